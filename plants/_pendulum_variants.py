"""Many cart-pendulum parameter variants as arrays, without building a rig per variant.

:func:`plants.simulate_batch` on the compiled closed loop needs, per trajectory, only the
kernel constants (:data:`plants._compiled_pendulum.CONSTANT_NAMES`) and the actuator limits.
Building a :class:`plants.CartPendulum` for each of a thousand variants (its constants,
limits, state limits and geometry) cost about as much as the batch's physics, so
:func:`pendulum_variants` computes them for the whole batch from one ``(B, 13)`` array of the
parameter fields, with the same floating-point operations, in the same order, as
:meth:`plants.CartPendulum._constants` and :func:`plants._compiled_pendulum.pendulum_constants`
(bit-equal, tested).

The parameter sets are checked again as arrays (finite, positive / non-negative,
break-away >= Coulomb): a frozen dataclass was validated when it was built, but a bad variant
in a batch must still raise an error that names the field *and the variant index*.

Reading the 13 fields of a thousand dataclasses is ~0.5 ms, more than the rest of the set-up:
:class:`plants.pendulum_params_batch.CartPendulumParamsBatch` holds them as an array from the
start (and keeps the constants derived from it), and for sequences of dataclasses the field
arrays of the last :data:`RECENT_BATCHES` sequences are kept, keyed by the identity of every
element (see :func:`pendulum_variants`).
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from plants._validation import FloatArray
from plants.errors import InvalidParameter, InvalidSignal

#: The parameter fields read, in column order of the field array.
FIELDS = (
    "cart_mass_kg",
    "rod_mass_kg",
    "rod_length_m",
    "gravity_m_s2",
    "force_gain_n_per_v",
    "back_emf_damping_ns_per_m",
    "coulomb_force_n",
    "breakaway_force_n",
    "cart_viscous_ns_per_m",
    "pivot_viscous_nms_per_rad",
    "amplifier_limit_v",
    "track_half_length_m",
    "angle_limit_rad",
)
_POSITIVE = (0, 1, 2, 3, 4, 10, 11, 12)
_NONNEGATIVE = (5, 6, 7, 8, 9)
_POSITIVE_MASK = np.isin(np.arange(len(FIELDS)), _POSITIVE)
_GET = operator.attrgetter(*FIELDS)


@dataclass(frozen=True)
class PendulumVariants:
    """The kernel inputs of ``B`` pendulum variants.

    Attributes
    ----------
    params : sequence of CartPendulumParams, length B
        The parameter sets as given (a tuple, or the CartPendulumParamsBatch; friction not
        removed).
    constants : ndarray, shape (B, 10)
        Kernel constants, order :data:`plants._compiled_pendulum.CONSTANT_NAMES` (friction
        removed if so requested).
    lo, hi : ndarray, shape (B, 1)
        Actuator limits [V] (voltage form) or [N] (force form).
    """

    params: Sequence[Any]
    constants: FloatArray
    lo: FloatArray
    hi: FloatArray


def field_array(params_batch: Sequence[Any], expected: type) -> FloatArray:
    """The :data:`FIELDS` of every parameter set, shape (B, 13), checked as in the dataclass.

    Raises
    ------
    InvalidSignal
        An element is not an ``expected`` instance (names its index).
    InvalidParameter
        A field is not finite, not > 0 / >= 0, or a break-away force is below the Coulomb
        force; the owner is ``params_batch[i]``.
    """
    if set(map(type, params_batch)) - {expected}:  # one pass over types, not B isinstance
        for i, p in enumerate(params_batch):
            if not isinstance(p, expected):
                raise InvalidSignal(
                    f"params_batch[{i}]", f"a {expected.__name__}", type(p).__name__
                )
    n = len(params_batch)
    try:  # one pass, no list of rows (np.array of B tuples was ~0.5 ms at B = 1000)
        values = itertools.chain.from_iterable(map(_GET, params_batch))
        F = np.fromiter(values, dtype=float, count=n * len(FIELDS)).reshape(n, len(FIELDS))
    except (TypeError, ValueError) as exc:  # a field that is not a number
        for i, row in enumerate(map(_GET, params_batch)):
            for name, value in zip(FIELDS, row, strict=True):
                if not isinstance(value, int | float) or isinstance(value, bool):
                    raise InvalidParameter(
                        f"params_batch[{i}]", name, value, "a real number"
                    ) from exc
        raise
    check_field_array(F)
    return F


def check_field_array(F: FloatArray, owner: str = "params_batch") -> None:
    """Raise :class:`InvalidParameter` for the first variant of ``F`` (B, 13) with a bad field.

    The rules of :class:`plants.CartPendulumParams`; the error's owner is ``owner[i]``.
    """
    # The common case in whole-array passes (~25 instead of ~55 µs at B = 1000); only a batch
    # with a bad entry is searched for the first one.
    if (
        np.isfinite(F).all()
        and (F >= 0.0).all()
        and ((F > 0.0) | ~_POSITIVE_MASK).all()
        and (F[:, 7] >= F[:, 6]).all()
    ):
        return
    finite = np.isfinite(F)
    bad = ~finite
    bad[:, _POSITIVE] |= ~(F[:, _POSITIVE] > 0.0)
    bad[:, _NONNEGATIVE] |= ~(F[:, _NONNEGATIVE] >= 0.0)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        expected = "> 0 and finite" if j in _POSITIVE else ">= 0"
        raise InvalidParameter(f"{owner}[{i}]", FIELDS[j], F[i, j].item(), expected)
    low = F[:, 7] < F[:, 6]
    if low.any():
        i = int(np.flatnonzero(low)[0])
        raise InvalidParameter(
            f"{owner}[{i}]", FIELDS[7], F[i, 7].item(), f">= coulomb_force_n = {F[i, 6]}"
        )


def pendulum_variants(
    params_batch: Sequence[Any], *, input_form: str, friction: bool = True
) -> PendulumVariants:
    """Kernel constants and actuator limits of ``B`` :class:`CartPendulumParams`.

    A :class:`plants.pendulum_params_batch.CartPendulumParamsBatch` was checked when it was
    built and keeps its constants. For a sequence of parameter sets, the field array of the
    last :data:`RECENT_BATCHES` sequences is kept, keyed by the identity of every element
    (frozen dataclasses, held by the cache so that no identity is reused): a batch of the same
    objects again (several controllers on one Monte-Carlo sample) is not read and checked
    again. A frozen instance changed behind its back with ``object.__setattr__`` after its
    first batch is not seen.

    Parameters
    ----------
    params_batch : sequence of CartPendulumParams, or CartPendulumParamsBatch, length B
        The variants.
    input_form : {"voltage", "force"}
        The rig's input form (:class:`plants.CartPendulum`).
    friction : bool
        False: the constants of :meth:`plants.CartPendulum.frictionless` (no dry or viscous
        friction; the back-EMF damping stays).

    Returns
    -------
    PendulumVariants
        Fresh arrays (the caller may write to them).
    """
    from plants.pendulum import CartPendulumParams  # runtime import: pendulum imports plants
    from plants.pendulum_params_batch import CartPendulumParamsBatch

    global _RECENT
    params: Sequence[Any]
    if isinstance(params_batch, CartPendulumParamsBatch):
        batch, params = params_batch, params_batch
    else:
        params = as_tuple = tuple(params_batch)
        kept = _recent(as_tuple)
        if kept is None:
            F = field_array(as_tuple, CartPendulumParams)
            kept = CartPendulumParamsBatch._trusted(F)
            _RECENT = [(as_tuple, kept), *_RECENT[: RECENT_BATCHES - 1]]
        batch = kept
    v = batch._variants(input_form, friction)
    return PendulumVariants(
        params=params, constants=v.constants.copy(), lo=v.lo.copy(), hi=v.hi.copy()
    )


#: Sequences of parameter sets whose field arrays :func:`pendulum_variants` keeps.
RECENT_BATCHES = 4
_RECENT: list[tuple[tuple[Any, ...], Any]] = []


def _recent(params: tuple[Any, ...]) -> Any:
    """The kept batch of exactly these objects (element by element identity), or None."""
    for kept, batch in _RECENT:  # a snapshot: the list is replaced, never changed in place
        if len(kept) == len(params) and all(map(operator.is_, kept, params)):
            return batch
    return None


def variants_of(
    F: FloatArray, params: Sequence[Any], *, input_form: str, friction: bool
) -> PendulumVariants:
    """:class:`PendulumVariants` from the checked field array ``F`` (B, 13) of ``params``."""
    m, rod_l, g = F[:, 1], F[:, 2], F[:, 3]
    B = F.shape[0]
    voltage = input_form == "voltage"
    zero = np.zeros(B)
    fc, fs = (F[:, 6], F[:, 7]) if friction else (zero, zero)
    cart_visc, pivot_visc = (F[:, 8], F[:, 9]) if friction else (zero, zero)
    # CartPendulumParams.rod_inertia_pivot_kgm2 is m * L**2 / 3 with Python's float power
    # (libm pow): L**2 per variant with the same operation (numpy's square could differ by
    # rounding), the product and quotient elementwise in the same order.
    # (pow with the float 2.0, as float ** 2 converts it: ~65 instead of ~150 µs at B = 1000.)
    L2 = np.fromiter(map(pow, rod_l.tolist(), itertools.repeat(2.0)), dtype=float, count=B)
    J = m * L2 / 3.0
    Mt = F[:, 0] + m
    mlc = m * rod_l / 2.0
    ku = F[:, 4] if voltage else np.ones(B)
    bx = cart_visc + (F[:, 5] if voltage else 0.0)
    P = np.column_stack([J, Mt, mlc, mlc * g, J * Mt, bx, pivot_visc, ku, fc, fs])
    limit = F[:, 10] if voltage else F[:, 10] * F[:, 4]
    return PendulumVariants(
        params=params,
        constants=np.ascontiguousarray(P),
        lo=(-limit)[:, None].copy(),
        hi=limit[:, None].copy(),
    )
