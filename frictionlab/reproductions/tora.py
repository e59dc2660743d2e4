"""The TORA output-regulation paper reproduced on the H-bridge model.

Pavlov, Janssen, van de Wouw & Nijmeijer, experimental nonlinear output regulation of the TORA
(``shared/seeds/002``; numbers in RIGS.md §3).

What is reproduced:

- the closed-loop eigenvalues of A + B·K with the paper's K = [29, −1.5, −11, −1.9] and the CAD
  estimates (Section V-A prints −1.0313 ± 5.8493i, −0.9121 ± 3.8901i);
- the paper's second experiment type (its Figs. 10–11): for A = 15 N and 25 N at 1 Hz, only the
  feedback ``T_u = K·x`` acts first (the cart oscillates), then the full regulator
  ``T_u = c(w) + K·(x − π(w))`` is switched on mid-run (:class:`controllers.ToraOutputRegulator`),
  on the ``hbridge`` plant (cart friction compensated at 90 % with the 0.035 m/s fade and
  first-harmonic cogging compensation inside the plant's low-level loop; gear backlash and
  friction), with the arm friction compensated at 1.5× (:class:`controllers.ArmFrictionCompensation`).

Every choice the paper leaves open is in :class:`ToraReproductionChoices`. The most important:
the paper tuned J and m·l on the real rig "to obtain better performance" and used the tuned
values in the feedforward, i.e. the rig behaves like the tuned values. Our plant therefore takes
the tuned J = 0.4270 kg·m² and m·l = 1.3389 kg·m as its true values (M̄ and k stay the CAD/set
values); run with the CAD values as truth, the 7 % / 21 % feedforward mismatch alone leaves
about 20 mm of residual oscillation (measured while preparing this module).
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

import plants
from controllers import ArmFrictionCompensation, ToraOutputRegulator
from controllers.tora_regulator import (
    PAPER_K,
    PAPER_OMEGA_RAD_S,
    PAPER_TUNED_J_KG_M2,
    PAPER_TUNED_ML_KG_M,
    ToraLinearModel,
)
from frictionlab.reproductions.comparison import comparison_row as _row

_log = logging.getLogger(__name__)

#: Section V-A: eigenvalues of A + B·K with the CAD estimates.
PAPER_EIGENVALUES = (
    complex(-1.0313, 5.8493),
    complex(-1.0313, -5.8493),
    complex(-0.9121, 3.8901),
    complex(-0.9121, -3.8901),
)


@dataclass(frozen=True)
class ToraReproductionChoices:
    """The values the paper does not give, with the reason for each.

    Attributes
    ----------
    sample_time_s : float
        1 ms: the paper runs on dSPACE without stating the rate; 1 kHz is typical, and the
        zero-order hold of the 1 Hz feedforward then costs about 0.3 mm (see the tests).
    amplitudes_n : tuple of float
        The paper's A = 15 N and 25 N.
    t_final_s, switch_on_s : float
        Run length and switch-on instant (full run). The closed loop's slowest mode decays at
        0.9 1/s, so 20 s after switch-on leaves no transient in the last 2 s.
    t_final_quick_s, switch_on_quick_s : float
        The same for ``quick=True``.
    window_s : float
        Length of the windows the metrics are taken over (2 periods of the disturbance).
    arm_band_rad_s : float
        Linear band of the arm Coulomb compensation (not given; keeps it from switching at rest).
    """

    sample_time_s: float = 1e-3
    amplitudes_n: tuple[float, ...] = (15.0, 25.0)
    t_final_s: float = 30.0
    switch_on_s: float = 10.0
    t_final_quick_s: float = 12.0
    switch_on_quick_s: float = 4.0
    window_s: float = 2.0
    arm_band_rad_s: float = 0.01


def tora_rig() -> plants.Tora:
    """The H-bridge TORA with the paper's tuned J and m·l as its true values (module docstring)."""
    return plants.Tora(variant="hbridge").with_params(
        ml_kgm=PAPER_TUNED_ML_KG_M, J_kgm2=PAPER_TUNED_J_KG_M2
    )


