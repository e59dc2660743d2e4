"""Discrete-time section of the H∞ benchmark (``frictionlab bench hinf --discrete``).

Plants: the continuous benchmark's seeded random plants
(:func:`lmi_design.reference_plants.random_plant`, same seeds) and Scherer–Gahinet–Chilali
Example 7 (:func:`lmi_design.reference_plants.sgc_example7`), all ZOH-sampled
(``control.c2d(P, dt, "zoh")``) — so an open-loop unstable continuous plant stays unstable.

H∞, all in the same run on the same plant:

- our discrete LMI (:func:`lmi_design.lmi_synthesis.hinfsyn_lmi`, discrete bounded-real
  lemma), **cold** (empty private problem cache) and **warm** (``repeats`` further designs,
  each followed by one timed SLICOT search, so both see the same machine load);
- our discrete Riccati (``hinfsyn(P, 1, 1, method="riccati")``, via the bilinear map);
- SLICOT SB10DD (``slycot.sb10dd``, discrete Riccati equations). SB10DD designs at a *given*
  level, so its optimum is found by a level search around it: doubling from γ = 1 to an
  admissible level, then bisection to ``SLICOT_BISECTION_RTOL``; the time is the whole search.
  SB10DD reports success below the optimum, with controllers that do not meet the level
  (measured: SGC7 ZOH at 0.05 s, "success" at every γ from 0.4 to 9.1 < γ_opt = 9.48 with a
  closed-loop spectral radius 1.02–1.16; random n=4 at γ = 0.96 < γ_opt = 1.05, stable but
  ‖·‖∞ = 1.16). So a level counts as admissible only if SB10DD succeeds **and** its closed loop
  is stable with ``hinfnorm ≤ γ(1 + 1e-8)``: the check a user must make; its time is part of
  the SLICOT wall time and is also reported apart (``slicot_check_s``). Its γ is
  **recomputed** from the closed loop of  its final controller (``hinfnorm(lft(P, K))``), never taken from SLICOT.

Every method's controller is certified: stable and ``‖lft(P, K)‖∞ ≤ γ(1 + 1e-3)`` with γ the
level the method claims. H2 on the same plants (SGC7: its H2 channel): LMI vs the DARE form,
time and relative gap of the optimum, each certified with ``‖lft(P, K)‖₂ ≤ ν(1 + 1e-3)``.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from frictionlab.benchmarks.hinf import (
    DEFAULT_DISCRETE_ORDERS,
    _cert_summary,
    _fmt,
    _groups,
    _lmi_summary,
    _median,
    _ms,
    _p99,
    _rate,
    _ratio,
    _time_call,
)

RANDOM_SAMPLE_TIME_S = 0.1
"""ZOH sample time of the random plants [s] (their poles have |s| ≲ 2√n rad/s)."""
SGC7_SAMPLE_TIME_S = 0.05
"""ZOH sample time of SGC Example 7 [s] (as in tests/lmi_design/test_riccati_discrete.py)."""
SLICOT_BISECTION_RTOL = 1e-6
"""Relative width at which the SB10DD level bisection stops."""
_SEARCH_CHECK_RTOL = 1e-8
"""Relative slack of the closed-loop check inside the SB10DD search (``hinfnorm`` accuracy)."""
_SB10DD_TOO_SMALL = {5, 6, 7, 8}
"""SB10DD ``info`` codes meaning "not admissible at this γ" (1–4, 9: assumptions/SVD)."""


def discrete_plants(
    orders: tuple[int, ...], seeds: int, *, textbook: bool
) -> list[tuple[str, int, Any, Any]]:
    """``(case, order, P_hinf, P_h2)`` of every discrete case, ZOH-sampled."""
    import control

    from lmi_design.reference_plants import random_plant, sgc_example7

    cases = []
    if textbook:
        zoh = [control.c2d(sgc_example7(ch), SGC7_SAMPLE_TIME_S, "zoh") for ch in ("hinf", "h2")]
        cases.append(("SGC7-zoh", 3, *zoh))
    for order in orders:
        for seed in range(seeds):
            Pd = control.c2d(random_plant(order, 100 * order + seed), RANDOM_SAMPLE_TIME_S, "zoh")
            cases.append((f"rand{order}-{seed}-zoh", order, Pd, Pd))
    return cases


def slicot_discrete_hinf(P: Any, nmeas: int, ncon: int) -> dict[str, Any]:
    """Optimal discrete H∞ level by a checked SB10DD bisection (see the module doc).

    Returns
    -------
    dict
        ``K`` (the controller SB10DD designed at ``level``, the smallest admissible level
        found), ``level``, ``calls`` (SB10DD calls), ``false_successes`` (calls SB10DD reported
        successful whose controller failed the closed-loop check), ``sb10dd_s`` and
        ``check_s`` (time inside SB10DD and in the closed-loop checks [s]).

    Raises
    ------
    slycot.exceptions.SlycotArithmeticError
        SB10DD refuses the plant (its assumptions, ``info`` 1–4 or 9).
    RuntimeError
        No admissible level up to 2⁶⁰.
    """
    import control
    import slycot

    from lmi_design import hinfnorm

    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    args = (A.shape[0], B.shape[1], C.shape[0], ncon, nmeas)
    stats = {"calls": 0, "false_successes": 0, "sb10dd_s": 0.0, "check_s": 0.0}

    def design(gamma: float) -> Any:
        stats["calls"] += 1
        t0 = time.perf_counter()
        try:
            out = slycot.sb10dd(*args, gamma, A, B, C, D)
        except slycot.exceptions.SlycotArithmeticError as exc:
            if exc.info in _SB10DD_TOO_SMALL:
                return None
            raise
        finally:
            stats["sb10dd_s"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        K = control.ss(out[1], out[2], out[3], out[4], P.dt)
        cl = P.lft(K)
        cl_A = np.asarray(cl.A, dtype=float)
        ok = not cl_A.size or np.max(np.abs(np.linalg.eigvals(cl_A))) < 1.0
        # Tight (the norm's own accuracy), not the certificate's 1e-3: a loose check lets
        # the search accept levels below the optimum whose controllers only nearly meet them.
        ok = ok and hinfnorm(cl).norm <= gamma * (1 + _SEARCH_CHECK_RTOL)
        stats["check_s"] += time.perf_counter() - t0
        if not ok:
            stats["false_successes"] += 1
            return None
        return K

    lo, hi = 0.0, 1.0
    K = design(hi)
    while K is None:
        lo, hi = hi, 2.0 * hi
        if hi > 2.0**60:
            raise RuntimeError("SB10DD: no admissible level up to 2^60")
        K = design(hi)
    while hi - lo > SLICOT_BISECTION_RTOL * hi:
        mid = 0.5 * (lo + hi)
        K_mid = design(mid)
        if K_mid is None:
            lo = mid
        else:
            hi, K = mid, K_mid
    return {"K": K, "level": hi, **stats}


def _lmi(row: dict, P: Any, repeats: int, between: Any = None) -> None:
    """Cold and warm discrete LMI designs into ``row``; ``between()`` runs after each warm one
    (the SLICOT call, so both see the same machine load)."""
    from lmi_design import LmiDesignError, certify_hinf
    from lmi_design.lmi_synthesis import hinfsyn_lmi
    from lmi_design.problem_cache import ProblemCache

    cache = ProblemCache(maxsize=4)  # private: cold means empty, warm means this plant's shape
    lmi, cold_s = _time_call(lambda: hinfsyn_lmi(P, 1, 1, cache=cache))
    if isinstance(lmi, LmiDesignError):
        row.update(lmi_error=f"{type(lmi).__name__}: {lmi}", lmi_certified=False)
        return
    if isinstance(lmi, Exception):
        raise lmi
    warm = []
    for _ in range(repeats):
        warm.append(_time_call(lambda: hinfsyn_lmi(P, 1, 1, cache=cache)))
        if between is not None:
            between()
    ok = [(r, t) for r, t in warm if not isinstance(r, Exception)]
    row.update(
        lmi_cold_wall_s=[cold_s],
        lmi_cold_compile_s=[lmi.build_time_s],
        lmi_cold_solve_s=[lmi.solve_time_s],
        lmi_warm_wall_s=[t for _, t in ok],
        lmi_warm_compile_s=[r.build_time_s for r, _ in ok],
        lmi_warm_solve_s=[r.solve_time_s for r, _ in ok],
        lmi_gamma_opt=lmi.gamma_lmi,
        lmi_gamma_certified=lmi.gamma,
        lmi_certified=certify_hinf(P, lmi.K, lmi.gamma_lmi * (1 + 1e-3)).passed,
        lmi_status=lmi.status.value,
        lmi_backoff=lmi.diagnostics.backoff,
        lmi_gamma_proven=lmi.diagnostics.level_proven,
        lmi_warm_gamma_opt=[r.gamma_lmi for r, _ in ok],
        lmi_cold_problems_compiled=lmi.diagnostics.problems_compiled,
        lmi_warm_problems_compiled=[r.diagnostics.problems_compiled for r, _ in ok],
        lmi_rebuild=lmi.diagnostics.rebuild,
        lmi_controller_pole_max_abs=controller_pole_max_abs(lmi.K),
    )


def controller_pole_max_abs(K: Any) -> float:
    """Largest ``|pole|`` of controller ``K`` (continuous: its fastest pole [rad/s]; discrete:
    its largest ``|z|``), ``0`` for a static gain: how far the rebuild ran the poles out."""
    import numpy as np

    A = np.asarray(K.A, dtype=float)
    return float(np.abs(np.linalg.eigvals(A)).max()) if A.size else 0.0


def _riccati(row: dict, P: Any, repeats: int) -> None:
    from lmi_design import certify_hinf, hinfsyn

    runs = [_time_call(lambda: hinfsyn(P, 1, 1, method="riccati")) for _ in range(repeats)]
    ric = runs[0][0]
    row["riccati_wall_s"] = [t for _, t in runs]
    if isinstance(ric, Exception):
        row.update(riccati_error=f"{type(ric).__name__}: {ric}", riccati_certified=False)
        return
    row.update(
        riccati_gamma_opt=ric.gamma_lmi,
        riccati_gamma_certified=ric.gamma,
        riccati_certified=certify_hinf(P, ric.K, ric.gamma_lmi * (1 + 1e-3)).passed,
    )


def _slicot(row: dict, P: Any, repeats: int, runs: list | None = None) -> None:
    """SLICOT's checked SB10DD search into ``row``: the timed ``runs`` given (made alongside
    the warm LMI designs), else ``repeats`` fresh ones."""
    from lmi_design import certify_hinf

    if not runs:
        runs = [_time_call(lambda: slicot_discrete_hinf(P, 1, 1)) for _ in range(repeats)]
    out = runs[0][0]
    row["slicot_wall_s"] = [t for _, t in runs]
    if isinstance(out, Exception):
        row.update(slicot_error=f"{type(out).__name__}: {out}", slicot_certified=False)
        return
    cert = certify_hinf(P, out["K"], out["level"])  # ‖lft(P, K)‖∞ ≤ level·(1 + 1e-3)
    row.update(
        slicot_gamma_bisected=out["level"],
        slicot_gamma_certified=cert.norm,  # recomputed from SLICOT's own closed loop
        slicot_certified=cert.passed,
        slicot_sb10dd_calls=out["calls"],
        slicot_false_successes=out["false_successes"],
        slicot_sb10dd_s=[r["sb10dd_s"] for r, _ in runs if isinstance(r, dict)],
        slicot_check_s=[r["check_s"] for r, _ in runs if isinstance(r, dict)],
    )


def _h2(row: dict, P: Any, repeats: int) -> None:
    from lmi_design import certify_h2, h2syn

    for method in ("lmi", "riccati"):
        runs = [_time_call(lambda m=method: h2syn(P, 1, 1, method=m)) for _ in range(repeats)]
        res = runs[0][0]
        row[f"h2_{method}_wall_s"] = [t for _, t in runs]
        if isinstance(res, Exception):
            row.update(
                {
                    f"h2_{method}_error": f"{type(res).__name__}: {res}",
                    f"h2_{method}_certified": False,
                }
            )
            continue
        row.update(
            {
                f"h2_{method}_opt": res.h2_lmi,
                f"h2_{method}_certified_norm": res.h2,
                f"h2_{method}_certified": certify_h2(P, res.K, res.h2_lmi * (1 + 1e-3)).passed,
            }
        )
    if "h2_lmi_opt" in row and "h2_riccati_opt" in row:
        row["h2_rel_lmi_vs_riccati"] = row["h2_lmi_opt"] / row["h2_riccati_opt"] - 1.0


def measure_discrete(
    name: str, order: int, P: Any, P_h2: Any, *, slicot: bool, repeats: int
) -> dict[str, Any]:
    """Time and check every method on one discrete plant; one JSON-ready row."""
    row: dict[str, Any] = {"case": name, "order": order, "sample_time_s": float(P.dt)}
    slicot_runs: list[tuple[Any, float]] = []

    def slicot_call() -> None:
        slicot_runs.append(_time_call(lambda: slicot_discrete_hinf(P, 1, 1)))

    _lmi(row, P, repeats, between=slicot_call if slicot else None)
    _riccati(row, P, repeats)
    if slicot:
        _slicot(row, P, repeats, runs=slicot_runs)
    ref = row.get("riccati_gamma_opt")
    if ref is not None:
        if "lmi_gamma_opt" in row:
            row["gamma_rel_lmi_vs_riccati"] = row["lmi_gamma_opt"] / ref - 1.0
            row["gamma_rel_proven_vs_riccati"] = row["lmi_gamma_proven"] / ref - 1.0
            row["gamma_rel_certified_vs_riccati"] = row["lmi_gamma_certified"] / ref - 1.0
        if "slicot_gamma_certified" in row:
            row["gamma_rel_slicot_vs_riccati"] = row["slicot_gamma_certified"] / ref - 1.0
    _h2(row, P_h2, repeats)
    return row


def run_discrete(
    *,
    orders: tuple[int, ...] = DEFAULT_DISCRETE_ORDERS,
    seeds: int = 2,
    textbook: bool = True,
    repeats: int = 3,
    slicot: bool = True,
) -> dict[str, Any]:
    """The ``discrete`` section: per-plant rows and per-group summaries."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats: expected an integer >= 1; got {repeats!r}")
    rows = [
        measure_discrete(name, order, P, P_h2, slicot=slicot, repeats=repeats)
        for name, order, P, P_h2 in discrete_plants(orders, seeds, textbook=textbook)
    ]
    return {
        "random_sample_time_s": RANDOM_SAMPLE_TIME_S,
        "sgc7_sample_time_s": SGC7_SAMPLE_TIME_S,
        "slicot_bisection_rtol": SLICOT_BISECTION_RTOL,
        "rows": rows,
        "summary": summarise_discrete(rows),
    }


