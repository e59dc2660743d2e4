"""The ``comparison`` rows every reproduction returns: the paper's number beside ours."""

from __future__ import annotations

from typing import Any


def comparison_row(
    quantity: str, paper: Any, ours: Any, unit: str, holds: bool | None, note: str
) -> dict[str, Any]:
    """One row of a reproduction's ``comparison`` table (see ``docs/architecture.md``).

    Parameters
    ----------
    quantity : str
        What is compared.
    paper, ours
        The paper's value and ours (numbers, strings, or ``None`` where one does not exist).
    unit : str
        SI unit of both (``"1"`` for ratios).
    holds : bool or None
        Whether the paper's result holds on our model; ``None`` where that is not a yes/no.
    note : str
        Why they agree or differ.
    """
    return {
        "quantity": quantity,
        "paper": paper,
        "ours": ours,
        "unit": unit,
        "holds": holds,
        "note": note,
    }