def closed_loop_eigenvalues() -> list[complex]:
    """Eigenvalues of A + B·K with the paper's K and CAD estimates, sorted [1/s]."""
    cad = plants.ToraParams()
    lin = ToraLinearModel.from_parameters(
        M_bar_kg=cad.M_bar_kg, ml_kg_m=cad.ml_kgm, J_kg_m2=cad.J_kgm2, k_n_m=cad.k_n_per_m
    )
    return [complex(v) for v in lin.closed_loop_eigenvalues(PAPER_K)]


def _window(traj: plants.Trajectory, start_s: float, end_s: float) -> np.ndarray:
    mask = (traj.t >= start_s - 1e-9) & (traj.t < end_s - 1e-9)
    return traj.x[mask, 0]


@dataclass(frozen=True)
class SwitchOnRun:
    """One simulated Fig. 10/11 experiment.

    Attributes
    ----------
    trajectory : plants.Trajectory
        The run.
    metrics : dict of str to float
        ``e_peak_feedback_only_m`` (max |e| over the window before switch-on),
        ``e_rms_feedback_only_m``, ``e_rms_regulated_m`` and ``e_peak_regulated_m`` (the last
        window of the run), ``e_final_abs_m`` (|e| at the end), ``e_offset_m`` (mean e over the
        last window: where the cart settles) and ``theta_peak_regulated_rad``; SI units.
    """

    trajectory: plants.Trajectory
    metrics: dict[str, float]


def simulate_switch_on(
    amplitude_n: float, *, t_final_s: float, switch_on_s: float, choices: ToraReproductionChoices
) -> SwitchOnRun:
    """One Fig. 10/11 run: feedback only, then the regulator from ``switch_on_s`` [s].

    ``amplitude_n`` is A [N] of F_d = A·sin(2π·t).
    """
    rig = tora_rig()
    p = rig.params
    regulator = ToraOutputRegulator(
        w0=[0.0, amplitude_n], sample_time=choices.sample_time_s, switch_on_time_s=switch_on_s
    )
    controller = ArmFrictionCompensation(
        regulator,
        p.gear_coulomb_nm,
        p.gear_viscous_nms_per_rad + p.arm_viscous_nms_per_rad,
        band_rad_s=choices.arm_band_rad_s,
    )
    traj = plants.simulate(
        rig,
        controller,
        t_final_s,
        dt=choices.sample_time_s,
        disturbance=plants.Tora.exosystem_disturbance(amplitude_n, PAPER_OMEGA_RAD_S),
        meta={"reproduction": "tora", "amplitude_n": amplitude_n, "switch_on_s": switch_on_s},
    )
    w = choices.window_s
    before = _window(traj, switch_on_s - w, switch_on_s)
    last = _window(traj, t_final_s - w, t_final_s + 1e-6)
    mask_last = traj.t >= t_final_s - w - 1e-9
    metrics = {
        "e_peak_feedback_only_m": float(np.max(np.abs(before))),
        "e_rms_feedback_only_m": float(np.sqrt(np.mean(before**2))),
        "e_rms_regulated_m": float(np.sqrt(np.mean(last**2))),
        "e_peak_regulated_m": float(np.max(np.abs(last))),
        "e_final_abs_m": float(abs(traj.x[-1, 0])),
        "e_offset_m": float(np.mean(last)),
        "theta_peak_regulated_rad": float(np.max(np.abs(traj.x[mask_last, 2]))),
    }
    return SwitchOnRun(trajectory=traj, metrics=metrics)


