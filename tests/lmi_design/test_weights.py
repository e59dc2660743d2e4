"""Weight builders against hand-derived and published frequency responses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmi_design.weights import constant_weight, first_order_weight, makeweight, reference_weight


def _gain(W, w_rad_s: float) -> float:
    return float(abs(complex(W(1j * w_rad_s))))


def test_makeweight_matches_matlab_documented_example() -> None:
    # MathWorks answer 1947288: makeweight(100, 10, 0.1) = (0.1 s + 9.95)/(s + 0.0995).
    W = makeweight(100.0, 10.0, 0.1)
    for w in (1e-3, 0.05, 1.0, 10.0, 300.0):
        expected = abs((0.1 * 1j * w + 100 * 0.0995037) / (1j * w + 0.0995037))
        assert _gain(W, w) == pytest.approx(expected, rel=1e-6)
    assert _gain(W, 10.0) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize(
    ("dc", "point", "hf"), [(100.0, (10.0, 1.0), 0.1), (0.5, (3.0, 2.0), 20.0)]
)
def test_makeweight_constraints_and_butterworth_shape(order, dc, point, hf) -> None:
    W = makeweight(dc, point, hf, order=order)
    freq, mag = point
    assert W.nstates == order
    assert abs(complex(W(0j))) == pytest.approx(dc, rel=1e-9)
    assert float(W.D[0, 0]) == pytest.approx(hf, rel=1e-9)
    assert _gain(W, freq) == pytest.approx(mag, rel=1e-9)
    # Closed form |W|^2 = (dc^2 + hf^2 r)/(1 + r), r = (w/w0)^(2N).
    r0 = (dc**2 - mag**2) / (mag**2 - hf**2)
    w0 = freq * r0 ** (-1 / (2 * order))
    for w in np.geomspace(1e-2, 1e2, 9) * freq:
        r = (w / w0) ** (2 * order)
        assert _gain(W, w) == pytest.approx(math.sqrt((dc**2 + hf**2 * r) / (1 + r)), rel=1e-8)
    poles = np.linalg.eigvals(W.A)
    assert np.all(poles.real < 0)
    assert np.allclose(np.abs(poles), w0, rtol=1e-8)


def test_makeweight_rejects_magnitude_outside_gains() -> None:
    with pytest.raises(ValueError, match="strictly between"):
        makeweight(10.0, (1.0, 20.0), 0.1)
    with pytest.raises(ValueError, match="dc_gain"):
        makeweight(-1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="order"):
        makeweight(10.0, 1.0, 0.1, order=0)


def test_first_order_weight_is_the_stated_transfer_function() -> None:
    W = first_order_weight(10.0, 0.1, 2.0)
    for w in (0.0, 0.5, 2.0, 50.0):
        s = 1j * w
        assert complex(W(s)) == pytest.approx((0.1 * s + 10.0 * 2.0) / (s + 2.0), rel=1e-12)
    with pytest.raises(ValueError, match="corner_rad_s"):
        first_order_weight(1.0, 0.0, 0.0)


def test_reference_weight_is_paper_table_one() -> None:
    # W_r(s, γ) = 50/(s/γ + 1), van der Linden & Lambrechts (1993) Table I.
    theta = 0.0334
    W = reference_weight(theta)
    for w in (0.0, 0.01, theta, 1.0, 1.67):
        assert complex(W(1j * w)) == pytest.approx(50.0 / (1j * w / theta + 1.0), rel=1e-12)
    # θ enters only A and B, affinely.
    assert W.A[0, 0] == -theta and W.B[0, 0] == pytest.approx(50 * theta)
    assert W.C[0, 0] == 1.0 and W.D[0, 0] == 0.0
    # Unity crossover at ω = θ·sqrt(50² − 1) ≈ 50θ: the bandwidth demand.
    assert _gain(W, theta * math.sqrt(50**2 - 1)) == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="theta"):
        reference_weight(0.0)


def test_constant_weight() -> None:
    W = constant_weight(0.2)
    assert W.nstates == 0 and W.D[0, 0] == 0.2 and W.dt == 0
    with pytest.raises(ValueError, match="gain"):
        constant_weight(float("nan"))
