"""The result of a simulation: time series, names, events and metadata, with .npz round trip."""

from __future__ import annotations

import json
import os
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from plants._validation import FloatArray
from plants.events import StickSlipEvent

_ARRAYS = ("t", "x", "u", "u_requested", "y", "d")
_NAMES = ("state_names", "input_names", "output_names", "disturbance_names")
_JSON_LEAVES = (str, bool, int, float, type(None))
_HINTS = {
    "ndarray": "store it as .tolist() (it loads back as a list)",
    "tuple": "store it as a list (JSON has no tuples: it would load back as a list)",
    "Path": "store it as str(...)",
}


def json_ready_meta(meta: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``meta`` that :meth:`Trajectory.save` writes and ``load`` reads back equal.

    ``meta`` may hold ``str``, ``int``, ``float``, ``bool``, ``None``, lists and dicts with
    ``str`` keys, nested. numpy scalars (``np.float32(1.5)``, ``np.int64(3)``, ``np.bool_``)
    are converted to the Python number of the same value (so the loaded meta compares equal).
    Everything else is refused rather than changed silently on the way through JSON: tuples
    (they would load back as lists), non-``str`` dict keys (``1`` would load back as ``"1"``),
    arrays, paths and other objects.

    Parameters
    ----------
    meta : dict of str to object
        The metadata.

    Returns
    -------
    dict
        The converted copy.

    Raises
    ------
    TypeError
        Naming the offending entry (``meta['controller']['K']``), what is allowed and the
        type that came in.
    """
    if not isinstance(meta, dict):
        raise TypeError(f"Trajectory.meta must be a dict; got {type(meta).__name__}")
    return dict(_json_ready(meta, "meta"))


def _json_ready(value: Any, where: str) -> Any:
    if isinstance(value, (np.bool_, np.integer, np.floating)):
        return value.item()
    if isinstance(value, _JSON_LEAVES):
        return value
    if isinstance(value, list):
        return [_json_ready(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(
                    f"Trajectory {where} keys must be str (JSON object keys; {k!r} would load "
                    f"back as {json.dumps(str(k))}); got key {k!r} of type {type(k).__name__}"
                )
            out[k] = _json_ready(v, f"{where}[{k!r}]")
        return out
    kind = type(value).__name__
    hint = next((h for name, h in _HINTS.items() if name in kind), "convert it to one of those")
    raise TypeError(
        f"Trajectory {where} must be JSON-ready (str, int, float, bool, None, numpy scalar, "
        f"list, dict with str keys); got {type(value).__module__}.{kind}: {hint}"
    )


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated run, sampled at the controller's sample instants.

    Row ``k`` holds the state ``x(t_k)``, the measurement ``y_k`` taken then, the command
    ``u_k`` the controller returned (``u_requested``) and the one applied after saturation
    (``u``, held over :math:`[t_k, t_{k+1})`), and the disturbance ``d(t_k)``.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    x : ndarray, shape (N, n_states)
        True states.
    u : ndarray, shape (N, n_inputs)
        Applied (saturated) commands.
    u_requested : ndarray, shape (N, n_inputs)
        Commands as the controller returned them.
    y : ndarray, shape (N, n_outputs)
        Measured outputs (sensor models applied).
    d : ndarray, shape (N, n_disturbances)
        Disturbance inputs.
    events : tuple of StickSlipEvent
        Stick, slip and reversal events, in time order.
    state_names, input_names, output_names, disturbance_names : tuple of str
        Column names.
    meta : dict
        JSON-ready run description (rig, parameters, dt, seed, controller, ...): what it may
        hold is in :func:`json_ready_meta` (checked by :meth:`save`).
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    u_requested: FloatArray
    y: FloatArray
    d: FloatArray
    events: tuple[StickSlipEvent, ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for name, names in (
            ("x", self.state_names),
            ("u", self.input_names),
            ("u_requested", self.input_names),
            ("y", self.output_names),
            ("d", self.disturbance_names),
        ):
            arr = getattr(self, name)
            if arr.shape != (n, len(names)):
                raise ValueError(
                    f"Trajectory.{name} must have shape ({n}, {len(names)}); got {arr.shape}"
                )

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def final_state(self) -> FloatArray:
        """The state at the last sample."""
        return self.x[-1].copy()

    def column(self, name: str, kind: str | None = None) -> FloatArray:
        """One signal by name.

        Parameters
        ----------
        name : str
            A state, input, disturbance or output name.
        kind : {"state", "input", "disturbance", "output"}, optional
            Where to look; by default states, then inputs, disturbances and outputs (a measured
            output that is also a state gives the true state unless ``kind="output"``).

        Raises
        ------
        KeyError
            If no signal has that name; the message lists the names.
        """
        tables = {
            "state": (self.state_names, self.x),
            "input": (self.input_names, self.u),
            "disturbance": (self.disturbance_names, self.d),
            "output": (self.output_names, self.y),
        }
        if kind is not None and kind not in tables:
            raise KeyError(f"kind must be one of {sorted(tables)}; got {kind!r}")
        for k in [kind] if kind else list(tables):
            names, data = tables[k]
            if name in names:
                return data[:, names.index(name)].copy()
        known = {k: list(v[0]) for k, v in tables.items()}
        raise KeyError(f"no signal {name!r}; known: {known}")

    def stick_events(self) -> tuple[StickSlipEvent, ...]:
        """Only the STICK events."""
        return tuple(e for e in self.events if e.kind.value == "stick")

    def save(self, path: str | Path) -> Path:
        """Write the trajectory to a ``.npz`` file (arrays, plus names/events/meta as JSON).

        The header is serialised first and the file written to a temporary file in the same
        directory, then moved over ``path`` (:func:`os.replace`): a failure leaves an existing
        file at ``path`` untouched.

        Parameters
        ----------
        path : str or Path
            Destination (written as given; no ``.npz`` is appended).

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        TypeError
            If :attr:`meta` is not JSON-ready (see :func:`json_ready_meta`); nothing is written.
        """
        path = Path(path)
        header = {
            "format": "frictionlab.trajectory/1",
            **{n: list(getattr(self, n)) for n in _NAMES},
            "events": [e.to_dict() for e in self.events],
            "meta": json_ready_meta(self.meta),
        }
        text = json.dumps(header)
        arrays = {n: getattr(self, n) for n in _ARRAYS}
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
        # os.open with 0o666 so the file gets the usual umask-derived permissions.
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, header=np.array(text), **arrays)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            ``path`` does not exist.
        ValueError
            ``path`` is not an ``.npz`` archive, or not one written by :meth:`save`.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"path: expected a trajectory file (.npz); {str(path)!r} does not exist"
            )
        if not zipfile.is_zipfile(path):
            raise ValueError(
                f"path: expected a trajectory file (.npz, written by Trajectory.save); "
                f"{str(path)!r} is not an .npz archive"
            )
        with np.load(path, allow_pickle=False) as data:
            if "header" not in data.files:
                raise ValueError(
                    f"path: {str(path)!r} is an .npz archive but not a frictionlab trajectory file (no header)"
                )
            header = json.loads(str(data["header"]))
            a = {n: np.array(data[n], dtype=float) for n in _ARRAYS}
        if header.get("format") != "frictionlab.trajectory/1":
            raise ValueError(f"{path} is not a frictionlab trajectory file")
        return cls(
            t=a["t"],
            x=a["x"],
            u=a["u"],
            u_requested=a["u_requested"],
            y=a["y"],
            d=a["d"],
            events=tuple(StickSlipEvent.from_dict(e) for e in header["events"]),
            state_names=tuple(header["state_names"]),
            input_names=tuple(header["input_names"]),
            output_names=tuple(header["output_names"]),
            disturbance_names=tuple(header["disturbance_names"]),
            meta=header["meta"],
        )
