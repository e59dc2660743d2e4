"""linearize() against central finite differences, and the TORA paper's closed-loop poles."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import plants
from plants import CartPendulum, Macha, Tora


def _dry_free(rig: plants.Rig) -> plants.Rig:
    """The rig with only its dry friction removed (viscous kept): linearize()'s model at rest."""
    dry = {
        "pendulum": {"coulomb_force_n": 0.0, "breakaway_force_n": 0.0},
        "macha": {"cart_fs_n": 0.0, "cart_fc_n": 0.0, "beam_fs_nm": 0.0, "beam_fc_nm": 0.0},
        "tora": {
            "cart_coulomb_n": 0.0,
            "cart_breakaway_n": 0.0,
            "gear_coulomb_nm": 0.0,
            "gear_breakaway_nm": 0.0,
        },
    }[rig.name]
    return rig.with_params(**dry)


def _central_differences(rig: plants.Rig, x0, u0, d0, h: float = 1e-6):
    n, m, q = rig.n_states, rig.n_inputs, rig.n_disturbances
    w0 = np.concatenate([u0, d0])

    def f(x, w):
        return rig.dynamics(0.0, x, w[:m], w[m:])

    A = np.column_stack([(f(x0 + h * e, w0) - f(x0 - h * e, w0)) / (2 * h) for e in np.eye(n)])
    B = np.column_stack([(f(x0, w0 + h * e) - f(x0, w0 - h * e)) / (2 * h) for e in np.eye(m + q)])
    return A, B


#: Central differences with h = 1e-6 are accurate to ~3e-8 relative for these models (the
#: TORA gear stiffness makes the largest entries ~1e5); linearize() is exact to rounding.
_FD_RTOL = 2e-7


def _assert_matches_fd(J, J_fd):
    np.testing.assert_array_less(np.abs(J - J_fd), _FD_RTOL * (1.0 + np.abs(J_fd)))


def _resting_velocity_columns(rig: plants.Rig, x0) -> list[int]:
    """State indices of the velocities of the friction joints at rest in ``x0``."""
    cols = [rig.v_index[qi] for qi in rig.friction_coordinates]
    return [k for k in cols if x0[k] == 0.0]


# Sliding operating points: every friction joint moves (|v| >> h), large angles, so every
# nonlinear term and the kinetic dry friction (Coulomb, the MACHA's Stribeck curve, the TORA's
# Coulomb compensation) are exercised. There dynamics() is smooth and linearize() must be its
# Jacobian: checked against central differences of the real rig, friction included.
SLIDING = [
    (CartPendulum(), [0.2, -0.7, 0.1, 0.4], [1.5]),
    (CartPendulum(), [-0.3, 0.2, 0.05, -0.9], [-2.0]),
    (CartPendulum(input_form="force"), [2.5, 1.1, -0.3, -0.8], [-7.0]),
    (CartPendulum(input_form="force"), [0.1, -0.4, 0.2, 0.02], [3.0]),
    (Macha(), [0.4, 0.3, -0.2, 0.05], [150.0]),
    (Macha(), [1.9, -0.45, 0.6, -0.2], [-80.0]),
    # Cart inside the Stribeck region (|v| ~ v_s), where the slope F_k'(|v|) is largest.
    (Macha(), [1.2, 0.1, 0.003, -0.002], [120.0]),
    (Tora(), [0.02, -0.1, 1.2, 3.0], [0.7]),
    (Tora(), [-0.05, 0.3, -2.6, -1.0], [-4.0]),
    # hbridge: gear in contact (phi - theta beyond the half-gap); e_dot above the compensation's
    # fade speed (0.035 m/s) in the first, below it in the second, phi_dot != 0 in both.
    # (Above the fade the net cart friction is only 10 % of F_c: a large angle makes its
    # M^-1(theta) dependence visible.)
    (Tora(variant="hbridge"), [0.01, 0.08, 1.0, 0.5, 1.01, 0.52], [2.0]),
    (Tora(variant="hbridge"), [-0.02, -0.01, -0.4, -0.2, -0.41, -0.1], [-3.0]),
    (Tora(variant="hbridge", arm_encoder="motor"), [0.03, -0.02, 0.1, -0.3, 0.112, -0.25], [1.0]),
]

# Operating points with some friction joint at rest (v == 0, dry friction not differentiable).
AT_REST = [
    (CartPendulum(), [0.0, 0.0, 0.0, 0.0], [0.0]),
    (CartPendulum(input_form="force"), [0.3, 0.5, 0.1, 0.0], [2.0]),
    (Macha(), [1.1, 0.0, 0.0, 0.0], [109.7]),
    (Macha(), [0.4, 0.3, -0.2, 0.0], [150.0]),  # cart slides, beam at rest
    (Tora(), [0.0, 0.0, 0.0, 0.0], [0.0]),
    (Tora(variant="hbridge"), [0.01, 0.0, 0.3, 0.5, 0.31, 0.52], [2.0]),  # cart at rest
    (Tora(variant="hbridge"), [0.01, 0.0, 0.3, 0.0, 0.31, 0.0], [2.0]),  # both at rest
]


def _ids(v):
    return getattr(v, "name", None)


@pytest.mark.parametrize(("rig", "x0", "u0"), SLIDING, ids=_ids)
def test_linearize_is_the_jacobian_of_dynamics_while_sliding(rig, x0, u0):
    x0, u0 = np.asarray(x0, float), np.asarray(u0, float)
    d0 = np.array([0.3])
    assert _resting_velocity_columns(rig, x0) == []
    sys = rig.linearize(x0, u0, d0)
    A_fd, B_fd = _central_differences(rig, x0, u0, d0)
    _assert_matches_fd(sys.A, A_fd)
    _assert_matches_fd(sys.B, B_fd)


