"""An LTIController never emits a non-finite command (repro /tmp/review/lti_inf.py: [inf]).

x⁺ = 2x + y with y = 1 from x = 0 gives x_k = 2^k − 1 exactly: finite up to k = 1023 (2^1023
is the largest power of two below float64's 1.8e308), and x_1024 = 2^1024 − 1 overflows. So the
step at sample index 1023 (the 1024th call) is the first whose next state is non-finite.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest

from controllers import LTIController, NonFiniteCommand
from controllers.lti import NonFiniteControllerState


def _doubling(name: str = "doubling") -> LTIController:
    return LTIController(control.ss([[2.0]], [[1.0]], [[1.0]], [[0.0]], 0.01), name=name)


def test_overflowing_state_raises_naming_controller_sample_and_state() -> None:
    c = _doubling()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the overflow itself
        for k in range(1023):
            u = c.step(k * 0.01, [1.0])
            assert np.isfinite(u).all()
        assert u[0] == 2.0**1022 - 1  # u_k = x_k = 2^k − 1 (k = 1022)
        with pytest.raises(NonFiniteControllerState) as info:
            c.step(10.23, [1.0])
    err = info.value
    assert isinstance(err, NonFiniteCommand)  # runners that catch the package error see it
    assert err.source == "doubling" and err.sample == 1023 and err.state_entries == (0,)
    message = str(err)
    assert "doubling" in message and "sample 1023" in message and "x[0]=inf" in message
    # No command was emitted and the state stays at its last finite value (2^1023 − 1).
    assert float(c._xk[0]) == 2.0**1023 - 1
    c.reset()
    assert c.step(0.0, [1.0]).tolist() == [0.0]


def test_nan_from_inf_minus_inf_is_caught() -> None:
    # Two states growing to +inf and −inf: their sum is NaN, not a large finite number.
    K = control.ss(np.diag([1e200, 1e200]), [[1.0], [-1.0]], [[1.0, 1.0]], [[0.0]], 0.01)
    c = LTIController(K, name="pair")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        c.step(0.0, [1.0])
        c.step(0.01, [1.0])  # x = (1e200 + 1, −1e200 − 1): finite
        with pytest.raises(NonFiniteControllerState, match=r"sample 2.*x\[0\]=inf, x\[1\]=-inf"):
            c.step(0.02, [1.0])


def test_batch_names_the_overflowing_rows() -> None:
    c = _doubling("batch")
    c.reset_batch(3)
    Y = np.array([[0.0], [1.0], [0.5]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for k in range(1023):
            U = c.step_batch(k * 0.01, Y)
        assert U[1, 0] == 2.0**1022 - 1 and U[0, 0] == 0.0
        with pytest.raises(NonFiniteControllerState) as info:
            c.step_batch(10.23, Y)
    # Row 1 overflows (2^1024 − 1); row 2 stays at 0.5·(2^1024 − 1)... which is 2^1023 − 0.5:
    # finite, so only row 1 is named.
    assert info.value.rows == (1,) and info.value.sample == 1023
    assert "batch rows [1]" in str(info.value)


def test_overflow_raises_without_a_runtime_warning() -> None:
    # Review: "RuntimeWarning: overflow encountered in matmul" was printed before the error.
    c = _doubling("quiet")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # any numpy warning fails the test
        for k in range(1023):
            c.step(k * 0.01, [1.0])
        with pytest.raises(NonFiniteControllerState, match=r"sample 1023.*x\[0\]=inf"):
            c.step(10.23, [1.0])
        b = _doubling("quiet batch")
        b.reset_batch(2)
        for _ in range(1023):
            b.step_batch(0.0, np.array([[0.0], [1.0]]))
        with pytest.raises(NonFiniteControllerState) as info:
            b.step_batch(0.0, np.array([[0.0], [1.0]]))
        assert info.value.rows == (1,)
