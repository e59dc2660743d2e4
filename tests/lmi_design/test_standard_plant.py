"""Standard-plant builders: every channel's frequency response equals the intended product."""

from __future__ import annotations

import control
import numpy as np
import pytest

from lmi_design.standard_plant import (
    ExogenousInput,
    GeneralizedPlant,
    Injection,
    PerformanceOutput,
    augw,
    build_generalized_plant,
    mixsyn,
)
from lmi_design.weights import first_order_weight, reference_weight

FREQS = (0.03, 0.4, 2.0, 17.0)


def _cart_like() -> control.StateSpace:
    """A 4-state two-input three-output plant (stand-in for the linearised pendulum)."""
    A = [[0, 1, 0, 0], [20.0, -0.1, 0, 1.5], [0, 0, 0, 1], [-2.0, 0.05, 0, -3.0]]
    B = [[0, 0], [-1.2, -0.8], [0, 0], [2.5, 0.5]]
    C = [[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    return control.ss(
        A, B, C, np.zeros((3, 2)), inputs=["u", "F_d"], outputs=["alpha", "x", "x_dot"]
    )


def _tf(sys, out: int, inp: int, s: complex) -> complex:
    return complex(np.asarray(sys(s))[out, inp])


def _pendulum_style(theta: float = 0.05) -> GeneralizedPlant:
    Wr = reference_weight(theta)
    Wn = first_order_weight(1e-3, 1e-2, 50.0)
    return build_generalized_plant(
        _cart_like(),
        controls=["u"],
        measurements=["alpha", "x", "x_dot"],
        exogenous=[
            ExogenousInput("d_o", "x", Wr, Injection.PLANT_OUTPUT),
            ExogenousInput("d_i", "F_d", 0.7),
            ExogenousInput("n_x", "x", Wn, Injection.MEASUREMENT),
        ],
        performance=[PerformanceOutput("z_e", "x", 1.0), PerformanceOutput("z_u", "u", 0.2)],
    )


def test_channels_are_the_intended_products() -> None:
    G = _cart_like()
    Wr = reference_weight(0.05)
    Wn = first_order_weight(1e-3, 1e-2, 50.0)
    gp = _pendulum_style(0.05)
    assert gp.exogenous == ("d_o", "d_i", "n_x") and gp.controls == ("u",)
    assert gp.performance == ("z_e", "z_u") and gp.measurements == ("alpha", "x", "x_dot")
    assert (gp.nmeas, gp.ncon) == (3, 1)
    assert list(gp.P.input_labels) == ["d_o", "d_i", "n_x", "u"]
    assert list(gp.P.output_labels) == ["z_e", "z_u", "alpha", "x", "x_dot"]
    for w in FREQS:
        s = 1j * w
        P = np.asarray(gp.P(s))
        g = np.asarray(G(s))  # rows alpha, x, x_dot; cols u, F_d
        wr, wn = complex(Wr(s)), complex(Wn(s))
        # z_e = x + W_r d_o: sees reference and force, not noise.
        assert P[0, 0] == pytest.approx(wr, rel=1e-10)
        assert P[0, 1] == pytest.approx(0.7 * g[1, 1], rel=1e-10)
        assert P[0, 2] == 0
        assert P[0, 3] == pytest.approx(g[1, 0], rel=1e-10)
        # z_u = 0.2 u only.
        assert np.allclose(P[1, :3], 0) and P[1, 3] == pytest.approx(0.2)
        # Measurements: x sees W_r d_o and the noise; alpha and x_dot see neither.
        assert np.allclose(P[2:, 1], 0.7 * g[:, 1], rtol=1e-10)
        assert np.allclose(P[2:, 3], g[:, 0], rtol=1e-10)
        assert P[3, 0] == pytest.approx(wr) and P[2, 0] == 0 and P[4, 0] == 0
        assert P[3, 2] == pytest.approx(wn) and P[2, 2] == 0 and P[4, 2] == 0
    ch = gp.channel("z_e", "d_i")
    assert ch.nstates == gp.P.nstates
    assert complex(ch(2j)) == pytest.approx(0.7 * complex(np.asarray(G(2j))[1, 1]), rel=1e-10)
    with pytest.raises(KeyError, match="not one of"):
        gp.channel("z_e", "nope")


def test_reference_parameter_enters_only_A_and_B1_affinely() -> None:
    p1, p2, p3 = (_pendulum_style(t).P for t in (0.01, 0.03, 0.05))
    for name in ("A", "B"):
        m1, m2, m3 = (np.asarray(getattr(p, name)) for p in (p1, p2, p3))
        assert np.allclose(m2, (m1 + m3) / 2, atol=1e-14)
    assert np.array_equal(p1.C, p3.C) and np.array_equal(p1.D, p3.D)
    # Controls and measurements are independent of θ.
    assert np.array_equal(p1.B[:, -1], p3.B[:, -1])


def test_closed_loop_is_lft_with_named_channels() -> None:
    gp = _pendulum_style()
    K = control.ss([[-5.0]], [[0.0, 1.0, 0.0]], [[2.0]], [[30.0, 1.0, 2.0]])
    T = gp.closed_loop(K)
    assert list(T.input_labels) == list(gp.exogenous)
    assert list(T.output_labels) == list(gp.performance)
    for w in FREQS:
        # Lower LFT by hand: T = P11 + P12 K (I − P22 K)⁻¹ P21.
        P, k = np.asarray(gp.P(1j * w)), np.asarray(K(1j * w))
        P11, P12, P21, P22 = P[:2, :3], P[:2, 3:], P[2:, :3], P[2:, 3:]
        ref = P11 + P12 @ k @ np.linalg.solve(np.eye(3) - P22 @ k, P21)
        assert np.allclose(T(1j * w), ref, rtol=1e-10)
    with pytest.raises(ValueError, match="K must be 1×3"):
        gp.closed_loop(control.ss([], [], [], [[1.0]]))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controls": ["v"]}, "control 'v' is not a plant input"),
        ({"measurements": ["theta"]}, "measurement 'theta' is not a plant output"),
        ({"exogenous": [ExogenousInput("d", "q")]}, "target 'q' is not one of"),
        (
            {
                "exogenous": [
                    ExogenousInput("d", "F_d", control.tf([1], [1, 1, 1]) * np.ones((1, 2)))
                ]
            },
            "must be SISO",
        ),
        ({"performance": [PerformanceOutput("z", "F_d")]}, "neither a plant output"),
        ({"performance": [PerformanceOutput("x", "x")]}, "'x' is used twice"),
        ({"exogenous": []}, "exogenous must not be empty"),
    ],
)
def test_bad_specifications_are_named(kwargs, match) -> None:
    spec = {
        "controls": ["u"],
        "measurements": ["alpha", "x", "x_dot"],
        "exogenous": [ExogenousInput("d_i", "F_d")],
        "performance": [PerformanceOutput("z_e", "x")],
    }
    spec.update(kwargs)
    with pytest.raises(ValueError, match=match):
        build_generalized_plant(_cart_like(), **spec)


