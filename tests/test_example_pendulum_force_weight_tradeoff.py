"""examples/pendulum_force_weight_tradeoff.py shows the trade-off its docstring claims.

Review finding: with the old default ``--rtol 1e-2`` every row up to W_f = 3 printed the same
bisection bracket end (θ* = 0.03049), so the table showed no trade-off. With the default
(1e-3) the rows must show: θ* flat to within the precision up to W_f = 1 while the force-step
excursion falls by more than 30×, then θ* drops at W_f = 10 by more than the precision.
"""

from __future__ import annotations

import importlib.util
import sys

from tests.conftest import REPO_ROOT


def _example():
    path = REPO_ROOT / "examples" / "pendulum_force_weight_tradeoff.py"
    spec = importlib.util.spec_from_file_location("pendulum_force_weight_tradeoff", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_default_precision_resolves_the_trade_off(capsys) -> None:
    assert _example().main(["--weights", "0", "1", "10"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("θ* to a relative precision of 0.001")
    rows = {float(r.split()[0]): [float(v) for v in r.split()[1:]] for r in lines[3:6]}
    rtol = 1e-3
    theta = {wf: row[0] for wf, row in rows.items()}
    excursion = {wf: row[3] for wf, row in rows.items()}  # mm/N
    assert abs(theta[1.0] / theta[0.0] - 1) <= 2 * rtol  # the paper's "θ barely drops"
    assert excursion[0.0] / excursion[1.0] > 30  # ... while the excursion falls (paper: 30×)
    assert theta[10.0] / theta[0.0] < 1 - 10 * rtol  # a heavy force weight costs bandwidth
    assert rows[1.0][1] == round(theta[1.0] / theta[0.0], 4)  # the printed ratio column
    assert lines[6].startswith("trade-off: from W_f = 0 to 10")
