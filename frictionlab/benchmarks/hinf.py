"""Benchmark: H∞ synthesis by LMI vs Riccati (ours) vs python-control/SLICOT ``hinfsyn``.

Seeded random regular plants of order 4–20 (:func:`lmi_design.reference_plants.random_plant`)
and textbook plants (Scherer–Gahinet–Chilali Example 7; Skogestad–Postlethwaite Example 2.11,
LMI and SLICOT only since D11 ≠ 0). All three methods run on the same plants in the same run.

The LMI path keeps its compiled cvxpy problems in a cache keyed by shape, so it is timed twice:
**cold** (an empty cache: problems built and compiled, what a first design costs) and **warm**
(``--repeats`` further designs of the same plant with the cache filled, what a design loop,
a weight search or a second plant of that shape costs). For each, build/compile time (problem
construction, cvxpy compilation or parameter update) and backend solve time are reported
separately. SLICOT is timed ``--repeats`` times as well, in the same run, each call alternating
with a warm LMI design (both see the same machine load).

Reported per order: medians (and p99 over all repeats of the group) of each method's wall time,
the time ratios LMI / SLICOT cold and warm, the relative differences to the Riccati optimum
(median and max) and the closed-loop certificate pass rate (stable and
``‖lft(P, K)‖∞ ≤ γ(1 + 1e-3)`` recomputed, with ``γ`` what each method claims).  The machine
may be shared: only ratios against the peer measured in the same run mean much.

Which γ is compared: the peer is our Riccati bisection (``method="riccati"``, bisected to
~1e-9 relative; SLICOT's claimed γ agrees with it to ~1e-10 on these plants, reported as
``gamma_rel_slicot_vs_riccati``, though its controllers often fail the certificate).  Three LMI
numbers are compared with it: the solver's optimal level (``gamma_rel_lmi_vs_riccati``, not a
bound: an inaccurate solve can put it on either side), the level its ``X, Y`` prove when
re-checked in double precision (``gamma_rel_proven_vs_riccati``,
:func:`lmi_design.level_check.proven_level`; an upper bound, ``null`` in JSON when that solve
proves none), and the certified closed-loop norm of the rebuilt controller
(``gamma_rel_certified_vs_riccati``: what a user gets, including the back-off).

Opt-in discrete-time section (``--discrete``, or ``--discrete-only``; JSON key ``discrete``):
ZOH-sampled random plants and SGC Example 7, discrete LMI cold/warm vs our discrete Riccati vs
SLICOT SB10DD, and discrete H2 by LMI vs DARE; see :mod:`frictionlab.benchmarks.hinf_discrete`.

``--rebuild lmi|explicit`` fixes the controller rebuild for the run (the LMI one, or the closed
form of :mod:`lmi_design.explicit_controller` first; default: the library's); every row records
``lmi_rebuild`` and ``lmi_controller_pole_max_abs`` (fastest controller pole [rad/s], discrete:
largest ``|z|``), the summaries the largest of those and the fraction rebuilt in closed form.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time
import warnings
from typing import Any

import numpy as np

DEFAULT_ORDERS = (4, 6, 8, 10, 14, 20)
DEFAULT_DISCRETE_ORDERS = (4, 6, 10)
"""Orders of the discrete section's random plants (ZOH samples of the continuous ones)."""


