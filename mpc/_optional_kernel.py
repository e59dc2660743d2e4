"""Import an optional numba kernel module of :mod:`mpc` once, or None without numba.

The kernels (point location, the exact-penalty KKT check, the cold-step test) each have a NumPy
fallback; what they share is how the compiled module is found: imported on first use (numba's
import costs ~0.5 s), and remembered, including its absence (logged once at debug).
"""

from __future__ import annotations

import importlib
import logging
from types import ModuleType

_log = logging.getLogger(__name__)
_LOADED: dict[str, ModuleType | None] = {}


def optional_kernel(module: str, fallback: str) -> ModuleType | None:
    """The compiled module ``module`` (e.g. ``"mpc._cold_step_kernel"``), or None.

    Parameters
    ----------
    module : str
        Dotted name of the numba kernel module.
    fallback : str
        What serves instead when numba cannot be imported, for the debug log.
    """
    if module not in _LOADED:
        try:
            _LOADED[module] = importlib.import_module(module)
        except ImportError as exc:  # numba missing or broken: the NumPy path serves
            _log.debug("numba unavailable (%s): %s", exc, fallback)
            _LOADED[module] = None
    return _LOADED[module]
