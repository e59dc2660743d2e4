"""The report's ``index.html``: one self-contained page (inline CSS, figures as PNG data URIs).

Only the replays are separate files (each carries meshcat's viewer); the page links to them
relatively, so the report directory can be moved or zipped as a whole.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from frictionlab.report_environment import Environment
from frictionlab.report_tables import (
    comparison_rows,
    detail_rows,
    format_value,
    riccati_vs_lmi_rows,
)

if TYPE_CHECKING:
    from frictionlab.report import ReproductionOutcome
    from frictionlab.report_assets import Asset

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6rem; } h2 { margin-top: 2.5rem; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ddd; padding: 0.25rem 0.55rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.ok { color: #17742c; font-weight: 600; } .failed { color: #b00020; font-weight: 600; }
.unavailable { color: #8a6d00; font-weight: 600; }
.holds-yes { background: #e8f5e9; } .holds-no { background: #fdecea; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: #555; }
pre { background: #f7f7f7; padding: 0.6rem; overflow-x: auto; font-size: 0.8rem; }
"""


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _table(
    header: Sequence[str], rows: Sequence[Sequence[str]], classes: Sequence[str] = ()
) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = []
    for i, row in enumerate(rows):
        cls = f' class="{classes[i]}"' if i < len(classes) and classes[i] else ""
        body.append(f"<tr{cls}>" + "".join(row) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _cell(value: Any, numeric: bool = False) -> str:
    return (
        f'<td class="num">{_e(format_value(value))}</td>'
        if numeric
        else f"<td>{_e(format_value(value))}</td>"
    )


def comparison_table(result: Mapping[str, Any]) -> str:
    """The paper's numbers beside ours, one row per quantity."""
    rows = comparison_rows(result)
    if not rows:
        return "<p>This reproduction reports no comparison rows.</p>"
    cells = [
        [
            _cell(r["quantity"]),
            _cell(r["paper"], True),
            _cell(r["ours"], True),
            _cell(r["unit"]),
            _cell(r["holds"]),
            _cell(r["note"]),
        ]
        for r in rows
    ]
    classes = [{True: "holds-yes", False: "holds-no"}.get(r["holds"], "") for r in rows]
    return _table(("quantity", "paper", "ours", "unit", "holds", "note"), cells, classes)


def methods_table(result: Mapping[str, Any]) -> str:
    """Riccati beside LMI for every quantity both produced (empty string if none)."""
    rows = riccati_vs_lmi_rows(result)
    if not rows:
        return ""
    cells = [
        [
            _cell(r.quantity),
            _cell(r.lmi, True),
            _cell(r.riccati, True),
            _cell(r.relative_difference, True),
        ]
        for r in rows
    ]
    return "<h3>Riccati beside LMI</h3>" + _table(
        ("quantity", "LMI", "Riccati", "|Riccati − LMI| / |LMI|"), cells
    )


def details_table(result: Mapping[str, Any]) -> str:
    """All scalar results, flattened."""
    rows = detail_rows(result)
    if not rows:
        return ""
    cells = [[_cell(k), _cell(v, isinstance(v, int | float))] for k, v in rows]
    return (
        "<details><summary>All scalar results</summary>"
        + _table(("key", "value"), cells)
        + "</details>"
    )


def _figure_html(asset: Asset, directory: Path) -> str:
    data = base64.b64encode((directory / asset.path).read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{_e(asset.key)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{_e(asset.caption)} ({_e(asset.path)})</figcaption></figure>"
    )


def _outcome_html(outcome: ReproductionOutcome, assets: Sequence[Asset], directory: Path) -> str:
    from frictionlab.report import OutcomeStatus

    r = outcome.reproduction
    status = outcome.status.value
    parts = [
        f'<h2 id="{_e(r.name)}">{_e(r.title)}</h2>',
        f'<p>Status: <span class="{status}">{_e(status)}</span>'
        + (f" — {outcome.duration_s:.1f} s" if outcome.duration_s else "")
        + f" — <code>{_e(r.module)}</code></p>",
    ]
    if outcome.status is OutcomeStatus.UNAVAILABLE:
        parts.append(f"<p>Reproduction {_e(r.name)} not available: {_e(outcome.error)}.</p>")
        return "\n".join(parts)
    if outcome.status is OutcomeStatus.FAILED:
        parts.append(f"<p>Reproduction {_e(r.name)} failed: {_e(outcome.error)}</p>")
        parts.append(f"<pre>{_e(outcome.traceback)}</pre>")
        return "\n".join(parts)
    parts.append("<h3>Paper beside ours</h3>" + comparison_table(outcome.result))
    parts.append(methods_table(outcome.result))
    parts.append(details_table(outcome.result))
    replays = [a for a in assets if a.kind == "replay"]
    if replays:
        links = "".join(
            f'<li><a href="{_e(a.path)}">{_e(a.key.replace("_", " "))}</a> ({_e(a.caption)})</li>'
            for a in replays
        )
        parts.append(
            "<h3>3-D replays</h3><p>Static meshcat pages (open in a browser; no server or "
            f"network needed):</p><ul>{links}</ul>"
        )
    for asset in assets:
        if asset.kind == "figure":
            parts.append(_figure_html(asset, directory))
    return "\n".join(p for p in parts if p)


def environment_html(env: Environment) -> str:
    """The environment section."""
    rows = [
        [_cell("date (UTC)"), _cell(env.date_utc)],
        [_cell("python"), _cell(env.python)],
        [_cell("platform"), _cell(env.platform)],
        [_cell("machine"), _cell(env.machine)],
        [_cell("logical CPUs"), _cell(env.cpu_count)],
    ]
    packages = [[_cell(name), _cell(version)] for name, version in env.packages.items()]
    return (
        '<h2 id="environment">Environment</h2>'
        + _table(("", ""), rows)
        + _table(("package", "version"), packages)
    )


def render_index(
    outcomes: Sequence[ReproductionOutcome],
    assets: Mapping[str, Sequence[Asset]],
    environment: Environment,
    directory: Path,
    *,
    quick: bool,
    problems: Sequence[str] = (),
) -> str:
    """The whole ``index.html``."""
    overview_rows = [
        [
            f'<td><a href="#{_e(o.reproduction.name)}">{_e(o.reproduction.name)}</a></td>',
            f'<td class="{o.status.value}">{_e(o.status.value)}</td>',
            _cell(o.duration_s or None, True),
            _cell(o.error or ""),
        ]
        for o in outcomes
    ]
    sections = [_outcome_html(o, assets.get(o.reproduction.name, ()), directory) for o in outcomes]
    problem_html = ""
    if problems:
        items = "".join(f"<li>{_e(p)}</li>" for p in problems)
        problem_html = f"<h2>Problems while writing the report</h2><ul>{items}</ul>"
    mode = " (quick runs: shorter simulations, coarser searches)" if quick else ""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        "<title>frictionlab: reproduction report</title>"
        f"<style>{_CSS}</style></head><body>\n"
        f"<h1>frictionlab: the lab papers reproduced in simulation{_e(mode)}</h1>\n"
        f"<p>Generated {_e(environment.date_utc)} by <code>frictionlab reproduce all "
        "--report</code>. Each section puts the paper's numbers beside ours and says why they "
        "differ; <code>summary.json</code> beside this page holds every result.</p>\n"
        + _table(("reproduction", "status", "time [s]", "error"), overview_rows)
        + "\n".join(sections)
        + problem_html
        + environment_html(environment)
        + "\n</body></html>\n"
    )
