"""The runnable examples in the lmi_design docstrings give the results they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = (
    "lmi_design.partition",
    "lmi_design.solvers",
    "lmi_design.hinf_lmi",
    "lmi_design.norms",
    "lmi_design.synthesis",
    "lmi_design.h2",
    "lmi_design.state_feedback",
    "lmi_design.reference_plants",
    "lmi_design.search",
    "lmi_design.weights",
    "lmi_design.standard_plant",
    "lmi_design.discretize",
    "lmi_design.mixed",
    "lmi_design.bilinear",
    "lmi_design.problem_cache",
)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
