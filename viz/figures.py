"""matplotlib figures: time responses, limit cycles, singular values, solve times, comparisons.

Every function builds a ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, no global
backend switch, safe in threads and on machines without a display), labels its axes in SI
units, returns the figure, and writes a PNG when ``path`` is given.

Inputs are the objects the rest of frictionlab produces: anything with ``t`` and ``x`` (and
``u``, ``d``, ``state_names``) such as :class:`plants.Trajectory` or a loaded run log, a
``control.StateSpace``, an array of solve times in µs, or a reproduction's ``comparison`` rows.

Examples
--------
>>> import numpy as np
>>> fig = solve_time_histogram(np.array([40.0, 42.0, 45.0, 60.0]), label="OSQP")
>>> fig.axes[0].get_xlabel()
'solve time [µs]'
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from viz.errors import BadArgument, StateShapeError
from viz.replay import STATE_NAMES, infer_rig

logger = logging.getLogger(__name__)

#: SI unit of each state name used by the rigs.
STATE_UNITS: dict[str, str] = {
    "alpha": "rad",
    "alpha_dot": "rad/s",
    "x": "m",
    "x_dot": "m/s",
    "theta": "rad",
    "theta_dot": "rad/s",
    "e": "m",
    "e_dot": "m/s",
    "phi": "rad",
    "phi_dot": "rad/s",
}

#: Default unit of each rig's input and disturbance (``docs/architecture.md``).
INPUT_UNITS: dict[str, str] = {"pendulum": "V", "macha": "N", "tora": "N·m"}
DISTURBANCE_UNIT = "N"

#: The position and velocity coordinates of the cart on each rig (limit cycles, steps).
CART_COORDINATES: dict[str, tuple[str, str]] = {
    "macha": ("x", "x_dot"),
    "pendulum": ("x", "x_dot"),
    "tora": ("e", "e_dot"),
}


@dataclass(frozen=True)
class _Signals:
    rig: str | None
    t: np.ndarray
    x: np.ndarray
    state_names: tuple[str, ...]
    u: np.ndarray | None
    d: np.ndarray | None


def _figure(n_rows: int = 1, n_cols: int = 1, *, size: tuple[float, float] = (7.0, 4.5)) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    fig.subplots(n_rows, n_cols, squeeze=False)
    return fig


def _save(fig: Any, path: str | Path | None, dpi: int = 110) -> Any:
    if path is not None:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi)
        logger.debug("figure written to %s", out)
    return fig


def _signals(run: Any) -> _Signals:
    def get(name: str) -> Any:
        return run.get(name) if isinstance(run, Mapping) else getattr(run, name, None)

    t, x = get("t"), get("x")
    if t is None or x is None:
        raise StateShapeError("run", "an object with t and x", type(run).__name__)
    T = np.asarray(t, dtype=float).reshape(-1)
    X = np.asarray(x, dtype=float)
    if X.ndim != 2 or X.shape[0] != T.shape[0]:
        raise StateShapeError("run.x", f"shape ({T.shape[0]}, n) to match t", str(X.shape))
    names = tuple(get("state_names") or ())
    rig = get("rig") or (get("meta") or {}).get("rig") or infer_rig(names)
    if not names and rig in STATE_NAMES and X.shape[1] >= 4:
        names = STATE_NAMES[rig] + tuple(f"x{i}" for i in range(4, X.shape[1]))
    if not names:
        names = tuple(f"x{i}" for i in range(X.shape[1]))

    def block(name: str) -> np.ndarray | None:
        value = get(name)
        if value is None:
            return None
        arr = np.asarray(value, dtype=float)
        arr = arr.reshape(T.shape[0], -1) if arr.size else np.empty((T.shape[0], 0))
        return arr if arr.shape[1] else None

    return _Signals(rig if isinstance(rig, str) else None, T, X, names, block("u"), block("d"))


def _column(s: _Signals, name: str) -> np.ndarray:
    if name not in s.state_names:
        raise BadArgument("state", f"one of {s.state_names}", name)
    return s.x[:, s.state_names.index(name)]


def _label(name: str) -> str:
    return f"{name} [{STATE_UNITS.get(name, '-')}]"


def time_response_figure(
    run: Any,
    *,
    states: Sequence[str] | None = None,
    reference: ArrayLike | None = None,
    reference_state: str | None = None,
    title: str = "",
    path: str | Path | None = None,
) -> Any:
    """Plot chosen states, the input and (if logged) the disturbance against time.

    Parameters
    ----------
    run : trajectory-like
        ``t`` (N,) [s], ``x`` (N, n), optional ``u``, ``d``, ``state_names``, ``rig``/``meta``.
    states : sequence of str, optional
        State names to plot, one axis each; default the rig's position and angle coordinates.
    reference : array_like, shape (N,) or scalar, optional
        Drawn dashed on the axis of ``reference_state`` (default the first plotted state).
    title : str
        Figure title.
    path : str or Path, optional
        Write a PNG there.

    Returns
    -------
    matplotlib.figure.Figure
        One axis per state, then ``u``, then ``d`` when present; x axes ``time [s]``.
    """
    s = _signals(run)
    chosen = list(states) if states is not None else _default_states(s)
    n_rows = len(chosen) + (s.u is not None) + (s.d is not None)
    fig = _figure(n_rows, 1, size=(7.0, 1.9 * n_rows + 0.6))
    axes = fig.axes
    for ax, name in zip(axes, chosen, strict=False):
        ax.plot(s.t, _column(s, name), label=name)
        ax.set_ylabel(_label(name))
        if reference is not None and name == (reference_state or chosen[0]):
            ref = np.broadcast_to(np.asarray(reference, dtype=float), s.t.shape)
            ax.plot(s.t, ref, "--", color="0.4", label="reference")
            ax.legend(loc="best", fontsize="small")
    row = len(chosen)
    if s.u is not None:
        axes[row].plot(s.t, s.u, color="tab:red")
        axes[row].set_ylabel(f"u [{INPUT_UNITS.get(s.rig or '', '-')}]")
        row += 1
    if s.d is not None:
        axes[row].plot(s.t, s.d, color="tab:purple")
        axes[row].set_ylabel(f"d [{DISTURBANCE_UNIT}]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def _default_states(s: _Signals) -> list[str]:
    preferred = {
        "macha": ["x", "theta"],
        "pendulum": ["x", "alpha"],
        "tora": ["e", "theta"],
    }.get(s.rig or "", [])
    chosen = [n for n in preferred if n in s.state_names]
    return chosen or list(s.state_names[: min(2, len(s.state_names))])


def step_response_figure(
    run: Any, *, reference: ArrayLike | None = None, title: str = "Step response", **kw: Any
) -> Any:
    """A step response: :func:`time_response_figure` with the reference on the position axis."""
    return time_response_figure(run, reference=reference, title=title, **kw)


def disturbance_response_figure(
    run: Any, *, title: str = "Force-disturbance response", **kw: Any
) -> Any:
    """A disturbance response: :func:`time_response_figure` (the ``d`` axis shows the force)."""
    return time_response_figure(run, title=title, **kw)


def limit_cycle_figure(
    run: Any,
    *,
    position: str | None = None,
    velocity: str | None = None,
    t_from_s: float | None = None,
    title: str = "Limit cycle",
    path: str | Path | None = None,
) -> Any:
    """Cart position against time and the phase plot (position, velocity).

    Parameters
    ----------
    run : trajectory-like
        As for :func:`time_response_figure`.
    position, velocity : str, optional
        State names; default the rig's cart coordinates (``x``/``x_dot``, TORA ``e``/``e_dot``).
    t_from_s : float, optional
        Draw the phase plot from this time on [s] (skip the transient); default the last half.
    path : str or Path, optional
        Write a PNG there.

    Returns
    -------
    matplotlib.figure.Figure
        Axes: ``[position vs time, velocity vs position]``; the phase plot's title gives the
        peak-to-peak amplitude of the position over the plotted window [m].
    """
    s = _signals(run)
    pos_name, vel_name = CART_COORDINATES.get(s.rig or "", ("x", "x_dot"))
    pos_name, vel_name = position or pos_name, velocity or vel_name
    p, v = _column(s, pos_name), _column(s, vel_name)
    start = t_from_s if t_from_s is not None else s.t[0] + 0.5 * (s.t[-1] - s.t[0])
    window = s.t >= start
    fig = _figure(1, 2, size=(10.0, 4.0))
    ax_t, ax_p = fig.axes
    ax_t.plot(s.t, p)
    ax_t.axvline(start, color="0.6", ls=":", lw=1)
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel(_label(pos_name))
    ax_p.plot(p[window], v[window])
    ax_p.set_xlabel(_label(pos_name))
    ax_p.set_ylabel(_label(vel_name))
    amplitude = float(np.ptp(p[window])) if np.any(window) else math.nan
    ax_p.set_title(f"phase plot, peak-to-peak {1000 * amplitude:.1f} mm", fontsize="medium")
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def trajectory_comparison_figure(
    runs: Mapping[str, Any],
    *,
    state: str | None = None,
    title: str = "Comparison",
    path: str | Path | None = None,
) -> Any:
    """One state of several runs on one time axis (e.g. each controller's cart position).

    Parameters
    ----------
    runs : mapping of str to trajectory-like
        Label -> run (as for :func:`time_response_figure`); at least one.
    state : str, optional
        State to compare; default the first run's cart position coordinate.
    path : str or Path, optional
        Write a PNG there.

    Returns
    -------
    matplotlib.figure.Figure
        One line per run, labelled, in the order given; y axis in the state's SI unit.
    """
    if not runs:
        raise BadArgument("runs", "at least one labelled run", "an empty mapping")
    signals = {label: _signals(run) for label, run in runs.items()}
    first = next(iter(signals.values()))
    name = state or CART_COORDINATES.get(first.rig or "", ("x", "x_dot"))[0]
    fig = _figure()
    ax = fig.axes[0]
    for label, s in signals.items():
        ax.plot(s.t, _column(s, name), label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(_label(name))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title, fontsize="medium")
    return _save(fig, path)


def singular_values(sys: Any, omega_rad_s: ArrayLike) -> np.ndarray:
    """Singular values of ``G(jω) = C (jωI − A)⁻¹ B + D`` at each frequency.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or array_like, shape (p, m)
        Continuous-time system (``dt == 0``); for a discrete one ``G(e^{jωT})``. A transfer
        function is converted with ``control.ss``; a 2-D array is a static gain ``G = D``.
    omega_rad_s : array_like, shape (K,)
        Frequencies [rad/s].

    Returns
    -------
    ndarray, shape (K, min(n_outputs, n_inputs))
        Descending singular values at each frequency.

    Raises
    ------
    TypeError
        If ``sys`` is none of the above.
    """
    A, B, C, D = _state_space_matrices(sys)
    w = np.asarray(omega_rad_s, dtype=float).reshape(-1)
    dt = getattr(sys, "dt", 0)
    if dt is True:  # python-control's "discrete, unspecified sample time": T = 1
        dt = 1.0
    continuous = dt is None or float(dt) == 0.0
    points = 1j * w if continuous else np.exp(1j * w * float(dt))
    n = A.shape[0]
    out = np.empty((w.size, min(C.shape[0], B.shape[1])))
    for k, s in enumerate(points):
        G = D + (C @ np.linalg.solve(s * np.eye(n) - A, B) if n else 0.0)
        out[k] = np.linalg.svd(G, compute_uv=False)
    return out


def _state_space_matrices(sys: Any) -> tuple[np.ndarray, ...]:
    """``(A, B, C, D)`` of a state-space model, a transfer function or a static gain array."""
    if isinstance(sys, np.ndarray | list | tuple | float | int):
        D = np.asarray(sys, dtype=float)
        if D.ndim != 2:
            raise TypeError(
                "sys: expected a control.StateSpace, a control.TransferFunction or a 2-D "
                f"static gain array; got an array of shape {D.shape}"
            )
        p, m = D.shape
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D
    if not all(hasattr(sys, m) for m in ("A", "B", "C", "D")):
        import control

        if not isinstance(sys, control.LTI):
            raise TypeError(
                "sys: expected a control.StateSpace, a control.TransferFunction or a 2-D "
                f"static gain array; got {type(sys).__name__}"
            )
        sys = control.ss(sys)
    return tuple(np.asarray(getattr(sys, m), dtype=float) for m in ("A", "B", "C", "D"))


def singular_value_figure(
    sys: Any,
    *,
    omega_rad_s: ArrayLike | None = None,
    gamma: float | None = None,
    title: str = "Singular values of the weighted closed loop",
    path: str | Path | None = None,
) -> Any:
    """Singular values of a (weighted closed-loop) system against frequency, log-log.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or array_like, shape (p, m)
        E.g. ``HinfResult.closed_loop`` (see :func:`singular_values`).
    omega_rad_s : array_like, optional
        Frequencies [rad/s]; default 400 points from 1e-3 to 1e4 rad/s.
    gamma : float, optional
        A bound to draw (the design's γ): ``σ_max ≤ γ`` is the H∞ claim.

    Returns
    -------
    matplotlib.figure.Figure
        One line per singular value (the first is σ_max), plus the dashed γ line.
    """
    w = np.logspace(-3, 4, 400) if omega_rad_s is None else np.asarray(omega_rad_s, dtype=float)
    if np.any(w <= 0):
        raise BadArgument("omega_rad_s", "positive frequencies", "values <= 0")
    sv = singular_values(sys, w)
    fig = _figure()
    ax = fig.axes[0]
    for i in range(sv.shape[1]):
        ax.loglog(w, sv[:, i], lw=2.0 if i == 0 else 1.0, label="σ_max" if i == 0 else None)
    if gamma is not None:
        ax.axhline(gamma, color="k", ls="--", lw=1, label=f"γ = {gamma:.4g}")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("singular value [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title, fontsize="medium")
    return _save(fig, path)


def solve_time_histogram(
    times_us: ArrayLike,
    *,
    label: str = "solver",
    title: str = "MPC solve times",
    path: str | Path | None = None,
) -> Any:
    """Histogram of solve times with the median and the 99th percentile marked.

    Parameters
    ----------
    times_us : array_like, shape (K,)
        Solve times [µs], finite and non-negative.
    label : str
        Solver name for the legend.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(times_us, dtype=float).reshape(-1)
    if t.size == 0 or not np.all(np.isfinite(t)) or np.any(t < 0):
        raise BadArgument("times_us", "a non-empty array of finite times >= 0 [µs]", t[:5])
    median, p99 = np.percentile(t, [50, 99])
    fig = _figure()
    ax = fig.axes[0]
    ax.hist(t, bins=min(60, max(5, t.size // 5)), color="tab:blue", alpha=0.8, label=label)
    ax.axvline(median, color="k", lw=1.5, label=f"median {median:.1f} µs")
    ax.axvline(p99, color="tab:red", ls="--", lw=1.2, label=f"99th pct {p99:.1f} µs")
    ax.set_xlabel("solve time [µs]")
    ax.set_ylabel("solves [-]")
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title, fontsize="medium")
    return _save(fig, path)


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def comparison_figure(
    rows: Sequence[Mapping[str, Any]],
    *,
    title: str = "Paper vs ours",
    path: str | Path | None = None,
) -> Any:
    """The papers' numbers beside ours: one bar per quantity from 1 to ``ours / paper``, log axis.

    Parameters
    ----------
    rows : sequence of mapping
        A reproduction's ``comparison`` rows ``{"quantity", "paper", "ours", "unit", "holds"}``.
        Rows without two finite numbers (or with ``paper == 0``) are listed in the title count
        but not drawn.

    Returns
    -------
    matplotlib.figure.Figure
        Bars green where ``holds`` is true, red where false, grey where unknown; each labelled
        with both values and the unit.
    """
    drawn = []
    for row in rows:
        paper, ours = _number(row.get("paper")), _number(row.get("ours"))
        if paper is None or ours is None or paper == 0 or ours / paper <= 0:
            continue
        drawn.append((str(row.get("quantity", "?")), paper, ours, row))
    fig = _figure(size=(8.0, 0.45 * max(len(drawn), 2) + 1.4))
    ax = fig.axes[0]
    colours = {True: "tab:green", False: "tab:red", None: "0.6"}
    for i, (_, paper, ours, row) in enumerate(drawn):
        # Bars run from parity (1) to the ratio, so over- and under-shoot read the same way.
        ax.barh(i, ours / paper - 1.0, left=1.0, color=colours.get(row.get("holds"), "0.6"))
        unit = row.get("unit") or ""
        # Labels sit right of the bar or of the parity line, whichever is further right.
        ax.text(
            max(ours / paper, 1.0),
            i,
            f"  {ours:.4g} vs {paper:.4g} {unit}",
            va="center",
            fontsize="x-small",
        )
    ax.set_yticks(range(len(drawn)), [q for q, *_ in drawn], fontsize="small")
    ax.set_xscale("log")
    from matplotlib.ticker import NullFormatter

    ratios = [ours / paper for _, paper, ours, _ in drawn] or [1.0]
    # Room on the right for the value labels.
    lo, hi = min(min(ratios), 1.0) / 1.5, max(max(ratios), 1.0) * 4.0
    ax.set_xlim(lo, hi)
    # Plain 1-2-5 ticks read better than powers of ten on a span of a decade or two.
    ticks = [m * 10.0**e for e in range(-4, 5) for m in (1, 2, 5) if lo <= m * 10.0**e <= hi]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.axvline(1.0, color="k", lw=1)
    ax.invert_yaxis()
    ax.set_xlabel("ours / paper [-]")
    ax.set_title(f"{title} ({len(drawn)} of {len(rows)} rows numeric)", fontsize="medium")
    return _save(fig, path)
