"""Explicit MPC: the piecewise-affine law of the mp-QP, evaluated by point location.

Offline, :meth:`ExplicitMPC.build` condenses the problem (:mod:`mpc.condensed`) with the
parameter ``θ = (x, u_prev, r)`` and explores its critical regions inside a box
(:func:`mpc.mpqp.explore`). Online, :meth:`ExplicitMPC.step` finds the region containing ``θ``
and applies ``u = K_i θ + k_i`` (:class:`mpc.point_location.RegionTable`): first the region of
the previous step is tested (a state moves little between samples), then the regions in order,
each rejected at its first violated half-space, in one compiled call (numba; a NumPy search
without it) that also assembles θ, checks it is finite and evaluates the law. A parameter outside every region (infeasible, or outside the
explored box) gets the status ``OUTSIDE_REGIONS`` and the saturated LQR law; never garbage.
The region table is saved to / loaded from ``.npz`` with the problem data that produced it.
"""

from __future__ import annotations

import itertools
import json
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np

from mpc.condensed import CondensedQP, condense
from mpc.errors import (
    DimensionMismatch,
    InfeasibleTarget,
    InvalidParameter,
    NonFiniteInput,
    RegionTableError,
)
from mpc.mpqp import ExplorationStatus, Partition, explore
from mpc.point_location import RegionTable
from mpc.spec import MPCSpec, StateConstraintKind, TerminalCost, _build
from mpc.statistics import FallbackEvent, SolveStatistics, StatisticsRecorder
from mpc.status import CommandSource, SolveStatus
from mpc.target import SteadyState, TargetCalculator
from mpc.validation import FloatArray, as_vector, shape_of

_log = logging.getLogger(__name__)

_FORMAT = "frictionlab.explicit_mpc/1"
_SPEC_ARRAYS: tuple[str, ...] = ("A", "B", "C_r", "D_r", "Q", "R", "P_N", "u_min", "u_max")
_SPEC_ARRAYS += ("du_min", "du_max", "x_min", "x_max", "soft_penalty")


@dataclass(frozen=True)
class ExplicitSolution:
    """One explicit-MPC step.

    Attributes
    ----------
    u : ndarray, shape (n_u,)
    region : int
        Index of the region used (−1 when outside every region).
    status : SolveStatus
        ``OPTIMAL`` inside a region, ``OUTSIDE_REGIONS`` otherwise.
    source : CommandSource
        ``QP`` (the explicit law) or ``LQR``.
    """

    u: FloatArray
    region: int
    status: SolveStatus
    source: CommandSource


