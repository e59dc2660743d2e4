"""The README's two commands and CI stay in step; the packages import without heavy extras."""

from __future__ import annotations

import re
import subprocess
import sys

from tests.conftest import REPO_ROOT


def _readme_commands() -> list[str]:
    text = (REPO_ROOT / "README.md").read_text()
    quickstart = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", quickstart, flags=re.S)


def test_readme_quickstart_has_exactly_two_commands() -> None:
    commands = _readme_commands()
    assert len(commands) == 2, commands
    assert all("\n" not in c for c in commands), "each quickstart command is one line"
    assert "frictionlab reproduce all" in commands[0]
    assert "pytest" in commands[1] and ".[test]" in commands[1]


def test_ci_runs_the_readme_test_command() -> None:
    ci = (REPO_ROOT / ".ci" / "run").read_text()
    assert "grep -E '^python3 -m venv .* pytest' README.md" in ci
    assert re.match(r"^python3 -m venv .* pytest", _readme_commands()[1])


def test_core_packages_do_not_import_optional_heavy_modules() -> None:
    code = (
        "import sys\n"
        "import plants, lmi_design, mpc, controllers, hw_io, viz\n"
        # matplotlib is not checked: python-control itself imports it at import time.
        "bad = [m for m in ('meshcat', 'serial', 'zmq', 'numba', 'distributed') if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"imported at package import time: {out.stdout.strip()}"


def test_cli_help_runs() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "frictionlab", "--help"], capture_output=True, text=True, check=True
    )
    assert "frictionlab" in out.stdout


def test_readme_python_example_runs_and_lmi_matches_riccati() -> None:
    text = (REPO_ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)\n```", text, flags=re.S)
    assert blocks, "the README shows a design example"
    out = subprocess.run(
        [sys.executable, "-c", blocks[0]], capture_output=True, text=True, check=True, timeout=300
    )
    lines = out.stdout.splitlines()
    gamma_lmi, gamma_riccati, gamma_recomputed = (float(v) for v in lines[0].split())
    # Both are certified closed-loop norms at the same suboptimal θ: the optimal levels agree.
    assert gamma_lmi <= 1.0 and gamma_riccati <= 1.0
    assert abs(gamma_lmi - gamma_riccati) <= 1e-2 * gamma_riccati
    assert abs(gamma_recomputed - gamma_lmi) <= 1e-6 * gamma_lmi
    # The example solves cleanly, as its comment says: no inaccurate status, no solver failure
    # logged (it used to return OPTIMAL_INACCURATE with "CLARABEL failed" warnings).
    assert lines[1].split() == ["OPTIMAL", "OPTIMAL"], lines[1]
    assert "# OPTIMAL OPTIMAL" in blocks[0]
    assert "failed" not in out.stderr and "INACCURATE" not in out.stderr, out.stderr


def test_readme_golden_data_paths_exist() -> None:
    text = (REPO_ROOT / "README.md").read_text()
    section = text.split("## Solver regression tests", 1)[1].split("\n## ", 1)[0]
    paths = re.findall(r"`(tests/[^`\s]+)`", section)
    assert "tests/mpc/golden/" in paths and "tests/reference/" in paths, paths
    for path in paths:
        assert (REPO_ROOT / path).exists(), path
    for name in ("hinf_golden.json", "regenerate_hinf.py", "pendulum_golden.json"):
        assert (REPO_ROOT / "tests" / "reference" / name).is_file(), name
    assert list((REPO_ROOT / "tests" / "mpc" / "golden").glob("*.npz"))
    assert (REPO_ROOT / "tests" / "mpc" / "golden" / "make_golden.py").is_file()
    assert "MPC costs and trajectories) per solver" not in section
