"""Discrete-time H2: the norm against its definition, the DARE controller against the discrete
H2 LMIs and against its own first-order optimality (finite differences)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from lmi_design import AssumptionViolation, h2norm, h2syn
from tests.lmi_design.problems import sgc_example7
from tests.solver_tolerances import tol

H2_REL = tol("CLARABEL", "h2_rel")


def _random_discrete(seed: int, dt: float = 0.1, d22: float = 0.0) -> control.StateSpace:
    """ZOH-sampled random plant: 2 w, 3 z, 1 u, 1 y, every D block random (D22 = ``d22``)."""
    rng = np.random.default_rng(seed)
    n, m1, p1 = 4, 2, 3
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() - 0.3) * np.eye(n)
    D = 0.5 * rng.standard_normal((p1 + 1, m1 + 1))
    D[-1, -1] = d22
    P = control.ss(A, rng.standard_normal((n, m1 + 1)), rng.standard_normal((p1 + 1, n)), D)
    Pd = control.c2d(P, dt, "zoh")
    return control.ss(Pd.A, Pd.B, Pd.C, D, dt)


def _impulse_energy(sys: control.StateSpace, steps: int) -> float:
    """``Σ_k ‖h_k‖_F²`` with ``h_0 = D``, ``h_k = C A^{k−1} B``: the definition of ``‖G‖₂²``."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    total, AkB = float(np.sum(D**2)), B
    for _ in range(steps):
        total += float(np.sum((C @ AkB) ** 2))
        AkB = A @ AkB
    return total


def test_discrete_h2norm_is_the_impulse_response_energy() -> None:
    # 1/(z − a): ‖G‖₂² = Σ a^{2k} = 1/(1 − a²).
    a = 0.8
    assert h2norm(control.ss([[a]], [[1.0]], [[1.0]], [[0.0]], 1.0)) == pytest.approx(
        1 / np.sqrt(1 - a**2), rel=1e-12
    )
    for seed in range(3):
        sys = _random_discrete(seed).lft(control.ss([], [], [], [[-0.1]], 0.1))
        if np.max(np.abs(np.linalg.eigvals(sys.A))) >= 1:
            continue
        assert h2norm(sys) ** 2 == pytest.approx(_impulse_energy(sys, 4000), rel=1e-10)
    # Unstable: infinite; the feedthrough counts in discrete time.
    assert h2norm(control.ss([[1.2]], [[1.0]], [[1.0]], [[0.0]], 1.0)) == np.inf
    assert h2norm(control.ss([], [], [], [[3.0, 4.0]], 1.0)) == pytest.approx(5.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_dare_controller_is_h2_optimal_and_the_lmi_reaches_it(seed: int) -> None:
    P = _random_discrete(seed, d22=0.3 if seed == 2 else 0.0)
    ric = h2syn(P, 1, 1, method="riccati")
    lmi = h2syn(P, 1, 1)
    for result in (ric, lmi):
        cl = P.lft(result.K)
        assert result.K.dt == pytest.approx(0.1)
        assert np.max(np.abs(np.linalg.eigvals(cl.A))) < 1
        assert h2norm(cl) == pytest.approx(result.h2, rel=1e-10)
    assert lmi.h2_lmi == pytest.approx(ric.h2, rel=H2_REL)
    assert lmi.h2 >= ric.h2 * (1 - 1e-9)  # nobody beats the optimum
    assert lmi.h2 <= ric.h2 * (1 + tol("CLARABEL", "certificate_rel"))


def test_dare_controller_is_stationary_under_finite_differences() -> None:
    """``‖lft(P, K + tΔ)‖₂²`` has zero slope at ``t = 0`` in every controller direction."""
    P = _random_discrete(3)
    K = h2syn(P, 1, 1, method="riccati").K
    rng = np.random.default_rng(0)
    base = h2norm(P.lft(K)) ** 2
    t = 1e-5
    for _ in range(4):
        dA, dB, dC, dD = (rng.standard_normal(np.shape(M)) for M in (K.A, K.B, K.C, K.D))

        def cost(s: float, dA=dA, dB=dB, dC=dC, dD=dD) -> float:
            Ks = control.ss(K.A + s * dA, K.B + s * dB, K.C + s * dC, K.D + s * dD, K.dt)
            return h2norm(P.lft(Ks)) ** 2

        plus, minus = cost(t), cost(-t)
        slope = (plus - minus) / (2 * t)
        curvature = (plus - 2 * base + minus) / t**2
        assert abs(slope) <= 1e-5 * base  # a stationary point ...
        assert plus >= base and minus >= base  # ... and a minimum along the line
        assert curvature > 0


def test_sgc_example7_sampled_h2_lmi_matches_dare() -> None:
    """D21 square and invertible: the LMI optimum is an infimum (Y → ∞), reached by the closure."""
    P = control.c2d(sgc_example7("h2"), 0.05, "zoh")
    ric = h2syn(P, 1, 1, method="riccati")
    lmi = h2syn(P, 1, 1)
    assert lmi.h2_lmi == pytest.approx(ric.h2, rel=H2_REL)
    assert ric.h2 * (1 - 1e-9) <= lmi.h2 <= ric.h2 * (1 + tol("CLARABEL", "certificate_rel"))


def test_h2_riccati_loop_shift_and_refusals() -> None:
    P0 = sgc_example7("h2")
    D = np.array(P0.D, dtype=float)
    D[-1, -1] = 0.5
    shifted = h2syn(control.ss(P0.A, P0.B, P0.C, D), 1, 1, method="riccati")
    assert shifted.h2 == pytest.approx(h2syn(P0, 1, 1, method="riccati").h2, rel=1e-9)
    D = np.array(P0.D, dtype=float)
    D[0, 0] = 1.0
    with pytest.raises(AssumptionViolation, match="D11"):
        h2syn(control.ss(P0.A, P0.B, P0.C, D), 1, 1, method="riccati")


@pytest.mark.slow
def test_order10_benchmark_plant_lmi_certifies_at_the_dare_optimum() -> None:
    """ZOH random_plant(10, 1000) (dt = 0.1 s, the discrete benchmark's order-10 seed 0): its
    one-shot optimal-trace solve failed (Clarabel NumericalError, H2 level 28.77); now the
    input-scaled, pair-balanced re-solve and the rebuild on its coordinates certify it."""
    from lmi_design.reference_plants import random_plant

    P = control.c2d(random_plant(10, 1000), 0.1, "zoh")
    ric = h2syn(P, 1, 1, method="riccati")
    lmi = h2syn(P, 1, 1)
    # The LMI optimum is the DARE's (an infimum the closure reaches) ...
    assert lmi.h2_lmi == pytest.approx(ric.h2, rel=H2_REL)
    # ... and the rebuilt controller, closed on the original plant here, stabilises it with an
    # H2 norm within the certificate tolerance of that optimum (and not below the DARE's).
    loop = P.lft(lmi.K)
    assert np.max(np.abs(np.linalg.eigvals(loop.A))) < 1.0
    norm = h2norm(loop)
    assert norm == pytest.approx(lmi.h2, rel=1e-9)
    assert ric.h2 * (1 - 1e-9) <= norm <= lmi.h2_lmi * (1 + tol("CLARABEL", "certificate_rel"))