class ExplicitMPC:
    """Explicit MPC with the same ``step`` interface as :class:`mpc.OnlineMPC`.

    Build it with :meth:`build` or :meth:`load`. ``compiled`` (keyword of the constructor,
    :meth:`from_partition` and :meth:`load`) chooses the point location as for
    :class:`mpc.point_location.RegionTable` (None: numba when it imports); ``neighbours``
    and ``bounding_boxes`` (constructor) are passed on to it, and saved with the table.

    Attributes
    ----------
    spec : MPCSpec
    table : RegionTable
        The regions and their laws, with the point location.
    n_regions : int
    offline_s : float
        Time the exploration took [s].
    exploration_status : ExplorationStatus
    theta_min, theta_max : ndarray
        Explored parameter box.
    """

    def __init__(
        self,
        spec: MPCSpec,
        *,
        A: FloatArray,
        b: FloatArray,
        starts: np.ndarray,
        K: FloatArray,
        k: FloatArray,
        theta_min: FloatArray,
        theta_max: FloatArray,
        offline_s: float,
        exploration_status: ExplorationStatus,
        name: str = "ExplicitMPC",
        compiled: bool | None = None,
        neighbours: Sequence[Sequence[int]] | None = None,
        bounding_boxes: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        self.spec = spec
        self.name = name
        self._cqp_layout = condense(spec)
        self.table = RegionTable(
            A, b, starts, K, k, neighbours=neighbours, compiled=compiled,
            bounding_boxes=bounding_boxes,
        )  # fmt: skip
        self.theta_min, self.theta_max = theta_min, theta_max
        self.offline_s = float(offline_s)
        self.exploration_status = exploration_status
        self._targets = TargetCalculator(spec)
        self._recorder = StatisticsRecorder()
        self._nx, self._nu, self._nr = spec.n_x, spec.n_u, spec.n_r
        if self.table.n_theta != self.n_theta or self.table.n_u != self._nu:
            raise RegionTableError(
                f"the table has n_θ = {self.table.n_theta}, n_u = {self.table.n_u}; the problem "
                f"needs n_θ = {self.n_theta}, n_u = {self._nu}"
            )
        self._theta = np.zeros(self.n_theta)
        self._has_u_prev = self._cqp_layout.has_u_prev
        # The reference part of θ: kept from the previous step when step() gets none.
        self._theta_r = self._theta[self.n_theta - self._nr :]
        self._no_u_prev = np.zeros(0)
        self._target_reference: FloatArray | None = None
        self.reset()
        self.table.warm_up()  # compile or load the kernels now, never inside a control loop

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        model: control.StateSpace,
        horizon: int,
        Q: object,
        R: object,
        *,
        x_explore_min: object,
        x_explore_max: object,
        reference_min: object | None = None,
        reference_max: object | None = None,
        terminal: TerminalCost | object = "dare",
        u_min: object = -np.inf,
        u_max: object = np.inf,
        du_min: object = -np.inf,
        du_max: object = np.inf,
        x_min: object = -np.inf,
        x_max: object = np.inf,
        state_constraints: StateConstraintKind = "hard",
        tracked_outputs: object | None = None,
        control_inputs: object | None = None,
        max_regions: int = 20_000,
        name: str = "ExplicitMPC",
    ) -> ExplicitMPC:
        """Solve the mp-QP offline over the box of states (and references, previous inputs).

        Parameters
        ----------
        model, horizon, Q, R, terminal, u_min, u_max, du_min, du_max, x_min, x_max,
        tracked_outputs, control_inputs
            As for :class:`mpc.OnlineMPC`; state bounds must be hard.
        x_explore_min, x_explore_max : array_like, shape (n_x,)
            The state box to cover [state units].
        reference_min, reference_max : array_like, shape (n_r,), optional
            The reference box (required with tracked outputs).
        max_regions : int
            Safety stop of the exploration.

        Raises
        ------
        InvalidParameter
            For soft state constraints or a missing/invalid box.
        RegionTableError
            If the exploration finds no feasible starting region.
        """
        spec = MPCSpec.from_model(
            model,
            horizon,
            Q,
            R,
            terminal=terminal,
            u_min=u_min,
            u_max=u_max,
            du_min=du_min,
            du_max=du_max,
            x_min=x_min,
            x_max=x_max,
            state_constraints=state_constraints,
            tracked_outputs=tracked_outputs,
            control_inputs=control_inputs,
        )
        cqp = condense(spec)
        lo = [as_vector(x_explore_min, spec.n_x, "x_explore_min")]
        hi = [as_vector(x_explore_max, spec.n_x, "x_explore_max")]
        _check_box(lo[0], hi[0], "x_explore")
        if cqp.has_u_prev:
            lo.append(np.where(np.isfinite(spec.u_min), spec.u_min, -1e3))
            hi.append(np.where(np.isfinite(spec.u_max), spec.u_max, 1e3))
        if spec.n_r:
            if reference_min is None or reference_max is None:
                raise InvalidParameter(
                    "reference_min/reference_max", f"vectors of length {spec.n_r}", None
                )
            lo.append(as_vector(reference_min, spec.n_r, "reference_min"))
            hi.append(as_vector(reference_max, spec.n_r, "reference_max"))
            _check_box(lo[-1], hi[-1], "reference")
        start = _start_parameter(cqp, np.concatenate(lo), np.concatenate(hi))
        partition = explore(
            cqp, np.concatenate(lo), np.concatenate(hi), max_regions=max_regions, start=start
        )
        return cls.from_partition(spec, partition, name=name)

    @classmethod
    def from_partition(
        cls,
        spec: MPCSpec,
        partition: Partition,
        *,
        name: str = "ExplicitMPC",
        compiled: bool | None = None,
    ) -> ExplicitMPC:
        """Stack the regions of ``partition`` into a point-location table."""
        regions = partition.regions
        if not regions:
            raise RegionTableError("the partition has no regions")
        sizes = np.array([r.A.shape[0] for r in regions])
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        return cls(
            spec,
            A=np.vstack([r.A for r in regions]),
            b=np.concatenate([r.b for r in regions]),
            starts=starts,
            K=np.stack([r.K for r in regions]),
            k=np.stack([r.k for r in regions]),
            theta_min=partition.theta_min,
            theta_max=partition.theta_max,
            offline_s=partition.offline_s,
            exploration_status=partition.status,
            name=name,
            compiled=compiled,
            neighbours=partition.neighbours or None,
        )

    # ---- persistence -----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the region table and the problem data to ``path`` (.npz)."""
        path = Path(path)
        spec = self.spec
        meta = {
            "format": _FORMAT,
            "horizon": spec.horizon,
            "sample_time_s": spec.sample_time_s,
            "state_constraints": spec.state_constraints,
            "soft_quadratic": spec.soft_quadratic,
            "terminal": spec.terminal,
            "offline_s": self.offline_s,
            "exploration_status": self.exploration_status.value,
            "name": self.name,
        }
        arrays = {f"spec_{n}": getattr(spec, n) for n in _SPEC_ARRAYS}
        boxes: dict[str, Any] = {}
        if self.table.bounding_boxes is not None:
            boxes = dict(zip(("box_lo", "box_hi"), self.table.bounding_boxes, strict=True))
        np.savez(
            path,
            meta=np.array(json.dumps(meta)),
            A=self.table.A,
            b=self.table.b,
            starts=self.table.starts,
            K=self.table.K,
            k=self.table.k,
            theta_min=self.theta_min,
            theta_max=self.theta_max,
            adjacency=self.table.adjacency,
            adjacency_starts=self.table.adjacency_starts,
            **boxes,
            **arrays,
        )
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path, *, compiled: bool | None = None) -> ExplicitMPC:
        """Read a table written by :meth:`save`.

        Raises
        ------
        RegionTableError
            If the file is missing, of another format, or inconsistent.
        """
        path = Path(path)
        if not path.exists():
            raise RegionTableError(f"no region table at {path}")
        with np.load(path, allow_pickle=False) as data:
            try:
                meta = json.loads(str(data["meta"]))
            except (KeyError, ValueError) as exc:
                raise RegionTableError(f"{path} has no readable metadata") from exc
            if meta.get("format") != _FORMAT:
                raise RegionTableError(f"{path}: format {meta.get('format')!r}, expected {_FORMAT}")
            s = {n: np.array(data[f"spec_{n}"]) for n in _SPEC_ARRAYS}
            terminal: object = s["P_N"] if meta["terminal"] == "matrix" else meta["terminal"]
            spec = _build(
                s["A"],
                s["B"],
                s["C_r"],
                s["D_r"],
                meta["sample_time_s"],
                horizon=int(meta["horizon"]),
                Q=s["Q"],
                R=s["R"],
                terminal=terminal,
                u_min=s["u_min"],
                u_max=s["u_max"],
                du_min=s["du_min"],
                du_max=s["du_max"],
                x_min=s["x_min"],
                x_max=s["x_max"],
                state_constraints=meta["state_constraints"],
                soft_penalty=s["soft_penalty"],
                soft_quadratic=meta["soft_quadratic"],
            )
            return cls(
                spec,
                A=np.array(data["A"]),
                b=np.array(data["b"]),
                starts=np.array(data["starts"]),
                K=np.array(data["K"]),
                k=np.array(data["k"]),
                theta_min=np.array(data["theta_min"]),
                theta_max=np.array(data["theta_max"]),
                offline_s=float(meta["offline_s"]),
                exploration_status=ExplorationStatus(meta["exploration_status"]),
                name=str(meta["name"]),
                compiled=compiled,
                neighbours=_neighbour_lists(data),
                bounding_boxes=(
                    (np.array(data["box_lo"]), np.array(data["box_hi"]))
                    if "box_lo" in data.files
                    else None
                ),
            )

    # ---- properties --------------------------------------------------------------------
    @property
    def n_regions(self) -> int:
        """Number of critical regions."""
        return self.table.n_regions

    @property
    def n_theta(self) -> int:
        """Length of the parameter θ = (x, u_prev, r)."""
        return self._cqp_layout.n_theta

    @property
    def sample_time(self) -> float:
        """Model sample time [s]."""
        return self.spec.sample_time_s

    @property
    def n_x(self) -> int:
        """Number of states."""
        return self._nx

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return self._nu

    @property
    def n_r(self) -> int:
        """Length of the reference."""
        return self._nr

    @property
    def target(self) -> SteadyState:
        """Steady state of the current reference (computed on demand)."""
        r = self._theta[self.n_theta - self.n_r :].copy() if self.n_r else np.zeros(0)
        if self._target_reference is None or not np.array_equal(r, self._target_reference):
            try:
                self._target = self._targets.compute(r)
            except InfeasibleTarget:
                # A reference outside the table's box: the fallback law aims at the closest
                # admissible steady state, as the module promises, instead of raising mid-run.
                _log.warning(
                    "%s: no admissible target for r = %s; saturated", self.name, r.tolist()
                )
                self._target = self._targets.saturated(r)
            self._target_reference = r
        return self._target

    @property
    def condensed(self) -> CondensedQP:
        """The condensed QP the table solves (for peers and checks)."""
        return self._cqp_layout

    # ---- online ------------------------------------------------------------------------------
    def reset(self, *, u_prev: object | None = None) -> None:
        """Forget the previous input, the reference and the statistics."""
        self._u_prev = (
            np.zeros(self.n_u) if u_prev is None else as_vector(u_prev, self.n_u, "u_prev")
        )
        self._theta[:] = 0.0
        self._target_reference = None
        self._target = self._targets.compute(np.zeros(self.n_r))
        self._last_region = 0
        self._outside = False
        self._recorder.reset()

    def locate(self, theta: FloatArray) -> int:
        """Index of a region containing ``θ`` (the previous step's region tried first), or −1."""
        return self.table.locate(np.ascontiguousarray(theta, dtype=float), self._last_region)

    def step(
        self,
        x: object,
        reference: object | None = None,
        *,
        u_prev: object | None = None,
        disturbance: object | None = None,
        affine: object | None = None,
    ) -> FloatArray:
        """Evaluate the explicit law at ``x``; same arguments as :meth:`OnlineMPC.step`.

        ``disturbance`` and ``affine`` must be None or zero: the table has no such parameter.
        """
        return self._evaluate(x, reference, u_prev, disturbance if affine is None else affine)[0]

    def solve(
        self,
        x: object,
        reference: object | None = None,
        *,
        u_prev: object | None = None,
        disturbance: object | None = None,
        affine: object | None = None,
    ) -> ExplicitSolution:
        """Like :meth:`step`, returning the region, status and source."""
        known = disturbance if affine is None else affine
        u, region, status, source = self._evaluate(x, reference, u_prev, known)
        return ExplicitSolution(u=u.copy(), region=region, status=status, source=source)

    def _evaluate(
        self,
        x: object,
        reference: object | None,
        u_prev: object | None,
        disturbance: object | None,
    ) -> tuple[FloatArray, int, SolveStatus, CommandSource]:
        t0 = time.perf_counter()
        if disturbance is not None and np.any(np.asarray(disturbance, dtype=float) != 0):
            raise InvalidParameter(
                "disturbance",
                "None or 0 (the explicit table has no disturbance parameter)",
                disturbance,
            )
        xv = self._shaped(x, self._nx, "x")
        if self._has_u_prev:
            if u_prev is not None:
                self._u_prev = self._shaped(u_prev, self._nu, "u_prev").copy()
            up = self._u_prev
        else:
            up = self._no_u_prev
        # The target enters the law through θ; (x_s, u_s) are computed lazily (fallback).
        r = self._theta_r if reference is None else self._shaped(reference, self._nr, "reference")
        u = np.empty(self._nu)
        region = self.table.evaluate(xv, up, r, self._theta, u, self._last_region)
        if region >= 0:
            self._last_region = region
            status, source = SolveStatus.OPTIMAL, CommandSource.QP
            if self._outside:
                self._outside = False
                _log.info("%s: θ back inside region %d", self.name, region)
        elif region == -1:
            u = self._lqr(xv)
            status, source = SolveStatus.OUTSIDE_REGIONS, self._fallback_source
            # Warn once per excursion (a handler's output costs tens of µs, NumPy's str of θ
            # alone ~70 µs, hence the list); every fallback step is an event anyway.
            if not self._outside:
                self._outside = True
                _log.warning(
                    "%s: θ = %s outside every region; %s fallback",
                    self.name,
                    self._theta.tolist(),
                    self._fallback_source.value,
                )
            else:
                _log.debug("%s: θ = %s still outside every region", self.name, self._theta)
        else:
            self._raise_non_finite(x, u_prev, reference)
            raise NonFiniteInput("x", x)  # unreachable: the check above names the argument
        if self._has_u_prev:
            self._u_prev = u.copy()
        self._recorder.record(time.perf_counter() - t0, 0.0, 0, status, source)
        return u, region, status, source

    def statistics(self) -> SolveStatistics:
        """Summary of the evaluation times and statuses."""
        return self._recorder.summary()

    @property
    def events(self) -> tuple[FallbackEvent, ...]:
        """Every step that fell back to the LQR law."""
        return self._recorder.summary().events

    # ---- internals ---------------------------------------------------------------------------
    @staticmethod
    def _shaped(value: object, n: int, argument: str) -> FloatArray:
        """``value`` as a contiguous float64 vector of length ``n`` (no copy when it is one)."""
        if (
            type(value) is np.ndarray
            and value.dtype == np.float64
            and value.shape == (n,)
            and value.flags.c_contiguous
        ):
            return value
        arr = np.ascontiguousarray(value, dtype=float)
        if arr.shape != (n,):
            arr = arr.reshape(-1)
            if arr.shape != (n,):
                raise DimensionMismatch(argument, (n,), shape_of(value))
        return arr

    @staticmethod
    def _raise_non_finite(x: object, u_prev: object | None, reference: object | None) -> None:
        for argument, value in (("x", x), ("u_prev", u_prev), ("reference", reference)):
            if value is not None and not np.isfinite(np.asarray(value, dtype=float)).all():
                raise NonFiniteInput(argument, value)

    def _saturate(self, u: FloatArray) -> FloatArray:
        spec = self.spec
        lo = np.maximum(spec.u_min, self._u_prev + spec.du_min)
        hi = np.minimum(spec.u_max, self._u_prev + spec.du_max)
        return np.minimum(np.maximum(u, lo), hi)

    @property
    def _fallback_source(self) -> CommandSource:
        """The label of the outside-regions law: LQR, or the steady input without an LQR law."""
        return CommandSource.LQR if self.spec.lqr is not None else CommandSource.STEADY_INPUT

    def _lqr(self, x: FloatArray) -> FloatArray:
        target = self.target
        u = target.u_s.copy()
        if self.spec.lqr is not None:
            u -= self.spec.lqr.K @ (x - target.x_s)
        return self._saturate(u)


