"""Split a generalized plant ``P`` into the nine blocks of the standard H∞/H2 problem.

The partition is python-control's / MATLAB's: the last ``nmeas`` outputs of ``P`` are the
measurements ``y``, the last ``ncon`` inputs are the controls ``u``; the remaining inputs are the
exogenous ``w`` and the remaining outputs the performance ``z``:

.. math::

    \\dot x = A x + B_1 w + B_2 u,\\quad z = C_1 x + D_{11} w + D_{12} u,\\quad
    y = C_2 x + D_{21} w + D_{22} u .
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from lmi_design.errors import NonFiniteData, PartitionError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlantPartition:
    """The blocks of a generalized plant, with its sizes and sample time.

    Attributes
    ----------
    A : ndarray, shape (n, n)
    B1 : ndarray, shape (n, m1)
        Exogenous input ``w`` to state.
    B2 : ndarray, shape (n, m2)
        Control ``u`` to state.
    C1 : ndarray, shape (p1, n)
        State to performance output ``z``.
    C2 : ndarray, shape (p2, n)
        State to measurement ``y``.
    D11, D12, D21, D22 : ndarray
        Feedthroughs, shapes (p1, m1), (p1, m2), (p2, m1), (p2, m2).
    dt : float
        Sample time [s]; 0 for continuous time.
    """

    A: FloatArray
    B1: FloatArray
    B2: FloatArray
    C1: FloatArray
    C2: FloatArray
    D11: FloatArray
    D12: FloatArray
    D21: FloatArray
    D22: FloatArray
    dt: float

    @property
    def n(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def m1(self) -> int:
        """Number of exogenous inputs ``w``."""
        return int(self.B1.shape[1])

    @property
    def m2(self) -> int:
        """Number of controls ``u`` (``ncon``)."""
        return int(self.B2.shape[1])

    @property
    def p1(self) -> int:
        """Number of performance outputs ``z``."""
        return int(self.C1.shape[0])

    @property
    def p2(self) -> int:
        """Number of measurements ``y`` (``nmeas``)."""
        return int(self.C2.shape[0])

    @property
    def is_discrete(self) -> bool:
        """True for a sampled plant (``dt > 0``)."""
        return self.dt > 0

    def to_statespace(self) -> control.StateSpace:
        """Reassemble ``P`` as a :class:`control.StateSpace` (same partition)."""
        B = np.hstack([self.B1, self.B2])
        C = np.vstack([self.C1, self.C2])
        D = np.block([[self.D11, self.D12], [self.D21, self.D22]])
        return control.ss(self.A, B, C, D, self.dt)


def sample_time(sys: control.StateSpace) -> float:
    """Return the sample time of ``sys`` [s] as a float, 0 for continuous time.

    Raises
    ------
    PartitionError
        ``sys.dt`` is ``True`` (discrete with unspecified period): frequencies need a number.
    """
    dt = sys.dt
    if dt is None or dt == 0:
        return 0.0
    if dt is True:
        raise PartitionError("P.dt", "0 (continuous) or a sample time in seconds", dt)
    return float(dt)


def partition(P: control.StateSpace, nmeas: int, ncon: int) -> PlantPartition:
    """Split ``P`` into its nine blocks, checking sizes and finiteness.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant with ``m1 + ncon`` inputs and ``p1 + nmeas`` outputs.
    nmeas : int
        Number of measurements (the last outputs), ``1 ≤ nmeas < P.noutputs``.
    ncon : int
        Number of controls (the last inputs), ``1 ≤ ncon < P.ninputs``.

    Returns
    -------
    PlantPartition

    Raises
    ------
    PartitionError
        ``P`` is not a state space, or ``nmeas`` / ``ncon`` do not fit its size.
    NonFiniteData
        A block has NaN or infinite entries.

    Examples
    --------
    >>> import control
    >>> P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
    >>> blocks = partition(P, nmeas=1, ncon=1)
    >>> blocks.D12.tolist(), blocks.D21.tolist()
    ([[1.0]], [[1.0]])
    """
    if not isinstance(P, control.StateSpace):
        raise PartitionError("P", "a control.StateSpace generalized plant", type(P).__name__)
    n_out, n_in = int(P.noutputs), int(P.ninputs)
    for name, value, total in (("nmeas", nmeas, n_out), ("ncon", ncon, n_in)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise PartitionError(name, "an int", value)
        if not 1 <= value < total:
            side = "outputs" if name == "nmeas" else "inputs"
            raise PartitionError(
                name, f"1 ≤ {name} < {total} (P has {total} {side}; z/w must be non-empty)", value
            )
    if P.nstates == 0:
        raise PartitionError("P", "a plant with at least one state", "0 states")
    A = np.asarray(P.A, dtype=float)
    B = np.asarray(P.B, dtype=float)
    C = np.asarray(P.C, dtype=float)
    D = np.asarray(P.D, dtype=float)
    m1, p1 = n_in - ncon, n_out - nmeas
    blocks = PlantPartition(
        A=A,
        B1=B[:, :m1],
        B2=B[:, m1:],
        C1=C[:p1, :],
        C2=C[p1:, :],
        D11=D[:p1, :m1],
        D12=D[:p1, m1:],
        D21=D[p1:, :m1],
        D22=D[p1:, m1:],
        dt=sample_time(P),
    )
    for name in ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22"):
        if not np.all(np.isfinite(getattr(blocks, name))):
            raise NonFiniteData(name)
    return blocks
