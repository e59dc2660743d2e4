"""Branch-free sine and cosine for the numba pendulum kernels (imported only with numba).

Why not ``math.sin``/``math.cos``: the cart-pendulum's RK4 needs the sine and cosine of the
rod angle at four stage angles per physics step; eight libm calls were most of a step's cost,
and a libm call stops LLVM from vectorising a loop over trajectories. Here instead:

- :func:`sincos` — both functions of one angle, by Cody–Waite reduction
  :math:`x = k \\pi/2 + r`, :math:`|r| \\le \\pi/4` (:math:`\\pi/2` split into three parts,
  :data:`PIO2_1` + :data:`PIO2_2` + :data:`PIO2_3`, the first two with 33 significant bits so
  that :math:`k \\cdot` part is exact for :math:`|k| < 2^{20}`), then Taylor polynomials of
  :math:`\\sin r` (to :math:`r^{17}`) and :math:`\\cos r` (to :math:`r^{18}`), whose
  truncation errors (:math:`r^{19}/19! < 10^{-19}`, :math:`r^{20}/20! < 4 \\cdot 10^{-21}`)
  are far below half an ulp; the quadrant is chosen by selects, not branches. Valid for
  :math:`|x| \\le` :data:`ANGLE_MAX`; callers use libm beyond it.
- :func:`rotate` — :math:`\\sin(\\alpha + \\delta)`, :math:`\\cos(\\alpha + \\delta)` from
  those of :math:`\\alpha` by the angle-addition formulas, with Taylor polynomials of the small
  stage increment :math:`\\delta` (:math:`\\sin\\delta` to :math:`\\delta^9`,
  :math:`\\cos\\delta` to :math:`\\delta^8`; truncation :math:`< 3 \\cdot 10^{-19}`
  for :math:`|\\delta| \\le` :data:`DELTA_MAX`). An RK4 stage moves the angle by at most
  :math:`h |\\dot\\alpha|` (0.0625 rad is 62.5 rad/s at 1 ms); callers fall back to
  :func:`sincos` beyond the bound.

:func:`sincos` agrees with libm to 2 ulp (tested against ``math.sin``/``math.cos``), not bit
for bit. :func:`rotate` is accurate in absolute terms (≈ 1e-17, tested to ``2 * eps(1)``), not
in ulp of its result: near a zero of the sine or cosine its relative error is unbounded, which
which does not matter here: the kernels use these values only in products and sums (no division
by a sine or cosine), where the absolute error is what counts.
The polynomials use :func:`fma`: the fused multiply-add instruction where the CPU has one (an
explicit operation, so the scalar and the vectorised kernels round alike, unlike letting
LLVM contract ``a * b + c`` wherever it likes), else ``a * b + c``.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def _host_has_fma() -> bool:
    """True if the CPU numba compiles for has fused multiply-add (x86 FMA3, any AArch64)."""
    config: Any = numba.config  # numba ships no type stubs for its config
    if config.CPU_NAME not in (None, "host"):
        return False  # a generic / cross target: do not assume it
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    return bool(features.get("fma", False) or features.get("neon", False))


#: Whether :func:`fma` is the hardware fused multiply-add (else ``a * b + c``, two roundings).
HAS_FMA = _host_has_fma()


@intrinsic
def _llvm_fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]  # pragma: no cover
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        f64 = ir.DoubleType()
        fnty = ir.FunctionType(f64, [f64, f64, f64])
        fn = builder.module.declare_intrinsic("llvm.fma", [f64], fnty)
        return builder.call(fn, args)

    return sig, codegen


if HAS_FMA:

    @numba.njit(cache=True, error_model="numpy", inline="always")
    def fma(a, b, c):  # pragma: no cover - compiled
        """``a * b + c`` rounded once (the hardware instruction; vectorises)."""
        return _llvm_fma(a, b, c)

else:

    @numba.njit(cache=True, error_model="numpy", inline="always")
    def fma(a, b, c):  # pragma: no cover - compiled
        """``a * b + c`` (this CPU has no fused multiply-add: two roundings)."""
        return a * b + c


#: pi/2 in three parts (the first two with 33 significant bits), computed from 110 digits of
#: pi with exact rational arithmetic; their sum is pi/2 to 1e-37.
PIO2_1 = 1.5707963267341256
PIO2_2 = 6.077100506303966e-11
PIO2_3 = 2.0222662487959506e-21
#: 2/pi rounded to double.
TWO_OVER_PI = 0.6366197723675814
#: Largest |angle| [rad] :func:`sincos` serves (k < 2**20 keeps k * PIO2_1 exact).
ANGLE_MAX = 1.0e5
#: Largest |stage increment| [rad] :func:`rotate` serves.
DELTA_MAX = 0.0625

# Taylor coefficients (-1)^n / (2n+1)! and (-1)^n / (2n)!, as exact quotients rounded once.
_S3, _S5, _S7, _S9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_S11, _S13, _S15, _S17 = (
    -1.0 / 39916800.0,
    1.0 / 6227020800.0,
    -1.0 / 1307674368000.0,
    (1.0 / 355687428096000.0),
)
_C2, _C4, _C6, _C8 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
_C10, _C12, _C14, _C16, _C18 = (
    -1.0 / 3628800.0,
    1.0 / 479001600.0,
    -1.0 / 87178291200.0,
    1.0 / 20922789888000.0,
    -1.0 / 6402373705728000.0,
)


@numba.njit(cache=True, error_model="numpy", inline="always")
def sincos(x):  # pragma: no cover - compiled
    """``(sin x, cos x)`` for ``|x| <= ANGLE_MAX`` [rad], branch-free."""
    k = np.rint(x * TWO_OVER_PI)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    # Estrin's scheme with fused multiply-adds: the same terms in a shallower chain.
    z2 = z * z
    z4 = z2 * z2
    ps = fma(
        fma(fma(_S17, z, _S15), z2, fma(_S13, z, _S11)),
        z4,
        fma(fma(_S9, z, _S7), z2, fma(_S5, z, _S3)),
    )
    s = fma(r * z, ps, r)
    pc = fma(
        fma(_C18, z4, fma(fma(_C16, z, _C14), z2, fma(_C12, z, _C10))),
        z4,
        fma(fma(_C8, z, _C6), z2, fma(_C4, z, _C2)),
    )
    c = fma(z, pc, 1.0)
    q = k - 4.0 * np.floor(k * 0.25)  # the quadrant, 0.0 to 3.0 exactly
    swap = q == 1.0 or q == 3.0
    a = c if swap else s
    b = s if swap else c
    return (-a if q >= 2.0 else a), (-b if (q == 1.0 or q == 2.0) else b)


@numba.njit(cache=True, error_model="numpy", inline="always")
def rotate(s, c, d):  # pragma: no cover - compiled
    """``(sin(a + d), cos(a + d))`` from ``s = sin a``, ``c = cos a``; ``|d| <= DELTA_MAX``."""
    z = d * d
    sd = fma(d * z, fma(fma(fma(_S9, z, _S7), z, _S5), z, _S3), d)
    cd = fma(z, fma(fma(fma(_C8, z, _C6), z, _C4), z, _C2), 1.0)
    return fma(s, cd, c * sd), fma(c, cd, -(s * sd))
