"""The examples in the docstrings of the online-MPC modules run and print what they claim."""

from __future__ import annotations

import doctest
import importlib

import pytest

#: The online-MPC modules and the break-away integral (the explicit-MPC modules are tested with their own suite).
MODULES = [
    "mpc.breakaway",
    "mpc.condensed_qp",
    "mpc.indexing",
    "mpc.lqr",
    "mpc.online",
    "mpc.osqp_",
    "mpc.qp_builder",
    "mpc.spec",
    "mpc.target",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"