@pytest.mark.parametrize(("rig", "x0", "u0"), SLIDING, ids=_ids)
def test_sliding_linearisation_differs_from_the_dry_free_rig(rig, x0, u0):
    # Guards the test above: dropping the dry friction (what linearize() did before the fix:
    # the force-input pendulum's A[1,0] was -25.69 instead of -23.14) fails it by a wide margin.
    x0, u0 = np.asarray(x0, float), np.asarray(u0, float)
    d0 = np.array([0.3])
    A_dry_free = _dry_free(rig).linearize(x0, u0, d0).A
    A_fd, _ = _central_differences(rig, x0, u0, d0)
    rel = np.abs(A_dry_free - A_fd) / (1.0 + np.abs(A_fd))
    if rig.friction_coordinates:
        assert rel.max() > 10 * _FD_RTOL
    else:
        np.testing.assert_array_equal(A_dry_free, rig.linearize(x0, u0, d0).A)


@pytest.mark.parametrize(("rig", "x0", "u0"), AT_REST, ids=_ids)
def test_linearize_at_rest(rig, x0, u0):
    x0, u0 = np.asarray(x0, float), np.asarray(u0, float)
    d0 = np.array([0.3])
    sys = rig.linearize(x0, u0, d0)
    # Every column but the resting joints' velocities is a partial derivative of dynamics()
    # itself (its dry friction vanishes at v = 0 whatever the other states do).
    A_fd, B_fd = _central_differences(rig, x0, u0, d0)
    keep = [k for k in range(rig.n_states) if k not in _resting_velocity_columns(rig, x0)]
    _assert_matches_fd(sys.A[:, keep], A_fd[:, keep])
    _assert_matches_fd(sys.B, B_fd)
    # The resting joints' velocity columns: the documented choice, the dry-free rig's slope
    # (viscous only; no joint's dry friction depends on another joint's velocity).
    rest = _resting_velocity_columns(rig, x0)
    free = _dry_free(rig).linearize(x0, u0, d0)
    np.testing.assert_allclose(sys.A[:, rest], free.A[:, rest], rtol=1e-12, atol=1e-12)
    if len(rest) == len(rig.friction_coordinates):
        # All at rest: exactly the dry-free rig's linearisation, as controllers designed at
        # equilibria expect.
        np.testing.assert_array_equal(sys.A, free.A)
        np.testing.assert_array_equal(sys.B, free.B)


def test_linearization_is_not_trivially_zero():
    # Guards the FD test: the pendulum's gravity term must appear (source: the model, m g l_c / det).
    rig = CartPendulum()
    p = rig.params
    J, Mt, mlc = p.rod_inertia_pivot_kgm2, p.cart_mass_kg + p.rod_mass_kg, p.rod_mass_kg * 0.285
    A = rig.linearize(np.zeros(4), [0.0]).A
    assert A[1, 0] == pytest.approx(Mt * mlc * 9.81 / (J * Mt - mlc**2), rel=1e-12)


def test_named_signals():
    sys = CartPendulum().linearize(np.zeros(4), [0.0])
    assert sys.state_labels == ["alpha", "alpha_dot", "x", "x_dot"]
    assert sys.input_labels == ["u", "F_d"]
    assert sys.output_labels == ["alpha", "x", "x_dot"]
    assert Macha().linearize(Macha().default_x0, [0.0]).input_labels == ["F2", "F_d"]


def test_tora_paper_closed_loop_eigenvalues():
    """Pavlov et al. (seeds/002): A + B K with the CAD parameters and K = [29, -1.5, -11, -1.9]."""
    sys = Tora().linearize(np.zeros(4), [0.0])
    p = plants.ToraParams()  # the defaults are the paper's CAD estimates
    assert (p.M_bar_kg, p.ml_kgm, p.J_kgm2, p.k_n_per_m) == (20.965, 1.2514, 0.5405, 500.0)
    delta = p.M_bar_kg * p.J_kgm2 - p.ml_kgm**2
    np.testing.assert_allclose(
        sys.B[:, 0], [0.0, -p.ml_kgm / delta, 0.0, p.M_bar_kg / delta], rtol=1e-12
    )
    K = np.array([[29.0, -1.5, -11.0, -1.9]])
    eig = np.linalg.eigvals(sys.A + sys.B[:, :1] @ K)
    expected = [-1.0313 + 5.8493j, -1.0313 - 5.8493j, -0.9121 + 3.8901j, -0.9121 - 3.8901j]
    got = sorted(np.round(eig, 4), key=lambda z: (z.real, z.imag))
    assert got == sorted(expected, key=lambda z: (z.real, z.imag))


def test_viscous_friction_is_kept_and_dry_friction_left_out():
    rig = Macha()
    x0 = rig.default_x0
    A = rig.linearize(x0, [rig.holding_force(x0)]).A
    A_nov = rig.with_params(cart_fv_ns_per_m=0.0).linearize(x0, [rig.holding_force(x0)]).A
    # The cart's viscous term changes the x_dot column by -f_v * Minv[0, 0].
    assert A[2, 2] < A_nov[2, 2]
    A_nodry = rig.with_params(cart_fs_n=0.0, cart_fc_n=0.0).linearize(x0, [rig.holding_force(x0)]).A
    np.testing.assert_array_equal(A, A_nodry)
    assert dataclasses.is_dataclass(rig.params)
