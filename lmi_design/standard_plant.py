"""Generalized (standard) plants with named channels.

A standard plant ``P`` maps ``[w; u] ↦ [z; y]``: exogenous inputs ``w`` (references,
disturbances, noise) and controls ``u`` to performance outputs ``z`` and measurements ``y``. It is
partitioned as :func:`lmi_design.hinfsyn` expects (and as python-control and MATLAB do): the last
``ncon`` inputs are the controls and the last ``nmeas`` outputs are the measurements. With
``u = K y`` the closed loop is the lower LFT ``T_zw = lft(P, K)``.

:func:`build_generalized_plant` assembles ``P`` from a plant with named inputs and outputs and a
list of weighted channels, connected by signal name, in exact matrix arithmetic (it equals the
:func:`control.interconnect` wiring, which linearises numerically; tested). Exogenous inputs
enter in one of three places (:class:`Injection`):

- ``PLANT_INPUT``: added to a plant input (a force disturbance on the cart),
  ``p_in = u + W·w``;
- ``PLANT_OUTPUT``: added to a plant output, seen by the performance outputs *and* the
  measurements (an output disturbance; a reference enters this way for a one-degree-of-freedom
  controller, which then sees the error), ``ỹ = G·p_in + W·w``;
- ``MEASUREMENT``: added to a measurement only (sensor noise), ``y = ỹ + W·w``.

Performance outputs are ``z = W·s`` for a signal ``s`` that is a (disturbed) plant output ``ỹ`` or
a control ``u``. :func:`augw` is the mixed-sensitivity special case with MATLAB's semantics (wired with
:func:`control.interconnect`), :func:`mixsyn` its synthesis.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeAlias

import control
import numpy as np

__all__ = [
    "ExogenousInput",
    "GeneralizedPlant",
    "Injection",
    "MixsynResult",
    "PerformanceOutput",
    "augw",
    "build_generalized_plant",
    "mixsyn",
]

#: A weight: a static gain or a SISO continuous-time LTI system.
Weight: TypeAlias = float | control.StateSpace | control.TransferFunction


class Injection(enum.Enum):
    """Where an exogenous input enters the loop."""

    PLANT_INPUT = "plant_input"
    PLANT_OUTPUT = "plant_output"
    MEASUREMENT = "measurement"


@dataclass(frozen=True)
class ExogenousInput:
    """One exogenous input channel ``w`` of a standard plant.

    Attributes
    ----------
    name : str
        Name of the channel in ``P`` (e.g. ``"d_i"``).
    target : str
        The plant input (``PLANT_INPUT``) or plant output (``PLANT_OUTPUT``, ``MEASUREMENT``) that
        ``W·w`` is added to.
    weight : float or SISO LTI
        ``W``; the input is normalised (‖w‖ ≤ 1) and ``W`` carries its size and spectrum, in the
        target signal's unit per unit of ``w``.
    injection : Injection
        Where the signal enters.
    """

    name: str
    target: str
    weight: Weight = 1.0
    injection: Injection = Injection.PLANT_INPUT


@dataclass(frozen=True)
class PerformanceOutput:
    """One performance output channel ``z = W·s`` of a standard plant.

    Attributes
    ----------
    name : str
        Name of the channel in ``P`` (e.g. ``"z_e"``).
    source : str
        A plant output name (the disturbed output ``ỹ``, before measurement noise) or a control
        name.
    weight : float or SISO LTI
        ``W``, in units of ``z`` (dimensionless) per unit of ``s``.
    """

    name: str
    source: str
    weight: Weight = 1.0


@dataclass(frozen=True)
class GeneralizedPlant:
    """A standard plant ``P: [w; u] ↦ [z; y]`` with named channels.

    Attributes
    ----------
    P : control.StateSpace
        Continuous-time, inputs ``exogenous + controls``, outputs ``performance +
        measurements`` (its signal names are these).
    exogenous : tuple of str
        Names of ``w`` (``n_w``).
    performance : tuple of str
        Names of ``z`` (``n_z``).
    measurements : tuple of str
        Names of ``y`` (``nmeas``), the last outputs of ``P``.
    controls : tuple of str
        Names of ``u`` (``ncon``), the last inputs of ``P``.
    """

    P: control.StateSpace
    exogenous: tuple[str, ...]
    performance: tuple[str, ...]
    measurements: tuple[str, ...]
    controls: tuple[str, ...]

    @property
    def nmeas(self) -> int:
        """Number of measurements (the last outputs of ``P``)."""
        return len(self.measurements)

    @property
    def ncon(self) -> int:
        """Number of controls (the last inputs of ``P``)."""
        return len(self.controls)

    def channel(self, output: str, input: str) -> control.StateSpace:
        """The open-loop SISO channel of ``P`` from ``input`` to ``output`` (names).

        Raises
        ------
        KeyError
            If a name is not a channel of ``P``.
        """
        outputs = self.performance + self.measurements
        inputs = self.exogenous + self.controls
        if output not in outputs:
            raise KeyError(f"output {output!r} is not one of {outputs}")
        if input not in inputs:
            raise KeyError(f"input {input!r} is not one of {inputs}")
        i, j = outputs.index(output), inputs.index(input)
        return control.ss(self.P.A, self.P.B[:, [j]], self.P.C[[i], :], self.P.D[[i]][:, [j]])

    def closed_loop(self, K: control.StateSpace) -> control.StateSpace:
        """``T_zw = lft(P, K)`` for the controller ``u = K y`` (``ncon × nmeas``).

        Raises
        ------
        ValueError
            If ``K`` does not map ``nmeas`` measurements to ``ncon`` controls.
        """
        if (K.noutputs, K.ninputs) != (self.ncon, self.nmeas):
            raise ValueError(
                f"K must be {self.ncon}×{self.nmeas} (controls × measurements); "
                f"got {K.noutputs}×{K.ninputs}"
            )
        T = self.P.lft(K, self.ncon, self.nmeas)
        return control.ss(
            T.A, T.B, T.C, T.D, inputs=list(self.exogenous), outputs=list(self.performance)
        )


def _as_siso(weight: Weight, what: str) -> control.StateSpace:
    """Return ``weight`` as a continuous SISO :class:`control.StateSpace` or raise ValueError."""
    if isinstance(weight, control.TransferFunction | control.StateSpace):
        sys = control.ss(weight)
        if (sys.ninputs, sys.noutputs) != (1, 1):
            raise ValueError(f"the weight of {what} must be SISO; got {sys.noutputs}×{sys.ninputs}")
        if sys.dt not in (0, None):
            raise ValueError(f"the weight of {what} must be continuous-time; got dt={sys.dt!r}")
    else:
        try:
            k = float(weight)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"the weight of {what} must be a number or a SISO LTI system; got {weight!r}"
            ) from exc
        if not np.isfinite(k):
            raise ValueError(f"the weight of {what} must be finite; got {weight!r}")
        sys = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], dt=0)
    if not all(np.all(np.isfinite(m)) for m in (sys.A, sys.B, sys.C, sys.D)):
        raise ValueError(f"the weight of {what} has non-finite entries")
    return sys


def _renamed(
    sys: control.StateSpace,
    inputs: list[str],
    outputs: list[str],
    name: str,
    states: list[str] | None = None,
) -> control.StateSpace:
    """Copy of ``sys`` with new signal names (for connection by name in interconnect)."""
    if states is None:
        states = [f"x{i}" for i in range(sys.nstates)]
    return control.ss(
        sys.A, sys.B, sys.C, sys.D, inputs=inputs, outputs=outputs, name=name, states=states, dt=0
    )


def _check_unique(names: Sequence[str]) -> None:
    seen: set[str] = set()
    for n in names:
        if not isinstance(n, str) or not n:
            raise ValueError(f"channel names must be non-empty strings; got {n!r}")
        if n.startswith("_"):
            raise ValueError(f"channel names may not start with '_' (reserved); got {n!r}")
        if n in seen:
            raise ValueError(f"channel name {n!r} is used twice")
        seen.add(n)


def build_generalized_plant(
    plant: control.StateSpace,
    *,
    controls: Sequence[str],
    measurements: Sequence[str],
    exogenous: Sequence[ExogenousInput],
    performance: Sequence[PerformanceOutput],
) -> GeneralizedPlant:
    """Connect a plant, weights and named channels into a standard plant.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant ``G`` with named inputs and outputs (e.g. from
        ``plants.CartPendulum.linearize``: inputs ``("u", "F_d")``, outputs
        ``("alpha", "x", "x_dot")``).
    controls : sequence of str
        Plant inputs driven by the controller; become the last inputs of ``P``. Plant inputs
        that are neither controls nor targets of an exogenous input are held at zero.
    measurements : sequence of str
        Plant outputs the controller sees; become the last outputs of ``P`` (in this order).
    exogenous : sequence of ExogenousInput
        The ``w`` channels, in the order they appear in ``P``.
    performance : sequence of PerformanceOutput
        The ``z`` channels, in the order they appear in ``P``.

    Returns
    -------
    GeneralizedPlant
        ``P`` with states ordered plant first, then the weights in the order given.

    Raises
    ------
    ValueError
        On an unknown signal name, a duplicate channel name, a non-SISO or discrete weight, or
        empty ``controls``/``measurements``/``exogenous``/``performance``.

    Examples
    --------
    A double integrator with a force disturbance and a position error output:

    >>> import control
    >>> G = control.ss([[0, 1], [0, 0]], [[0, 0], [1, 1]], [[1, 0]], [[0, 0]],
    ...                inputs=["u", "f"], outputs=["x"])
    >>> gp = build_generalized_plant(
    ...     G, controls=["u"], measurements=["x"],
    ...     exogenous=[ExogenousInput("d", "f", 2.0)],
    ...     performance=[PerformanceOutput("z", "x", 1.0)])
    >>> gp.P.ninputs, gp.P.noutputs, gp.nmeas, gp.ncon
    (2, 2, 1, 1)
    """
    if not isinstance(plant, control.StateSpace):
        raise TypeError(f"plant must be a control.StateSpace; got {type(plant).__name__}")
    if plant.dt not in (0, None):
        raise ValueError(f"plant must be continuous-time; got dt={plant.dt!r}")
    plant_in = list(plant.input_labels)
    plant_out = list(plant.output_labels)
    controls, measurements = list(controls), list(measurements)
    for arg, vals in (
        ("controls", controls),
        ("measurements", measurements),
        ("exogenous", exogenous),
        ("performance", performance),
    ):
        if len(vals) == 0:
            raise ValueError(f"{arg} must not be empty")
    for c in controls:
        if c not in plant_in:
            raise ValueError(f"control {c!r} is not a plant input; plant inputs are {plant_in}")
    for m in measurements:
        if m not in plant_out:
            raise ValueError(
                f"measurement {m!r} is not a plant output; plant outputs are {plant_out}"
            )
    _check_unique([e.name for e in exogenous] + controls)
    _check_unique([p.name for p in performance] + measurements)

    valid_targets = {
        Injection.PLANT_INPUT: plant_in,
        Injection.PLANT_OUTPUT: plant_out,
        Injection.MEASUREMENT: measurements,
    }
    exo_weights: list[control.StateSpace] = []
    for e in exogenous:
        if not isinstance(e, ExogenousInput):
            raise TypeError(f"exogenous entries must be ExogenousInput; got {type(e).__name__}")
        if e.target not in valid_targets[e.injection]:
            raise ValueError(
                f"exogenous input {e.name!r}: target {e.target!r} is not one of "
                f"{valid_targets[e.injection]} (injection {e.injection.value})"
            )
        exo_weights.append(_as_siso(e.weight, f"exogenous input {e.name!r}"))
    perf_weights: list[control.StateSpace] = []
    for z in performance:
        if not isinstance(z, PerformanceOutput):
            raise TypeError(
                f"performance entries must be PerformanceOutput; got {type(z).__name__}"
            )
        if z.source not in plant_out and z.source not in controls:
            raise ValueError(
                f"performance output {z.name!r}: source {z.source!r} is neither a plant output "
                f"{plant_out} nor a control {controls}"
            )
        perf_weights.append(_as_siso(z.weight, f"performance output {z.name!r}"))
    P = _assemble(plant, controls, measurements, exogenous, exo_weights, performance, perf_weights)
    return GeneralizedPlant(
        P,
        tuple(e.name for e in exogenous),
        tuple(z.name for z in performance),
        tuple(measurements),
        tuple(controls),
    )


class _Signal:
    """A signal as a linear map of the standard plant's ``(x, w, u)``: ``Cx·x + Dw·w + Du·u``."""

    def __init__(self, Cx: np.ndarray, Dw: np.ndarray, Du: np.ndarray) -> None:
        self.Cx, self.Dw, self.Du = Cx, Dw, Du

    def __add__(self, other: _Signal) -> _Signal:
        return _Signal(self.Cx + other.Cx, self.Dw + other.Dw, self.Du + other.Du)

    def scaled(self, M: np.ndarray) -> _Signal:
        """``M · signal`` for a matrix ``M`` acting on the signal's rows."""
        return _Signal(M @ self.Cx, M @ self.Dw, M @ self.Du)

    def rows(self, index: list[int]) -> _Signal:
        return _Signal(self.Cx[index], self.Dw[index], self.Du[index])


