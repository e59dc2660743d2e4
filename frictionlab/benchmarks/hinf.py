"""Benchmark: H∞ synthesis by LMI vs Riccati (ours) vs python-control/SLICOT ``hinfsyn``.

Seeded random regular plants of order 4–20 (:func:`lmi_design.reference_plants.random_plant`)
and textbook plants (Scherer–Gahinet–Chilali Example 7; Skogestad–Postlethwaite Example 2.11,
LMI and SLICOT only since D11 ≠ 0). All three methods run on the same plants in the same run.
Reported per order: median wall time of each method (for the LMI also cvxpy compile and
solver time separately), the time ratio LMI / SLICOT, the relative difference of the LMI
optimum to the Riccati optimum (median and max), and the closed-loop certificate pass rate
(stable and ``‖lft(P, K)‖∞ ≤ γ(1 + 1e-3)`` recomputed, with ``γ`` what each method claims).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from typing import Any

DEFAULT_ORDERS = (4, 6, 8, 10, 14, 20)


def _time_call(fn: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    try:
        out = fn()
    except Exception as exc:  # a failed method is a data point, not a crash of the benchmark
        out = exc
    return out, time.perf_counter() - t0


def _measure(name: str, order: int, P: Any, *, riccati: bool, slicot: bool) -> dict:
    import control

    from lmi_design import LmiDesignError, certify_hinf, hinfsyn

    row: dict[str, Any] = {"case": name, "order": order}
    lmi, row["lmi_wall_s"] = _time_call(lambda: hinfsyn(P, 1, 1, method="lmi"))
    if isinstance(lmi, LmiDesignError):
        row.update(lmi_error=type(lmi).__name__, lmi_certified=False)
    elif isinstance(lmi, Exception):
        raise lmi
    else:
        row.update(
            lmi_compile_s=lmi.build_time_s,
            lmi_solve_s=lmi.solve_time_s,
            lmi_gamma_opt=lmi.gamma_lmi,
            lmi_gamma_certified=lmi.gamma,
            lmi_certified=certify_hinf(P, lmi.K, lmi.gamma_lmi * (1 + 1e-3)).passed,
            lmi_status=lmi.status.value,
            lmi_backoff=lmi.diagnostics.backoff,
        )
    if riccati:
        ric, row["riccati_wall_s"] = _time_call(lambda: hinfsyn(P, 1, 1, method="riccati"))
        if isinstance(ric, Exception):
            row.update(riccati_error=type(ric).__name__, riccati_certified=False)
        else:
            row.update(
                riccati_gamma_opt=ric.gamma_lmi,
                riccati_gamma_certified=ric.gamma,
                riccati_certified=certify_hinf(P, ric.K, ric.gamma_lmi * (1 + 1e-3)).passed,
            )
            if "lmi_gamma_opt" in row:
                row["gamma_rel_lmi_vs_riccati"] = row["lmi_gamma_opt"] / ric.gamma_lmi - 1.0
    if slicot:
        out, row["slicot_wall_s"] = _time_call(lambda: control.hinfsyn(P, 1, 1))
        if isinstance(out, Exception):
            row.update(slicot_error=type(out).__name__, slicot_certified=False)
        else:
            K, _, gamma, _ = out
            cert = certify_hinf(P, K, float(gamma) * (1 + 1e-3))
            row.update(
                slicot_gamma_claimed=float(gamma),
                slicot_gamma_certified=cert.norm,
                slicot_certified=cert.passed,
            )
    return row


def run(*, orders: tuple[int, ...] = DEFAULT_ORDERS, seeds: int = 2, textbook: bool = True) -> dict:
    """Measure every case; returns the JSON-ready result with per-row data and summaries."""
    import importlib.util

    from lmi_design.reference_plants import random_plant, sgc_example7, sp_example_2_11

    slicot = importlib.util.find_spec("slycot") is not None
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if textbook:
            rows.append(_measure("SGC7", 3, sgc_example7("hinf"), riccati=True, slicot=slicot))
            rows.append(_measure("SP2.11", 4, sp_example_2_11(), riccati=False, slicot=slicot))
        for order in orders:
            for seed in range(seeds):
                P = random_plant(order, 100 * order + seed)
                rows.append(_measure(f"rand{order}-{seed}", order, P, riccati=True, slicot=slicot))
    return {"slicot_available": slicot, "rows": rows, "summary": _summarise(rows)}


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows if key in r]
    return statistics.median(values) if values else None


def _rate(rows: list[dict], key: str) -> float | None:
    values = [bool(r[key]) for r in rows if key in r]
    return sum(values) / len(values) if values else None


def _summarise(rows: list[dict]) -> list[dict]:
    groups: dict[str, list[dict]] = {}
    for r in rows:
        label = r["case"] if not r["case"].startswith("rand") else f"random n={r['order']}"
        groups.setdefault(label, []).append(r)
    out = []
    for label, group in groups.items():
        lmi_t = _median(group, "lmi_wall_s")
        sl_t = _median(group, "slicot_wall_s")
        rel = [abs(r["gamma_rel_lmi_vs_riccati"]) for r in group if "gamma_rel_lmi_vs_riccati" in r]
        out.append(
            {
                "group": label,
                "cases": len(group),
                "lmi_compile_ms": _ms(_median(group, "lmi_compile_s")),
                "lmi_solve_ms": _ms(_median(group, "lmi_solve_s")),
                "lmi_wall_ms": _ms(lmi_t),
                "riccati_wall_ms": _ms(_median(group, "riccati_wall_s")),
                "slicot_wall_ms": _ms(sl_t),
                "lmi_over_slicot_time": (lmi_t / sl_t) if lmi_t and sl_t else None,
                "gamma_rel_median": statistics.median(rel) if rel else None,
                "gamma_rel_max": max(rel) if rel else None,
                "cert_lmi": _rate(group, "lmi_certified"),
                "cert_riccati": _rate(group, "riccati_certified"),
                "cert_slicot": _rate(group, "slicot_certified"),
            }
        )
    return out


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else 1e3 * seconds


def _fmt(value: Any, spec: str) -> str:
    width = spec.split(".")[0]
    return "-".rjust(int(width) if width.isdigit() else 0) if value is None else format(value, spec)


def _table(result: dict) -> str:
    head = (
        f"{'group':14s} {'N':>2s} {'compile':>8s} {'solve':>8s} {'LMI':>8s} {'Ric':>7s} "
        f"{'SLICOT':>8s} {'LMI/SL':>6s} {'dγ med':>8s} {'dγ max':>8s} "
        f"{'cert L/R/S':>14s}"
    )
    lines = ["H∞ synthesis, times in ms (medians); dγ = |γ_LMI/γ_Riccati − 1|", head]
    for s in result["summary"]:
        cert = "/".join(_fmt(s[k], ".2f") for k in ("cert_lmi", "cert_riccati", "cert_slicot"))
        lines.append(
            f"{s['group']:14s} {s['cases']:2d} {_fmt(s['lmi_compile_ms'], '8.1f')} "
            f"{_fmt(s['lmi_solve_ms'], '8.1f')} {_fmt(s['lmi_wall_ms'], '8.1f')} "
            f"{_fmt(s['riccati_wall_ms'], '7.1f')} {_fmt(s['slicot_wall_ms'], '8.1f')} "
            f"{_fmt(s['lmi_over_slicot_time'], '6.2f')} {_fmt(s['gamma_rel_median'], '8.1e')} "
            f"{_fmt(s['gamma_rel_max'], '8.1e')} {cert:>14s}"
        )
    if not result["slicot_available"]:
        lines.append("slycot not installed: no SLICOT peer")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``frictionlab bench hinf [--json] [--orders 4 6 8] [--seeds N]``."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench hinf", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--orders", type=int, nargs="+", default=list(DEFAULT_ORDERS))
    parser.add_argument("--seeds", type=int, default=2, help="random plants per order")
    parser.add_argument("--no-textbook", action="store_true", help="skip SGC7 and S&P 2.11")
    args = parser.parse_args(argv)
    result = run(orders=tuple(args.orders), seeds=args.seeds, textbook=not args.no_textbook)
    if args.json:
        from frictionlab.output import print_json

        print_json(result)
    else:
        print(_table(result))
    return 0
