"""OSQP backend of the online MPC: settings for control, the status table, a thin workspace.

Named with a trailing underscore so that it never shadows the ``osqp`` package.

Why these settings (:meth:`OSQPSettings.control`)
-------------------------------------------------
Two presets, one per QP form of :class:`mpc.OnlineMPC`, measured on the pendulum benchmark
(``frictionlab bench mpc``: N = 50, one input, 2000 closed-loop steps) and on a mass–spring
(N = 20) against tight solves from the same states.

The condensed form (inputs only, dense Hessian, box rows), ``formulation="condensed"``:

* ``alpha = 1.0`` (no over-relaxation; OSQP's default is 1.6): with the relaxation, the error
  on the inactive constraints decays only like ``|1 − α| = 0.6`` per iteration, so a
  warm-started solve whose active set did not change still needs 10–15 iterations (median 15,
  p99 20 at ``check_termination = 5``); plain ADMM meets the same tolerance in 2 (max 10), and
  the command agrees with a tight solve to 1e-11 V (median; max 1e-7 V) instead of 7e-7 V
  (max 6e-3 V). Over-relaxation pays off on cold starts, which a control loop has once.
* ``check_termination = 2``: a termination check costs about as much as an iteration
  (residuals, objective); with ~2 iterations per solve, checking every 2 stops right away
  without a check after every iteration (1 gives larger command errors, up to 6e-4 V).
* ``adaptive_rho_interval = 10``: plain ADMM is slow on some saturated transients with rate
  bounds (a force-input pendulum with |Δu| ≤ 0.5 N per sample hit ``max_iter = 400`` and fell
  back 4 times in 240 steps with OSQP's automatic interval, which never adapts rho inside such
  short solves); adapting rho every 10 iterations brings those solves to ≤ 124 iterations and
  no fallback, and costs nothing in the 2-iteration solves.
* Accuracy on saturated transients is that of ``eps = 1e-4`` for both presets: on the
  force-input pendulum with |u| ≤ 3 N, command errors up to 4e-2 N against a tight solve
  (the sparse preset: the same), while unsaturated steps agree to ~1e-10. With ``alpha = 1``
  tighter tolerances are cheap in the median (eps 1e-6: still 2 iterations, max error 6e-4 N)
  but lengthen the transients (p99 88 instead of 32 iterations); pass ``eps_abs``/``eps_rel``
  to :meth:`OSQPSettings.control` to trade them.

The condensed form with soft state bounds (``soft_state_bounds=True``: slacks after ``U``):
the same preset with ``polishing = True``. The ℓ1 penalty ρ (1e3 by default) is large against
the condensed Hessian (eigenvalues 0.2–0.6 on the rig runner's pendulum MPC, N = 20 at 2 ms),
and every inactive slack's ``s ≥ 0`` row carries the multiplier ρ: at eps 1e-4 ADMM's
multipliers are off by ~1e-4·ρ, and the command by 1e-2–1 V (median 2e-2 V against a tight
solve along a closed loop with active slacks, max 11 V). Polishing (one reduced KKT solve on
the active set ADMM identified) makes it exact: median |Δu| 1e-9 V with the slacks active, but
costs ~50–60 µs of OSQP time per solve at these sizes. So :class:`mpc.OnlineMPC` first solves
slack-free QPs with the rows of the hard-bounded one, each state row inside its bounds or
beyond them with the linear ℓ1 cost (:mod:`mpc.exact_penalty`, unpolished, state rows scaled
to unit norm, eps_abs ≤ 1e-7, eps_rel ≤ 1e-8, ≤ 50 iterations), and keeps the plan when its
multipliers certify it (all ``|y| ≤ ρ``, primal residual ≤ 1e-6 in input units): ~2 iterations
and 10–18 µs instead of 70–90 µs, with or without active slacks, the command within 2e-7 V of
the exact soft optimum. The polished soft solve is the fallback of an uncertified one. Where
ADMM does not identify the active set within ``max_iter`` (kicks far outside the bounds that a
40 ms horizon cannot undo) the soft solve stops inaccurate or falls back like any other; the
sparse preset is no better there and is inaccurate everywhere else on this problem (median
|Δu| 5e-2–0.8 V). Polishing prints through stdout, so these solves go through the quiet path
of :meth:`OSQPWorkspace.solve` (a few µs).

The sparse form (states and inputs, equality rows for the dynamics), the default preset:

* ``alpha = 1.6``, ``check_termination = 5``: here plain ADMM stops early on the slowly moving
  dynamics rows (command errors up to 2.8 N on the mass–spring against 0.2 N with 1.6), so the
  sparse form keeps OSQP's relaxation and checks every 5 iterations (median 10 iterations).

Common to both:

* ``eps_abs = eps_rel = 1e-4``: the command only needs to be right to well below actuator
  resolution (a 12-bit DAC on ±10 V is 5e-3 V); tighter tolerances cost iterations every sample.
* ``max_iter = 400`` and an optional ``time_limit_s``: a bounded budget per sample. A solve that
  does not finish inside it is not used; the controller falls back (shifted plan, then LQR).
  400 iterations is a warm-start budget: a closed loop needs ~2–30 per sample. From a cold
  start (the first step, or a state far from the last plan's prediction) ADMM needs
  thousands on degenerate soft problems: on the review double integrator (N = 15, ρ = 50,
  50 seeded random states, ``frictionlab bench mpc``, key ``cold_soft_states``) the sparse
  preset falls back on 10 and is inaccurate on 28 (|Δu| up to 0.6 against cvxpy + Clarabel),
  and the condensed soft solve without the finish below fell back on 33 (the same states
  without the bench's untimed first solve). :class:`mpc.OnlineMPC` therefore
  finishes soft condensed solves exactly with DAQP (:mod:`mpc.dense_finish`): on cold steps
  before ADMM, otherwise when ADMM ends not OPTIMAL; now 0 fallbacks, |Δu| ≤ 2e-11.
* ``polishing = False``: polishing factorises a reduced KKT system after ADMM, as expensive as a
  setup; in a real-time loop it adds latency for accuracy the command does not need. The
  reference checks use :meth:`OSQPSettings.tight` (polishing on, eps 1e-10).
* ``rho = 0.1`` with ``adaptive_rho`` on and ``adaptive_rho_interval = 0`` (OSQP chooses the
  interval from the setup time): rho updates refactorise the KKT matrix, so they stay rare once
  warm. With ``alpha = 1`` rho between 0.01 and 0.1 gave the same iteration counts; a fixed rho
  (no adaptation) gave wrong commands (up to 3e-2 V) on the saturated transients.
* ``check_dualgap = False``: OSQP 1.x can also require a small duality gap; on the pendulum
  closed loop it doubled the iteration count at the tail (p99) with no effect on the command.
  Termination then uses the classic primal/dual residual test.
* ``warm_starting = True``: OSQP 1.x restarts ADMM from the previous primal/dual iterate, which
  for MPC is already close to the new solution (shifting it by one sample first did not reduce
  the iterations further).

The hot path (:meth:`OSQPWorkspace.update_vectors`, :meth:`OSQPWorkspace.solve`) calls the
compiled solver object held by ``osqp.OSQP`` directly when it has the expected methods (feature
detected at setup). The public wrapper re-clips infinite bounds and builds a ``SimpleNamespace``
of every info field on each call, ~30 µs per sample in our measurements, half the real-time
budget; here the bounds are clipped to ``OSQP_INFTY`` by the caller's templates instead, and
:class:`RawSolve` is a named tuple (a frozen dataclass costs ~2 µs to build, per sample).
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from mpc.errors import InvalidParameter
from mpc.status import SolveStatus
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)
_STDOUT_SWAP_LOCK = threading.Lock()


def _status_table() -> dict[int, SolveStatus]:
    import osqp

    S = osqp.SolverStatus
    return {
        int(S.OSQP_SOLVED): SolveStatus.OPTIMAL,
        int(S.OSQP_SOLVED_INACCURATE): SolveStatus.OPTIMAL_INACCURATE,
        int(S.OSQP_PRIMAL_INFEASIBLE): SolveStatus.INFEASIBLE,
        int(S.OSQP_PRIMAL_INFEASIBLE_INACCURATE): SolveStatus.INFEASIBLE,
        int(S.OSQP_DUAL_INFEASIBLE): SolveStatus.UNBOUNDED,
        int(S.OSQP_DUAL_INFEASIBLE_INACCURATE): SolveStatus.UNBOUNDED,
        int(S.OSQP_MAX_ITER_REACHED): SolveStatus.MAX_ITER,
        int(S.OSQP_TIME_LIMIT_REACHED): SolveStatus.TIME_LIMIT,
        int(S.OSQP_NON_CVX): SolveStatus.NON_CONVEX,
        int(S.OSQP_SIGINT): SolveStatus.INTERRUPTED,
        int(S.OSQP_UNSOLVED): SolveStatus.ERROR,
    }


def map_status(status_val: int) -> SolveStatus:
    """Translate an OSQP ``info.status_val`` into :class:`SolveStatus` (unknown → ERROR)."""
    return _STATUS_TABLE.get(int(status_val), SolveStatus.ERROR)


_STATUS_TABLE: dict[int, SolveStatus] = _status_table()

#: ``info.status_polish`` values of a polish that did its job: 1 (successful) and 2 (no active
#: constraint at the ADMM solution: nothing to polish, OSQP prints "Polishing not needed").
#: Failed (−1), a linear-system error (−2) or not performed (0) with polishing requested make
#: a solved status OPTIMAL_INACCURATE (:meth:`OSQPWorkspace.solve`).
_POLISH_OK = frozenset({1, 2})

#: OSQP's ``status_val`` of a time-limit stop (also used for a budget spent before a solve).
TIME_LIMIT_STATUS_VAL: int = next(
    k for k, v in _STATUS_TABLE.items() if v is SolveStatus.TIME_LIMIT
)
#: OSQP's code of a solved problem: the status value of a plan certified without OSQP's own
#: "solved" (the active-set finish of :mod:`mpc.exact_penalty`).
SOLVED_STATUS_VAL: int = next(k for k, v in _STATUS_TABLE.items() if v is SolveStatus.OPTIMAL)


def osqp_infinity() -> float:
    """OSQP's infinity (``OSQP_INFTY``): bounds at or beyond ±this value are absent."""
    import osqp

    return float(osqp.constant("OSQP_INFTY"))


