"""Named positions of the variables and constraint rows of the sparse MPC QP.

The decision vector is ``z = (x_0, …, x_N, u_0, …, u_{N−1}, s_1, …, s_N)`` and the constraint
rows come in blocks, in this order: initial state, dynamics, input bounds, input-rate bounds,
state upper bounds, state lower bounds, slack non-negativity. Blocks that a problem does not need
have zero rows. Every offset the QP builder and the online loop use comes from here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class QPLayout:
    """Offsets of the sparse MPC QP.

    Parameters
    ----------
    n_x, n_u : int
        State and input dimensions.
    horizon : int
        N.
    n_bounded : int
        Number of states with a finite bound (rows per step of each state-bound block).
    has_input_rows, has_rate_rows, has_slacks : bool
        Which optional blocks exist.

    Examples
    --------
    >>> lay = QPLayout(n_x=2, n_u=1, horizon=3, n_bounded=0, has_input_rows=True,
    ...                has_rate_rows=False, has_slacks=False)
    >>> lay.x(1), lay.u(0), lay.n_variables
    (slice(2, 4, None), slice(8, 9, None), 11)
    """

    n_x: int
    n_u: int
    horizon: int
    n_bounded: int
    has_input_rows: bool
    has_rate_rows: bool
    has_slacks: bool

    # ---- variables -------------------------------------------------------------------------
    @property
    def n_state_vars(self) -> int:
        """Number of predicted-state entries, ``(N + 1)·n_x``."""
        return (self.horizon + 1) * self.n_x

    @property
    def n_input_vars(self) -> int:
        """Number of input entries, ``N·n_u``."""
        return self.horizon * self.n_u

    @property
    def n_slack_vars(self) -> int:
        """Number of slack entries, ``N·n_bounded`` when soft, else 0."""
        return self.horizon * self.n_bounded if self.has_slacks else 0

    @property
    def n_variables(self) -> int:
        """Length of ``z``."""
        return self.n_state_vars + self.n_input_vars + self.n_slack_vars

    def x(self, k: int) -> slice:
        """Entries of ``x_k`` in ``z`` (``0 ≤ k ≤ N``)."""
        return slice(k * self.n_x, (k + 1) * self.n_x)

    def u(self, k: int) -> slice:
        """Entries of ``u_k`` in ``z`` (``0 ≤ k < N``)."""
        start = self.n_state_vars + k * self.n_u
        return slice(start, start + self.n_u)

    def s(self, k: int) -> slice:
        """Entries of the slack ``s_k`` in ``z`` (``1 ≤ k ≤ N``)."""
        start = self.n_state_vars + self.n_input_vars + (k - 1) * self.n_bounded
        return slice(start, start + self.n_bounded)

    @property
    def states(self) -> slice:
        """All ``x_0..x_N``."""
        return slice(0, self.n_state_vars)

    @property
    def inputs(self) -> slice:
        """All ``u_0..u_{N−1}``."""
        return slice(self.n_state_vars, self.n_state_vars + self.n_input_vars)

    @property
    def slacks(self) -> slice:
        """All slacks."""
        start = self.n_state_vars + self.n_input_vars
        return slice(start, start + self.n_slack_vars)

    # ---- constraint rows -------------------------------------------------------------------
    def _block_sizes(self) -> tuple[int, ...]:
        N = self.horizon
        return (
            self.n_x,  # initial state
            N * self.n_x,  # dynamics
            N * self.n_u if self.has_input_rows else 0,
            N * self.n_u if self.has_rate_rows else 0,
            N * self.n_bounded,  # state upper
            N * self.n_bounded,  # state lower
            self.n_slack_vars,  # slack ≥ 0
        )

    def _block(self, index: int) -> slice:
        sizes = self._block_sizes()
        start = sum(sizes[:index])
        return slice(start, start + sizes[index])

    @property
    def n_constraints(self) -> int:
        """Number of rows of the constraint matrix."""
        return sum(self._block_sizes())

    @property
    def rows_initial(self) -> slice:
        """Rows ``x_0 = x``."""
        return self._block(0)

    @property
    def rows_dynamics(self) -> slice:
        """Rows ``A x_k + B u_k − x_{k+1} = −e``, k = 0..N−1."""
        return self._block(1)

    def rows_dynamics_k(self, k: int) -> slice:
        """Dynamics rows of step ``k``."""
        start = self._block(1).start + k * self.n_x
        return slice(start, start + self.n_x)

    @property
    def rows_input(self) -> slice:
        """Rows ``u_min ≤ u_k ≤ u_max``."""
        return self._block(2)

    @property
    def rows_rate(self) -> slice:
        """Rows ``du_min ≤ u_k − u_{k−1} ≤ du_max`` (row block k = 0 involves ``u_prev``)."""
        return self._block(3)

    def rows_rate_k(self, k: int) -> slice:
        """Rate rows of step ``k``."""
        start = self._block(3).start + k * self.n_u
        return slice(start, start + self.n_u)

    @property
    def rows_state_upper(self) -> slice:
        """Rows ``x_k[J] − s_k ≤ x_max[J]`` (``s_k`` absent when hard), k = 1..N."""
        return self._block(4)

    @property
    def rows_state_lower(self) -> slice:
        """Rows ``x_k[J] + s_k ≥ x_min[J]``, k = 1..N."""
        return self._block(5)

    @property
    def rows_slack(self) -> slice:
        """Rows ``s ≥ 0``."""
        return self._block(6)
