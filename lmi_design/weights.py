"""Weighting functions for H∞/H2 standard plants.

Every builder returns a continuous-time :class:`control.StateSpace` with one input and one output
and a minimal, real realisation. Frequencies are in rad/s, gains are absolute (not dB).

The builders:

- :func:`constant_weight` — a static gain ``W(s) = k``.
- :func:`first_order_weight` — ``W(s) = (k_hf·s + k_dc·ω₀)/(s + ω₀)`` from its DC gain, its
  high-frequency gain and its corner ω₀.
- :func:`makeweight` — MATLAB's ``makeweight(dcgain, [freq, mag], hfgain, 0, N)``: the gain goes
  monotonically from ``dcgain`` to ``hfgain`` and passes through ``mag`` at ``freq``; order ``N``
  puts poles and zeros in Butterworth patterns.
- :func:`reference_weight` — the pendulum paper's ``W_r(s, θ) = 50/(s/θ + 1) = 50θ/(s + θ)``,
  realised as ``A = −θ, B = 50θ, C = 1, D = 0`` so that θ enters only ``A`` and ``B`` (affinely),
  which is what :func:`lmi_design.search.largest_weight_parameter` exploits.
"""

from __future__ import annotations

import math

import control
import numpy as np

__all__ = [
    "constant_weight",
    "first_order_weight",
    "makeweight",
    "reference_weight",
]


def _positive(value: object, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or ≥ 0), else raise a ValueError naming it."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number; got {value!r}") from exc
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}; got {value!r}")
    return x


def constant_weight(gain: float, *, name: str | None = None) -> control.StateSpace:
    """Static weight ``W(s) = gain``.

    Parameters
    ----------
    gain : float
        The gain (≥ 0, dimensionless or in the units that make the weighted signal
        dimensionless).
    name : str, optional
        System name.

    Returns
    -------
    control.StateSpace
        A zero-state 1×1 system with ``D = [[gain]]``.

    Examples
    --------
    >>> float(constant_weight(0.2).D[0, 0])
    0.2
    """
    k = _positive(gain, "gain", allow_zero=True)
    return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], dt=0, name=name)


def first_order_weight(
    dc_gain: float, hf_gain: float, corner_rad_s: float, *, name: str | None = None
) -> control.StateSpace:
    """First-order weight ``W(s) = (k_hf·s + k_dc·ω₀)/(s + ω₀)``.

    ``W(0) = k_dc``, ``W(∞) = k_hf`` and the pole is at ``s = −ω₀``. With ``k_hf = 0`` this is
    the low-pass ``k_dc·ω₀/(s + ω₀)``.

    Parameters
    ----------
    dc_gain : float
        ``k_dc ≥ 0``, the gain at ω = 0.
    hf_gain : float
        ``k_hf ≥ 0``, the gain as ω → ∞.
    corner_rad_s : float
        ``ω₀ > 0`` [rad/s], the pole.
    name : str, optional
        System name.

    Returns
    -------
    control.StateSpace
        Realisation ``A = −ω₀, B = ω₀, C = k_dc − k_hf, D = k_hf`` (one state).

    Examples
    --------
    >>> W = first_order_weight(10.0, 0.1, 2.0)
    >>> round(abs(complex(W(0j))), 6), round(float(W.D[0, 0]), 6)
    (10.0, 0.1)
    """
    k_dc = _positive(dc_gain, "dc_gain", allow_zero=True)
    k_hf = _positive(hf_gain, "hf_gain", allow_zero=True)
    w0 = _positive(corner_rad_s, "corner_rad_s")
    return control.ss([[-w0]], [[w0]], [[k_dc - k_hf]], [[k_hf]], name=name)


def _butterworth_polynomial(order: int, radius_rad_s: float) -> np.ndarray:
    """Coefficients (highest power first) of ``B(s/ρ)`` with ``|B(jω)|² = 1 + (ω/ρ)^{2N}``.

    The roots are the left-half-plane Butterworth roots on the circle of radius ρ, scaled so that
    ``B(0) = 1``.
    """
    k = np.arange(1, order + 1)
    roots = radius_rad_s * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    poly = np.real(np.poly(roots))
    return poly / poly[-1]