def _siso_plant() -> control.TransferFunction:
    return control.tf([2.0, 1.0], [1.0, 0.3, 4.0])


# control.augw itself still calls the deprecated control.connect.
@pytest.mark.filterwarnings("ignore:connect\\(\\) is deprecated:FutureWarning")
def test_augw_equals_python_control_augw() -> None:
    G = _siso_plant()
    W1 = control.tf([1.0, 2.0], [1.0, 0.01])
    W2 = control.tf([0.1], [1.0])
    W3 = control.tf([1.0, 0.0], [1.0, 10.0])
    ours = augw(G, W1, W2, W3)
    ref = control.augw(G, W1, W2, W3)
    assert ours.P.nstates == ref.nstates
    for w in FREQS:
        # Relative to the response's largest entry: at w = 0.03 the W1 pole at 0.01 makes the
        # largest entry ~63 and python-control's state-space evaluation rounds the small
        # entries to ~4e-12 absolute, which an entrywise rtol cannot allow for.
        ours_w, ref_w = ours.P(1j * w), ref(1j * w)
        assert np.max(np.abs(ours_w - ref_w)) <= 1e-12 * np.max(np.abs(ref_w))
    assert ours.exogenous == ("w[0]",) and ours.controls == ("u[0]",)
    assert ours.performance == ("z1[0]", "z2[0]", "z3[0]") and ours.measurements == ("e[0]",)


