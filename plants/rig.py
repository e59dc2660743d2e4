"""The common machinery of every rig: names, checks, dynamics assembly and linearisation.

A rig is written as a mechanical system in generalized coordinates ``q`` (``n_q`` of them)

.. math::

    \\ddot q = a_0(q, \\dot q, u, d) + M(q)^{-1} S f,

where :math:`a_0` holds every smooth force (gravity, springs, Coriolis terms, actuator, viscous
friction) already multiplied by the inverse mass matrix, :math:`S` selects the *friction
coordinates* and :math:`f` are the dry (non-smooth) friction forces there. A subclass provides
:math:`a_0` and :math:`M^{-1}` (``_accelerations``) and the dry-friction law of each friction
coordinate (``_kinetic_magnitude``, ``_breakaway``); the exact stick–slip stepper
(:mod:`plants.stick_slip`) and the linearisation use only this structure.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from types import SimpleNamespace
from typing import Any, ClassVar

import control
import numpy as np

from plants import _ops
from plants._validation import FloatArray, as_vector
from plants.sensors import SensorSuite, ideal_sensors

#: Complex-step increment: the derivative error is O(h²) with no cancellation, so any tiny h works.
_COMPLEX_STEP = 1e-30


class Rig:
    """Base class of the rig models (not instantiated directly).

    Attributes
    ----------
    name : str
        Registry name (``"pendulum"``, ``"macha"``, ``"tora"``).
    params : dataclass
        The frozen parameter set.
    state_names, input_names, disturbance_names, output_names : tuple of str
        Signal names, in vector order.
    state_units, input_units, disturbance_units, output_units : tuple of str
        SI units of the signals.
    input_limits : tuple of ndarray
        ``(lo, hi)`` actuator saturation, shape ``(n_inputs,)`` each.
    state_limits : dict of str to (float, float)
        Soft limits (track ends, angle limits) by state name.
    friction_joint_names : tuple of str
        The coordinates with dry friction, in the order of the friction force vector.
    """

    name: ClassVar[str]
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    disturbance_units: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    #: State index of each generalized coordinate q_i and of its velocity.
    q_index: tuple[int, ...]
    v_index: tuple[int, ...]
    #: Index into q of each friction coordinate, and its name.
    friction_coordinates: tuple[int, ...]
    friction_joint_names: tuple[str, ...]
    #: State index of each output (every output is a measured state).
    output_state_index: tuple[int, ...]

    params: Any
    input_limits: tuple[FloatArray, FloatArray]
    state_limits: dict[str, tuple[float, float]]

    def __init__(self, params: Any) -> None:
        self.params = params
        self._c = self._constants(params)

    # ----------------------------------------------------------------- sizes
    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        """Number of control inputs."""
        return len(self.input_names)

    @property
    def n_disturbances(self) -> int:
        """Number of disturbance inputs."""
        return len(self.disturbance_names)

    @property
    def n_outputs(self) -> int:
        """Number of measured outputs."""
        return len(self.output_names)

    @property
    def n_q(self) -> int:
        """Number of generalized coordinates."""
        return len(self.q_index)

    @property
    def default_x0(self) -> FloatArray:
        """The default initial state (at rest at the rig's nominal position)."""
        return np.zeros(self.n_states)

    # ------------------------------------------------------- subclass hooks
    def _constants(self, params: Any) -> SimpleNamespace:
        """Derived constants (floats; arrays in batch runs) used by ``_accelerations``."""
        raise NotImplementedError

    def _accelerations(
        self, c: Any, x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        """Return ``(a0, Minv)``: smooth accelerations (n_q,) and inverse mass matrix (n_q, n_q)."""
        raise NotImplementedError

    def _kinetic_magnitude(self, c: Any, j: int, speed: Any, ops: _ops.Ops) -> Any:
        """Magnitude (>= 0) of the dry kinetic friction at friction joint ``j`` for ``speed >= 0``."""
        raise NotImplementedError

    def _breakaway(self, c: Any, j: int) -> Any:
        """Largest static friction force magnitude at friction joint ``j``."""
        raise NotImplementedError

    def _smooth_accelerations(
        self, c: Any, x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], ops: _ops.Ops
    ) -> tuple[list[Any], list[list[Any]]]:
        """The model used by :meth:`linearize` (default: ``_accelerations``).

        Rigs with non-smooth elements other than dry friction (the TORA gear backlash) override
        this with their smooth counterpart.
        """
        return self._accelerations(c, x, u, d, ops)

    def _fused_rk4(
        self, c: Any, u: Sequence[float], d: Sequence[float], dirs: list[int], stuck: list[bool]
    ) -> Callable[[list[float], float], list[float]] | None:
        """Optional fused scalar RK4 step ``(x, h) -> x_next`` with the friction modes frozen.

        ``None`` (the default) makes the stepper use the generic path built on
        ``_accelerations``. A rig may override it for speed; it must compute the same thing.
        """
        return None

    def default_sensors(self) -> SensorSuite:
        """The rig's realistic sensor models (default: ideal sensors)."""
        return ideal_sensors(self.n_outputs)

    def frictionless(self) -> Rig:
        """The same rig with every friction coefficient (dry and viscous) set to zero."""
        raise NotImplementedError

    def with_params(self, **changes: Any) -> Rig:
        """A copy of the rig with some parameters replaced (validated again)."""
        return type(self)(dataclasses.replace(self.params, **changes))

    # ----------------------------------------------------------- public API
    def _check_inputs(self, x: object, u: object, d: object) -> tuple[FloatArray, ...]:
        xv = as_vector(x, self.n_states, "x")
        uv = as_vector(u, self.n_inputs, "u")
        dv = as_vector(d, self.n_disturbances, "d", allow_none=True)
        return xv, uv, dv

    def dynamics(self, t: float, x: object, u: object, d: object = None) -> FloatArray:
        """Continuous-time state derivative with friction as a function of velocity.

        Dry friction is :math:`f = -\\operatorname{sgn}(v)\\,F_k(|v|)` with ``sgn(0) = 0``: the
        classical discontinuous model, used e.g. by the ``solve_ivp`` peer in the benchmark.
        The fixed-step simulator does not call this: it integrates the exact stick–slip
        dynamics (:mod:`plants.stick_slip`).

        Parameters
        ----------
        t : float
            Time [s] (the rigs are time invariant; kept for ODE-solver signatures).
        x : array_like, shape (n_states,)
            State in SI units.
        u : array_like, shape (n_inputs,)
            Control input.
        d : array_like, shape (n_disturbances,), optional
            Disturbance input (zero if omitted).

        Returns
        -------
        ndarray, shape (n_states,)
            :math:`\\dot x`.
        """
        xv, uv, dv = self._check_inputs(x, u, d)
        xs, us, ds = xv.tolist(), uv.tolist(), dv.tolist()
        a0, Minv = self._accelerations(self._c, xs, us, ds, _ops.SCALAR)
        forces = []
        for j, qi in enumerate(self.friction_coordinates):
            v = xs[self.v_index[qi]]
            sgn = (v > 0) - (v < 0)
            forces.append(-sgn * self._kinetic_magnitude(self._c, j, abs(v), _ops.SCALAR))
        return np.array(self._assemble(xs, a0, Minv, forces))

    def _assemble(
        self, x: Sequence[Any], a0: list[Any], Minv: list[list[Any]], forces: Sequence[Any]
    ) -> list[Any]:
        """State derivative from ``a0``, ``Minv`` and the dry friction forces."""
        xdot: list[Any] = [0.0] * self.n_states
        for i in range(self.n_q):
            acc = a0[i]
            for j, qj in enumerate(self.friction_coordinates):
                acc = acc + Minv[i][qj] * forces[j]
            xdot[self.q_index[i]] = x[self.v_index[i]]
            xdot[self.v_index[i]] = acc
        return xdot

    def _smooth_rhs(self, x: Sequence[Any], u: Sequence[Any], d: Sequence[Any]) -> list[Any]:
        """The right-hand side :meth:`linearize` differentiates (complex-step backend).

        A friction joint that slides at the operating point (real part of its velocity
        non-zero) keeps its kinetic dry friction :math:`-\\operatorname{sgn}(v)\\,F_k(|v|)`,
        smooth there; one at rest (``v == 0``, where the law is not differentiable) contributes
        no dry friction.
        """
        ops = _ops.COMPLEX
        a0, Minv = self._smooth_accelerations(self._c, x, u, d, ops)
        forces: list[Any] = []
        for j, qi in enumerate(self.friction_coordinates):
            v = x[self.v_index[qi]]
            v_real = ops.real(v)
            if v_real == 0.0:
                forces.append(0.0)
                continue
            sgn = 1.0 if v_real > 0.0 else -1.0
            # |v| through its analytic branch (sgn * v), so the complex step sees its slope.
            forces.append(-sgn * self._kinetic_magnitude(self._c, j, sgn * v, ops))
        return self._assemble(x, a0, Minv, forces)

    def output(self, x: object) -> FloatArray:
        """Noise-free measured outputs ``y`` (n_outputs,) for the state ``x``."""
        xv = as_vector(x, self.n_states, "x")
        return xv[list(self.output_state_index)]

    def linearize(self, x0: object, u0: object, d0: object = None) -> control.StateSpace:
        """Exact linearisation about ``(x0, u0, d0)`` by complex-step differentiation.

        For :math:`\\dot x = f(x, w)`, :math:`w = (u, d)`, the Jacobian column ``k`` is
        :math:`\\operatorname{Im} f(x + i h e_k) / h` with :math:`h = 10^{-30}`: exact to
        rounding (no subtractive cancellation, unlike finite differences).

        Dry friction at a joint that **slides** at the operating point (its velocity in ``x0``
        non-zero) is the smooth kinetic law :math:`-\\operatorname{sgn}(v)\\,F_k(|v|)` there; it
        is kept, with its Stribeck slope :math:`-F_k'(|v|)` in the velocity column and its
        configuration dependence through :math:`M^{-1}(q)`, so the result is the Jacobian of
        :meth:`dynamics` at such points.

        At a joint **at rest** (velocity exactly 0) the dry friction (Coulomb, stiction, the
        non-viscous part of Stribeck) is not differentiable and is left out: the linearisation
        there is that of the rig with its dry friction removed (viscous friction kept), the
        model the controllers designed at equilibria (every caller in the package linearises
        at rest) expect. Its columns for the other states and the inputs still equal the
        partial derivatives of :meth:`dynamics`, whose friction vanishes at ``v = 0``.
        ``(x0, u0, d0)`` need not be an equilibrium (then the affine term is dropped).

        Parameters
        ----------
        x0 : array_like, shape (n_states,)
            Operating state.
        u0 : array_like, shape (n_inputs,)
            Operating input.
        d0 : array_like, shape (n_disturbances,), optional
            Operating disturbance (zero if omitted).

        Returns
        -------
        control.StateSpace
            Continuous-time ``(A, B, C, D)`` with states ``state_names``, inputs
            ``input_names + disturbance_names`` and outputs ``output_names``.

        Examples
        --------
        >>> import plants
        >>> sys = plants.Tora().linearize([0, 0, 0, 0], [0])
        >>> sys.input_labels
        ['T_u', 'F_d']
        """
        xv, uv, dv = self._check_inputs(x0, u0, d0)
        n, m, q = self.n_states, self.n_inputs, self.n_disturbances
        w = np.concatenate([uv, dv])
        A = np.zeros((n, n))
        B = np.zeros((n, m + q))
        for k in range(n):
            xc = xv.astype(complex)
            xc[k] += 1j * _COMPLEX_STEP
            fk = self._smooth_rhs(xc.tolist(), w[:m].astype(complex).tolist(), w[m:].tolist())
            A[:, k] = np.imag(np.asarray(fk, dtype=complex)) / _COMPLEX_STEP
        for k in range(m + q):
            wc = w.astype(complex)
            wc[k] += 1j * _COMPLEX_STEP
            fk = self._smooth_rhs(xv.astype(complex).tolist(), wc[:m].tolist(), wc[m:].tolist())
            B[:, k] = np.imag(np.asarray(fk, dtype=complex)) / _COMPLEX_STEP
        C = np.zeros((self.n_outputs, n))
        C[np.arange(self.n_outputs), list(self.output_state_index)] = 1.0
        D = np.zeros((self.n_outputs, m + q))
        return control.ss(
            A,
            B,
            C,
            D,
            states=list(self.state_names),
            inputs=list(self.input_names + self.disturbance_names),
            outputs=list(self.output_names),
            name=f"{self.name}_linearized",
        )

    def saturate(self, u: FloatArray) -> FloatArray:
        """Clip a command to :attr:`input_limits`."""
        lo, hi = self.input_limits
        return np.clip(u, lo, hi)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"
