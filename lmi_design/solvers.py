"""Conic (SDP) solver choice, solver settings and the one cvxpy-status table.

Numerical policy (the one place it is set)
------------------------------------------
Every LMI here is solved on a plant scaled so that the state matrices are balanced and the
performance level is of order one (see :mod:`lmi_design.scaling`).  A strict inequality
``F ≺ 0`` is imposed as ``F ⪯ −ε I`` with ``ε = STRICTNESS`` (dimensionless, on that scale).
The margin must sit well above what the solver resolves, otherwise the "strict" LMI proves
nothing: Clarabel is run with feasibility / gap tolerances ``1e-8`` (``ε / tol = 100``; tighter
tolerances stall its KKT solves on these degenerate SDPs), SCS with ``1e-7`` (SCS is first
order: its answers are checked, not trusted).  Interior-point residuals scale with the size of
``X, Y``, so certificate checks of an LMI solution are relative to the matrix norm
(``tests/solver_tolerances.py``: ``lmi_eig_rel``).  Near the optimum the H∞ SDP is degenerate
(the coupling ``[[X, I], [I, Y]]`` turns singular) and ``X, Y`` span several decades, so the
solver stalls at ``OPTIMAL_INACCURATE`` short of it, whatever the tolerances; the synthesis
re-solves in coordinates where the first solution's ``X, Y`` and LMI slacks are ≈ I
(:mod:`lmi_design.lmi_synthesis`, "Why the level is re-centred"), which converges and proves
the level within 4.1e-5 of the Riccati optimum on the benchmark's plants up to order 10.
Such an inaccurate level is not a bound (the same LMIs solved in other coordinates reported
levels on both sides of the optimum); :func:`lmi_design.level_check.proven_level` re-checks the
solution in double precision and reports the level it does prove.  No level is taken from the
solver alone: the controller is rebuilt and its closed-loop norm recomputed
(:mod:`lmi_design.certify`).
"""

from __future__ import annotations

import enum
import importlib.util
import logging
import time
import warnings
from dataclasses import dataclass
from typing import Any

import cvxpy as cp

from lmi_design.errors import SolverUnavailable

_log = logging.getLogger(__name__)

INACCURATE_WARNING = "Solution may be inaccurate"
"""The start of cvxpy's ``UserWarning`` for an inaccurate solve, ignored process-wide once
this module is imported (by message: cvxpy attributes it to its caller's frame, here
:func:`solve`): :func:`solve` maps the status and logs
it (never silently accepted), so the duplicate would only reach a CLI user's terminal
unformatted.  A filter installed once, not ``warnings.catch_warnings`` around each solve: that
context manager swaps the process-wide filter list and is not thread-safe (two designs in two
threads restored each other's filters, and the warning leaked through)."""


def _install_inaccurate_filter() -> None:
    """Put the :data:`INACCURATE_WARNING` filter in place unless it already is.

    Called at import and by :func:`solve` (a ``catch_warnings`` block of the caller's, e.g.
    pytest's per-test one, may have dropped it since); reading ``warnings.filters`` is safe
    across threads, and the insert happens once per filter list."""
    probe = ("ignore", INACCURATE_WARNING, UserWarning, None)
    for action, message, category, module, _ in warnings.filters:
        pattern = getattr(message, "pattern", message)
        mod = getattr(module, "pattern", module)
        if (action, pattern, category, mod or None) == probe:
            return
    try:
        warnings.filterwarnings("ignore", message=INACCURATE_WARNING, category=UserWarning)
    except ValueError:  # another thread inserted it between the check and the insert
        pass


_install_inaccurate_filter()

STRICTNESS: float = 1e-6
"""Margin ``ε`` of every strict LMI ``F ⪯ −ε I`` (dimensionless, on the scaled plant)."""


class SolveStatus(enum.Enum):
    """Outcome of one conic solve, mapped from the backend's status by :data:`STATUS_TABLE`."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    UNBOUNDED = "unbounded"
    UNBOUNDED_INACCURATE = "unbounded_inaccurate"
    SOLVER_ERROR = "solver_error"
    ITERATION_LIMIT = "iteration_limit"

    @property
    def has_solution(self) -> bool:
        """True when the variables hold a (possibly inaccurate) primal solution."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.OPTIMAL_INACCURATE)


