"""Saved controller designs (``.npz``): what ``frictionlab design --save`` writes and ``lti`` reads.

A design file records what it holds, so the controller that runs is the one designed:

=================  ==========================================================================
key                value
=================  ==========================================================================
``format``         ``"frictionlab-design/1"``
``A, B, C, D``     the controller ``u = K y`` (shapes (n, n), (n, n_y), (n_u, n), (n_u, n_y))
``time_domain``    ``"continuous"`` (``dt = 0``) or ``"discrete"`` (``dt > 0``)
``dt``             sample time [s]; 0 for a continuous design
``inputs``         names of K's inputs: the rig's measured outputs, in order (``alpha, x, x_dot``)
``outputs``        names of K's outputs: the rig's inputs, in order (``u``)
``rig``            the rig it was designed for (``"pendulum"``), or ``""``
``convention``     ``"u = K y"`` (positive feedback, as :func:`lmi_design.hinfsyn` returns it)
=================  ==========================================================================

plus free-form scalar metadata (``theta``, ``closed_loop_norm``, ``design``, ``method``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

__all__ = ["DESIGN_FORMAT", "DesignFile", "DesignFileError", "load_design", "save_design"]

DESIGN_FORMAT = "frictionlab-design/1"
_CONVENTION = "u = K y"
_RESERVED = ("format", "A", "B", "C", "D", "time_domain", "dt", "inputs", "outputs", "rig")


class DesignFileError(ValueError):
    """A design file cannot be read, or does not say what it holds.

    Attributes
    ----------
    path : str
        The file.
    key : str
        The offending key (``"<file>"`` if the file itself is unreadable).
    """

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path = path
        self.key = key
        super().__init__(f"{path}: {key}: {message}")


@dataclass(frozen=True)
class DesignFile:
    """A controller design read from a file.

    Attributes
    ----------
    K : control.StateSpace
        The controller, ``u = K y``; ``K.dt`` is 0 (continuous) or the sample time [s].
    inputs : tuple of str
        Names of K's inputs (the rig's measured outputs), length ``K.ninputs``.
    outputs : tuple of str
        Names of K's outputs (the rig's inputs), length ``K.noutputs``.
    rig : str or None
        The rig it was designed for.
    meta : mapping
        The other scalars of the file (``theta``, ``design``, ...).
    path : str
        Where it was read from.
    """

    K: control.StateSpace
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    rig: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    path: str = ""

    @property
    def is_continuous(self) -> bool:
        """True for a continuous-time design (``dt = 0``)."""
        return not self.K.dt


def save_design(
    path: str | Path,
    K: control.StateSpace,
    *,
    inputs: Sequence[str],
    outputs: Sequence[str],
    rig: str | None = None,
    meta: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``K`` and what it is to ``path`` (``.npz`` appended if missing).

    Parameters
    ----------
    path : str or Path
        Target file.
    K : control.StateSpace
        Controller ``u = K y``, continuous (``dt = 0``) or discrete (``dt > 0`` [s]).
    inputs, outputs : sequence of str
        Names of K's inputs (measurements) and outputs (commands), ``K.ninputs`` and
        ``K.noutputs`` of them.
    rig : str, optional
        The rig it was designed for.
    meta : mapping, optional
        Extra scalars (numbers or strings) stored beside it.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        If the names do not match K's sizes, ``K.dt`` is not 0 or a positive number, or a
        ``meta`` key is reserved.
    """
    dt = _sample_time(K.dt)
    if len(inputs) != K.ninputs or len(outputs) != K.noutputs:
        raise ValueError(
            f"inputs/outputs: expected {K.ninputs} input and {K.noutputs} output names for K; "
            f"got {list(inputs)} and {list(outputs)}"
        )
    extra = dict(meta or {})
    clash = sorted(set(extra) & set((*_RESERVED, "convention")))
    if clash:
        raise ValueError(f"meta: keys {clash} are reserved by the design file format")
    target = Path(path)
    if target.suffix != ".npz":
        target = target.with_suffix(".npz")
    np.savez(
        target,
        format=DESIGN_FORMAT,
        A=np.asarray(K.A, dtype=float),
        B=np.asarray(K.B, dtype=float),
        C=np.asarray(K.C, dtype=float),
        D=np.asarray(K.D, dtype=float),
        time_domain="continuous" if dt == 0 else "discrete",
        dt=dt,
        inputs=np.array(list(inputs), dtype=str),
        outputs=np.array(list(outputs), dtype=str),
        rig=rig or "",
        convention=_CONVENTION,
        **extra,
    )
    return target


def _sample_time(dt: object) -> float:
    if dt is None or dt is False or dt == 0:
        return 0.0
    if dt is True or not isinstance(dt, int | float) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"K.dt: expected 0 (continuous) or a sample time > 0 [s]; got {dt!r}")
    return float(dt)


def load_design(path: str | Path) -> DesignFile:
    """Read a design file written by :func:`save_design`.

    Raises
    ------
    DesignFileError
        If the file is missing or unreadable, lacks a key of the format (a file from before
        the format recorded ``time_domain``, ``dt`` and signal names is refused: re-save it),
        or its matrices, time domain or names are inconsistent.
    """
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            content = {k: data[k] for k in data.files}
    except (OSError, ValueError) as exc:
        raise DesignFileError(str(p), "<file>", f"cannot read a design (.npz): {exc}") from exc
    missing = [k for k in _RESERVED if k not in content]
    if missing:
        raise DesignFileError(
            str(p),
            missing[0],
            f"missing (keys {missing} absent; the file has {sorted(content)}); a design file "
            "records what it holds — re-save it with `frictionlab design --save`",
        )
    if str(content["format"]) != DESIGN_FORMAT:
        raise DesignFileError(
            str(p), "format", f"expected {DESIGN_FORMAT!r}; got {str(content['format'])!r}"
        )
    try:
        A, B, C, D = (np.atleast_2d(np.asarray(content[k], dtype=float)) for k in "ABCD")
        dt = float(content["dt"])
    except (TypeError, ValueError) as exc:
        raise DesignFileError(str(p), "A/B/C/D/dt", f"not numeric: {exc}") from exc
    domain = str(content["time_domain"])
    if domain not in ("continuous", "discrete") or (domain == "continuous") != (dt == 0):
        raise DesignFileError(
            str(p),
            "time_domain",
            f"expected 'continuous' with dt = 0 or 'discrete' with dt > 0; got {domain!r} "
            f"with dt = {dt!r}",
        )
    if not math.isfinite(dt) or dt < 0:
        raise DesignFileError(str(p), "dt", f"expected 0 or a sample time > 0 [s]; got {dt!r}")
    try:
        K = control.ss(A, B, C, D, dt)
    except ValueError as exc:
        raise DesignFileError(str(p), "A/B/C/D", f"inconsistent shapes: {exc}") from exc
    inputs = tuple(str(v) for v in np.atleast_1d(content["inputs"]))
    outputs = tuple(str(v) for v in np.atleast_1d(content["outputs"]))
    if len(inputs) != K.ninputs or len(outputs) != K.noutputs:
        raise DesignFileError(
            str(p),
            "inputs/outputs",
            f"expected {K.ninputs} input and {K.noutputs} output names for the matrices; "
            f"got {list(inputs)} and {list(outputs)}",
        )
    meta = {
        k: v.item() if v.ndim == 0 else v.tolist() for k, v in content.items() if k not in _RESERVED
    }
    rig = str(content["rig"]) or None
    return DesignFile(K=K, inputs=inputs, outputs=outputs, rig=rig, meta=meta, path=str(p))