def test_augw_blocks_by_hand_and_mixed_sensitivity_closed_loop() -> None:
    # P = [[W1, −W1 G], [0, W2], [I, −G]] with W3 dropped (MATLAB semantics).
    G, W1 = _siso_plant(), control.tf([1.0, 2.0], [1.0, 0.01])
    gp = augw(G, W1, 0.5)
    K = control.tf([3.0, 1.0], [1.0, 5.0])
    T = gp.closed_loop(control.ss(K))
    for w in FREQS:
        s = 1j * w
        g, w1, k = complex(G(s)), complex(W1(s)), complex(K(s))
        P = np.asarray(gp.P(s))
        assert np.allclose(P, [[w1, -w1 * g], [0, 0.5], [1, -g]], rtol=1e-10)
        S = 1 / (1 + g * k)
        assert np.allclose(np.asarray(T(s)).ravel(), [w1 * S, 0.5 * k * S], rtol=1e-9)


@pytest.mark.filterwarnings("ignore:connect\\(\\) is deprecated:FutureWarning")
def test_augw_mimo_scalar_weight_is_identity_times_scalar() -> None:
    G = control.ss([[-1.0, 0.2], [0.0, -2.0]], np.eye(2), np.eye(2), np.zeros((2, 2)))
    ours = augw(G, 2.0, None, 0.3)
    ref = control.augw(
        G, control.ss([], [], [], 2.0 * np.eye(2)), None, control.ss([], [], [], 0.3 * np.eye(2))
    )
    for w in FREQS:
        assert np.allclose(ours.P(1j * w), ref(1j * w), rtol=1e-10)
    with pytest.raises(ValueError, match="at least one"):
        augw(G)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_mixsyn_skogestad_example_2_11() -> None:
    import lmi_design

    if not hasattr(lmi_design, "hinfsyn"):
        pytest.skip("lmi_design.hinfsyn is not available yet (built by the synthesis core)")
    # Skogestad & Postlethwaite, Multivariable Feedback Control, Example 2.11 (S/KS):
    # optimal γ ≈ 1.37 (± 0.01, shared/reference/README.md).
    G = control.tf([200.0], np.polymul([10.0, 1.0], np.polymul([0.05, 1.0], [0.05, 1.0])))
    M, wb, A = 1.5, 10.0, 1e-4
    W1 = control.tf([1.0 / M, wb], [1.0, wb * A])
    res = mixsyn(G, W1, 1.0)
    assert res.gamma == pytest.approx(1.37, abs=0.01)
    S = control.feedback(1, control.ss(G) * res.K)
    assert np.all(np.linalg.eigvals(control.ss(S).A).real < 0)
    for w in (0.01, 1.0, 10.0):
        assert abs(complex(W1(1j * w)) * complex(S(1j * w))) <= res.gamma * (1 + 1e-6)


def test_exact_assembly_equals_python_control_interconnect() -> None:
    # The same standard plant wired by name with control.interconnect (which linearises the
    # connected system numerically): equal up to its finite-difference rounding.
    G = _cart_like()
    Wr = reference_weight(0.05)
    Wn = first_order_weight(1e-3, 1e-2, 50.0)
    parts = [
        control.ss(G.A, G.B, G.C, G.D, inputs=["p_u", "p_F"], outputs=["g_a", "g_x", "g_v"],
                   name="G"),
        control.ss(Wr.A, Wr.B, Wr.C, Wr.D, inputs=["d_o"], outputs=["r"], name="Wr"),
        control.ss(Wn.A, Wn.B, Wn.C, Wn.D, inputs=["n_x"], outputs=["nx"], name="Wn"),
        control.summing_junction(["u"], "p_u", name="su"),
        control.ss([], [], [], [[0.7]], inputs=["d_i"], outputs=["p_F"], name="Wf"),
        control.summing_junction(["g_x", "r"], "xt", name="sx"),
        control.summing_junction(["xt", "nx"], "y_x", name="sy"),
        control.ss([], [], [], [[0.2]], inputs=["u"], outputs=["z_u"], name="Wu"),
    ]  # fmt: skip
    ref = control.interconnect(
        parts,
        inplist=["d_o", "d_i", "n_x", "u"],
        outlist=["xt", "z_u", "g_a", "y_x", "g_v"],
        inputs=["d_o", "d_i", "n_x", "u"],
        outputs=["z_e", "z_u", "alpha", "x", "x_dot"],
        check_unused=False,
    )
    ours = _pendulum_style(0.05).P
    assert ours.nstates == ref.nstates
    for w in FREQS:
        assert np.allclose(ours(1j * w), ref(1j * w), rtol=1e-8, atol=1e-12)