def makeweight(
    dc_gain: float,
    crossover: float | tuple[float, float],
    hf_gain: float,
    *,
    order: int = 1,
    name: str | None = None,
) -> control.StateSpace:
    """MATLAB-style ``makeweight``: a monotonic weight through a prescribed gain.

    Builds the continuous-time weight of MATLAB's ``makeweight(dcgain, [freq, mag], hfgain, 0,
    N)`` (Robust Control Toolbox): ``W(0) = dcgain``, ``W(∞) = hfgain`` and
    ``|W(j·freq)| = mag``. ``crossover`` may be a bare frequency ``wc``, meaning ``[wc, 1]``.
    The gain ``mag`` must lie strictly between ``dcgain`` and ``hfgain``.

    For order ``N`` the squared gain is

    .. math:: |W(jω)|² = \\frac{k_{dc}^2 + k_{hf}^2 (ω/ω_0)^{2N}}{1 + (ω/ω_0)^{2N}},
              \\qquad ω_0 = f · \\Big(\\frac{k_{dc}^2 − m^2}{m^2 − k_{hf}^2}\\Big)^{−1/(2N)},

    i.e. ``W(s) = k_dc · B_N(s/ω₁)/B_N(s/ω₀)`` with Butterworth polynomials ``B_N`` and
    ``ω₁ = ω₀ (k_dc/k_hf)^{1/N}``. For ``N = 1``: ``W(s) = (k_hf s + k_dc ω₀)/(s + ω₀)``.

    Parameters
    ----------
    dc_gain : float
        Gain at ω = 0 (> 0).
    crossover : float or (float, float)
        ``wc`` [rad/s] (gain 1 there) or ``(freq [rad/s], mag)``.
    hf_gain : float
        Gain as ω → ∞ (> 0).
    order : int
        ``N ≥ 1``, the number of poles (and zeros).
    name : str, optional
        System name.

    Returns
    -------
    control.StateSpace
        A stable, minimum-phase 1×1 weight of order ``N``.

    Raises
    ------
    ValueError
        If a gain or frequency is not positive and finite, ``order < 1``, or ``mag`` is not
        strictly between ``dc_gain`` and ``hf_gain``.

    Examples
    --------
    MATLAB's documented ``makeweight(100, 10, 0.1)`` is ``(0.1 s + 9.95)/(s + 0.0995)``:

    >>> W = makeweight(100.0, 10.0, 0.1)
    >>> round(float(-W.A[0, 0]), 4)
    0.0995
    """
    k_dc = _positive(dc_gain, "dc_gain")
    k_hf = _positive(hf_gain, "hf_gain")
    if isinstance(crossover, tuple | list):
        if len(crossover) != 2:
            raise ValueError(f"crossover must be wc or (freq, mag); got {crossover!r}")
        freq = _positive(crossover[0], "crossover frequency")
        mag = _positive(crossover[1], "crossover magnitude")
    else:
        freq, mag = _positive(crossover, "crossover"), 1.0
    if not isinstance(order, int | np.integer) or isinstance(order, bool) or order < 1:
        raise ValueError(f"order must be an integer ≥ 1; got {order!r}")
    if not (min(k_dc, k_hf) < mag < max(k_dc, k_hf)):
        raise ValueError(
            f"the crossover magnitude must lie strictly between dc_gain={k_dc} and "
            f"hf_gain={k_hf}; got mag={mag}"
        )
    ratio = (k_dc**2 - mag**2) / (mag**2 - k_hf**2)
    w0 = freq * ratio ** (-1.0 / (2 * order))
    w1 = w0 * (k_dc / k_hf) ** (1.0 / order)
    num = k_dc * _butterworth_polynomial(int(order), w1)
    den = _butterworth_polynomial(int(order), w0)
    # Normalise to a monic denominator for a well-scaled realisation.
    tf = control.tf(num / den[0], den / den[0])
    return control.ss(tf, name=name)


def reference_weight(
    theta: float, *, dc_gain: float = 50.0, name: str | None = None
) -> control.StateSpace:
    """The pendulum paper's reference weight ``W_r(s, θ) = k/(s/θ + 1) = kθ/(s + θ)``.

    van der Linden & Lambrechts (1993), Table I, with ``k = 50``: the weighted closed loop has
    ``‖T‖∞ ≤ 1`` only if the position-error sensitivity stays below ``1/|W_r|``, i.e. a bandwidth
    of at least ≈ ``kθ`` rad/s and a static error below ``1/k``.

    Parameters
    ----------
    theta : float
        θ > 0 [rad/s], the corner of the weight (the paper's γ).
    dc_gain : float
        ``k > 0``, the gain at ω = 0 (paper: 50).
    name : str, optional
        System name.

    Returns
    -------
    control.StateSpace
        ``A = [[−θ]], B = [[kθ]], C = [[1]], D = [[0]]``: affine in θ, with θ only in ``A, B``.

    Examples
    --------
    >>> W = reference_weight(0.0334)
    >>> round(abs(complex(W(0j))), 6)
    50.0
    """
    th = _positive(theta, "theta")
    k = _positive(dc_gain, "dc_gain")
    return control.ss([[-th]], [[k * th]], [[1.0]], [[0.0]], name=name)