STATUS_TABLE: dict[str, SolveStatus] = {
    cp.OPTIMAL: SolveStatus.OPTIMAL,
    cp.OPTIMAL_INACCURATE: SolveStatus.OPTIMAL_INACCURATE,
    cp.INFEASIBLE: SolveStatus.INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: SolveStatus.INFEASIBLE_INACCURATE,
    cp.UNBOUNDED: SolveStatus.UNBOUNDED,
    cp.UNBOUNDED_INACCURATE: SolveStatus.UNBOUNDED_INACCURATE,
    cp.SOLVER_ERROR: SolveStatus.SOLVER_ERROR,
    cp.USER_LIMIT: SolveStatus.ITERATION_LIMIT,
    "iteration_limit": SolveStatus.ITERATION_LIMIT,
}
"""The one table translating cvxpy's status strings (for every backend) to :class:`SolveStatus`."""


@dataclass(frozen=True)
class SolverSpec:
    """A supported conic backend.

    Attributes
    ----------
    name : str
        cvxpy solver name.
    module : str
        Python module whose presence means the backend is installed.
    install_hint : str
        What to install when it is missing.
    options : dict
        Keyword options passed to ``Problem.solve`` (tolerances of the numerical policy).
    """

    name: str
    module: str
    install_hint: str
    options: dict[str, Any]


SOLVERS: dict[str, SolverSpec] = {
    "CLARABEL": SolverSpec(
        "CLARABEL",
        "clarabel",
        "pip install clarabel",
        {
            "tol_gap_abs": 1e-8,
            "tol_gap_rel": 1e-8,
            "tol_feas": 1e-8,
            "tol_ktratio": 1e-7,
            "max_iter": 200,
            # One thread for the KKT factorisation (faer): these KKT systems (a few hundred
            # rows up to order 20) gain nothing from a second thread; measured on the shared
            # 2-core box, order 8/10 designs took 17% less wall time, with bit-identical answers
            # (γ and the certified level of random_plant(8, 800) and (10, 1000), three runs
            # each), and parallel designs (threads or processes) no longer oversubscribe.
            "max_threads": 1,
        },
    ),
    "SCS": SolverSpec("SCS", "scs", "pip install scs", {"eps": 1e-7, "max_iters": 200_000}),
    "MOSEK": SolverSpec("MOSEK", "mosek", "pip install mosek (and a licence)", {}),
}


MARGIN_SOLVE_OVERRIDES: dict[str, dict[str, Any]] = {
    "CLARABEL": {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6},
}
"""Options replacing :data:`SOLVERS`' for the controller-rebuild solves (per backend).

Their objective is the coupling margin ``t`` of ``[[X, I], [I, Y]] ⪰ t I`` (~1e-4 to 1e-1 on
the scaled plant), a conditioning aid and not a level: a duality gap of 1e-6 leaves it within
~1% at the smallest, while the feasibility tolerance stays 1e-8 (``STRICTNESS / tol_feas =
100``, so the strict LMIs still mean what they say) and the rebuilt controller is certified on
the closed loop anyway.  Measured on the benchmark's random plants of order 8–14: 15–21
interior-point iterations instead of 18–42 (the last ones only polished ``t`` in its fourth
digit), the same certified levels."""


def margin_solve_options(solver: str) -> dict[str, Any]:
    """Options of a rebuild (margin) solve with ``solver``: :data:`MARGIN_SOLVE_OVERRIDES`."""
    return dict(MARGIN_SOLVE_OVERRIDES.get(solver.upper(), {}))


def is_available(solver: str) -> bool:
    """Return whether ``solver`` can be used, checked without importing the backend.

    Parameters
    ----------
    solver : str
        Case-insensitive name: ``"CLARABEL"``, ``"SCS"`` or ``"MOSEK"``.

    Examples
    --------
    >>> is_available("CLARABEL")
    True
    """
    spec = SOLVERS.get(solver.upper())
    return spec is not None and importlib.util.find_spec(spec.module) is not None


