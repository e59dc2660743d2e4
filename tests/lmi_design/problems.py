"""Reference plants used by the lmi_design tests (sources in :mod:`lmi_design.reference_plants`)."""

from __future__ import annotations

import control
import numpy as np

from lmi_design.reference_plants import random_plant, sgc_example7, sp_example_2_11

__all__ = ["compleib_plant", "random_plant", "sgc_example7", "sp_example_2_11"]


def compleib_plant(data: dict) -> tuple[control.StateSpace, int, int]:
    """``(P, nmeas, ncon)`` of a COMPleib problem (``A, B1, B, C1, C, D11, D12, D21``, D22 = 0)."""
    A = np.array(data["A"], dtype=float)
    B1 = np.array(data["B1"], dtype=float)
    B2 = np.array(data["B"], dtype=float)
    C1 = np.array(data["C1"], dtype=float)
    C2 = np.array(data["C"], dtype=float)
    D11 = np.array(data["D11"], dtype=float)
    D12 = np.array(data["D12"], dtype=float)
    D21 = np.array(data["D21"], dtype=float)
    D22 = np.zeros((C2.shape[0], B2.shape[1]))
    P = control.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, D22]]))
    return P, C2.shape[0], B2.shape[1]
