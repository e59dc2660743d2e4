"""The runnable examples in the viz docstrings really run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["viz.geometry", "viz.poses", "viz.scenes", "viz.offline", "viz.replay", "viz.figures"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
