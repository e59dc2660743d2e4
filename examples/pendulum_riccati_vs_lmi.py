"""Riccati vs LMI on the pendulum paper's three designs: largest θ, time, certificate.

For each design (tracking, disturbance, combined) the largest weight parameter θ with
‖T_zw‖∞ ≤ 1 is searched twice: with the projected H∞ LMIs (one compiled cvxpy problem, re-solved
per bisection step) and with a Glover–Doyle Riccati design per step. Both controllers are
certified by recomputing the closed loop. Run::

    python examples/pendulum_riccati_vs_lmi.py [--rtol 1e-3] [--design tracking] [--method lmi]

θ* is the bisection's answer; the certified controller is built a little below it, at θ_design
(the "below θ*" column). The LMI search rebuilds the controller at θ*·(1 − b), b = 0.2 %, and
doubles b until the recomputed closed loop certifies (``lmi_design.largest_weight_parameter``).
The LMI tracking design is a singular problem (without the tiny force weight the Riccati method
needs, (A, B1, C2, D21) has a zero at s = 0), so close to θ* the reconstruction from X, Y is
ill-conditioned (cond(I − XY) ≈ 1e9): there the rebuilds at 0.2 % and 0.4 % below θ* give no
stable controller and it is certified 0.8 % below. The table says how many rebuilds failed and
why, instead of a wall of solver warnings (``--verbose`` shows those).
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from dataclasses import dataclass

from frictionlab.reproductions.pendulum import DESIGNS, find_design
from lmi_design.errors import LmiDesignError

#: The logger whose INFO records name each failed controller rebuild of the search.
SEARCH_LOGGER = "lmi_design.search"


class FailedRebuilds(logging.Handler):
    """Collects the search's "design at θ = … failed (…); backing off ×k" records (INFO: a
    failed rebuild near θ* is expected on singular plants and handled by backing off).

    Attributes
    ----------
    records : list of (float, str)
        θ of each failed rebuild and the reason the search gave.
    """

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self.records: list[tuple[float, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        args = record.args if isinstance(record.args, tuple) else ()
        if str(record.msg).startswith("design at θ = ") and len(args) >= 2:
            theta, reason = args[:2]
            if isinstance(theta, (int, float)):
                self.records.append((float(theta), str(reason)))


@dataclass(frozen=True)
class Row:
    """One (design, method) result of the comparison.

    Attributes
    ----------
    design, method : str
    theta : float or None
        θ* of the bisection [rad/s, or N for the disturbance design].
    theta_design : float or None
        θ at which the certified controller was built (same unit).
    closed_loop_norm : float or None
        Recomputed ‖T_zw‖∞ of that controller.
    certified : bool
    order : int or None
        Controller order.
    steps : int
        Bisection steps.
    time_s : float
        Wall time of the search [s].
    path : str
        How the search solved (``parametric``, ``riccati``, …) or the error's name.
    failed_rebuilds : tuple of (float, str)
        Controller rebuilds nearer θ* that gave no certified controller: θ and reason.
    """

    design: str
    method: str
    theta: float | None
    theta_design: float | None
    closed_loop_norm: float | None
    certified: bool
    order: int | None
    steps: int
    time_s: float
    path: str
    failed_rebuilds: tuple[tuple[float, str], ...] = ()

    @property
    def below_theta_star(self) -> float | None:
        """``1 − θ_design/θ*``, the certification's back-off (None without a design)."""
        if self.theta is None or self.theta_design is None:
            return None
        return 1.0 - self.theta_design / self.theta


def compare(design: str, method: str, rtol: float) -> Row:
    """Search one design with one method and collect what the search had to do."""
    failed = FailedRebuilds()
    logger = logging.getLogger(SEARCH_LOGGER)
    level = logger.level
    if not logger.isEnabledFor(logging.INFO):
        logger.setLevel(logging.INFO)  # the records exist only if the logger passes INFO
    logger.addHandler(failed)
    t0 = time.perf_counter()
    try:
        res = find_design(design, method=method, rtol=rtol)  # type: ignore[arg-type]
    except LmiDesignError as exc:
        return Row(
            design, method, None, None, None, False, None, 0,
            time.perf_counter() - t0, type(exc).__name__, tuple(failed.records),
        )  # fmt: skip
    finally:
        logger.removeHandler(failed)
        logger.setLevel(level)
    return Row(
        design=design,
        method=method,
        theta=res.theta,
        theta_design=res.theta_design,
        closed_loop_norm=res.closed_loop_norm,
        certified=res.certified,
        order=int(res.controller.nstates) if res.controller is not None else None,
        steps=res.iterations,
        time_s=time.perf_counter() - t0,
        path=res.path.value,
        failed_rebuilds=tuple(failed.records),
    )


def _fmt(value: float | None, spec: str = ".5g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return format(value, spec)


HEADER = (
    f"{'design':<12} {'method':<8} {'theta*':>10} {'theta_d':>10} {'below':>7} {'|T|inf':>8} "
    f"{'cert':>5} {'order':>5} {'steps':>5} {'time [s]':>9}  note"
)


def format_row(row: Row) -> str:
    """One table line; the note names the failed rebuilds nearer θ*, if any."""
    below = row.below_theta_star
    note = row.path
    if row.failed_rebuilds:
        thetas = ", ".join(f"{t:.6g}" for t, _ in row.failed_rebuilds)
        n = len(row.failed_rebuilds)
        note += (
            f"; {n} rebuild{'s' if n > 1 else ''} nearer θ* failed (θ = {thetas}: "
            f"{row.failed_rebuilds[-1][1]})"
        )
    return (
        f"{row.design:<12} {row.method:<8} {_fmt(row.theta):>10} {_fmt(row.theta_design):>10} "
        f"{(_fmt(100 * below, '.2f') + ' %') if below is not None else '—':>7} "
        f"{_fmt(row.closed_loop_norm, '.4f'):>8} {'yes' if row.certified else 'no':>5} "
        f"{row.order if row.order is not None else '—':>5} {row.steps:>5} "
        f"{row.time_s:>9.2f}  {note}"
    )


def main(argv: list[str] | None = None) -> int:
    """Print one row per (design, method): θ*, θ_design, certified ‖T‖∞, order, steps, time."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--rtol", type=float, default=1e-3, help="relative precision of θ")
    parser.add_argument(
        "--design", choices=DESIGNS, action="append", help="only this design (repeatable)"
    )
    parser.add_argument(
        "--method", choices=("lmi", "riccati"), action="append", help="only this method"
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="show the library logs")
    args = parser.parse_args(argv)
    # The failed rebuilds are summarised in the table; the solver's own warnings about them
    # (one per back-off level) are shown with --verbose.
    logging.basicConfig(level=logging.INFO if args.verbose else logging.ERROR)
    search_logger = logging.getLogger(SEARCH_LOGGER)
    search_logger.setLevel(logging.INFO if args.verbose else logging.WARNING)
    search_logger.propagate = args.verbose
    print(HEADER)
    print("-" * len(HEADER))
    for design in args.design or DESIGNS:
        for method in args.method or ("lmi", "riccati"):
            print(format_row(compare(design, method, args.rtol)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