def _time_call(fn: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    try:
        out = fn()
    except Exception as exc:  # a failed method is a data point, not a crash of the benchmark
        out = exc
    return out, time.perf_counter() - t0


def _lmi_timings(prefix: str, results: list[tuple[Any, float]]) -> dict[str, Any]:
    ok = [(r, t) for r, t in results if not isinstance(r, Exception)]
    if not ok:
        return {}
    return {
        f"{prefix}_wall_s": [t for _, t in ok],
        f"{prefix}_compile_s": [r.build_time_s for r, _ in ok],
        f"{prefix}_solve_s": [r.solve_time_s for r, _ in ok],
    }


def _measure(name: str, order: int, P: Any, *, riccati: bool, slicot: bool, repeats: int) -> dict:
    import control

    from frictionlab.benchmarks.hinf_discrete import controller_pole_max_abs
    from lmi_design import LmiDesignError, certify_hinf, hinfsyn
    from lmi_design.lmi_synthesis import hinfsyn_lmi
    from lmi_design.problem_cache import ProblemCache

    row: dict[str, Any] = {"case": name, "order": order}
    cache = ProblemCache(maxsize=4)  # private: cold means empty, warm means this plant's shape
    lmi, cold_s = _time_call(lambda: hinfsyn_lmi(P, 1, 1, cache=cache))
    if isinstance(lmi, Exception) and not isinstance(lmi, LmiDesignError):
        raise lmi
    lmi_ok = not isinstance(lmi, Exception)
    # Warm LMI designs and SLICOT calls alternate, so both see the same (shared) machine load.
    warm: list[tuple[Any, float]] = []
    runs: list[tuple[Any, float]] = []
    for _ in range(repeats):
        if lmi_ok:
            warm.append(_time_call(lambda: hinfsyn_lmi(P, 1, 1, cache=cache)))
        if slicot:
            runs.append(_time_call(lambda: control.hinfsyn(P, 1, 1)))
    if not lmi_ok:
        row.update(lmi_error=type(lmi).__name__, lmi_certified=False)
    else:
        row.update(_lmi_timings("lmi_cold", [(lmi, cold_s)]))
        row.update(_lmi_timings("lmi_warm", warm))
        row.update(
            lmi_gamma_opt=lmi.gamma_lmi,
            lmi_gamma_certified=lmi.gamma,
            lmi_certified=certify_hinf(P, lmi.K, lmi.gamma_lmi * (1 + 1e-3)).passed,
            lmi_status=lmi.status.value,
            lmi_backoff=lmi.diagnostics.backoff,
            lmi_level_refinements=lmi.diagnostics.level_refinements,
            lmi_gamma_proven=lmi.diagnostics.level_proven,
            lmi_warm_gamma_opt=[r.gamma_lmi for r, _ in warm if not isinstance(r, Exception)],
            lmi_cold_problems_compiled=lmi.diagnostics.problems_compiled,
            lmi_warm_problems_compiled=[
                r.diagnostics.problems_compiled for r, _ in warm if not isinstance(r, Exception)
            ],
            lmi_rebuild=lmi.diagnostics.rebuild,
            lmi_controller_pole_max_abs=controller_pole_max_abs(lmi.K),
        )
    if riccati:
        ric, ric_s = _time_call(lambda: hinfsyn(P, 1, 1, method="riccati"))
        row["riccati_wall_s"] = [ric_s]
        if isinstance(ric, Exception):
            row.update(riccati_error=type(ric).__name__, riccati_certified=False)
        else:
            row.update(
                riccati_gamma_opt=ric.gamma_lmi,
                riccati_gamma_certified=ric.gamma,
                riccati_certified=certify_hinf(P, ric.K, ric.gamma_lmi * (1 + 1e-3)).passed,
            )
            if "lmi_gamma_opt" in row:
                ref = ric.gamma_lmi
                row["gamma_rel_lmi_vs_riccati"] = row["lmi_gamma_opt"] / ref - 1.0
                row["gamma_rel_proven_vs_riccati"] = row["lmi_gamma_proven"] / ref - 1.0
                row["gamma_rel_certified_vs_riccati"] = row["lmi_gamma_certified"] / ref - 1.0
    if slicot:
        out = runs[0][0]
        row["slicot_wall_s"] = [t for _, t in runs]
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
            if "riccati_gamma_opt" in row:
                row["gamma_rel_slicot_vs_riccati"] = float(gamma) / row["riccati_gamma_opt"] - 1.0
    return row


def run(
    *,
    orders: tuple[int, ...] = DEFAULT_ORDERS,
    seeds: int = 2,
    textbook: bool = True,
    repeats: int = 3,
    discrete_orders: tuple[int, ...] | None = None,
    continuous: bool = True,
    explicit: bool | None = None,
) -> dict:
    """Measure every case; returns the JSON-ready result with per-row data and summaries.

    ``discrete_orders`` (e.g. :data:`~frictionlab.benchmarks.hinf_discrete.DEFAULT_DISCRETE_ORDERS`)
    adds the discrete section under the key ``discrete`` (``None``: no discrete section);
    ``continuous=False`` skips the continuous rows (``rows`` and ``summary`` are then empty).
    ``explicit`` sets :data:`lmi_design.lmi_synthesis.EXPLICIT_REBUILD` for the run (closed-form
    rebuild first; ``None``: the library default), restored afterwards.
    """
    from lmi_design import lmi_synthesis

    default = lmi_synthesis.EXPLICIT_REBUILD
    if explicit is not None:
        lmi_synthesis.EXPLICIT_REBUILD = bool(explicit)
    try:
        result = _run(orders, seeds, textbook, repeats, discrete_orders, continuous)
    finally:
        lmi_synthesis.EXPLICIT_REBUILD = default
    result["explicit_rebuild"] = lmi_synthesis.EXPLICIT_REBUILD if explicit is None else explicit
    return result


def _run(
    orders: tuple[int, ...],
    seeds: int,
    textbook: bool,
    repeats: int,
    discrete_orders: tuple[int, ...] | None,
    continuous: bool,
) -> dict:
    """:func:`run` with the rebuild default already set."""
    from lmi_design.reference_plants import random_plant, sgc_example7, sp_example_2_11

    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats: expected an integer >= 1; got {repeats!r}")
    slicot = importlib.util.find_spec("slycot") is not None
    rows = []
    kw: dict[str, Any] = {"slicot": slicot, "repeats": repeats}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if textbook and continuous:
            rows.append(_measure("SGC7", 3, sgc_example7("hinf"), riccati=True, **kw))
            # D11 ≠ 0: the Riccati path uses the general (ZDG Thm 17.1) formulas.
            rows.append(_measure("SP2.11", 4, sp_example_2_11(), riccati=True, **kw))
        for order in orders if continuous else ():
            for seed in range(seeds):
                P = random_plant(order, 100 * order + seed)
                rows.append(_measure(f"rand{order}-{seed}", order, P, riccati=True, **kw))
        discrete = None
        if discrete_orders is not None:
            from frictionlab.benchmarks.hinf_discrete import run_discrete

            discrete = run_discrete(
                orders=tuple(discrete_orders), seeds=seeds, textbook=textbook, **kw
            )
    result = {
        "slicot_available": slicot,
        "repeats": repeats,
        "environment": _environment(),
        "rows": rows,
        "summary": _summarise(rows),
    }
    if discrete is not None:
        result["discrete"] = discrete
    return result


def _environment() -> dict[str, Any]:
    """What the timings depend on besides the code: cores, BLAS threads, load, versions.

    SLICOT (through NumPy's BLAS) suffers much more than the LMI path from oversubscribed
    BLAS threads on a loaded machine: measured on a shared 2-core box, ``OPENBLAS_NUM_THREADS=1``
    made SLICOT 10–50× faster (order 10 to order 4) while the LMI path barely changed.
    """
    import os
    from importlib.metadata import version

    env = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    versions = {pkg: version(pkg) for pkg in ("cvxpy", "clarabel", "control", "slycot")
                if importlib.util.find_spec(pkg) is not None}  # fmt: skip
    return {"cpu_count": os.cpu_count(), "load_1min": load, **env, "versions": versions}


def _samples(rows: list[dict], key: str) -> list[float]:
    return [v for r in rows for v in r.get(key, [])]


def _median(rows: list[dict], key: str) -> float | None:
    """Median over the group of each row's median sample."""
    values = [statistics.median(r[key]) for r in rows if r.get(key)]
    return statistics.median(values) if values else None


def _p99(rows: list[dict], key: str) -> float | None:
    values = _samples(rows, key)
    return float(np.percentile(values, 99)) if values else None


def _rate(rows: list[dict], key: str) -> float | None:
    values = [bool(r[key]) for r in rows if key in r]
    return sum(values) / len(values) if values else None


def _ratio(num: float | None, den: float | None) -> float | None:
    return num / den if num and den else None


def _groups(rows: list[dict]) -> dict[str, list[dict]]:
    """Rows by group: a textbook case by name, random plants by order (first-seen order)."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        label = r["case"] if not r["case"].startswith("rand") else f"random n={r['order']}"
        groups.setdefault(label, []).append(r)
    return groups


def _lmi_summary(label: str, group: list[dict]) -> dict:
    """The group's name and size and its LMI timings [ms], the first keys of every summary;
    the largest controller ``|pole|`` and the fraction rebuilt in closed form."""
    poles = [r["lmi_controller_pole_max_abs"] for r in group if "lmi_controller_pole_max_abs" in r]
    return {
        "group": label,
        "cases": len(group),
        "lmi_cold_compile_ms": _ms(_median(group, "lmi_cold_compile_s")),
        "lmi_cold_solve_ms": _ms(_median(group, "lmi_cold_solve_s")),
        "lmi_cold_wall_ms": _ms(_median(group, "lmi_cold_wall_s")),
        "lmi_warm_compile_ms": _ms(_median(group, "lmi_warm_compile_s")),
        "lmi_warm_solve_ms": _ms(_median(group, "lmi_warm_solve_s")),
        "lmi_warm_wall_ms": _ms(_median(group, "lmi_warm_wall_s")),
        "lmi_warm_wall_p99_ms": _ms(_p99(group, "lmi_warm_wall_s")),
        "lmi_controller_pole_max_abs": max(poles) if poles else None,
        "lmi_rebuild_explicit": _rate(
            [{"x": r.get("lmi_rebuild") == "explicit"} for r in group if "lmi_rebuild" in r], "x"
        ),
    }


def _cert_summary(group: list[dict]) -> dict:
    """The group's certified fractions of the LMI, Riccati and SLICOT H∞ designs."""
    return {
        "cert_lmi": _rate(group, "lmi_certified"),
        "cert_riccati": _rate(group, "riccati_certified"),
        "cert_slicot": _rate(group, "slicot_certified"),
    }


def _summarise(rows: list[dict]) -> list[dict]:
    out = []
    for label, group in _groups(rows).items():
        cold = _median(group, "lmi_cold_wall_s")
        warm = _median(group, "lmi_warm_wall_s")
        sl_t = _median(group, "slicot_wall_s")
        rel = _abs_values(group, "gamma_rel_lmi_vs_riccati")
        proven = _abs_values(group, "gamma_rel_proven_vs_riccati")
        certified = _abs_values(group, "gamma_rel_certified_vs_riccati")
        slicot_rel = _abs_values(group, "gamma_rel_slicot_vs_riccati")
        out.append(
            {
                **_lmi_summary(label, group),
                "riccati_wall_ms": _ms(_median(group, "riccati_wall_s")),
                "slicot_wall_ms": _ms(sl_t),
                "slicot_wall_p99_ms": _ms(_p99(group, "slicot_wall_s")),
                "lmi_cold_over_slicot_time": _ratio(cold, sl_t),
                "lmi_warm_over_slicot_time": _ratio(warm, sl_t),
                "gamma_rel_median": statistics.median(rel) if rel else None,
                "gamma_rel_max": max(rel) if rel else None,
                "gamma_rel_proven_median": statistics.median(proven) if proven else None,
                "gamma_rel_proven_max": max(proven) if proven else None,
                "gamma_rel_certified_median": statistics.median(certified) if certified else None,
                "gamma_rel_certified_max": max(certified) if certified else None,
                "gamma_rel_slicot_claimed_max": max(slicot_rel) if slicot_rel else None,
                **_cert_summary(group),
            }
        )
    return out


def _abs_values(rows: list[dict], key: str) -> list[float]:
    """``|row[key]|`` over the rows that have it."""
    return [abs(r[key]) for r in rows if key in r]


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else 1e3 * seconds


def _fmt(value: Any, spec: str) -> str:
    width = spec.split(".")[0]
    return "-".rjust(int(width) if width.isdigit() else 0) if value is None else format(value, spec)


def _table(result: dict) -> str:
    head = (
        f"{'group':14s} {'N':>2s} {'cold':>8s} {'(comp':>7s} {'solve)':>7s} {'warm':>7s} "
        f"{'(comp':>6s} {'solve)':>7s} {'p99':>7s} {'Ric':>6s} {'SLICOT':>8s} {'p99':>8s} "
        f"{'c/SL':>5s} {'w/SL':>5s} {'dγ med':>8s} {'dγ max':>8s} {'prov max':>8s} "
        f"{'cert max':>8s} {'SL claim':>8s} {'cert L/R/S':>14s}"
    )
    lines = [
        "H∞ synthesis, times in ms (medians; p99 over repeats); cold = empty problem cache, "
        "warm = cached",
        "dγ = |γ/γ_Riccati − 1| against our Riccati bisection: of the LMI solver's level (dγ), "
        "of the level its X, Y prove (prov), of the certified closed loop of the rebuilt K "
        "(cert, includes the back-off), and of SLICOT's claimed γ (SL claim: max, either side)",
        head,
    ]
    for s in result["summary"]:
        cert = "/".join(_fmt(s[k], ".2f") for k in ("cert_lmi", "cert_riccati", "cert_slicot"))
        lines.append(
            f"{s['group']:14s} {s['cases']:2d} {_fmt(s['lmi_cold_wall_ms'], '8.1f')} "
            f"{_fmt(s['lmi_cold_compile_ms'], '7.1f')} {_fmt(s['lmi_cold_solve_ms'], '7.1f')} "
            f"{_fmt(s['lmi_warm_wall_ms'], '7.1f')} {_fmt(s['lmi_warm_compile_ms'], '6.1f')} "
            f"{_fmt(s['lmi_warm_solve_ms'], '7.1f')} {_fmt(s['lmi_warm_wall_p99_ms'], '7.1f')} "
            f"{_fmt(s['riccati_wall_ms'], '6.1f')} {_fmt(s['slicot_wall_ms'], '8.1f')} "
            f"{_fmt(s['slicot_wall_p99_ms'], '8.1f')} "
            f"{_fmt(s['lmi_cold_over_slicot_time'], '5.2f')} "
            f"{_fmt(s['lmi_warm_over_slicot_time'], '5.2f')} "
            f"{_fmt(s['gamma_rel_median'], '8.1e')} {_fmt(s['gamma_rel_max'], '8.1e')} "
            f"{_fmt(s['gamma_rel_proven_max'], '8.1e')} "
            f"{_fmt(s['gamma_rel_certified_max'], '8.1e')} "
            f"{_fmt(s['gamma_rel_slicot_claimed_max'], '8.1e')} {cert:>14s}"
        )
    if not result["slicot_available"]:
        lines.append("slycot not installed: no SLICOT peer")
    env = result["environment"]
    lines.append(
        f"{env['cpu_count']} cores, load {env['load_1min']}, OPENBLAS_NUM_THREADS="
        f"{env['OPENBLAS_NUM_THREADS']}: a shared machine makes absolute times noisy; compare "
        "the ratios (same run)"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``frictionlab bench hinf [--json] [--orders 4 6 8] [--seeds N]
    [--discrete | --discrete-only] [--discrete-orders 4 6 10]``."""
    parser = argparse.ArgumentParser(
        prog="frictionlab bench hinf", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--orders", type=int, nargs="+", default=list(DEFAULT_ORDERS))
    parser.add_argument("--seeds", type=int, default=2, help="random plants per order")
    parser.add_argument("--no-textbook", action="store_true", help="skip SGC7 and S&P 2.11")
    parser.add_argument(
        "--repeats", type=int, default=3, help="warm LMI and SLICOT designs per plant (≥ 1)"
    )
    parser.add_argument(
        "--discrete", action="store_true", help="add the discrete-time section (ZOH plants)"
    )
    parser.add_argument(
        "--discrete-only", action="store_true", help="run only the discrete-time section"
    )
    parser.add_argument(
        "--discrete-orders", type=int, nargs="+", default=list(DEFAULT_DISCRETE_ORDERS),
        help="orders of the discrete random plants",
    )  # fmt: skip
    parser.add_argument(
        "--rebuild", choices=("default", "lmi", "explicit"), default="default",
        help="controller rebuild: the LMI, the closed form first, or the library default",
    )  # fmt: skip
    args = parser.parse_args(argv)
    discrete = args.discrete or args.discrete_only
    result = run(
        orders=tuple(args.orders),
        seeds=args.seeds,
        textbook=not args.no_textbook,
        repeats=args.repeats,
        discrete_orders=tuple(args.discrete_orders) if discrete else None,
        continuous=not args.discrete_only,
        explicit={"default": None, "lmi": False, "explicit": True}[args.rebuild],
    )
    if args.json:
        from frictionlab.output import print_json

        print_json(result)
    else:
        if not args.discrete_only:
            print(_table(result))
        if discrete:
            from frictionlab.benchmarks.hinf_discrete import discrete_table

            print(discrete_table(result["discrete"]))
    return 0