def available_solvers() -> list[str]:
    """Names of the supported SDP backends that are installed, in preference order."""
    return [name for name in SOLVERS if is_available(name)]


def resolve_solver(solver: str) -> SolverSpec:
    """Return the :class:`SolverSpec` of ``solver`` or raise a clear error.

    Raises
    ------
    ValueError
        ``solver`` is not one of :data:`SOLVERS`.
    SolverUnavailable
        It is supported but not installed.
    """
    if not isinstance(solver, str) or solver.upper() not in SOLVERS:
        raise ValueError(f"solver: expected one of {sorted(SOLVERS)}; got {solver!r}")
    spec = SOLVERS[solver.upper()]
    if not is_available(spec.name):
        raise SolverUnavailable(spec.name, spec.install_hint)
    return spec


@dataclass(frozen=True)
class SolveReport:
    """What one call of :func:`solve` did.

    Attributes
    ----------
    status : SolveStatus
        Mapped status.
    raw_status : str
        cvxpy's status string.
    solver : str
        Backend name.
    compile_time_s : float
        cvxpy canonicalisation time [s] (0 on a cached DPP re-solve).
    solve_time_s : float
        Time spent in the backend [s].
    """

    status: SolveStatus
    raw_status: str
    solver: str
    compile_time_s: float
    solve_time_s: float


def solve(
    problem: cp.Problem, solver: str = "CLARABEL", *, quiet: bool = False, **overrides: Any
) -> SolveReport:
    """Solve ``problem`` with the policy's settings and map its status.

    ``OPTIMAL_INACCURATE`` is returned as such and logged as a warning; it is never reported as
    ``OPTIMAL``.  Backend exceptions become ``SOLVER_ERROR``.

    Parameters
    ----------
    problem : cvxpy.Problem
        A compiled (or DPP-parametrised) problem.
    solver : str
        Backend name, see :data:`SOLVERS`.
    quiet : bool
        Log ``OPTIMAL_INACCURATE`` and backend failures at INFO instead of WARNING (for a
        caller that handles them and reports what it keeps).
    **overrides
        Options replacing the defaults of :data:`SOLVERS` (and ``warm_start=False``).
    """
    spec = resolve_solver(solver)
    options = {**spec.options, **overrides}
    # cvxpy's default warm_start=True hands a re-solved DPP problem the previous backend
    # object, updated in place: Clarabel then keeps the equilibration of the old data, and a
    # cached level problem re-solved for another plant failed outright (random order-8 plant,
    # solver_error; fresh: solved). A new backend object per solve costs well under 1 ms.
    options.setdefault("warm_start", False)
    _install_inaccurate_filter()
    t0 = time.perf_counter()
    failed = False
    try:
        # cvxpy's duplicate "Solution may be inaccurate" warning is filtered at import
        # (INACCURATE_WARNING); the status is mapped and logged just below.
        problem.solve(solver=spec.name, **options)
        raw = str(problem.status)
    except cp.error.SolverError as exc:
        _log.log(logging.INFO if quiet else logging.WARNING, "%s failed: %s", spec.name, exc)
        raw = cp.SOLVER_ERROR
        failed = True
    status = STATUS_TABLE.get(raw, SolveStatus.SOLVER_ERROR)
    if status is SolveStatus.OPTIMAL_INACCURATE:
        _log.log(
            logging.INFO if quiet else logging.WARNING,
            "%s returned OPTIMAL_INACCURATE; the result is checked, not trusted",
            spec.name,
        )
    stats = problem.solver_stats
    compile_time = float(getattr(problem, "compilation_time", 0.0) or 0.0)
    if failed:
        # The problem's statistics still describe its previous solve: count the wall time of
        # this failed call as backend time instead.
        solve_time = max(time.perf_counter() - t0 - compile_time, 0.0)
    else:
        solve_time = float(stats.solve_time) if stats is not None and stats.solve_time else 0.0
    return SolveReport(status, raw, spec.name, compile_time, solve_time)
