"""The examples in the plants docstrings run and print what they claim."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import plants

MODULES = [
    *sorted(
        m.name for m in pkgutil.walk_packages(plants.__path__, prefix="plants.") if not m.ispkg
    ),
    "plants",
    "plants.friction",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"
