"""The examples in the hw_io docstrings run and give the printed results."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "hw_io.cobs",
    "hw_io.command_frame",
    "hw_io.crc",
    "hw_io.heartbeat",
    "hw_io.protocol",
    "hw_io.runlog",
    "hw_io.runner",
    "hw_io.soft_limits",
    "hw_io.transport",
    "frictionlab.controller_registry",
    "controllers.lqg",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
