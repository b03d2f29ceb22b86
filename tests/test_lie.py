"""SE(3) exp/log/adjoint against independent references (scipy.linalg.expm, SciPy rotations)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from qprr import lie
from qprr.errors import NotRigidTransformError

vec3 = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


def hat(xi):
    """The 4×4 matrix [ξ] of a twist (v, ω)."""
    m = np.zeros((4, 4))
    m[:3, :3] = lie.skew(xi[3:])
    m[:3, 3] = xi[:3]
    return m


@settings(max_examples=200, deadline=None, derandomize=True)
@given(vec3, vec3, st.floats(1e-9, 1.0))
def test_exp_matches_expm_at_all_scales(v, w, scale):
    """Including rotations far below 1e-5 rad, where mink 1.3's SE3.exp loses ½[ω]v."""
    xi = np.concatenate([v, w * scale])
    np.testing.assert_allclose(lie.exp(xi), expm(hat(xi)), atol=1e-12)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(vec3, vec3, st.floats(1e-9, 1.0))
def test_log_inverts_exp(v, w, scale):
    w = w * scale
    if np.linalg.norm(w) >= np.pi - 1e-6:
        w = w / np.linalg.norm(w) * (np.pi - 1e-3)
    xi = np.concatenate([v, w])
    np.testing.assert_allclose(lie.log(lie.exp(xi)), xi, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 0.3, np.pi - 1e-4, np.pi - 1e-9, np.pi])
def test_rotation_log_matches_scipy_near_zero_and_pi(angle):
    axis = np.array([0.3, -0.5, 0.81])
    axis /= np.linalg.norm(axis)
    R = Rotation.from_rotvec(angle * axis).as_matrix()
    w = lie.rotation_log(R)
    assert lie.rotation_angle(R) == pytest.approx(angle, abs=1e-12)
    np.testing.assert_allclose(lie.rotation_exp(w), R, atol=1e-12)
    if angle < np.pi - 1e-6:  # at π the sign of the axis is a free choice
        np.testing.assert_allclose(w, angle * axis, atol=1e-9)


def test_half_turn_is_not_zero():
    """diag(1, −1, −1) (gripper pointing down) is a rotation by π about x."""
    R = np.diag([1.0, -1.0, -1.0])
    assert lie.rotation_angle(R) == pytest.approx(np.pi)
    assert abs(lie.rotation_log(R)[0]) == pytest.approx(np.pi)
    g = np.eye(4)
    g[:3, :3] = R
    assert lie.pose_error(np.eye(4), g)[1] == pytest.approx(np.pi)


def test_log_matches_logm_for_generic_pose():
    rng = np.random.default_rng(3)
    xi = rng.normal(size=6)
    xi[3:] *= 2.0 / np.linalg.norm(xi[3:])
    g = expm(hat(xi))
    np.testing.assert_allclose(hat(lie.log(g)), np.real(logm(g)), atol=1e-10)


def test_adjoint_maps_body_to_spatial_twists():
    """[Ad_g]ξ_b corresponds to g[ξ_b]g⁻¹."""
    rng = np.random.default_rng(4)
    g = lie.exp(rng.normal(size=6))
    xi_b = rng.normal(size=6)
    np.testing.assert_allclose(hat(lie.adjoint(g) @ xi_b), g @ hat(xi_b) @ lie.inverse(g),
                               atol=1e-12)
    np.testing.assert_allclose(lie.inverse(g) @ g, np.eye(4), atol=1e-12)


@pytest.mark.parametrize(
    ("matrix", "what"),
    [
        (np.eye(3), "4×4"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "det"),
        (np.diag([1.1, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), "last row"),
        (np.full((4, 4), np.nan), "NaN"),
    ],
)
def test_check_pose_rejects_non_rigid(matrix, what):
    with pytest.raises(NotRigidTransformError, match=what):
        lie.check_pose(matrix, "g")


def test_project_to_se3_repairs_drift():
    g = lie.exp(np.array([0.1, 0.2, 0.3, 0.4, -0.2, 0.1]))
    g[:3, :3] += 1e-4
    fixed = lie.project_to_se3(g)
    lie.check_pose(fixed, "fixed", tol=1e-12)


ANGLES = [0.0, 1e-12, 1e-7, 1e-3 - 1e-9, 1e-3 + 1e-9, 0.3, 2.0, np.pi - 1e-3 - 1e-9,
          np.pi - 1e-3 + 1e-9, np.pi - 1e-6, np.pi - 1e-12, np.pi]


def _twists(angle, count=8, seed=0):
    """Twists (v, ω) with ‖ω‖ = angle about random axes (the first about x)."""
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(count, 3))
    axes[0] = [1.0, 0.0, 0.0]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return np.hstack([rng.normal(size=(count, 3)), angle * axes])


