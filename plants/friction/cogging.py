"""Position-periodic cogging force of a permanent-magnet linear motor (TORA's H-bridge axis).

.. math::

    F_{cog}(e) = \\sum_k A_k \\sin\\big(2\\pi k\\, e / p + \\varphi_k\\big),

with magnet pitch :math:`p` [m], harmonic amplitudes :math:`A_k` [N] and phases
:math:`\\varphi_k` [rad]. It is conservative (a potential force), so it does not dissipate
energy, but it creates equilibria where a cart with friction stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants._validation import check_positive
from plants.errors import InvalidParameter

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CoggingForce:
    """Cogging force with harmonics ``amplitudes_n[k-1]`` at ``k`` times the pitch frequency.

    Examples
    --------
    >>> c = CoggingForce(amplitudes_n=(3.0,), period_m=0.05)
    >>> round(float(c.force(0.0125)), 12)   # a quarter pitch: the peak
    3.0
    """

    amplitudes_n: tuple[float, ...]
    period_m: float
    phases_rad: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check_positive(type(self).__name__, "period_m", self.period_m)
        if self.phases_rad and len(self.phases_rad) != len(self.amplitudes_n):
            raise InvalidParameter(
                type(self).__name__,
                "phases_rad",
                self.phases_rad,
                f"empty or of length len(amplitudes_n) = {len(self.amplitudes_n)}",
            )

    def force(self, position_m: ArrayLike) -> FloatArray:
        """Cogging force [N] at cart position ``position_m`` [m] (vectorised)."""
        e = np.asarray(position_m, dtype=float)
        phases = self.phases_rad or (0.0,) * len(self.amplitudes_n)
        out = np.zeros_like(e)
        for k, (a, ph) in enumerate(zip(self.amplitudes_n, phases, strict=True), start=1):
            out = out + a * np.sin(2.0 * np.pi * k * e / self.period_m + ph)
        return out

    def stiffness(self, position_m: ArrayLike) -> FloatArray:
        """:math:`dF_{cog}/de` [N/m]; negative values act as a negative spring."""
        e = np.asarray(position_m, dtype=float)
        phases = self.phases_rad or (0.0,) * len(self.amplitudes_n)
        out = np.zeros_like(e)
        for k, (a, ph) in enumerate(zip(self.amplitudes_n, phases, strict=True), start=1):
            w = 2.0 * np.pi * k / self.period_m
            out = out + a * w * np.cos(w * e + ph)
        return out