def run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    """Reproduce the TORA paper; a JSON-ready result with a ``"comparison"`` table.

    Parameters
    ----------
    quick : bool
        12 s runs with switch-on at 4 s instead of 30 s / 10 s.
    artifacts : dict, optional
        Receives the trajectories as ``"switch_on_A15"``, ``"switch_on_A25"``.

    Returns
    -------
    dict
        ``closed_loop_eigenvalues`` ([re, im] pairs after JSON conversion), ``amplitudes``
        (per ``"A15"``/``"A25"``: the metrics of :func:`simulate_switch_on`), ``choices``,
        ``plant`` (the parameters used), ``elapsed_s`` and ``comparison``.
    """
    t_start = time.perf_counter()
    c = ToraReproductionChoices()
    t_final = c.t_final_quick_s if quick else c.t_final_s
    switch_on = c.switch_on_quick_s if quick else c.switch_on_s
    eig = closed_loop_eigenvalues()
    amplitudes: dict[str, dict[str, float]] = {}
    for amplitude in c.amplitudes_n:
        key = f"A{amplitude:g}"
        one = simulate_switch_on(amplitude, t_final_s=t_final, switch_on_s=switch_on, choices=c)
        amplitudes[key] = one.metrics
        if artifacts is not None:
            artifacts[f"switch_on_{key}"] = one.trajectory
        _log.info("TORA %s: %s", key, one.metrics)
    result: dict[str, Any] = {
        "paper": "Pavlov, Janssen, van de Wouw & Nijmeijer, experimental output regulation of "
        "the TORA",
        "quick": quick,
        "closed_loop_eigenvalues": eig,
        "K": list(PAPER_K),
        "t_final_s": t_final,
        "switch_on_s": switch_on,
        "amplitudes": amplitudes,
        "choices": asdict(c),
        "plant": asdict(tora_rig().params),
        "elapsed_s": time.perf_counter() - t_start,
    }
    result["comparison"] = _comparison(result)
    return result


def _comparison(r: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    ours = sorted(r["closed_loop_eigenvalues"], key=lambda z: (z.real, z.imag))
    paper = sorted(PAPER_EIGENVALUES, key=lambda z: (z.real, z.imag))
    err = max(abs(a - b) for a, b in zip(ours, paper, strict=True))
    rows.append(
        _row(
            "closed-loop eigenvalues of A + B·K (CAD estimates)",
            [[z.real, z.imag] for z in paper],
            [[round(z.real, 4), round(z.imag, 4)] for z in ours],
            "1/s",
            err < 1e-4,
            f"largest difference {err:.1e}; the paper's printed values are rounded to 1e-4",
        )
    )
    for key, m in r["amplitudes"].items():
        amp = key[1:]
        reduction = m["e_peak_feedback_only_m"] / max(m["e_peak_regulated_m"], 1e-12)
        rows.append(
            _row(
                f"A = {amp} N: feedback only, cart oscillates (peak |e|)",
                "oscillates (Figs. 10-11)",
                round(m["e_peak_feedback_only_m"] * 1e3, 2),
                "mm",
                m["e_peak_feedback_only_m"] > 5e-3,
                "T_u = K·x alone leaves the 1 Hz forced oscillation",
            )
        )
        rows.append(
            _row(
                f"A = {amp} N: regulator on, disturbance rejected (rms e, last "
                f"{r['choices']['window_s']:g} s)",
                "rejected, small residual",
                round(m["e_rms_regulated_m"] * 1e3, 3),
                "mm",
                reduction > 5.0,
                f"peak |e| falls by {reduction:.0f}x after switch-on; holds when by more than 5x",
            )
        )
        offset_mm = m["e_offset_m"] * 1e3
        rows.append(
            _row(
                f"A = {amp} N: cart settles close to, but not at, zero (mean e)",
                "close to, not at, zero",
                round(offset_mm, 3),
                "mm",
                1e-3 < abs(offset_mm) < 5.0 if r["t_final_s"] >= 20.0 else None,
                "residual cart friction (90 % compensation, faded below 0.035 m/s), "
                "uncompensated cogging harmonic and gear backlash; our friction, cogging and "
                "backlash values are assumptions, so the size of the offset is ours, the "
                "phenomenon is the paper's"
                + ("" if r["t_final_s"] >= 20.0 else "; quick run too short to judge"),
            )
        )
    return rows