@pytest.mark.parametrize("angle", ANGLES)
def test_exp_and_exp_batch_match_expm_near_zero_and_pi(angle):
    xis = _twists(angle)
    batch = lie.exp_batch(xis)
    for xi, g in zip(xis, batch, strict=True):
        reference = expm(hat(xi))
        np.testing.assert_allclose(lie.exp(xi), reference, atol=1e-12)
        np.testing.assert_allclose(g, lie.exp(xi), rtol=0, atol=1e-14)


@pytest.mark.parametrize("angle", ANGLES)
def test_log_and_log_batch_invert_exp_near_zero_and_pi(angle):
    """The scalar log and the batch log are one formula: they agree to round-off, and both
    invert expm (at π the sign of ω is a free choice, so exp(log g) = g is what is checked)."""
    gs = np.array([expm(hat(xi)) for xi in _twists(angle, seed=1)])
    batch = lie.log_batch(gs)
    for g, xi in zip(gs, batch, strict=True):
        one = lie.log(g)
        # ω from (R − Rᵀ)/(2 sin θ) carries ε/sin θ of round-off next to π (1.2e-12 between
        # the two at θ = π − 1e-3 with numpy 1.24's kernels)
        tol = 1e-13 if angle < np.pi / 2 else max(1e-13, 20 * np.finfo(float).eps
                                                   / abs(np.sin(angle)))
        np.testing.assert_allclose(xi, one, rtol=0, atol=tol)
        np.testing.assert_allclose(expm(hat(one)), g, atol=1e-12)
        assert np.linalg.norm(one[3:]) == pytest.approx(angle, abs=1e-9)
        R = g[:3, :3]
        np.testing.assert_allclose(one[3:], lie.rotation_log(R), rtol=0, atol=1e-15)


def test_inverse_batch_and_inverse_invert_poses():
    gs = lie.exp_batch(np.random.default_rng(2).normal(size=(5, 6)))
    inv = lie.inverse_batch(gs)
    for g, gi in zip(gs, inv, strict=True):
        np.testing.assert_allclose(gi, np.linalg.inv(g), atol=1e-14)
        np.testing.assert_array_equal(lie.inverse(g), gi)
    assert lie.log_batch(np.zeros((0, 4, 4))).shape == (0, 6)


@pytest.mark.parametrize("theta", [1.0001e-3, 1.3e-3, 2e-3, 1e-2, 0.1, 1.0, 3.0])
def test_exp_and_log_to_round_off_against_40_digits(theta):
    """exp and log (scalar and batch) against mpmath's expm/logm at 40 digits, in the range
    just above the series cutoff where 1 − cos θ would cost digits (log's v was off by 1.5e-10
    at θ = 1.3e-3 before the half-angle forms)."""
    import mpmath

    mpmath.mp.dps = 40
    rng = np.random.default_rng(int(theta * 1e6))
    for _ in range(5):
        w = rng.normal(size=3)
        w *= theta / np.linalg.norm(w)
        xi = np.concatenate([rng.normal(size=3), w])
        X = np.zeros((4, 4))
        X[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
        X[:3, 3] = xi[:3]
        g = np.array(mpmath.expm(mpmath.matrix(X.tolist())).tolist(), dtype=float)
        for exp in (lie.exp, lambda x: lie.exp_batch(x[None])[0]):
            np.testing.assert_allclose(exp(xi), g, rtol=0, atol=2e-15)
        L = mpmath.logm(mpmath.matrix(g.tolist()))  # the exact log of the rounded g
        ref = np.array([float(L[i, j]) for i, j in ((0, 3), (1, 3), (2, 3), (2, 1), (0, 2),
                                                     (1, 0))])
        for log in (lie.log, lambda h: lie.log_batch(h[None])[0]):
            np.testing.assert_allclose(log(g), ref, rtol=0, atol=4e-15)


@pytest.mark.parametrize("angle", ANGLES)
def test_exp_each_and_rotation_exp_each_are_the_scalar_exps_bit_for_bit(angle):
    """The batches of the sampled paths: the floats of exp / rotation_exp one at a time (so a
    sampled path equals its pose(t)), both close to expm."""
    xis = _twists(angle)
    g = lie.exp_each(xis)
    R = lie.rotation_exp_each(xis[:, 3:])
    for xi, gk, Rk in zip(xis, g, R, strict=True):
        np.testing.assert_array_equal(gk, lie.exp(xi))
        np.testing.assert_array_equal(Rk, lie.rotation_exp(xi[3:]))
        np.testing.assert_allclose(gk, expm(hat(xi)), atol=1e-12)
    assert lie.exp_each(np.zeros((0, 6))).shape == (0, 4, 4)


def test_log_rows_is_log_of_the_rows():
    rng = np.random.default_rng(3)
    for xi in rng.normal(size=(20, 6)):
        g = lie.exp(xi)
        rows = g.tolist()
        np.testing.assert_array_equal(np.array(lie.log_rows(rows[0], rows[1], rows[2])),
                                      lie.log(g))
        np.testing.assert_allclose(lie.exp(lie.log(g)), g, atol=1e-12)
