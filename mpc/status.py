"""Status taxonomy of the MPC solves and of the commands they produce.

Every backend (OSQP, the explicit region table) maps its own statuses onto :class:`SolveStatus`
in one table in its module. ``OPTIMAL_INACCURATE`` is a status of its own: it is used, counted
in the statistics and logged, never silently merged with ``OPTIMAL``.
"""

from __future__ import annotations

from enum import Enum


class SolveStatus(Enum):
    """Outcome of one solve of the MPC problem."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    MAX_ITER = "max_iter"
    TIME_LIMIT = "time_limit"
    NON_CONVEX = "non_convex"
    INTERRUPTED = "interrupted"
    OUTSIDE_REGIONS = "outside_regions"
    ERROR = "error"

    @property
    def usable(self) -> bool:
        """True if the solution may be applied (optimal, possibly inaccurate)."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.OPTIMAL_INACCURATE)


class CommandSource(Enum):
    """Where the applied command came from."""

    QP = "qp"
    """The current solve (online QP or explicit region)."""
    SHIFTED_PLAN = "shifted_plan"
    """Fallback 1: the next input of the last accepted plan."""
    LQR = "lqr"
    """Fallback 2: the saturated LQR law ``u = u_s − K (x − x_s)``."""
    STEADY_INPUT = "steady_input"
    """Fallback 2 when there is no LQR law ((A, B) not stabilisable, e.g. an exosystem in the
    state): the saturated steady input ``u_s`` of the current target."""
    ZERO_INPUT = "zero_input"
    """Guard of the guards: zero (saturated), only if even the fallback came out non-finite."""
