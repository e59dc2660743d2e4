"""The MACHA paper reproduced: sliding-mode and adaptive control of a cart on a tilting beam.

Lucet, Liu, Mechbal & Vergé, "Sliding mode and adaptive control for an underactuated process"
(``shared/seeds/001``; numbers in RIGS.md §2). The laws are
:class:`controllers.MachaSlidingMode` (fixed ρ and the variable-ρ law of eq. 26) and
:class:`controllers.MachaAdaptive`, with the paper's gains; the plant is :class:`plants.Macha`.

Scenarios:

- **simulation** (the paper's Section V): start mid-beam (x = 1.1 m from the pivot A), beam
  level, at rest; a 0.8 m step filtered by a 1.5 s first-order lag; T_s = 10 ms; 90 s.
- **experiment-like** (Section VI): start at 0.22 m, a 1 m step, judged after 35 s (we run 40 s).
- **varying commands** for the adaptive law (Section VI: adaptation "depends on the frequency of
  control modification", the input was changed every 5–10 s): filtered steps alternating
  between mid-beam ± 0.3 m every 10 s, judged by the error at the end of each plateau.

The cart friction is the one number that decides the sliding-mode static error, and the paper
does not give it (identified by a genetic algorithm). A settled sliding-mode loop leaves the cart
stuck anywhere inside the dead band where the gravity force it commands,
M5·(K_p·ε + ρλε/(λ|ε| + α)), is below the break-away force
(:meth:`controllers.MachaSlidingMode.dead_band_m`). We therefore calibrate the cart's
break-away force of each scenario from the paper's fixed-ρ static error through that relation
(3 mm → 0.127 N for the simulation, 15 mm → 0.558 N for the experiment; the kinetic level is
2/3 of it, the plant's default ratio) and treat every *other* number (beam and force peaks, the
variable-ρ improvement, the adaptive result) as a prediction to compare. With the plant's default
1.5 N the dead band is 52 mm; it is reported too.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

import plants
from controllers import FilteredStep, MachaAdaptive, MachaSlidingMode, VariableRho
from controllers.macha_sliding_mode import SlidingModeGains
from controllers.reference import FilteredStepSequence
from frictionlab.reproductions.comparison import comparison_row as _row

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MachaReproductionChoices:
    """The values the paper does not give, with the reason for each.

    Attributes
    ----------
    sample_time_s : float
        10 ms (paper, Section V).
    reference_time_constant_s : float
        1.5 s (paper).
    simulation_start_m, simulation_step_m, simulation_t_final_s : float
        Mid-beam (our beam is 2.2 m from the pivot A, so 1.1 m), 0.8 m, 90 s (paper).
    experiment_start_m, experiment_step_m, experiment_t_final_s : float
        0.22 m, 1 m (paper); 40 s (the paper reads the error after 35 s).
    simulation_static_error_m, experiment_static_error_m : float
        The paper's fixed-ρ static errors (3 mm, 15 mm) that calibrate the cart friction.
    kinetic_to_breakaway : float
        f_c / f_s of the calibrated cart friction (the plant's default 1.0 N / 1.5 N).
    varying_levels_m, varying_period_s : tuple of float, float
        The adaptive controller's "varying commands" (paper Section VI: the input was changed
        every 5–10 s; its Fig. 7 shows ±0.4 m): filtered steps alternating between 1.4 m and
        0.8 m (mid-beam ± 0.3 m) every 10 s, from mid-beam.
    quick_t_final_s : float
        Run length with ``quick=True`` (the sliding-mode runs have stuck by then).
    dt_s, quick_dt_s : float
        Physics steps [s].
    """

    sample_time_s: float = 0.01
    reference_time_constant_s: float = 1.5
    simulation_start_m: float = 1.1
    simulation_step_m: float = 0.8
    simulation_t_final_s: float = 90.0
    experiment_start_m: float = 0.22
    experiment_step_m: float = 1.0
    experiment_t_final_s: float = 40.0
    simulation_static_error_m: float = 0.003
    experiment_static_error_m: float = 0.015
    kinetic_to_breakaway: float = 2.0 / 3.0
    varying_levels_m: tuple[float, float] = (1.4, 0.8)
    varying_period_s: float = 10.0
    quick_t_final_s: float = 20.0
    quick_varying_t_final_s: float = 40.0
    dt_s: float = 1e-3
    quick_dt_s: float = 2e-3


def breakaway_for_static_error(static_error_m: float) -> float:
    """The cart break-away force [N] whose fixed-ρ dead band is ``static_error_m`` [m].

    ``f_s = M5·(K_p·ε + ρλε/(λε + α))`` with the paper's gains (the inverse of
    :meth:`controllers.MachaSlidingMode.dead_band_m`).
    """
    k = SlidingModeGains()
    m5 = plants.MachaParams().cart_mass_kg
    eps = static_error_m
    return m5 * (k.Kp * eps + k.rho * k.lam * eps / (k.lam * eps + k.alpha))


def calibrated_rig(static_error_m: float, choices: MachaReproductionChoices) -> plants.Macha:
    """MACHA with the cart friction calibrated from a fixed-ρ static error (module docstring)."""
    fs = breakaway_for_static_error(static_error_m)
    params = dataclasses.replace(
        plants.MachaParams(), cart_fs_n=fs, cart_fc_n=choices.kinetic_to_breakaway * fs
    )
    return plants.Macha(params)


@dataclass(frozen=True)
class MachaRun:
    """One simulated MACHA run and its figures of merit.

    Attributes
    ----------
    trajectory : plants.Trajectory
    static_error_mm : float
        |x_target − x(t_final)| [mm].
    beam_peak_rad : float
        max |θ| [rad].
    force_peak_n : float
        max |F2| applied [N].
    """

    trajectory: plants.Trajectory
    static_error_mm: float
    beam_peak_rad: float
    force_peak_n: float

    def summary(self) -> dict[str, float]:
        """The JSON fields ``static_error_mm``, ``beam_peak_rad``, ``force_peak_n``."""
        return {
            "static_error_mm": self.static_error_mm,
            "beam_peak_rad": self.beam_peak_rad,
            "force_peak_n": self.force_peak_n,
        }


def simulate_step(
    rig: plants.Macha,
    controller: MachaSlidingMode | MachaAdaptive,
    *,
    start_m: float,
    target_m: float,
    t_final_s: float,
    dt_s: float,
) -> MachaRun:
    """Run ``controller`` from rest at ``start_m`` with the beam level; measure the result."""
    traj = plants.simulate(
        rig,
        controller,
        t_final_s,
        x0=[start_m, 0.0, 0.0, 0.0],
        dt=dt_s,
        meta={"reproduction": "macha", "target_m": target_m},
    )
    return MachaRun(
        trajectory=traj,
        static_error_mm=float(abs(target_m - traj.x[-1, 0]) * 1e3),
        beam_peak_rad=float(np.max(np.abs(traj.x[:, 1]))),
        force_peak_n=float(np.max(np.abs(traj.u[:, 0]))),
    )


def _adaptive_varying_commands(
    rig: plants.Macha, c: MachaReproductionChoices, *, t_final_s: float, dt_s: float
) -> dict[str, Any]:
    """The adaptive controller under the alternating steps; errors at each plateau's end.

    Returns the JSON fields ``plateau_errors_mm`` (|target − x| just before each new step),
    ``fs_estimate_final``, ``fc_estimate_final`` [N] and, under ``"trajectory"``, the run.
    """
    n_steps = max(1, int(t_final_s // c.varying_period_s))
    levels = tuple(c.varying_levels_m[k % 2] for k in range(n_steps))
    times = tuple(k * c.varying_period_s for k in range(n_steps))
    ref = FilteredStepSequence(c.simulation_start_m, levels, times, c.reference_time_constant_s)
    ctl = MachaAdaptive(ref, params=rig.params, sample_time=c.sample_time_s)
    traj = plants.simulate(
        rig,
        ctl,
        n_steps * c.varying_period_s,
        x0=[c.simulation_start_m, 0.0, 0.0, 0.0],
        dt=dt_s,
        meta={"reproduction": "macha", "reference": "alternating filtered steps"},
    )
    errors = []
    for k, level in enumerate(levels):
        i = int(np.searchsorted(traj.t, (k + 1) * c.varying_period_s - 1e-9)) - 1
        errors.append(float(abs(level - traj.x[i, 0]) * 1e3))
    return {
        "plateau_errors_mm": errors,
        "fs_estimate_final": float(ctl.cart_estimate[0]),
        "fc_estimate_final": float(ctl.cart_estimate[1]),
        "trajectory": traj,
    }


def run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    """Reproduce the MACHA paper; a JSON-ready result with a ``"comparison"`` table.

    Parameters
    ----------
    quick : bool
        20 s runs at a 2 ms physics step instead of 90 s / 40 s at 1 ms.
    artifacts : dict, optional
        Receives the trajectories: ``"smc"``, ``"smc_variable_rho"``, ``"adaptive"``,
        ``"adaptive_varying_commands"``, ``"experiment_smc"``,
        ``"experiment_smc_variable_rho"``.

    Returns
    -------
    dict
        ``smc``, ``smc_variable_rho`` (``static_error_mm``, ``beam_peak_rad``,
        ``force_peak_n``), ``adaptive`` (the same plus ``fs_estimate_final`` [N] and
        ``fs_true`` [N]), ``adaptive_varying_commands`` (``plateau_errors_mm``, the final
        f̂_s and f̂_c), ``experiment`` (``smc``, ``smc_variable_rho``), ``friction`` (the
        calibrated break-away forces and the default-friction dead band), ``choices``,
        ``elapsed_s`` and ``comparison``.
    """
    t_start = time.perf_counter()
    c = MachaReproductionChoices()
    dt = c.quick_dt_s if quick else c.dt_s
    t_sim = c.quick_t_final_s if quick else c.simulation_t_final_s
    t_exp = c.quick_t_final_s if quick else c.experiment_t_final_s

    sim_rig = calibrated_rig(c.simulation_static_error_m, c)
    exp_rig = calibrated_rig(c.experiment_static_error_m, c)
    sim_ref = FilteredStep(
        c.simulation_start_m,
        c.simulation_start_m + c.simulation_step_m,
        c.reference_time_constant_s,
    )
    exp_ref = FilteredStep(
        c.experiment_start_m,
        c.experiment_start_m + c.experiment_step_m,
        c.reference_time_constant_s,
    )
    sim_kw = {"start_m": c.simulation_start_m, "target_m": sim_ref.target, "t_final_s": t_sim}
    exp_kw = {"start_m": c.experiment_start_m, "target_m": exp_ref.target, "t_final_s": t_exp}

    def smc(rig: plants.Macha, ref: FilteredStep, variable: bool) -> MachaSlidingMode:
        return MachaSlidingMode(
            ref,
            params=rig.params,
            variable_rho=VariableRho() if variable else None,
            sample_time=c.sample_time_s,
        )

    adaptive_ctl = MachaAdaptive(sim_ref, params=sim_rig.params, sample_time=c.sample_time_s)
    runs = {
        "smc": simulate_step(sim_rig, smc(sim_rig, sim_ref, False), dt_s=dt, **sim_kw),
        "smc_variable_rho": simulate_step(sim_rig, smc(sim_rig, sim_ref, True), dt_s=dt, **sim_kw),
        "adaptive": simulate_step(sim_rig, adaptive_ctl, dt_s=dt, **sim_kw),
        "experiment_smc": simulate_step(exp_rig, smc(exp_rig, exp_ref, False), dt_s=dt, **exp_kw),
        "experiment_smc_variable_rho": simulate_step(
            exp_rig, smc(exp_rig, exp_ref, True), dt_s=dt, **exp_kw
        ),
    }
    varying = _adaptive_varying_commands(
        sim_rig, c, t_final_s=c.quick_varying_t_final_s if quick else t_sim, dt_s=dt
    )
    if artifacts is not None:
        for name, one in runs.items():
            artifacts[name] = one.trajectory
        artifacts["adaptive_varying_commands"] = varying.pop("trajectory")
    else:
        varying.pop("trajectory")
    default_fs = plants.MachaParams().cart_fs_n
    adaptive: dict[str, Any] = dict(runs["adaptive"].summary())
    adaptive.update(
        fs_estimate_final=adaptive_ctl.fs_estimate_final,
        fs_true=sim_rig.params.cart_fs_n,
        # Once a second, rounded to 1e-9 N (the early values are vanishingly small).
        fs_estimate_history_n=np.round(
            adaptive_ctl.estimates.cart[:: max(1, round(1.0 / c.sample_time_s)), 0], 9
        ).tolist(),
    )
    result: dict[str, Any] = {
        "paper": "Lucet, Liu, Mechbal & Vergé, sliding mode and adaptive control for an "
        "underactuated process (MACHA)",
        "quick": quick,
        "t_final_s": {"simulation": t_sim, "experiment": t_exp},
        "smc": runs["smc"].summary(),
        "smc_variable_rho": runs["smc_variable_rho"].summary(),
        "adaptive": adaptive,
        "adaptive_varying_commands": varying,
        "experiment": {
            "smc": runs["experiment_smc"].summary(),
            "smc_variable_rho": runs["experiment_smc_variable_rho"].summary(),
        },
        "friction": {
            "simulation_cart_breakaway_n": sim_rig.params.cart_fs_n,
            "experiment_cart_breakaway_n": exp_rig.params.cart_fs_n,
            "default_cart_breakaway_n": default_fs,
            "default_dead_band_mm": MachaSlidingMode(sim_ref).dead_band_m(default_fs) * 1e3,
            # Including the beam's own stiction (it can rest slightly off θ_r), at the target.
            "experiment_fixed_rho_dead_band_mm": MachaSlidingMode(
                exp_ref, params=exp_rig.params
            ).dead_band_m(
                exp_rig.params.cart_fs_n,
                beam_breakaway_nm=exp_rig.params.beam_fs_nm,
                x_m=exp_ref.target,
            )
            * 1e3,
            "experiment_variable_rho_dead_band_mm": MachaSlidingMode(
                exp_ref, params=exp_rig.params, variable_rho=VariableRho()
            ).dead_band_m(
                exp_rig.params.cart_fs_n,
                beam_breakaway_nm=exp_rig.params.beam_fs_nm,
                x_m=exp_ref.target,
            )
            * 1e3,
        },
        "choices": asdict(c),
        "variable_rho": dataclasses.asdict(VariableRho()),
        "elapsed_s": time.perf_counter() - t_start,
    }
    result["comparison"] = _comparison(result)
    return result


#: What "zero static error" is taken to mean [mm]: the cart within 1 mm of its target. The
#: simulated sensor reads the cart to 10 µm with 0.1 mm noise (:class:`plants.Macha`), so 1 mm is
#: ten noise standard deviations, and it is a third of the 3 mm static error the paper calls
#: non-zero for the fixed-ρ sliding mode, so a loop inside it is clearly better than that one.
ZERO_STATIC_ERROR_BAND_MM = 1.0


def _within(ours: float, paper: float, rel: float) -> bool:
    return abs(ours - paper) <= rel * abs(paper)


def _comparison(r: dict[str, Any]) -> list[dict[str, Any]]:
    s, v, a = r["smc"], r["smc_variable_rho"], r["adaptive"]
    ex, exv = r["experiment"]["smc"], r["experiment"]["smc_variable_rho"]
    fr = r["friction"]
    long_runs = not r["quick"]
    calib = (
        "the cart break-away force ({:.3f} N) is calibrated from this number through the "
        "dead band, so the cart must stop inside it: holds when ours <= paper"
    )
    return [
        _row(
            "sliding mode (simulation): static error",
            3.0,
            round(s["static_error_mm"], 2),
            "mm",
            s["static_error_mm"] <= 3.0,
            calib.format(fr["simulation_cart_breakaway_n"]),
        ),
        _row(
            "sliding mode (simulation): beam angle peak",
            0.17,
            round(s["beam_peak_rad"], 3),
            "rad",
            _within(s["beam_peak_rad"], 0.17, 0.25),
            "prediction; holds within 25 %",
        ),
        _row(
            "sliding mode (simulation): F2 peak",
            200.0,
            round(s["force_peak_n"], 1),
            "N",
            _within(s["force_peak_n"], 200.0, 0.25),
            "prediction, holds within 25 %; the peak is the beam's reversal near t = 1 s, shaped "
            "by the beam damping ζ = 0.3 that we add to the printed law (without it the loop "
            "diverges, see controllers.macha_sliding_mode); the 350 N limit is respected",
        ),
        _row(
            "sliding mode (simulation): variable ρ static error",
            None,
            round(v["static_error_mm"], 2),
            "mm",
            None,
            "not reported in the paper's simulation; for reference",
        ),
        _row(
            "adaptive (simulation): static error",
            0.0,
            round(a["static_error_mm"], 2),
            "mm",
            a["static_error_mm"] <= ZERO_STATIC_ERROR_BAND_MM,
            f"zero holds within {ZERO_STATIC_ERROR_BAND_MM:g} mm (10x the sensor noise); "
            "with the paper's weak cart loop (k1c = 2, λ = 0.1: a 10 s error time constant) and "
            "Γ = 0.1 the cart creeps at the friction limit and the estimates grow slowly; the "
            "paper's Fig. 7 used varying commands instead (next rows)",
        ),
        _row(
            "adaptive (simulation): cart stiction estimate f_s",
            "nearly constant (Fig. 14)",
            round(a["fs_estimate_final"], 4),
            "N",
            None,
            f"true value {a['fs_true']:.3f} N; starts from 0 with Γ = 0.1",
        ),
        _row(
            "adaptive, varying commands (Fig. 7): error at the end of each plateau",
            "zero static error",
            [round(e, 1) for e in r["adaptive_varying_commands"]["plateau_errors_mm"]],
            "mm",
            (r["adaptive_varying_commands"]["plateau_errors_mm"][-1] <= ZERO_STATIC_ERROR_BAND_MM)
            if long_runs
            else None,
            f"zero holds when the last plateau ends within {ZERO_STATIC_ERROR_BAND_MM:g} mm "
            "(10x the sensor noise); adaptation helps from command to command (the error "
            "falls from plateau to plateau, as the paper says it needs varying commands), but "
            "with the paper's gains on our model the error stays far from zero",
        ),
        _row(
            "sliding mode (experiment-like, 0.22 m + 1 m): static error",
            15.0,
            round(ex["static_error_mm"], 2),
            "mm",
            ex["static_error_mm"] <= 15.0 if long_runs else None,
            calib.format(fr["experiment_cart_breakaway_n"]),
        ),
        _row(
            "sliding mode (experiment-like): variable ρ static error",
            "< 5",
            round(exv["static_error_mm"], 2),
            "mm",
            exv["static_error_mm"] < 5.0 if long_runs else None,
            "at this friction the variable-ρ dead band (ρ = ρ_max = 0.78 near the target) is "
            f"{fr['experiment_variable_rho_dead_band_mm']:.1f} mm (fixed ρ: "
            f"{fr['experiment_fixed_rho_dead_band_mm']:.1f} mm), so < 5 mm needs a lucky stop "
            "or less stiction; our a1..a3 are assumptions (controllers.VariableRho)",
        ),
        _row(
            "sliding mode (experiment-like): variable ρ better than fixed ρ",
            True,
            exv["static_error_mm"] < ex["static_error_mm"],
            "",
            exv["static_error_mm"] < ex["static_error_mm"] if long_runs else None,
            "the larger ρ near the target shrinks the dead band, but where inside its band a "
            "cart sticks depends on its last approach, so one run can go either way",
        ),
        _row(
            "sliding mode with our default cart friction: dead band",
            None,
            round(fr["default_dead_band_mm"], 1),
            "mm",
            None,
            f"plants.MachaParams break-away {fr['default_cart_breakaway_n']} N (an assumption) "
            "would leave up to this static error",
        ),
    ]
