"""Tables of a reproduction's result, as plain rows for the HTML page and the terminal.

- :func:`comparison_rows`: the ``comparison`` list (paper beside ours), checked and normalised.
- :func:`riccati_vs_lmi_rows`: every number the result holds for both methods, side by side.
  Two layouts are recognised: a ``riccati`` mapping beside ``gamma_<design>`` LMI values (the
  pendulum reproduction), and any nested mapping with sibling keys ``lmi`` and ``riccati``.
- :func:`detail_rows`: the remaining scalar results, flattened to dotted keys.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

COMPARISON_KEYS = ("quantity", "paper", "ours", "unit", "holds", "note")


@dataclass(frozen=True)
class MethodRow:
    """One quantity computed by the LMI and by the Riccati method.

    Attributes
    ----------
    quantity : str
        Dotted path of the quantity in the result (``"tracking"``, ``"designs.combined.gamma"``).
    lmi, riccati : object
        The two values (``None`` where a method gave no answer).
    relative_difference : float or None
        ``|riccati − lmi| / |lmi|`` when both are finite numbers and ``lmi != 0``.
    """

    quantity: str
    lmi: Any
    riccati: Any
    relative_difference: float | None


def _finite(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def comparison_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The ``comparison`` rows of ``result``, each with all of :data:`COMPARISON_KEYS`.

    Missing keys become ``None`` (``""`` for text); a malformed entry becomes a row whose note
    says so, rather than being dropped silently.
    """
    rows = result.get("comparison") or []
    out = []
    for i, row in enumerate(rows if isinstance(rows, list) else []):
        if not isinstance(row, Mapping):
            out.append(
                {
                    **dict.fromkeys(COMPARISON_KEYS),
                    "quantity": f"row {i}",
                    "note": f"malformed comparison row: {row!r}",
                }
            )
            continue
        out.append(
            {
                "quantity": str(row.get("quantity", f"row {i}")),
                "paper": row.get("paper"),
                "ours": row.get("ours"),
                "unit": str(row.get("unit") or ""),
                "holds": row.get("holds") if isinstance(row.get("holds"), bool) else None,
                "note": str(row.get("note") or ""),
            }
        )
    return out


def _relative(lmi: Any, riccati: Any) -> float | None:
    a, b = _finite(lmi), _finite(riccati)
    if a is None or b is None or a == 0:
        return None
    return abs(b - a) / abs(a)


def _walk_pairs(node: Any, prefix: str, out: list[MethodRow]) -> None:
    if not isinstance(node, Mapping):
        return
    keys = {str(k).lower(): k for k in node}
    if "lmi" in keys and "riccati" in keys:
        lmi, ric = node[keys["lmi"]], node[keys["riccati"]]
        if isinstance(lmi, Mapping) and isinstance(ric, Mapping):
            for k in lmi:
                if k in ric and not isinstance(lmi[k], Mapping | list):
                    name = f"{prefix}.{k}" if prefix else str(k)
                    out.append(MethodRow(name, lmi[k], ric[k], _relative(lmi[k], ric[k])))
        elif not isinstance(lmi, Mapping | list):
            out.append(MethodRow(prefix or "value", lmi, ric, _relative(lmi, ric)))
    for k, v in node.items():
        if str(k).lower() not in ("lmi", "riccati"):
            _walk_pairs(v, f"{prefix}.{k}" if prefix else str(k), out)


def riccati_vs_lmi_rows(result: Mapping[str, Any]) -> list[MethodRow]:
    """Every quantity of ``result`` that both methods produced, LMI first."""
    rows: list[MethodRow] = []
    riccati = result.get("riccati")
    if isinstance(riccati, Mapping):
        for design, value in riccati.items():
            key = f"gamma_{design}"
            if key in result and not isinstance(value, Mapping):
                lmi = result[key]
                rows.append(MethodRow(f"largest θ, {design}", lmi, value, _relative(lmi, value)))
    _walk_pairs({k: v for k, v in result.items() if k != "riccati"}, "", rows)
    return rows


def detail_rows(result: Mapping[str, Any], *, limit: int = 80) -> list[tuple[str, Any]]:
    """Scalar entries of ``result`` (nested mappings flattened to dotted keys), at most ``limit``.

    The comparison table and long lists are left out; lists of up to 6 scalars are kept.
    """
    out: list[tuple[str, Any]] = []

    def visit(node: Any, prefix: str) -> None:
        if len(out) >= limit:
            return
        if isinstance(node, Mapping):
            for k, v in node.items():
                if prefix == "" and k == "comparison":
                    continue
                visit(v, f"{prefix}.{k}" if prefix else str(k))
        elif isinstance(node, list | tuple):
            if len(node) <= 6 and all(not isinstance(v, Mapping | list | tuple) for v in node):
                out.append((prefix, list(node)))
        else:
            out.append((prefix, node))

    visit(result, "")
    return out


def format_value(value: Any) -> str:
    """Short text for a table cell: 4 significant digits for floats, ``—`` for ``None``."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    if isinstance(value, list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def format_comparison_text(rows: list[dict[str, Any]], *, note_width: int = 60) -> str:
    """The comparison rows as a fixed-width text table for the terminal."""
    if not rows:
        return "(no comparison rows)"
    header = ("quantity", "paper", "ours", "unit", "holds", "note")
    cells = [
        (
            r["quantity"],
            format_value(r["paper"]),
            format_value(r["ours"]),
            r["unit"],
            format_value(r["holds"]),
            r["note"] if len(r["note"]) <= note_width else r["note"][: note_width - 1] + "…",
        )
        for r in rows
    ]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    for c in cells:
        lines.append("  ".join(v.ljust(w) for v, w in zip(c, widths, strict=True)).rstrip())
    return "\n".join(lines)