@dataclass(frozen=True)
class OSQPSettings:
    """OSQP settings used by :class:`mpc.OnlineMPC` (see the module docstring for the why).

    Attributes
    ----------
    eps_abs, eps_rel : float
        Absolute and relative termination tolerances.
    max_iter : int
        Iteration budget per solve.
    check_termination : int
        Check the termination criteria every this many iterations.
    polishing : bool
        Polish the ADMM solution (an extra KKT solve; exact active-set accuracy).
    polish_refine_iter : int
        Iterative refinement steps of the polish.
    time_limit_s : float or None
        Wall-clock budget per solve [s]; None for no limit.
    adaptive_rho : bool
    adaptive_rho_interval : int
        0 lets OSQP choose.
    warm_starting : bool
    scaling : int
        Ruiz equilibration iterations.
    check_dualgap : bool
        Also require a small duality gap to terminate (OSQP 1.x criterion).
    rho : float
        Initial ADMM step size.
    alpha : float
        ADMM relaxation parameter in (0, 2); 1 is plain ADMM.
    """

    eps_abs: float = 1e-4
    eps_rel: float = 1e-4
    max_iter: int = 400
    check_termination: int = 5
    polishing: bool = False
    polish_refine_iter: int = 3
    time_limit_s: float | None = None
    adaptive_rho: bool = True
    adaptive_rho_interval: int = 0
    warm_starting: bool = True
    scaling: int = 10
    check_dualgap: bool = False
    rho: float = 0.1
    alpha: float = 1.6

    @classmethod
    def control(
        cls, formulation: str = "sparse", *, soft_state_bounds: bool = False, **overrides: Any
    ) -> OSQPSettings:
        """The real-time preset of a QP form, with optional overrides.

        Parameters
        ----------
        formulation : {"sparse", "condensed"}
            ``"sparse"``: the defaults of this class; ``"condensed"``: plain ADMM
            (``alpha = 1``), a termination check every 2 iterations and a rho adaptation
            every 10 (module docstring).
        soft_state_bounds : bool
            The QP has ℓ1 slacks of soft state bounds. For the condensed form this turns
            polishing on (module docstring: without it the large slack multipliers leave the
            command off by up to volts); no effect on the sparse form.
        **overrides
            Any field of :class:`OSQPSettings`.
        """
        if formulation == "sparse":
            base = cls()
        elif formulation == "condensed":
            base = cls(
                alpha=1.0,
                check_termination=2,
                adaptive_rho_interval=10,
                polishing=bool(soft_state_bounds),
            )
        else:
            raise InvalidParameter("formulation", "'sparse' or 'condensed'", formulation)
        return replace(base, **overrides)

    @classmethod
    def tight(cls, **overrides: Any) -> OSQPSettings:
        """Reference-accuracy preset: eps 1e-10, polishing, large budget (for checks)."""
        base = cls(
            eps_abs=1e-10,
            eps_rel=1e-10,
            max_iter=200_000,
            check_termination=25,
            polishing=True,
            polish_refine_iter=20,
        )
        return replace(base, **overrides)

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidParameter(name, "a finite float ≥ 0", value)
        if self.max_iter < 1:
            raise InvalidParameter("max_iter", "an integer ≥ 1", self.max_iter)
        if self.check_termination < 0:
            raise InvalidParameter("check_termination", "an integer ≥ 0", self.check_termination)
        if not (np.isfinite(self.alpha) and 0.0 < self.alpha < 2.0):
            raise InvalidParameter("alpha", "a float in (0, 2)", self.alpha)
        if not (np.isfinite(self.rho) and self.rho > 0.0):
            raise InvalidParameter("rho", "a finite float > 0", self.rho)
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InvalidParameter("time_limit_s", "None or a time > 0 [s]", self.time_limit_s)

    def as_osqp_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``osqp.OSQP.setup`` / ``update_settings``."""
        kwargs = asdict(self)
        time_limit = kwargs.pop("time_limit_s")
        kwargs = {k: (int(v) if isinstance(v, bool) else v) for k, v in kwargs.items()}
        if time_limit is not None:
            kwargs["time_limit"] = float(time_limit)
        kwargs["verbose"] = False
        return kwargs


class RawSolve(NamedTuple):
    """What one OSQP solve returned (immutable).

    Attributes
    ----------
    z : ndarray
        The primal iterate (a fresh array owned by this object).
    status : SolveStatus
    status_val : int
        OSQP's status code (``raw_status`` gives its name).
    iterations : int
    solver_time_s : float
        OSQP's ``run_time`` (update + solve + polish) [s].
    objective : float
        ``½ zᵀPz + qᵀz`` as OSQP reports it.
    """

    z: FloatArray
    status: SolveStatus
    status_val: int
    iterations: int
    solver_time_s: float
    objective: float

    @property
    def raw_status(self) -> str:
        """OSQP's name of the status (e.g. ``"OSQP_MAX_ITER_REACHED"``)."""
        import osqp

        try:
            return osqp.SolverStatus(self.status_val).name
        except ValueError:
            return f"unknown OSQP status {self.status_val}"


