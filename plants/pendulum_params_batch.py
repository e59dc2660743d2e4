"""``CartPendulumParamsBatch``: ``B`` cart-pendulum parameter sets as one array, checked once.

The Monte-Carlo form of :class:`plants.CartPendulumParams`: each field is a column of a
read-only ``(B, 13)`` array (struct of arrays) instead of ``B`` dataclass instances. Build it
from the sampled fields (the others taken from a base parameter set), pass it to
:func:`plants.simulate_batch` as ``params_batch``, and read the sampled values back as arrays.
It is validated once, when it is built, with the dataclass's rules (every field finite,
masses, lengths, gravity, gains and limits > 0, dampings and frictions >= 0, break-away >=
Coulomb); an error names the variant index and the field. Because it cannot change, the
kernel constants a batch derives from it are computed once per input form and friction
setting and kept with it: a study that runs several controllers on the same sampled rigs pays
for them once.

It is a sequence of :class:`~plants.CartPendulumParams` (``batch[i]`` builds one), so
everything that takes a list of parameter sets takes it too. Simulated results are the same,
bit for bit, as with the equivalent list of dataclasses (tested).

>>> import numpy as np, plants
>>> from plants.pendulum_params_batch import CartPendulumParamsBatch
>>> rig = plants.CartPendulum(input_form="force")
>>> f = np.array([1.0, 2.0, 3.0])
>>> params = CartPendulumParamsBatch.from_fields(rig.params, coulomb_force_n=f,
...                                              breakaway_force_n=f)
>>> len(params), params.coulomb_force_n.tolist(), params.cart_mass_kg.tolist()
(3, [1.0, 2.0, 3.0], [2.0, 2.0, 2.0])
>>> x0 = np.tile([np.pi, 0.0, 0.0, 0.0], (3, 1))   # hanging, at rest
>>> res = plants.simulate_batch(rig, 0.5, u=[2.5], params_batch=params, x0_batch=x0)
>>> (res.x[:, -1, 2] > 0).tolist()   # only the carts with break-away below 2.5 N move
[True, True, False]
>>> params[2].breakaway_force_n
3.0
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np

from plants._pendulum_variants import FIELDS, PendulumVariants, check_field_array, variants_of
from plants._validation import FloatArray
from plants.errors import InvalidParameter, InvalidSignal
from plants.pendulum import CartPendulumParams

_OWNER = "CartPendulumParamsBatch"
_COLUMN = {name: j for j, name in enumerate(FIELDS)}


class CartPendulumParamsBatch(Sequence[CartPendulumParams]):
    """``B`` parameter sets of the cart-pendulum rig as a read-only ``(B, 13)`` array.

    Parameters
    ----------
    values : array_like, shape (B, 13)
        The fields of every parameter set in the column order of :attr:`FIELDS` (the
        :class:`~plants.CartPendulumParams` field order), SI units as there. Copied.

    Attributes
    ----------
    FIELDS : tuple of str
        The field names, in column order.
    values : ndarray, shape (B, 13)
        Read-only.
    <field name> : ndarray, shape (B,)
        Each field as a read-only column, e.g. ``batch.coulomb_force_n`` [N].

    Raises
    ------
    InvalidSignal
        ``values`` is not a real (B, 13) array with B >= 1.
    InvalidParameter
        A variant breaks a rule of :class:`~plants.CartPendulumParams`; the owner is
        ``CartPendulumParamsBatch[i]``.

    See Also
    --------
    from_fields : the usual constructor (sampled fields over a base parameter set).
    from_params : from a sequence of :class:`~plants.CartPendulumParams`.
    """

    FIELDS = FIELDS
    __slots__ = ("_cache", "_values")

    def __init__(self, values: object) -> None:
        arr = np.asarray(values)
        if arr.dtype.kind not in "iuf" or arr.ndim != 2 or arr.shape[1] != len(FIELDS):
            raise InvalidSignal(
                "values",
                f"a real array of shape (B, {len(FIELDS)})",
                f"{arr.dtype} array of shape {arr.shape}",
            )
        if arr.shape[0] < 1:
            raise InvalidSignal("values", "at least one parameter set", "none")
        F = np.array(arr, dtype=float)  # a copy the caller cannot change
        check_field_array(F, _OWNER)
        self._adopt(F)

    def _adopt(self, F: FloatArray) -> None:
        F.flags.writeable = False
        self._values = F
        self._cache: dict[tuple[str, bool], PendulumVariants] = {}

    @classmethod
    def _trusted(cls, F: FloatArray) -> CartPendulumParamsBatch:
        """Wrap ``F`` (float, (B, 13), owned by the caller no more), already checked."""
        batch = cls.__new__(cls)
        batch._adopt(F)
        return batch

    @classmethod
    def from_fields(
        cls,
        base: CartPendulumParams | None = None,
        *,
        size: int | None = None,
        **fields: object,
    ) -> CartPendulumParamsBatch:
        """A batch whose named fields vary; every other field is ``base``'s.

        Parameters
        ----------
        base : CartPendulumParams, optional
            The fields not given (default: ``CartPendulumParams()``).
        size : int, optional
            ``B`` when every given field is a scalar (else the arrays' length, which
            ``size`` must then equal).
        **fields : float or array_like of shape (B,)
            Any :attr:`FIELDS`, e.g. ``coulomb_force_n=rng.uniform(1.0, 5.0, 1000)`` [N].

        Returns
        -------
        CartPendulumParamsBatch

        Raises
        ------
        TypeError
            A keyword is not a field.
        InvalidSignal
            ``base`` is not a CartPendulumParams, lengths disagree, or no length is known.
        InvalidParameter
            A field is not real (names the field), or a variant breaks a rule (names
            ``CartPendulumParamsBatch[i]`` and the field).
        """
        if base is None:
            base = CartPendulumParams()
        elif not isinstance(base, CartPendulumParams):
            raise InvalidSignal("base", "a CartPendulumParams", type(base).__name__)
        unknown = sorted(set(fields) - set(FIELDS))
        if unknown:
            raise TypeError(
                f"{_OWNER}.from_fields() got unknown field(s) {unknown}; fields are {FIELDS}"
            )
        columns: dict[str, np.ndarray] = {}
        lengths: dict[str, int] = {} if size is None else {"size": _size(size)}
        for name, value in fields.items():
            col = np.asarray(value)
            if col.dtype.kind not in "iuf" or col.ndim > 1:
                raise InvalidParameter(
                    _OWNER,
                    name,
                    _short(value),
                    "a real number or a real array of shape (B,)",
                )
            if col.ndim == 1:
                lengths[name] = col.shape[0]
            columns[name] = col
        if len(set(lengths.values())) > 1:
            raise InvalidSignal(f"{_OWNER}.from_fields()", "equal lengths", str(lengths))
        if not lengths:
            raise InvalidSignal(
                "size", "the batch size B when every field is a scalar", "no length given"
            )
        B = next(iter(lengths.values()))
        if B < 1:
            raise InvalidSignal("batch size", ">= 1", str(B))
        F = np.empty((B, len(FIELDS)))
        for j, name in enumerate(FIELDS):
            F[:, j] = columns[name] if name in columns else float(getattr(base, name))
        check_field_array(F, _OWNER)
        return cls._trusted(F)

    @classmethod
    def from_params(cls, params: Sequence[CartPendulumParams]) -> CartPendulumParamsBatch:
        """The batch of a sequence of :class:`~plants.CartPendulumParams` (same values).

        Raises
        ------
        InvalidSignal
            An element is not a CartPendulumParams (names ``params_batch[i]``), or none given.
        InvalidParameter
            An element's field is bad (an instance changed behind its frozen back).
        """
        from plants._pendulum_variants import field_array

        if isinstance(params, CartPendulumParamsBatch):
            return params
        if len(params) < 1:
            raise InvalidSignal("params", "at least one parameter set", "none")
        return cls._trusted(field_array(params, CartPendulumParams))

    @property
    def values(self) -> FloatArray:
        """The fields, shape (B, 13), columns in :attr:`FIELDS` order (read-only)."""
        return self._values

    def column(self, name: str) -> FloatArray:
        """Field ``name`` of every variant, shape (B,), read-only."""
        try:
            return self._values[:, _COLUMN[name]]
        except KeyError:
            raise AttributeError(f"{_OWNER} has no field {name!r}; fields are {FIELDS}") from None

    def __getattr__(self, name: str) -> FloatArray:
        if name in _COLUMN:
            return self._values[:, _COLUMN[name]]
        raise AttributeError(f"{_OWNER!r} object has no attribute {name!r}")

    def __len__(self) -> int:
        return int(self._values.shape[0])

    @overload
    def __getitem__(self, index: int) -> CartPendulumParams: ...

    @overload
    def __getitem__(self, index: slice) -> CartPendulumParamsBatch: ...

    def __getitem__(self, index: int | slice) -> Any:
        if isinstance(index, slice):
            F = self._values[index]
            if F.shape[0] < 1:
                raise IndexError(f"empty slice {index} of a batch of {len(self)}")
            return CartPendulumParamsBatch._trusted(F.copy())
        row = self._values[index]  # IndexError from numpy names the bound
        if row.ndim != 1:
            raise TypeError(f"{_OWNER} indices must be integers or slices; got {index!r}")
        return CartPendulumParams(**dict(zip(FIELDS, row.tolist(), strict=True)))

    def __iter__(self) -> Iterator[CartPendulumParams]:
        for row in self._values.tolist():
            yield CartPendulumParams(**dict(zip(FIELDS, row, strict=True)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CartPendulumParamsBatch):
            return NotImplemented
        return bool(np.array_equal(self._values, other._values))

    __hash__ = None  # type: ignore[assignment]  # compared by value, like its arrays

    def __repr__(self) -> str:
        return f"{_OWNER}({len(self)} parameter sets)"

    def __reduce__(self) -> tuple[Any, ...]:
        return (CartPendulumParamsBatch, (np.array(self._values),))

    def _variants(self, input_form: str, friction: bool) -> PendulumVariants:
        """Kernel constants and limits (:func:`plants._pendulum_variants.pendulum_variants`),
        computed once per ``(input_form, friction)``; arrays read-only, ``params`` is self."""
        key = (input_form, bool(friction))
        hit = self._cache.get(key)
        if hit is None:
            hit = variants_of(self._values, self, input_form=input_form, friction=friction)
            for arr in (hit.constants, hit.lo, hit.hi):
                arr.flags.writeable = False
            self._cache[key] = hit
        return hit


def _size(size: object) -> int:
    if isinstance(size, bool) or not isinstance(size, int | np.integer):
        raise InvalidSignal("size", "an integer >= 1", repr(size))
    return int(size)


def _short(value: object) -> object:
    """``value`` for an error message (an array's type and shape, not its entries)."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype} array of shape {value.shape}"
    return value
