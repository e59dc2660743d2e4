"""Entry points: :func:`hinfsyn` dispatches to the LMI or the Riccati method."""

from __future__ import annotations

from typing import Literal

import control
import numpy as np

from lmi_design.lmi_synthesis import check_backoff, hinfsyn_lmi
from lmi_design.regions import LMIRegion
from lmi_design.result import HinfResult
from lmi_design.riccati import hinfsyn_riccati

Method = Literal["lmi", "riccati"]


def hinfsyn(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    method: Method = "lmi",
    gamma: float | None = None,
    solver: str = "CLARABEL",
    backoff: float | None = None,
    max_retries: int | None = None,
    pole_region: LMIRegion | None = None,
) -> HinfResult:
    """H∞ output-feedback synthesis ``min_K ‖lft(P, K)‖∞``, certified.

    The partition and sign convention are python-control's / MATLAB's: the last ``nmeas``
    outputs of ``P`` are measured, the last ``ncon`` inputs are controls, ``u = K y`` and the
    closed loop is ``P.lft(K)`` (``control.hinfsyn`` returns the same closed loop).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, continuous or discrete (both methods).
    nmeas, ncon : int
        Numbers of measurements and controls.
    method : {"lmi", "riccati"}
        Gahinet–Apkarian LMIs with a conditioning-aware rebuild (handles singular problems,
        ``D11 ≠ 0``, ``D22 ≠ 0``, discrete plants), or the Glover–Doyle γ-iteration (regular
        problems: D12 full column rank, D21 full row rank, no imaginary-axis zeros; ``D11 ≠ 0``
        and ``D22 ≠ 0`` (loop shift) allowed; discrete plants through the bilinear map).
    gamma : float, optional
        ``None``: optimal level; a float: suboptimal design at that level.
    solver : str
        Conic backend for ``method="lmi"`` (``"CLARABEL"``, ``"SCS"``, ``"MOSEK"``).
    backoff : float, optional
        First relative back-off from the optimum, in ``(0, MAX_BACKOFF]``
        (:data:`lmi_design.lmi_synthesis.MAX_BACKOFF` = 0.1; defaults: 3e-4 LMI, 1e-6 Riccati):
        an "optimal" design is one near the optimum, so a larger one is refused (ask for a
        level with ``gamma=`` instead).
    max_retries : int, optional
        Number of back-off widenings before :class:`CertificateFailed`.
    pole_region : LMIRegion, optional
        ``method="lmi"`` only: closed-loop pole region imposed on the rebuilt controller
        (e.g. ``lmi_design.disk(0, r)``; see :func:`lmi_design.lmi_synthesis.hinfsyn_lmi`).

    Returns
    -------
    HinfResult
        ``gamma`` is the recomputed closed-loop norm of the returned controller.

    Raises
    ------
    PartitionError, NonFiniteData, NotStabilizable, AssumptionViolation, InfeasibleLMI,
    CertificateFailed, SolverUnavailable
        ``method="riccati"`` with a ``gamma`` at or below the optimum raises
        :class:`~lmi_design.errors.RiccatiInfeasible` (an ``InfeasibleLMI``) naming the failed
        γ-test condition and the optimal level.

    Examples
    --------
    >>> import control
    >>> P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [0.0], [1.0]],
    ...                [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    >>> result = hinfsyn(P, nmeas=1, ncon=1, method="riccati")
    >>> result.gamma <= result.gamma_lmi * (1 + 1e-3)
    True
    """
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: expected a finite level > 0 or None; got {gamma!r}")
    check_backoff(backoff)
    if max_retries is not None and not (isinstance(max_retries, int) and max_retries >= 0):
        raise ValueError(f"max_retries: expected an integer >= 0; got {max_retries!r}")
    if method == "lmi":
        return hinfsyn_lmi(
            P, nmeas, ncon, gamma=gamma, solver=solver,
            backoff=3e-4 if backoff is None else backoff,
            max_retries=6 if max_retries is None else max_retries,
            pole_region=pole_region,
        )  # fmt: skip
    if pole_region is not None:
        raise ValueError(f"pole_region: applies to method='lmi' only; got method={method!r}")
    if method == "riccati":
        return hinfsyn_riccati(
            P, nmeas, ncon, gamma=gamma,
            backoff=1e-6 if backoff is None else backoff,
            max_retries=8 if max_retries is None else max_retries,
        )  # fmt: skip
    raise ValueError(f"method: expected 'lmi' or 'riccati'; got {method!r}")
