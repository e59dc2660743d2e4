"""Arithmetic backends for the rigs' equations of motion.

Each rig writes its equations once, in terms of ``ops.sin``, ``ops.cos``, ... and plain
operators, and runs them on three kinds of numbers:

- :data:`SCALAR`: Python floats with :mod:`math` (the fast single-trajectory stepper);
- :data:`COMPLEX`: Python complex numbers with :mod:`cmath` (complex-step linearisation);
- :data:`ARRAY`: numpy arrays with a leading batch axis (:func:`plants.simulate_batch`).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Ops:
    """The elementary functions one backend provides."""

    name: str
    sin: Any
    cos: Any
    exp: Any
    sqrt: Any
    where: Any
    #: Real part, for branch decisions (``abs``, dead zones) that must stay analytic in the
    #: complex-step backend.
    real: Any


def _scalar_where(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _identity(x: Any) -> Any:
    return x


def _complex_real(z: Any) -> Any:
    return z.real if isinstance(z, complex) else z


SCALAR = Ops("scalar", math.sin, math.cos, math.exp, math.sqrt, _scalar_where, _identity)
COMPLEX = Ops("complex", cmath.sin, cmath.cos, cmath.exp, cmath.sqrt, _scalar_where, _complex_real)
ARRAY = Ops("array", np.sin, np.cos, np.exp, np.sqrt, np.where, _identity)