def _assemble(
    plant: control.StateSpace,
    controls: list[str],
    measurements: list[str],
    exogenous: Sequence[ExogenousInput],
    exo_weights: list[control.StateSpace],
    performance: Sequence[PerformanceOutput],
    perf_weights: list[control.StateSpace],
) -> control.StateSpace:
    """The interconnection of the module docstring, in exact matrix arithmetic.

    Every signal is written as ``Cx x + Dw w + Du u`` with ``x = (x_G, x_W_w..., x_W_z...)``;
    the weights' state equations then give the rows of ``A, B`` and the outputs those of
    ``C, D``. (``control.interconnect`` builds the same system but by numerical linearisation
    of the connected system with a finite-difference step, which is slower and leaves rounding
    errors of ~1e-10 relative in the matrices; the tests cross-check the two.)
    """
    A_G, B_G, C_G, D_G = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    plant_in, plant_out = list(plant.input_labels), list(plant.output_labels)
    n_w, n_u = len(exogenous), len(controls)
    sizes = [plant.nstates] + [W.nstates for W in exo_weights] + [W.nstates for W in perf_weights]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    n = int(offsets[-1])

    def block(k: int) -> slice:
        return slice(int(offsets[k]), int(offsets[k + 1]))

    def zero(rows: int) -> _Signal:
        return _Signal(np.zeros((rows, n)), np.zeros((rows, n_w)), np.zeros((rows, n_u)))

    # Weighted exogenous signals s_e = C_e x_e + D_e w_e.
    weighted: list[_Signal] = []
    for k, W in enumerate(exo_weights):
        sig = zero(1)
        sig.Cx[:, block(1 + k)] = np.asarray(W.C, dtype=float)
        sig.Dw[0, k] = float(np.asarray(W.D)[0, 0])
        weighted.append(sig)
    # Plant inputs: controls plus the exogenous signals aimed at them.
    p_in = zero(len(plant_in))
    for j, c in enumerate(controls):
        p_in.Du[plant_in.index(c), j] = 1.0
    for e, sig in zip(exogenous, weighted, strict=True):
        if e.injection is Injection.PLANT_INPUT:
            p_in = p_in + _select(plant_in.index(e.target), len(plant_in), sig)
    # Disturbed plant outputs ỹ = C_G x_G + D_G p_in + output disturbances.
    y_tilde = p_in.scaled(D_G)
    y_tilde.Cx[:, block(0)] += C_G
    for e, sig in zip(exogenous, weighted, strict=True):
        if e.injection is Injection.PLANT_OUTPUT:
            y_tilde = y_tilde + _select(plant_out.index(e.target), len(plant_out), sig)
    # Measurements y = ỹ[measurements] + noise.
    y = y_tilde.rows([plant_out.index(m) for m in measurements])
    for e, sig in zip(exogenous, weighted, strict=True):
        if e.injection is Injection.MEASUREMENT:
            y = y + _select(measurements.index(e.target), len(measurements), sig)

    A, B = np.zeros((n, n)), np.zeros((n, n_w + n_u))
    x_dot = p_in.scaled(B_G)
    x_dot.Cx[:, block(0)] += A_G
    A[block(0)], B[block(0)] = x_dot.Cx, np.hstack([x_dot.Dw, x_dot.Du])
    for k, W in enumerate(exo_weights):
        A[block(1 + k), block(1 + k)] = np.asarray(W.A, dtype=float)
        B[block(1 + k), k] = np.asarray(W.B, dtype=float)[:, 0]
    z_rows: list[_Signal] = []
    for k, (z, W) in enumerate(zip(performance, perf_weights, strict=True)):
        if z.source in plant_out:
            src = y_tilde.rows([plant_out.index(z.source)])
        else:
            src = zero(1)
            src.Du[0, controls.index(z.source)] = 1.0
        b = block(1 + len(exo_weights) + k)
        state = src.scaled(np.asarray(W.B, dtype=float))
        state.Cx[:, b] += np.asarray(W.A, dtype=float)
        A[b], B[b] = state.Cx, np.hstack([state.Dw, state.Du])
        out = src.scaled(np.asarray(W.D, dtype=float))
        out.Cx[:, b] += np.asarray(W.C, dtype=float)
        z_rows.append(out)
    outputs = [*z_rows, y]
    C = np.vstack([o.Cx for o in outputs])
    D = np.vstack([np.hstack([o.Dw, o.Du]) for o in outputs])
    states = list(plant.state_labels)
    states += [f"W_{e.name}_x{i}" for e, W in zip(exogenous, exo_weights, strict=True)
               for i in range(W.nstates)]  # fmt: skip
    states += [f"W_{z.name}_x{i}" for z, W in zip(performance, perf_weights, strict=True)
               for i in range(W.nstates)]  # fmt: skip
    return control.ss(
        A, B, C, D,
        inputs=[e.name for e in exogenous] + controls,
        outputs=[z.name for z in performance] + measurements,
        states=states,
        name="P",
    )  # fmt: skip


