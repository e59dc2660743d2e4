"""Online linear MPC solved by OSQP, built once and warm-started every sample.

:class:`OnlineMPC` poses the problem of :mod:`mpc.spec` as the sparse QP of
:mod:`mpc.qp_builder`, sets it up in OSQP once, and at every :meth:`OnlineMPC.step` writes only
the vectors (initial state, previous input, target) before a warm-started solve (with soft state
bounds in the condensed form, slack-free solves certified by their multipliers first,
:mod:`mpc.exact_penalty`; a soft solve ADMM leaves unfinished, and every cold step, is
finished exactly by DAQP, :mod:`mpc.dense_finish`). With ``formulation="auto"`` and soft
bounds in the condensed form, a step whose condensed solve is still not usable goes to a sparse
peer (the same problem in the sparse form, :mod:`mpc.sparse_peer`, built on first need or by
:meth:`OnlineMPC.warm_up`) before any fallback. A solve that
is not usable within the budget falls back to the shifted previous plan, then to the saturated
LQR law (or, when the model has no LQR law, to the saturated steady input, labelled so); the
command is always finite.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from mpc.cold_step import ColdStepTest
from mpc.condensed_qp import (
    CondensedLayout,
    CondensedVectors,
    build_condensed,
    condensed_hessian_data,
    condensed_maps,
)
from mpc.dense_finish import DenseSoftFinish
from mpc.errors import DimensionMismatch, InfeasibleTarget, InvalidParameter, NonFiniteInput
from mpc.exact_penalty import SLACK_ACTIVE, HardShortcut
from mpc.indexing import QPLayout
from mpc.osqp_ import (
    SOLVED_STATUS_VAL,
    TIME_LIMIT_STATUS_VAL,
    OSQPSettings,
    OSQPWorkspace,
    RawSolve,
    osqp_infinity,
)
from mpc.qp_builder import QPVectors, build_qp, hessian_data
from mpc.sparse_peer import SparsePeer
from mpc.spec import MPCSpec, StateConstraintKind, TerminalCost
from mpc.statistics import FallbackEvent, SolveStatistics, StatisticsRecorder
from mpc.status import CommandSource, SolveStatus
from mpc.target import SteadyState, TargetCalculator
from mpc.validation import FloatArray, as_vector, shape_of

_log = logging.getLogger(__name__)

_OPTIMAL = SolveStatus.OPTIMAL
_INACCURATE = SolveStatus.OPTIMAL_INACCURATE


#: Above this many condensed variables (N·n_u) "auto" keeps the sparse form: the dense
#: Hessian's factor grows like (N·n_u)² per iteration, the sparse one linearly in N.
CONDENSED_MAX_VARIABLES = 200


#: A soft condensed step counts as cold (:meth:`OnlineMPC._is_cold`: the exact dense finish
#: before ADMM) when a bounded state with finite bounds on both sides is off its one-step
#: prediction by more than this fraction of its bound interval.
COLD_JUMP_FRACTION = 0.1

#: ``status_val`` of a plan from the dense finish (OSQP's "solved") and of a cold-step
#: finish that failed (OSQP's "maximum iterations reached", with 0 iterations).
_FINISHED = SOLVED_STATUS_VAL
_FINISH_FAILED = 7


#: With soft state bounds "auto" condenses only while ``max ρ / λ_min(H)`` (the ℓ1 slack
#: penalty against the condensed Hessian's smallest curvature) stays below this. Measured:
#: the rig runner's ``pendulum-mpc`` (N = 20 at 1–10 ms, ratio 5e3) and the pendulum study
#: (N = 30 at 10 ms, 1e4) solve exactly with the polished condensed preset; MACHA (force input,
#: R = 1e-4, N = 60, ratio 5e6) does not (median |Δu| 0.5 N against a tight solve), and
#: stays sparse.
CONDENSED_SOFT_MAX_PENALTY_RATIO = 1e5


def choose_formulation(spec: MPCSpec) -> str:
    """The QP form ``formulation="auto"`` uses for ``spec``.

    ``"condensed"`` when the problem has at most :data:`CONDENSED_MAX_VARIABLES` inputs over
    the horizon and, with soft state bounds, the ℓ1 penalty is not too large against the
    condensed Hessian (:data:`CONDENSED_SOFT_MAX_PENALTY_RATIO`; the slacks then add a
    diagonal block and three sparse rows each, the soft preset polishes, and certified
    slack-free solves are tried first, :mod:`mpc.exact_penalty`); else ``"sparse"``. On the pendulum at N = 50 the condensed
    QP (50 variables, 50 rows) solves in ~2 warm-started iterations of half the cost of a
    sparse one (254 variables, 254 rows); with the soft bounds of the rig runner's
    ``pendulum-mpc`` (N = 20) its commands match a tight solve to ~1e-9 V in the median where
    the sparse real-time preset is off by ~5e-2 V, in about half its time (a third with no
    slack active), see ``frictionlab bench mpc``.

    Examples
    --------
    >>> import control, numpy as np
    >>> from mpc.spec import MPCSpec
    >>> sys = control.ss([[1.0, 1.0], [0.0, 1.0]], [[0.5], [1.0]], np.eye(2), 0.0, 1.0)
    >>> choose_formulation(MPCSpec.from_model(sys, 10, 1.0, 1.0, u_min=-1, u_max=1))
    'condensed'
    >>> choose_formulation(MPCSpec.from_model(sys, 10, 1.0, 1.0, x_min=-5, x_max=5))
    'condensed'
    >>> choose_formulation(MPCSpec.from_model(sys, 10, 1.0, 1.0, x_min=-5, x_max=5,
    ...                                       soft_penalty=1e8))
    'sparse'
    >>> choose_formulation(MPCSpec.from_model(sys, 201, 1.0, 1.0))
    'sparse'
    """
    if spec.horizon * spec.n_u > CONDENSED_MAX_VARIABLES:
        return "sparse"
    if spec.uses_slacks and soft_penalty_ratio(spec) > CONDENSED_SOFT_MAX_PENALTY_RATIO:
        return "sparse"
    return "condensed"


def _sparse_settings(settings: OSQPSettings) -> OSQPSettings:
    """The sparse preset with the tolerances, budget and polishing of ``settings`` (the sparse
    peer's: polished when the condensed soft solve is, so that its plan can pass the
    exact-penalty KKT check that an OPTIMAL label needs, :mod:`mpc.sparse_peer`)."""
    return OSQPSettings.control(
        "sparse",
        eps_abs=settings.eps_abs,
        eps_rel=settings.eps_rel,
        max_iter=settings.max_iter,
        time_limit_s=settings.time_limit_s,
        polishing=settings.polishing,
    )


def soft_penalty_ratio(spec: MPCSpec) -> float:
    """``max ρ / λ_min(H)``: the largest ℓ1 slack weight over the condensed Hessian's smallest
    eigenvalue (dimensionless for a single input; 0 without soft state bounds)."""
    if not spec.uses_slacks:
        return 0.0
    H = condensed_maps(spec).H
    rho = float(np.max(spec.soft_penalty[spec.bounded_states]))
    return rho / float(np.linalg.eigvalsh(H)[0])


@dataclass(frozen=True)
class MPCSolution:
    """Everything about one MPC step.

    Attributes
    ----------
    u : ndarray, shape (n_u,)
        The applied command (model units).
    U : ndarray, shape (N, n_u)
        The planned inputs of this solve (NaN-free; the fallback plan when not usable).
    X : ndarray, shape (N + 1, n_x)
        The predicted states of this solve.
    slack : ndarray, shape (N, n_bounded)
        State-bound violations of the plan (zeros when hard or absent).
    cost : float
        The MPC cost of the plan (QP objective plus the dropped constant), NaN if not usable.
    status : SolveStatus
    source : CommandSource
    iterations : int
    solver_time_s : float
    target : SteadyState
    """

    u: FloatArray
    U: FloatArray
    X: FloatArray
    slack: FloatArray
    cost: float
    status: SolveStatus
    source: CommandSource
    iterations: int
    solver_time_s: float
    target: SteadyState


class OnlineMPC:
    """Linear MPC with input, input-rate and soft (or hard) state constraints, OSQP-solved.

    Parameters
    ----------
    model : control.StateSpace
        Discrete-time prediction model (``dt > 0``), e.g. a rig's ``linearize()`` discretised
        at the controller rate with ``control.c2d``. States and inputs are deviations from the
        linearisation point (see :class:`mpc.MPCController` for the offsets).
    horizon : int
        Prediction horizon N [samples].
    Q, R : array_like
        Stage weights on ``x − x_s`` and ``u − u_s − M (x − x_s)`` (matrix, diagonal vector
        or scalar; ``M = input_target_gain``, default 0).
    terminal : {"dare", "none"} or array_like
        Terminal weight: the DARE solution for (A, B, Q, R) (default), zero, or a matrix.
    u_min, u_max : float or array_like
        Input bounds [input units]. Always hard.
    du_min, du_max : float or array_like
        Input change per sample bounds [input units / sample]. Hard.
    x_min, x_max : float or array_like
        State bounds, applied to ``x_1..x_N``.
    state_constraints : {"soft", "hard"}
        ``"soft"`` (default) adds slacks with the exact ℓ1 penalty ``soft_penalty``, so the QP
        is feasible from every state; ``"hard"`` is for reference problems.
    soft_penalty : float or array_like
        ℓ1 weight ρ per state [cost / state unit].
    soft_quadratic : float
        Quadratic slack weight σ.
    tracked_outputs : sequence of int, optional
        Model outputs set by the reference in :meth:`step` (default: none; regulation).
    control_inputs : sequence of int, optional
        Manipulated model inputs (default: all); the others (e.g. a disturbance input of a
        rig's linearisation) are left out of the prediction.
    input_target_gain : array_like, shape (n_u, n_x), optional
        ``M``: the input is pulled toward ``u_s + M (x_k − x_s)`` along the prediction instead
        of ``u_s`` (:mod:`mpc.spec`), e.g. ``M = [0, Γ]`` for an exosystem in the state, so
        that the regulator's steady input ``Γ w`` costs nothing. Default 0.
    settings : OSQPSettings, optional
        Default :meth:`OSQPSettings.control` for the chosen formulation (and, for the
        condensed one, whether it has soft state bounds: then polished).
    formulation : {"auto", "sparse", "condensed"}
        ``"sparse"``: states and inputs as variables (:mod:`mpc.qp_builder`), cost linear
        in N. ``"condensed"``: inputs (and the slacks of soft state bounds) only
        (:mod:`mpc.condensed_qp`), a dense but much smaller QP, faster for single-input rigs
        at long horizons. ``"auto"`` (default): :func:`choose_formulation`. The chosen one is
        :attr:`formulation`.
    infeasible_target : {"raise", "saturate"}
        What :meth:`step` does when the reference and the disturbance estimate admit no steady
        state within the bounds: raise :class:`InfeasibleTarget` (default), or use the
        saturated target of :meth:`TargetCalculator.saturated` and count it
        (:attr:`target_saturations`) — for closed loops with an estimated disturbance.
    name : str
        Used in logs.

    Raises
    ------
    NotDiscreteTime, DimensionMismatch, NonFiniteInput, InvalidParameter,
    InfeasibleConstraints, NotStabilizable

    Examples
    --------
    >>> import control, numpy as np
    >>> sys = control.ss([[1.0, 1.0], [0.0, 1.0]], [[1.0], [0.5]], np.eye(2), 0.0, 1.0)
    >>> mpc = OnlineMPC(sys, 5, np.eye(2), 1.0, terminal="none", u_min=-1, u_max=1,
    ...                 x_min=-5, x_max=5, state_constraints="hard",
    ...                 settings=OSQPSettings.tight())
    >>> np.round(mpc.step(np.array([4.0, 0.0])), 4).tolist()
    [-1.0]
    """

    def __init__(
        self,
        model: control.StateSpace,
        horizon: int,
        Q: object,
        R: object,
        *,
        terminal: TerminalCost | object = "dare",
        u_min: object = -np.inf,
        u_max: object = np.inf,
        du_min: object = -np.inf,
        du_max: object = np.inf,
        x_min: object = -np.inf,
        x_max: object = np.inf,
        state_constraints: StateConstraintKind = "soft",
        soft_penalty: object = 1e3,
        soft_quadratic: float = 0.0,
        tracked_outputs: object | None = None,
        control_inputs: object | None = None,
        input_target_gain: object | None = None,
        settings: OSQPSettings | None = None,
        formulation: str = "auto",
        infeasible_target: str = "raise",
        name: str = "OnlineMPC",
    ) -> None:
        if infeasible_target not in ("raise", "saturate"):
            raise InvalidParameter("infeasible_target", "'raise' or 'saturate'", infeasible_target)
        self.infeasible_target = infeasible_target
        # The problem's arguments, kept together: the sparse peer below is built from them too.
        problem_args: dict[str, Any] = dict(
            terminal=terminal,
            u_min=u_min,
            u_max=u_max,
            du_min=du_min,
            du_max=du_max,
            x_min=x_min,
            x_max=x_max,
            state_constraints=state_constraints,
            soft_penalty=soft_penalty,
            soft_quadratic=soft_quadratic,
            tracked_outputs=tracked_outputs,
            control_inputs=control_inputs,
            input_target_gain=input_target_gain,
        )
        self.spec = MPCSpec.from_model(model, horizon, Q, R, **problem_args)
        self.name = name
        if formulation not in ("auto", "sparse", "condensed"):
            raise InvalidParameter("formulation", "'auto', 'sparse' or 'condensed'", formulation)
        auto = formulation == "auto"
        if auto:
            formulation = choose_formulation(self.spec)
        self.formulation = formulation
        self.settings = (
            settings
            if settings is not None
            else OSQPSettings.control(
                formulation=formulation, soft_state_bounds=self.spec.uses_slacks
            )
        )
        self._condensed = formulation == "condensed"
        self._vectors: QPVectors | CondensedVectors
        self.layout: QPLayout | CondensedLayout
        if self._condensed:
            P, A, self.layout, maps = build_condensed(self.spec)
            self._vectors = CondensedVectors(self.spec, maps, osqp_infinity())
            self._vectors.refresh()
        else:
            qp = build_qp(self.spec)
            P, A, self.layout = qp.P, qp.A, qp.layout
            self._vectors = QPVectors(self.spec, qp.layout)
        self._targets = TargetCalculator(self.spec)
        self._workspace = OSQPWorkspace(
            P, self._vectors.q, A, self._vectors.l, self._vectors.u, self.settings
        )
        self._infinity = self._workspace.infinity
        # Soft bounds, condensed: try the hard QP first and certify it (mpc.exact_penalty).
        self._shortcut: HardShortcut | None = None
        self._dense_finish: DenseSoftFinish | None = None
        self._dense_finishes = 0
        self._finish_time_limits = 0
        self._cold_finishes = 0
        # The last accepted sample (state, command, affine term) for the cold-step test;
        # x_prev None: no accepted plan then.
        self._x_prev: FloatArray | None = None
        self._u_last: FloatArray | None = None
        self._e_last: FloatArray | None = None
        self._cold_test: ColdStepTest | None = None
        self._cold_flag: bool | None = None  # this step's cold test, once asked
        self._x_now: FloatArray = np.zeros(0)  # this step's state, for that test
        if isinstance(self._vectors, CondensedVectors) and self.spec.uses_slacks:
            self._shortcut = HardShortcut(self.spec, self._vectors, self.settings, self._infinity)
            self._dense_finish = DenseSoftFinish(P, A)
        self._try_shortcut = True
        self._soft_stale = False  # the soft workspace's iterate is older than the last step
        self._soft_time_limit = self.settings.time_limit_s  # the soft workspace's current one
        self._recorder = StatisticsRecorder()
        # "auto" with soft bounds, condensed: a sparse peer solves the steps whose condensed
        # solve (and its exact finish) is not usable, before any fallback plan. Built on first
        # need or by warm_up() (its OSQP setup is ~0.15 s; mpc.sparse_peer).
        self._sparse_peer: SparsePeer | None = None
        self._sparse_solves = 0
        if auto and self._shortcut is not None:

            def build_peer(peer_settings: OSQPSettings) -> OnlineMPC:
                return OnlineMPC(
                    model,
                    horizon,
                    Q,
                    R,
                    **problem_args,
                    settings=peer_settings,
                    formulation="sparse",
                    infeasible_target=infeasible_target,
                    name=f"{name}/sparse",
                )

            self._sparse_peer = SparsePeer(build_peer, _sparse_settings(self.settings), name)
        # Hot-loop constants: slices and clipped bound copies kept in sync with the templates.
        self._u_index = self.layout.u(0)
        self._inputs = self.layout.inputs
        self._l_clipped = self._workspace.clip(self._vectors.l)
        self._u_clipped = self._workspace.clip(self._vectors.u)
        if isinstance(self.layout, QPLayout):
            self._rows_x0 = self.layout.rows_initial
            self._rows_rate0 = self.layout.rows_rate_k(0) if self.layout.has_rate_rows else None
        self._cache_bounds()
        self.reset()
        _log.info(
            "%s: QP with %d variables, %d constraints, horizon %d, set up once",
            name,
            self.layout.n_variables,
            self.layout.n_constraints,
            self.spec.horizon,
        )

    # ---- properties ------------------------------------------------------------------------
    @property
    def sample_time(self) -> float:
        """Model sample time [s]."""
        return self.spec.sample_time_s

    @property
    def n_x(self) -> int:
        """Number of model states."""
        return self.spec.n_x

    @property
    def n_u(self) -> int:
        """Number of manipulated inputs."""
        return self.spec.n_u

    @property
    def n_r(self) -> int:
        """Length of the reference."""
        return self.spec.n_r

    @property
    def u_prev(self) -> FloatArray:
        """The previous command used by the rate constraints."""
        return self._u_prev.copy()

    @property
    def target(self) -> SteadyState:
        """The current steady-state target."""
        return self._target

    # ---- life cycle ------------------------------------------------------------------------
    def reset(self, *, u_prev: object | None = None) -> None:
        """Forget the plan, the statistics and the previous input (``u_prev``, default 0)."""
        self._u_prev = (
            np.zeros(self.n_u) if u_prev is None else as_vector(u_prev, self.n_u, "u_prev")
        )
        self._reference = np.zeros(self.n_r)
        self._reference_list = self._reference.tolist()
        self._affine_e = np.zeros(self.n_x)
        self._target_saturations = 0
        self._target = self._targets.compute(self._reference)
        self._vectors.set_target(self._target.x_s, self._target.u_s)
        self._vectors.set_affine(np.zeros(self.n_x))
        self._q_dirty = True
        self._last_z: FloatArray | None = None  # the last accepted solve (owned, never reused)
        self._plan_age = 0
        self._last_raw: RawSolve | None = None
        self._try_shortcut = True
        self._soft_stale = False
        self._x_prev = None
        self._recorder.reset()
        peer = getattr(self, "_sparse_peer", None)
        if peer is not None:
            peer.reset(u_prev)

    def update(self, **changes: object) -> None:
        """Change weights or bounds without a new OSQP setup.

        Parameters
        ----------
        **changes
            Any of ``Q``, ``R`` (the terminal DARE is re-solved when ``terminal="dare"``),
            ``u_min``, ``u_max``, ``du_min``, ``du_max``, ``x_min``, ``x_max``,
            ``soft_penalty``, ``soft_quadratic``. Bounds must keep the same set of finite
            entries (the rows exist already); only numbers change.

        Raises
        ------
        InvalidParameter
            For a keyword that needs a new setup (e.g. a new horizon) or a bound that would
            add or remove constraint rows.
        """
        from mpc.qp_builder import layout_for

        spec = self.spec.replace(**changes)
        # The QP rows select particular bounded entries: every bound must keep its own pattern of
        # finite entries (counting rows is not enough — bounds moved to another state, or from
        # the upper to the lower side, would silently constrain the wrong thing).
        same_pattern = all(
            np.array_equal(np.isfinite(getattr(spec, name)), np.isfinite(getattr(self.spec, name)))
            for name in ("u_min", "u_max", "du_min", "du_max", "x_min", "x_max")
        )
        same_rows = same_pattern and (
            condensed_maps(spec).G.shape[0] == self.layout.n_constraints
            and spec.bounded_states.tolist() == self.spec.bounded_states.tolist()
            and spec.has_rate_bounds == self.spec.has_rate_bounds
            if isinstance(self._vectors, CondensedVectors)
            else layout_for(spec) == self.layout
        )
        if not same_rows:
            raise InvalidParameter(
                "update()",
                "bounds with the same finite/infinite pattern (same QP rows)",
                sorted(changes),
            )
        weights_changed = any(k in changes for k in ("Q", "R", "soft_quadratic"))
        previous = (self.spec, self._targets)
        self.spec = spec
        self._targets = TargetCalculator(spec)
        try:
            target = self._compute_target()
        except Exception:
            # An infeasible target leaves the controller exactly as it was.
            self.spec, self._targets = previous
            raise
        self._vectors.refresh_weights(spec)
        if self._shortcut is not None:
            self._shortcut.refresh_weights(spec, hessian_changed=weights_changed)
            # The σ > 0 rule turned the attempts off on an active slack; with the new weights
            # (e.g. σ = 0, where violated rows can be certified too) try again: the next soft
            # solve turns them off again if the rule still applies.
            self._try_shortcut = True
        if weights_changed:
            if isinstance(self._vectors, CondensedVectors):
                self._workspace.update_hessian(condensed_hessian_data(self._vectors.maps))
                if self._dense_finish is not None:
                    P, _, _, _ = build_condensed(spec)
                    self._dense_finish.update_hessian(P)
            else:
                assert isinstance(self.layout, QPLayout)
                self._workspace.update_hessian(hessian_data(spec, self.layout))
        self._target = target
        self._cache_bounds()
        self._vectors.set_target(self._target.x_s, self._target.u_s)
        self._push_all_vectors()
        if self._sparse_peer is not None:
            self._sparse_peer.update(changes)

    def update_settings(self, settings: OSQPSettings) -> None:
        """Change OSQP tolerances, budgets or polishing without a new setup."""
        self._workspace.update_settings(settings)
        if self._shortcut is not None:
            self._shortcut.update_settings(settings)
        self.settings = settings
        self._soft_time_limit = settings.time_limit_s
        if self._sparse_peer is not None:
            self._sparse_peer.update_settings(_sparse_settings(settings))

    # ---- the control step -------------------------------------------------------------------
    def step(
        self,
        x: object,
        reference: object | None = None,
        *,
        u_prev: object | None = None,
        disturbance: object | None = None,
        affine: object | None = None,
    ) -> FloatArray:
        """Solve the MPC problem from ``x`` and return the first input.

        Parameters
        ----------
        x : array_like, shape (n_x,)
            Current (estimated) state, model units.
        reference : array_like, shape (n_r,), optional
            Setpoint of the tracked outputs; None keeps the previous one (initially 0).
        u_prev : array_like, shape (n_u,), optional
            Previous input for the rate constraints; default: the last returned command.
        disturbance : array_like, shape (n_u,), optional
            Estimated input disturbance ``d̂`` (the prediction model becomes
            ``x⁺ = A x + B (u + d̂)``); None keeps the previous one (initially 0).
        affine : array_like, shape (n_x,), optional
            A general known term ``e`` of ``x⁺ = A x + B u + e`` (e.g. ``B_d d̂`` for a
            disturbance entering elsewhere than at the input); exclusive with ``disturbance``.

        Returns
        -------
        ndarray, shape (n_u,)
            The command; always finite and within the input bounds.

        Raises
        ------
        DimensionMismatch, NonFiniteInput
            For a bad ``x``, ``reference``, ``u_prev`` or ``disturbance``.
        InfeasibleTarget
            If the reference has no admissible steady state.
        """
        t0 = time.perf_counter()
        u, raw, source = self._advance(x, reference, u_prev, disturbance, affine)
        self._recorder.record(
            time.perf_counter() - t0, raw.solver_time_s, raw.iterations, raw.status, source
        )
        return u

    def solve(
        self,
        x: object,
        reference: object | None = None,
        *,
        u_prev: object | None = None,
        disturbance: object | None = None,
        affine: object | None = None,
    ) -> MPCSolution:
        """Like :meth:`step`, returning the whole plan, cost and status."""
        t0 = time.perf_counter()
        u, raw, source = self._advance(x, reference, u_prev, disturbance, affine)
        self._recorder.record(
            time.perf_counter() - t0, raw.solver_time_s, raw.iterations, raw.status, source
        )
        lay, N = self.layout, self.spec.horizon
        usable = raw.status.usable and source is CommandSource.QP
        z = raw.z if usable else None
        if z is not None:
            U = z[lay.inputs].reshape(N, self.n_u).copy()
            if isinstance(self._vectors, CondensedVectors):
                X = self._vectors.states(z[lay.inputs])
            else:
                assert isinstance(self.layout, QPLayout)
                X = z[self.layout.states].reshape(N + 1, self.n_x).copy()
            slack = (
                z[self.layout.slacks].reshape(N, lay.n_bounded).copy()
                if lay.has_slacks
                else np.zeros((N, lay.n_bounded))
            )
            cost = raw.objective + self._vectors.constant()
        else:
            U = np.tile(u, (N, 1))
            X = np.full((N + 1, self.n_x), np.nan)
            X[0] = np.asarray(x, dtype=float).reshape(-1)
            slack = np.zeros((N, lay.n_bounded))
            cost = float("nan")
        return MPCSolution(
            u=u.copy(),
            U=U,
            X=X,
            slack=slack,
            cost=float(cost),
            status=raw.status,
            source=source,
            iterations=raw.iterations,
            solver_time_s=raw.solver_time_s,
            target=self._target,
        )

    def statistics(self) -> SolveStatistics:
        """Summary (median / p99 / max step time, iterations, statuses, fallbacks)."""
        return self._recorder.summary()

    @property
    def events(self) -> tuple[FallbackEvent, ...]:
        """Every fallback since the last reset."""
        return self._recorder.summary().events

    def lqr_command(self, x: FloatArray) -> FloatArray:
        """The saturated LQR law ``u = u_s − K (x − x_s)`` around the current target.

        Without an LQR law (``spec.lqr is None``: (A, B) not stabilisable) this is the
        saturated steady input ``u_s``; the fallback then reports
        :attr:`CommandSource.STEADY_INPUT`, not ``LQR``.
        """
        spec = self.spec
        u = self._target.u_s.copy()
        if spec.lqr is not None:
            u -= spec.lqr.K @ (x - self._target.x_s)
        return self._saturate(u)

    def _last_resort(self, x: FloatArray) -> tuple[FloatArray, CommandSource]:
        """The fallback after the shifted plan: the LQR law, or the steady input without one."""
        source = CommandSource.LQR if self.spec.lqr is not None else CommandSource.STEADY_INPUT
        return self.lqr_command(x), source

    # ---- internals ----------------------------------------------------------------------------
    def _compute_target(self) -> SteadyState:
        try:
            return self._targets.compute(self._reference, self._affine_e)
        except InfeasibleTarget:
            if self.infeasible_target == "raise":
                raise
            self._target_saturations += 1
            _log.warning(
                "%s: no admissible target for r = %s; using the saturated one",
                self.name,
                self._reference.tolist(),
            )
            return self._targets.saturated(self._reference, self._affine_e)

    @property
    def hard_shortcut_counts(self) -> tuple[int, int]:
        """``(attempts, certified)`` of the hard-QP shortcut of soft bounds since setup.

        :mod:`mpc.exact_penalty`; ``(0, 0)`` when the problem has no soft state bounds or is
        sparse.
        """
        if self._shortcut is None:
            return (0, 0)
        return (self._shortcut.attempts, self._shortcut.certified)

    @property
    def target_saturations(self) -> int:
        """How many targets were saturated (``infeasible_target="saturate"``) since reset."""
        return self._target_saturations

    def _cache_bounds(self) -> None:
        """Hot-loop copies of the bounds (clipped to the solver's infinity where summed)."""
        spec, inf = self.spec, self._infinity
        self._has_rate = spec.has_rate_bounds
        if getattr(self, "_dense_finish", None) is not None:
            self._cold_test = ColdStepTest(
                spec.A, spec.B, spec.x_min, spec.x_max, COLD_JUMP_FRACTION
            )
        self._du_min_c = np.clip(spec.du_min, -inf, inf)
        self._du_max_c = np.clip(spec.du_max, -inf, inf)
        # Plain floats: for the few inputs of a rig, clipping in Python is 2-3× cheaper than
        # NumPy ufunc calls on length-1 arrays.
        self._bounds_lists = (
            spec.u_min.tolist(),
            spec.u_max.tolist(),
            spec.du_min.tolist(),
            spec.du_max.tolist(),
        )

    def _saturate(self, u: FloatArray) -> FloatArray:
        """``u`` clipped to the input and rate bounds, as a new array (NaN stays NaN)."""
        lo, hi, du_lo, du_hi = self._bounds_lists
        if self._has_rate:
            prev = self._u_prev.tolist()
            lo = [max(a, p + d) for a, p, d in zip(lo, prev, du_lo, strict=True)]
            hi = [min(b, p + d) for b, p, d in zip(hi, prev, du_hi, strict=True)]
        return np.array([min(max(v, a), b) for v, a, b in zip(u.tolist(), lo, hi, strict=True)])

    def _vector(self, value: object, n: int, argument: str) -> FloatArray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (n,):
            arr = arr.reshape(-1) if arr.size == n else arr
            if arr.shape != (n,):
                raise DimensionMismatch(argument, (n,), shape_of(value))
        # One dot product instead of isfinite(...).all() on the hot path: a NaN or ±inf entry
        # makes it non-finite; an overflow of finite entries is told apart by the exact test.
        if not math.isfinite(arr.dot(arr)) and not np.isfinite(arr).all():
            raise NonFiniteInput(argument, arr)
        return arr

    def _push_all_vectors(self) -> None:
        v = self._vectors
        if isinstance(v, CondensedVectors):  # kept clipped by CondensedVectors itself
            self._workspace.update_vectors(q=v.q, l=v.l, u=v.u)
        else:
            inf = self._infinity
            np.clip(v.l, -inf, inf, out=self._l_clipped)
            np.clip(v.u, -inf, inf, out=self._u_clipped)
            self._workspace.update_vectors(q=v.q, l=self._l_clipped, u=self._u_clipped)
        self._q_dirty = False

    def _advance(
        self,
        x: object,
        reference: object | None,
        u_prev: object | None,
        disturbance: object | None,
        affine: object | None,
    ) -> tuple[FloatArray, RawSolve, CommandSource]:
        xv = self._vector(x, self.n_x, "x")
        if u_prev is not None:
            self._u_prev = self._vector(u_prev, self.n_u, "u_prev").copy()
        target_changed = False
        saved = (self._reference, self._reference_list, self._affine_e)
        if reference is not None:
            r = self._vector(reference, self.n_r, "reference")
            r_list = r.tolist()  # a list comparison is cheaper than an array one here
            if r_list != self._reference_list:
                self._reference, self._reference_list = r.copy(), r_list
                target_changed = True
        if disturbance is not None or affine is not None:
            if disturbance is not None and affine is not None:
                raise InvalidParameter("affine", "None when disturbance is given", affine)
            if disturbance is not None:
                e = self.spec.B @ self._vector(disturbance, self.n_u, "disturbance")
            else:
                e = self._vector(affine, self.n_x, "affine")
            if not (e == self._affine_e).all():
                self._affine_e = e.copy()
                self._vectors.set_affine(e)
                target_changed = True
        if target_changed:
            try:
                self._target = self._compute_target()
            except Exception:
                # Roll back, so that repeating the call raises again instead of silently
                # reusing the previous target.
                self._reference, self._reference_list, self._affine_e = saved
                self._vectors.set_affine(self._affine_e)
                raise
            self._vectors.set_target(self._target.x_s, self._target.u_s)
            self._q_dirty = True
        vec = self._vectors
        raw: RawSolve | None = None
        spent: RawSolve | None = None  # a hard attempt that did not certify
        cold_tried = cold_done = False
        if isinstance(vec, CondensedVectors):
            vec.set_state(xv)
            vec.set_u_prev(self._u_prev)
            shortcut = self._shortcut
            # A cold step (no plan from the last sample, or a state far from its prediction):
            # ADMM from an unrelated iterate is what stalls, and the active-set finish of the
            # mode rounds starts from a wrong sign pattern (mpc.dense_finish), so after the
            # hard attempt (without that finish) the exact dense finish goes first. Not with a
            # time limit: DAQP has no budget of ours; those steps keep the ADMM route. Tested
            # only when the answer is used (a step the mode rounds certify does not need it).
            self._cold_flag, self._x_now = None, xv
            if shortcut is not None and self._try_shortcut:
                attempt, certified = shortcut.solve(finish=self._hard_finish_wanted)
                if certified:
                    raw = attempt
                else:
                    spent = attempt
                    # The soft workspace last solved some samples ago: start it from the
                    # hard solution instead (mpc.exact_penalty).
                    start = shortcut.soft_warm_start() if self._soft_stale else None
                    if start is not None:
                        self._workspace.warm_start(z=start[0], y=start[1])
                self._soft_stale = certified
            if raw is None and self._step_is_cold():
                cold_tried = True
                vec.refresh()
                first = self._finish_soft(None, spent)
                if first.status is _OPTIMAL:
                    raw, cold_done = first, True
                    self._cold_finishes += 1
                    self._soft_stale = False  # the soft workspace starts from this plan
                else:  # its time counts against this sample
                    spent = first._replace(
                        iterations=first.iterations + (spent.iterations if spent else 0),
                        solver_time_s=first.solver_time_s + (spent.solver_time_s if spent else 0.0),
                    )
            if raw is None:
                vec.refresh()
                if vec.bounds_vary:
                    self._workspace.update_vectors(q=vec.q, l=vec.l, u=vec.u)
                else:
                    self._workspace.update_vectors(q=vec.q)
            self._q_dirty = False
        elif self._q_dirty:
            vec.set_state(xv)
            vec.set_u_prev(self._u_prev)
            self._push_all_vectors()
        else:
            # Only the initial-state rows (finite x) and the first rate rows changed; they
            # are written straight into the clipped copies (the templates catch up on the next
            # full push, which sets them first).
            rows = self._rows_x0
            l_c, u_c = self._l_clipped, self._u_clipped
            l_c[rows] = xv
            u_c[rows] = xv
            rate = self._rows_rate0
            if rate is not None:
                np.add(self._du_min_c, self._u_prev, out=l_c[rate])
                np.add(self._du_max_c, self._u_prev, out=u_c[rate])
            self._workspace.update_vectors(l=l_c, u=u_c)
        if raw is None or cold_done:
            if raw is None:
                raw = self._soft_solve(spent)
                shortcut = self._shortcut
                solved = raw.status is _OPTIMAL or raw.status_val == SOLVED_STATUS_VAL
                if shortcut is not None and solved and self.settings.polishing:
                    # A polished "solved" claims the exact optimum, but a polish can succeed
                    # on a wrong active set (review S3): OPTIMAL only if the plan passes the
                    # exact-penalty KKT check (mpc.penalty_kkt). A solved one whose polish
                    # failed (OPTIMAL_INACCURATE, mpc.osqp_) is OPTIMAL when ADMM's plan
                    # passes it. Unpolished, OPTIMAL keeps OSQP's meaning (within the eps).
                    check = shortcut.check_soft(raw.z, self._workspace.dual())
                    status = _OPTIMAL if check.passed else _INACCURATE
                    if status is not raw.status:
                        _log.debug("%s: soft plan KKT check %s: %s", self.name, check, status.value)
                        raw = raw._replace(status=status)
                if shortcut is not None and raw.status is not _OPTIMAL and not cold_tried:
                    raw = self._finish_soft(raw, spent)
            shortcut = self._shortcut
            if shortcut is not None:
                if shortcut.modes_allowed:  # next attempt starts from this plan's violations
                    shortcut.observe_soft(raw.z)
                else:  # σ > 0: try the hard QP again once the soft plan has no active slack
                    slack = raw.z[self.layout.slacks]
                    self._try_shortcut = not slack.size or float(slack.max()) <= SLACK_ACTIVE
                if spent is not None:
                    raw = raw._replace(
                        iterations=raw.iterations + spent.iterations,
                        solver_time_s=raw.solver_time_s + spent.solver_time_s,
                    )
        z = raw.z
        status = raw.status
        u = z[self._u_index]
        if (status is _OPTIMAL or status is _INACCURATE) and math.isfinite(u.dot(u)):
            if status is _INACCURATE:
                _log.warning("%s: OSQP returned an inaccurate solution; using it", self.name)
            u = self._saturate(u)
            self._last_z = z  # a fresh array per solve: kept, not copied
            self._plan_age = 0
            source = CommandSource.QP
        else:
            peer = self._sparse_peer
            by_peer = None if peer is None else self._solve_sparse_peer(peer, xv, raw)
            if by_peer is not None:
                raw = by_peer
                u = self._saturate(raw.z[self._u_index])
                self._last_z = raw.z
                self._plan_age = 0
                source = CommandSource.QP
            else:
                u, source = self._fallback(xv, raw)
        self._u_prev = u.copy()
        if self._dense_finish is not None:
            # The next sample's cold-step test predicts from these (arrays replaced, never
            # written in place: references kept; x may be the caller's, so copied).
            if source is CommandSource.QP:
                self._x_prev, self._u_last, self._e_last = xv.copy(), self._u_prev, self._affine_e
            else:
                self._x_prev = None
        return u, raw, source

    def _finish_soft(self, raw: RawSolve | None, spent: RawSolve | None) -> RawSolve:
        """The dense exact finish (:mod:`mpc.dense_finish`) of this sample's soft QP: its plan,
        OPTIMAL, when the exact-penalty KKT check passes it; else ``raw`` (the soft ADMM
        solve it was to finish) with the finish's time added, or, with ``raw`` None (a cold
        step, no ADMM solve yet), a MAX_ITER solve of 0 iterations holding that time.

        With a time limit, DAQP gets what the earlier attempts left (none left: skipped); a
        finish that hits it returns ``raw`` as TIME_LIMIT unless ``raw`` is usable. The OSQP
        workspace is warm-started from the finished plan, so the next sample's ADMM starts at
        an optimum.
        """
        finish, shortcut = self._dense_finish, self._shortcut
        if raw is None:
            z0 = self._last_z if self._last_z is not None else np.zeros(self.layout.n_variables)
            raw = RawSolve(z0, SolveStatus.MAX_ITER, _FINISH_FAILED, 0, 0.0, math.nan)
        if finish is None or shortcut is None:
            return raw
        limit = self.settings.time_limit_s
        left: float | None = None
        if limit is not None:
            used = raw.solver_time_s + (spent.solver_time_s if spent is not None else 0.0)
            left = limit - used
            if left <= 0.0:
                return raw
        vec = self._vectors
        result = finish.solve(vec.q, vec.l, vec.u, time_limit_s=left)
        elapsed = finish.last_time_s
        if result is None:
            raw = raw._replace(solver_time_s=raw.solver_time_s + elapsed)
            if finish.last_time_limited:
                # The budget ran out in the finish: say so, unless ADMM's inaccurate plan is
                # still usable (then that plan is applied, and counted inaccurate).
                self._finish_time_limits += 1
                _log.debug("%s: dense finish stopped at its time limit", self.name)
                if not raw.status.usable:
                    raw = raw._replace(
                        status=SolveStatus.TIME_LIMIT, status_val=TIME_LIMIT_STATUS_VAL
                    )
            return raw
        z, y = result
        check = shortcut.check_soft(z, y)
        if not check.passed:
            _log.debug("%s: dense finish failed the KKT check: %s", self.name, check)
            return raw._replace(solver_time_s=raw.solver_time_s + elapsed)
        self._dense_finishes += 1
        self._workspace.warm_start(z=z, y=y)
        objective = float(0.5 * z @ (finish.hessian @ z) + vec.q @ z)
        return raw._replace(
            z=z,
            status=_OPTIMAL,
            status_val=_FINISHED,
            objective=objective,
            solver_time_s=raw.solver_time_s + elapsed,
        )

    def _step_is_cold(self) -> bool:
        """This step's cold test (:meth:`_is_cold` of its state, not with a time limit),
        computed once, when first asked."""
        flag = self._cold_flag
        if flag is None:
            flag = (
                self._dense_finish is not None
                and self.settings.time_limit_s is None
                and self._is_cold(self._x_now)
            )
            self._cold_flag = flag
        return flag

    def _hard_finish_wanted(self) -> bool:
        """Whether the hard attempt may run its active-set finish: not on a cold step (the
        dense finish goes first there)."""
        return not self._step_is_cold()

    def _is_cold(self, x: FloatArray) -> bool:
        """Whether ADMM starts this sample from an unrelated iterate: no accepted plan in the
        last sample, or a bounded state off its one-step prediction by more than
        :data:`COLD_JUMP_FRACTION` of its bound interval (a reset, a kick, a new setpoint
        jump of the estimate)."""
        x_prev, test = self._x_prev, self._cold_test
        if x_prev is None or test is None or self._plan_age > 0:
            return True
        assert self._u_last is not None and self._e_last is not None
        return test.missed(x, x_prev, self._u_last, self._e_last)

    @property
    def cold_finishes(self) -> int:
        """Cold steps solved by the dense finish before any ADMM iteration since setup."""
        return self._cold_finishes

    def _solve_sparse_peer(
        self, sparse_peer: SparsePeer, x: FloatArray, raw: RawSolve
    ) -> RawSolve | None:
        """The sparse peer's solve of this step (same state, previous input, reference and
        affine term) in the condensed layout, adding ``raw``'s iterations and time; None when
        it is not usable or the time limit is used up (then the peer is not even built)."""
        limit = self.settings.time_limit_s
        left = None if limit is None else limit - raw.solver_time_s
        if left is not None and left <= 0.0:
            return None
        peer = sparse_peer.get()
        if left is not None:
            peer._workspace.set_budget(peer.settings.max_iter, left)
            peer._soft_time_limit = left
        self._sparse_solves += 1
        sol = peer.solve(
            x,
            self._reference if self.n_r else None,
            u_prev=self._u_prev,
            affine=self._affine_e,
        )
        iterations = raw.iterations + sol.iterations
        solver_time = raw.solver_time_s + sol.solver_time_s
        if sol.source is not CommandSource.QP:
            _log.warning("%s: the sparse peer did not solve either (%s)", self.name, sol.status)
            return None
        _log.info("%s: condensed solve %s; the sparse peer solved the step", self.name, raw.status)
        z = np.concatenate([sol.U.ravel(), sol.slack.ravel()])
        status = sol.status
        shortcut = self._shortcut
        if status is _OPTIMAL and shortcut is not None:
            # OPTIMAL means what it means on the condensed path: the plan passes the
            # exact-penalty KKT check (mpc.sparse_peer: same rows, same multipliers).
            y = sparse_peer.condensed_multipliers(peer._workspace.dual())
            check = shortcut.check_soft(z, y)
            if not check.passed:
                _log.debug("%s: sparse peer plan KKT check %s: inaccurate", self.name, check)
                status = _INACCURATE
        return RawSolve(
            z,
            status,
            SOLVED_STATUS_VAL if status is _OPTIMAL else raw.status_val,
            iterations,
            solver_time,
            sol.cost - self._vectors.constant(),
        )

    def warm_up(self) -> float:
        """Build what is otherwise built on first need (the sparse peer of ``"auto"`` with soft
        bounds, :mod:`mpc.sparse_peer`), so that no control step pays for it.

        Call it before a real-time loop (:meth:`mpc.MPCController.reset` does). Returns the
        seconds it took (0 when there is nothing to build).
        """
        peer = self._sparse_peer
        return 0.0 if peer is None else peer.warm_up()

    @property
    def sparse_peer_built(self) -> bool:
        """Whether the sparse peer exists (False also when there is none)."""
        return self._sparse_peer is not None and self._sparse_peer.built

    @property
    def sparse_peer_solves(self) -> int:
        """Steps handed to the sparse peer (``formulation="auto"``, condensed with soft bounds)
        since setup."""
        return self._sparse_solves

    @property
    def dense_finish_time_limits(self) -> int:
        """Dense finishes (:mod:`mpc.dense_finish`) stopped by ``time_limit_s`` since setup."""
        return self._finish_time_limits

    @property
    def dense_finishes(self) -> int:
        """Soft condensed solves finished exactly by DAQP (:mod:`mpc.dense_finish`) since setup."""
        return self._dense_finishes

    def _soft_solve(self, spent: RawSolve | None) -> RawSolve:
        """Solve the main QP; with a time limit, within what a failed hard attempt left."""
        limit = self.settings.time_limit_s
        if limit is None or self._shortcut is None:
            return self._workspace.solve()
        left = limit - (spent.solver_time_s if spent is not None else 0.0)
        if left <= 0.0:  # the hard attempt took the whole budget: no solve this sample
            z = self._last_z if self._last_z is not None else np.zeros(self.layout.n_variables)
            return RawSolve(z, SolveStatus.TIME_LIMIT, TIME_LIMIT_STATUS_VAL, 0, 0.0, math.nan)
        if left != self._soft_time_limit:
            self._workspace.set_budget(self.settings.max_iter, left)
            self._soft_time_limit = left
        return self._workspace.solve()

    def _fallback(self, x: FloatArray, raw: RawSolve) -> tuple[FloatArray, CommandSource]:
        self._plan_age += 1
        N = self.spec.horizon
        if self._last_z is not None and self._plan_age < N:
            plan = self._last_z[self._inputs].reshape(N, self.n_u)
            u = self._saturate(plan[self._plan_age])
            source = CommandSource.SHIFTED_PLAN
        else:
            u, source = self._last_resort(x)
        if not np.isfinite(u).all():  # only if the target itself were corrupt
            u = self._saturate(np.zeros(self.n_u))
            source = CommandSource.ZERO_INPUT
        _log.warning(
            "%s: solve status %s (%s); applying %s",
            self.name,
            raw.status.value,
            raw.raw_status,
            source.value,
        )
        if not np.isfinite(raw.z).all():
            self._workspace.warm_start(z=np.zeros(self.layout.n_variables))
        return u, source