def _neighbour_lists(data: Any) -> list[list[int]] | None:
    """The neighbour lists stored by :meth:`ExplicitMPC.save` (None in older files)."""
    if "adjacency_starts" not in data.files or data["adjacency_starts"].size == 0:
        return None
    flat, starts = np.asarray(data["adjacency"]), np.asarray(data["adjacency_starts"])
    return [flat[s:e].tolist() for s, e in itertools.pairwise(starts)]


def _check_box(lo: FloatArray, hi: FloatArray, name: str) -> None:
    """Raise :class:`InvalidParameter` unless ``lo[i] < hi[i]`` for every entry of a box."""
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        i = int(bad[0])
        raise InvalidParameter(
            f"{name}_max",
            f"> {name}_min entry by entry (a box of nonzero width to explore); entry {i}: "
            f"{name}_min[{i}] = {lo[i]:g}",
            float(hi[i]),
        )


def _start_parameter(cqp: CondensedQP, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """A parameter in the box where the QP is feasible: the centre, else a seeded sample."""
    import daqp

    rng = np.random.default_rng(0)
    candidates = [0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(200)]
    for theta in candidates:
        b = cqp.w + cqp.S @ theta
        _, _, exitflag, _ = daqp.solve(
            np.ascontiguousarray(cqp.H),
            cqp.F @ theta,
            np.ascontiguousarray(cqp.G),
            b,
            np.full(b.size, -1e30),
        )
        if exitflag == 1:
            return theta
    raise RegionTableError("no feasible parameter found in the exploration box")