def _select(row: int, rows: int, sig: _Signal) -> _Signal:
    """A one-row signal placed in row ``row`` of a ``rows``-row signal."""
    M = np.zeros((rows, 1))
    M[row, 0] = 1.0
    return sig.scaled(M)


def _as_weight_matrix(w: object, n: int, what: str) -> control.StateSpace:
    """MATLAB/python-control augw convention: a scalar means ``w·I_n``; an LTI must be k×n."""
    if isinstance(w, control.TransferFunction | control.StateSpace):
        sys = control.ss(w)
        if sys.ninputs != n:
            raise ValueError(f"{what} must have {n} inputs; got {sys.ninputs}")
        return sys
    try:
        k = float(w)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be None, a scalar or an LTI system; got {w!r}") from exc
    return control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), k * np.eye(n), dt=0)


def augw(
    G: control.StateSpace | control.TransferFunction,
    W1: object | None = None,
    W2: object | None = None,
    W3: object | None = None,
) -> GeneralizedPlant:
    """Mixed-sensitivity standard plant with MATLAB's ``augw`` semantics.

    With ``e = w − G u``:

    .. math:: z_1 = W_1 e,\\quad z_2 = W_2 u,\\quad z_3 = W_3 G u,\\quad y = e,

    i.e. ``P = [[W1, −W1 G], [0, W2], [0, W3 G], [I, −G]]``, so that with ``u = K y`` the
    closed loop is ``[W1 S; W2 K S; W3 T]`` with ``S = (I + GK)⁻¹`` and ``T = I − S``. A missing
    weight drops its output block; a scalar weight means ``w·I``. This equals
    :func:`control.augw` (tested channel by channel), with named channels added.

    Parameters
    ----------
    G : LTI
        Plant, ``ny × nu``, continuous-time.
    W1, W2, W3 : None, scalar or LTI
        Weights on S (``k1 × ny``), KS (``k2 × nu``) and T (``k3 × ny``). At least one given.

    Returns
    -------
    GeneralizedPlant
        Exogenous ``w[i]``, controls ``u[j]``, performance ``z1[i]``, ``z2[i]``, ``z3[i]``,
        measurements ``e[i]``.

    Raises
    ------
    ValueError
        If all weights are None or a weight has the wrong number of inputs.
    """
    if W1 is None and W2 is None and W3 is None:
        raise ValueError("augw needs at least one of W1, W2, W3; got all None")
    Gs = control.ss(G)
    if Gs.dt not in (0, None):
        raise ValueError(
            f"G must be continuous-time (augw builds a continuous plant); got dt={Gs.dt!r}"
        )
    for name, W in (("W1", W1), ("W2", W2), ("W3", W3)):
        dt = getattr(W, "dt", 0)
        if dt not in (0, None):
            raise ValueError(f"{name} must be continuous-time; got dt={dt!r}")
    ny, nu = Gs.noutputs, Gs.ninputs
    w = [f"w[{i}]" for i in range(ny)]
    u = [f"u[{j}]" for j in range(nu)]
    e = [f"e[{i}]" for i in range(ny)]
    gy = [f"_gy[{i}]" for i in range(ny)]
    systems = [
        _renamed(Gs, u, gy, "G"),
        control.ss(
            np.zeros((0, 0)),
            np.zeros((0, 2 * ny)),
            np.zeros((ny, 0)),
            np.hstack([np.eye(ny), -np.eye(ny)]),
            inputs=w + gy,
            outputs=e,
            name="_err",
            dt=0,
        ),
    ]
    z: list[str] = []
    for label, W, src in (("z1", W1, e), ("z2", W2, u), ("z3", W3, gy)):
        if W is None:
            continue
        Ws = _as_weight_matrix(W, len(src), label.replace("z", "W"))
        names = [f"{label}[{i}]" for i in range(Ws.noutputs)]
        systems.append(_renamed(Ws, src, names, f"W_{label}"))
        z += names
    ic = control.interconnect(
        systems, inplist=w + u, outlist=z + e, inputs=w + u, outputs=z + e, check_unused=False
    )
    P = control.ss(ic.A, ic.B, ic.C, ic.D, inputs=w + u, outputs=z + e, name="P_augw")
    return GeneralizedPlant(P, tuple(w), tuple(z), tuple(e), tuple(u))


