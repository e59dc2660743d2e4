"""Discretisation of continuous-time controllers for sampled implementation.

A design from :func:`lmi_design.hinfsyn` is continuous; :class:`controllers.LTIController` runs a
discrete one. :func:`discretize_controller` maps one to the other and checks what can go wrong on
the way: a non-positive or non-finite sample time, a pre-warp frequency at or above Nyquist, and a
change in the number of unstable controller poles (H∞ controllers may be open-loop unstable; the
count must be preserved, or the sampled loop is not the designed one).

Tustin (bilinear) with pre-warp ω_p maps ``s ↦ (ω_p/tan(ω_p·T/2))·(z − 1)/(z + 1)``, which is
exact at ω_p; without pre-warp the factor is ``2/T``. It maps the open left half-plane onto the
open unit disc, so stability is preserved in exact arithmetic; ZOH maps a pole ``p`` to
``e^{pT}``.
"""

from __future__ import annotations

import logging
import math
from typing import Literal

import control
import numpy as np

from lmi_design.errors import LmiDesignError

__all__ = ["DiscretizationError", "discretize_controller"]

_log = logging.getLogger(__name__)

Method = Literal["tustin", "zoh", "foh", "matched"]
_METHODS: tuple[str, ...] = ("tustin", "zoh", "foh", "matched")

#: Poles within this distance of the stability boundary (|Re s|·T, or ||z| − 1|) count as
#: marginal (integrators) and are not compared.
_MARGINAL_TOL = 1e-9


class DiscretizationError(LmiDesignError):
    """The discretised controller does not keep the continuous controller's unstable poles.

    Attributes
    ----------
    n_unstable_continuous : int
        Poles with Re s > 0 of the continuous controller.
    n_unstable_discrete : int
        Poles with |z| > 1 of the discrete controller.
    sample_time_s : float
        The sample time tried [s].
    """

    def __init__(
        self, n_unstable_continuous: int, n_unstable_discrete: int, sample_time_s: float
    ) -> None:
        self.n_unstable_continuous = n_unstable_continuous
        self.n_unstable_discrete = n_unstable_discrete
        self.sample_time_s = sample_time_s
        super().__init__(
            f"discretisation at dt={sample_time_s} s changed the number of unstable controller "
            f"poles from {n_unstable_continuous} to {n_unstable_discrete}"
        )


def _count_unstable(poles: np.ndarray, *, discrete: bool, scale: float) -> int:
    if discrete:
        return int(np.sum(np.abs(poles) > 1.0 + _MARGINAL_TOL))
    return int(np.sum(poles.real * scale > _MARGINAL_TOL))


def discretize_controller(
    K: control.StateSpace,
    dt: float,
    *,
    method: Method = "tustin",
    prewarp_rad_s: float | None = None,
) -> control.StateSpace:
    """Discretise a continuous controller ``K(s)`` with sample time ``dt``.

    Parameters
    ----------
    K : control.StateSpace
        Continuous-time controller (``K.dt == 0``), ``n_u × n_y``, convention ``u = K y``.
    dt : float
        Sample time T > 0 [s].
    method : {"tustin", "zoh", "foh", "matched"}
        Discretisation rule (see :func:`control.sample_system`).
    prewarp_rad_s : float, optional
        Tustin pre-warp frequency ω_p [rad/s], ``0 < ω_p < π/T``; the discrete frequency
        response equals the continuous one at ω_p. Only with ``method="tustin"``.

    Returns
    -------
    control.StateSpace
        The discrete controller with ``dt = T``, same order and signal names, ready for
        :class:`controllers.LTIController`.

    Raises
    ------
    TypeError
        If ``K`` is not a :class:`control.StateSpace`.
    ValueError
        If ``K`` is discrete already, ``dt`` is not positive and finite, ``method`` is unknown,
        or ``prewarp_rad_s`` is not in ``(0, π/dt)`` or given without Tustin.
    DiscretizationError
        If the number of unstable poles changed.

    Examples
    --------
    >>> import control
    >>> Kd = discretize_controller(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), 0.01)
    >>> Kd.dt, round(float(Kd.A[0, 0]), 6)
    (0.01, 0.99005)
    """
    if not isinstance(K, control.StateSpace):
        raise TypeError(f"K must be a control.StateSpace; got {type(K).__name__}")
    if K.dt not in (0, None):
        raise ValueError(f"K must be continuous-time (dt=0); got dt={K.dt!r}")
    try:
        T = float(dt)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"dt must be a positive number of seconds; got {dt!r}") from exc
    if not math.isfinite(T) or T <= 0:
        raise ValueError(f"dt must be a positive finite sample time in seconds; got {dt!r}")
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}; got {method!r}")
    nyquist = math.pi / T
    if prewarp_rad_s is not None:
        if method != "tustin":
            raise ValueError(f"prewarp_rad_s is only used with method='tustin'; got {method!r}")
        wp = float(prewarp_rad_s)
        if not math.isfinite(wp) or not 0 < wp < nyquist:
            raise ValueError(
                f"prewarp_rad_s must be in (0, π/dt) = (0, {nyquist:.6g}) rad/s; "
                f"got {prewarp_rad_s!r}"
            )
    poles_c = np.linalg.eigvals(np.asarray(K.A, dtype=float)) if K.nstates else np.zeros(0)
    fastest = float(np.max(np.abs(poles_c))) if poles_c.size else 0.0
    if fastest > nyquist:
        _log.warning(
            "controller pole at %.3g rad/s is above the Nyquist frequency %.3g rad/s of "
            "dt=%g s; the sampled controller will differ from the design",
            fastest,
            nyquist,
            T,
        )
    Kd = control.sample_system(K, T, method=method, prewarp_frequency=prewarp_rad_s)
    poles_d = np.linalg.eigvals(np.asarray(Kd.A, dtype=float)) if Kd.nstates else np.zeros(0)
    n_c = _count_unstable(poles_c, discrete=False, scale=T)
    n_d = _count_unstable(poles_d, discrete=True, scale=T)
    if n_c != n_d:
        raise DiscretizationError(n_c, n_d, T)
    return Kd