class OSQPWorkspace:
    """One OSQP problem, set up once, with in-place vector/Hessian updates.

    Parameters
    ----------
    P : scipy.sparse.csc_matrix
        Upper-triangular Hessian.
    q : ndarray
    A : scipy.sparse.csc_matrix
    l, u : ndarray
        Bounds (±inf allowed; clipped to ``OSQP_INFTY`` here).
    settings : OSQPSettings
    """

    def __init__(
        self,
        P: sp.csc_matrix,
        q: FloatArray,
        A: sp.csc_matrix,
        l: FloatArray,
        u: FloatArray,
        settings: OSQPSettings,
    ) -> None:
        import osqp

        self.settings = settings
        self._solver = osqp.OSQP()
        self.infinity = osqp_infinity()
        self._solver.setup(P, q, A, self.clip(l), self.clip(u), **settings.as_osqp_kwargs())
        self._quiet_polish = settings.polishing
        self._last_y: FloatArray = np.zeros(A.shape[0])
        self._last_info: Any = None
        ext = getattr(self._solver, "_solver", None)
        needed = ("update_data_vec", "solve", "info", "solution")
        self._ext = ext if ext is not None and all(hasattr(ext, n) for n in needed) else None
        if self._ext is None:
            _log.info(
                "osqp %s: compiled solver not found; using the public wrapper", osqp.__version__
            )

    def clip(self, bound: FloatArray) -> FloatArray:
        """``bound`` with ±inf replaced by ±``OSQP_INFTY``."""
        return np.clip(bound, -self.infinity, self.infinity)

    def update_vectors(
        self, q: FloatArray | None = None, l: FloatArray | None = None, u: FloatArray | None = None
    ) -> None:
        """Replace ``q``, ``l``, ``u`` (bounds must already be clipped, see :meth:`clip`)."""
        if self._ext is not None:
            self._ext.update_data_vec(q, l, u)  # positional: pybind keyword matching costs ~1 µs
        else:
            self._solver.update(q=q, l=l, u=u)

    def update_hessian(self, Px: FloatArray) -> None:
        """Replace the data of ``P`` (same sparsity pattern)."""
        self._solver.update(Px=Px)

    def update_settings(self, settings: OSQPSettings) -> None:
        """Change the solver settings without a new setup (tolerances, budgets, polishing)."""
        kwargs = settings.as_osqp_kwargs()
        kwargs.pop("scaling")
        kwargs.pop("adaptive_rho")
        kwargs.pop("adaptive_rho_interval")
        if settings.time_limit_s is None:
            kwargs["time_limit"] = 1e10  # OSQP's "no limit" default
        self._solver.update_settings(**kwargs)
        self.settings = settings
        self._quiet_polish = settings.polishing

    def set_budget(self, max_iter: int, time_limit_s: float | None) -> None:
        """Change only the iteration and time budget of the next solves.

        Parameters
        ----------
        max_iter : int
            ≥ 1.
        time_limit_s : float or None
            Wall-clock budget [s], > 0; None for no limit.
        """
        if max_iter < 1:
            raise InvalidParameter("max_iter", "an integer ≥ 1", max_iter)
        if time_limit_s is not None and not time_limit_s > 0:
            raise InvalidParameter("time_limit_s", "None or a time > 0 [s]", time_limit_s)
        self._solver.update_settings(
            max_iter=int(max_iter), time_limit=1e10 if time_limit_s is None else time_limit_s
        )

    def primal_residual(self) -> float:
        """OSQP's primal residual ``‖A z − z̄‖∞`` of the last solve (``z̄`` within the bounds):
        an upper bound on how far ``A z`` is outside them, in the rows' units."""
        info = self._ext.info if self._ext is not None else self._last_info
        return float(info.prim_res)

    def dual(self) -> FloatArray:
        """The dual iterate ``y`` (one multiplier per constraint row) of the last solve.

        OSQP's sign convention: positive where the upper bound is active, negative where the
        lower one is. A fresh array.
        """
        if self._ext is not None:
            return np.array(self._ext.solution.y)
        return np.array(self._last_y)

    def warm_start(self, z: FloatArray | None = None, y: FloatArray | None = None) -> None:
        """Set the starting primal (and dual) iterate."""
        self._solver.warm_start(x=z, y=y)

    def _solve_quietly(self) -> RawSolve:
        # With polishing on, OSQP prints "Polishing not needed ..." through sys.stdout when no
        # constraint is active (verbose=False does not silence it), which would corrupt a
        # caller's --json output. Polished solves are reference checks, not the real-time
        # path, so the ~µs of redirecting sys.stdout (process-wide, briefly) are affordable.
        # The swap of sys.stdout is process-wide: one lock so that overlapping polished solves
        # in two threads cannot restore each other's buffers (leaving stdout on a dead one).
        self._quiet_polish = False
        try:
            with _STDOUT_SWAP_LOCK, contextlib.redirect_stdout(io.StringIO()) as note:
                raw = self.solve()
        finally:
            self._quiet_polish = True
        if note.getvalue():
            _log.debug("OSQP: %s", note.getvalue().strip())
        return raw

    def solve(self) -> RawSolve:
        """Run ADMM from the current warm start and translate the result."""
        ext = self._ext
        if self._quiet_polish:
            return self._solve_quietly()
        if ext is not None:
            ext.solve()
            info = ext.info
            z = ext.solution.x
        else:
            res = self._solver.solve(raise_error=False)
            info, z = res.info, res.x
            self._last_y = res.y
            self._last_info = info
        code = int(info.status_val)
        status = _STATUS_TABLE.get(code, SolveStatus.ERROR)
        if status is SolveStatus.OPTIMAL and self.settings.polishing:
            polish = int(info.status_polish)
            if polish not in _POLISH_OK:
                # The answer is ADMM's at eps (the soft condensed QP: 1e-2–1 V off), not the
                # polished one that was asked for: say so (review S3).
                _log.debug("OSQP solved, but the polish did not take (status %d)", polish)
                status = SolveStatus.OPTIMAL_INACCURATE
        return RawSolve(
            z,
            status,
            code,
            int(info.iter),
            float(info.run_time),
            float(info.obj_val),
        )