@dataclass(frozen=True)
class MixsynResult:
    """A mixed-sensitivity design: the augmented plant and its certified H∞ synthesis.

    Attributes
    ----------
    plant : GeneralizedPlant
        ``augw(G, W1, W2, W3)``.
    synthesis : lmi_design.HinfResult
        The synthesis on ``plant.P`` (``K``, certified ``gamma``, ``closed_loop``, ...).
    """

    plant: GeneralizedPlant
    synthesis: Any

    @property
    def K(self) -> control.StateSpace:
        """The controller, ``u = K e`` with ``e = w − G u`` (negative feedback on G's output)."""
        return self.synthesis.K

    @property
    def gamma(self) -> float:
        """Certified ``‖[W1 S; W2 K S; W3 T]‖∞``."""
        return float(self.synthesis.gamma)


def mixsyn(
    G: control.StateSpace | control.TransferFunction,
    W1: object | None = None,
    W2: object | None = None,
    W3: object | None = None,
    *,
    method: Literal["lmi", "riccati"] = "lmi",
    gamma: float | None = None,
) -> MixsynResult:
    """Mixed-sensitivity H∞ design (MATLAB/python-control ``mixsyn``) on :func:`augw`.

    Minimises ``‖[W1 S; W2 K S; W3 T]‖∞`` over stabilising ``K`` (or meets ``gamma``) with
    :func:`lmi_design.hinfsyn`.

    Parameters
    ----------
    G : LTI
        Plant, ``ny × nu``.
    W1, W2, W3 : None, scalar or LTI
        Weights as in :func:`augw`.
    method : {"lmi", "riccati"}
        Synthesis method.
    gamma : float, optional
        Requested level; ``None`` for the optimum.

    Returns
    -------
    MixsynResult
    """
    from lmi_design import hinfsyn  # type: ignore[attr-defined]  # beside this module

    gp = augw(G, W1, W2, W3)
    return MixsynResult(gp, hinfsyn(gp.P, gp.nmeas, gp.ncon, method=method, gamma=gamma))
