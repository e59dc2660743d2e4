"""Rig lookup by name: ``get_rig("pendulum" | "macha" | "tora", **kwargs)``."""

from __future__ import annotations

from typing import Any

from plants.errors import UnknownRig
from plants.macha import Macha
from plants.pendulum import CartPendulum
from plants.rig import Rig
from plants.tora import Tora

#: Registry names and the classes they build.
RIGS: dict[str, type[Rig]] = {"macha": Macha, "pendulum": CartPendulum, "tora": Tora}


def get_rig(name: str, **kwargs: Any) -> Rig:
    """Build a rig by name.

    Parameters
    ----------
    name : {"pendulum", "macha", "tora"}
        Registry name.
    **kwargs
        Passed to the rig's constructor (``params=``, ``input_form=`` for the pendulum,
        ``variant=`` for the TORA).

    Raises
    ------
    UnknownRig
        If ``name`` is not a registered rig; the message lists the valid names.

    Examples
    --------
    >>> get_rig("tora", variant="hbridge").n_states
    6
    """
    try:
        cls = RIGS[name]
    except (KeyError, TypeError):
        raise UnknownRig(str(name), sorted(RIGS)) from None
    return cls(**kwargs)