def _abs_stats(group: list[dict], key: str) -> tuple[float | None, float | None]:
    values = [abs(r[key]) for r in group if key in r]
    return (statistics.median(values), max(values)) if values else (None, None)


def summarise_discrete(rows: list[dict]) -> list[dict]:
    """Per group (a textbook case, or random plants of one order): medians, p99, ratios."""
    out = []
    for label, group in _groups(rows).items():
        cold = _median(group, "lmi_cold_wall_s")
        warm = _median(group, "lmi_warm_wall_s")
        ric = _median(group, "riccati_wall_s")
        sl_t = _median(group, "slicot_wall_s")
        sb = _median(group, "slicot_sb10dd_s")
        h2_lmi = _median(group, "h2_lmi_wall_s")
        h2_ric = _median(group, "h2_riccati_wall_s")
        lmi_med, lmi_max = _abs_stats(group, "gamma_rel_lmi_vs_riccati")
        sl_med, sl_max = _abs_stats(group, "gamma_rel_slicot_vs_riccati")
        _, proven_max = _abs_stats(group, "gamma_rel_proven_vs_riccati")
        _, certified_max = _abs_stats(group, "gamma_rel_certified_vs_riccati")
        h2_med, h2_max = _abs_stats(group, "h2_rel_lmi_vs_riccati")
        out.append(
            {
                **_lmi_summary(label, group),
                "riccati_wall_ms": _ms(ric),
                "riccati_wall_p99_ms": _ms(_p99(group, "riccati_wall_s")),
                "slicot_wall_ms": _ms(sl_t),
                "slicot_wall_p99_ms": _ms(_p99(group, "slicot_wall_s")),
                "slicot_sb10dd_ms": _ms(sb),
                "slicot_check_ms": _ms(_median(group, "slicot_check_s")),
                "lmi_warm_over_sb10dd_time": _ratio(warm, sb),
                "lmi_cold_over_slicot_time": _ratio(cold, sl_t),
                "lmi_warm_over_slicot_time": _ratio(warm, sl_t),
                "lmi_warm_over_riccati_time": _ratio(warm, ric),
                "riccati_over_slicot_time": _ratio(ric, sl_t),
                "gamma_rel_lmi_median": lmi_med,
                "gamma_rel_lmi_max": lmi_max,
                "gamma_rel_proven_max": proven_max,
                "gamma_rel_certified_max": certified_max,
                "gamma_rel_slicot_median": sl_med,
                "gamma_rel_slicot_max": sl_max,
                **_cert_summary(group),
                "h2_lmi_wall_ms": _ms(h2_lmi),
                "h2_lmi_wall_p99_ms": _ms(_p99(group, "h2_lmi_wall_s")),
                "h2_riccati_wall_ms": _ms(h2_ric),
                "h2_riccati_wall_p99_ms": _ms(_p99(group, "h2_riccati_wall_s")),
                "h2_lmi_over_riccati_time": _ratio(h2_lmi, h2_ric),
                "h2_rel_median": h2_med,
                "h2_rel_max": h2_max,
                "cert_h2_lmi": _rate(group, "h2_lmi_certified"),
                "cert_h2_riccati": _rate(group, "h2_riccati_certified"),
            }
        )
    return out


def discrete_table(section: dict) -> str:
    """Plain-text table of the ``discrete`` section."""
    lines = [
        "Discrete H∞ (ZOH-sampled plants), times in ms (medians; p99 over repeats); SLICOT = "
        f"SB10DD level bisection to {SLICOT_BISECTION_RTOL:g} with closed-loop checks "
        "(SB10DD: time inside SB10DD alone); dγ = |γ/γ_Riccati − 1|, SLICOT's γ recomputed "
        "from its closed loop",
        f"{'group':14s} {'N':>2s} {'cold':>8s} {'warm':>7s} {'p99':>7s} {'Ric':>6s} "
        f"{'SLICOT':>8s} {'p99':>8s} {'SB10DD':>7s} {'c/SL':>5s} {'w/SL':>5s} {'w/SB':>6s} "
        f"{'dγ LMI':>8s} {'dγ SL':>8s} "
        f"{'cert L/R/S':>14s}",
    ]
    for s in section["summary"]:
        cert = "/".join(_fmt(s[k], ".2f") for k in ("cert_lmi", "cert_riccati", "cert_slicot"))
        lines.append(
            f"{s['group']:14s} {s['cases']:2d} {_fmt(s['lmi_cold_wall_ms'], '8.1f')} "
            f"{_fmt(s['lmi_warm_wall_ms'], '7.1f')} {_fmt(s['lmi_warm_wall_p99_ms'], '7.1f')} "
            f"{_fmt(s['riccati_wall_ms'], '6.1f')} {_fmt(s['slicot_wall_ms'], '8.1f')} "
            f"{_fmt(s['slicot_wall_p99_ms'], '8.1f')} {_fmt(s['slicot_sb10dd_ms'], '7.1f')} "
            f"{_fmt(s['lmi_cold_over_slicot_time'], '5.2f')} "
            f"{_fmt(s['lmi_warm_over_slicot_time'], '5.2f')} "
            f"{_fmt(s['lmi_warm_over_sb10dd_time'], '6.1f')} "
            f"{_fmt(s['gamma_rel_lmi_max'], '8.1e')} {_fmt(s['gamma_rel_slicot_max'], '8.1e')} "
            f"{cert:>14s}"
        )
    lines += [
        "Discrete H2: LMI vs DARE, times in ms (medians, p99); dν = |ν_LMI/ν_DARE − 1|",
        f"{'group':14s} {'LMI':>8s} {'p99':>8s} {'DARE':>7s} {'p99':>7s} {'L/D':>6s} "
        f"{'dν max':>8s} {'cert L/D':>9s}",
    ]
    for s in section["summary"]:
        cert = "/".join(_fmt(s[k], ".2f") for k in ("cert_h2_lmi", "cert_h2_riccati"))
        lines.append(
            f"{s['group']:14s} {_fmt(s['h2_lmi_wall_ms'], '8.1f')} "
            f"{_fmt(s['h2_lmi_wall_p99_ms'], '8.1f')} {_fmt(s['h2_riccati_wall_ms'], '7.1f')} "
            f"{_fmt(s['h2_riccati_wall_p99_ms'], '7.1f')} "
            f"{_fmt(s['h2_lmi_over_riccati_time'], '6.1f')} {_fmt(s['h2_rel_max'], '8.1e')} "
            f"{cert:>9s}"
        )
    return "\n".join(lines)
