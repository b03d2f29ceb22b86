"""qprr.pose, pose-like objects (mink.SE3, spatialmath-like), and θ(t₀) = IK(g*(t₀))."""

import warnings

import numpy as np
import pytest

import qprr
from qprr.errors import InputError, NotRigidTransformError, QprrError, QprrWarning
from qprr.initial import initial_configuration
from qprr.poses import as_pose, quat_to_rotation, rpy_to_rotation


def _rot(axis, angle):
    return qprr.lie.rotation_exp(np.asarray(axis, float) * angle)


def test_pose_from_rpy_is_urdf_zyx():
    r, p, y = 0.3, -0.4, 1.1
    g = qprr.pose([1.0, 2.0, 3.0], rpy=[r, p, y])
    expected = _rot([0, 0, 1], y) @ _rot([0, 1, 0], p) @ _rot([1, 0, 0], r)
    np.testing.assert_allclose(g[:3, :3], expected, atol=1e-15)
    np.testing.assert_array_equal(g[:3, 3], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(g[3], [0, 0, 0, 1])


def test_pose_from_quat_is_scalar_first_as_mujoco():
    import mujoco

    quat = np.array([0.9, 0.1, -0.3, 0.2])
    quat /= np.linalg.norm(quat)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    g = qprr.pose([0, 0, 0], quat=quat)
    np.testing.assert_allclose(g[:3, :3], mat.reshape(3, 3), atol=1e-15)
    # not normalised: the same rotation (as MuJoCo normalises body_quat)
    np.testing.assert_allclose(quat_to_rotation(3 * quat), g[:3, :3], atol=1e-15)
    # a half-turn about x: (w, x, y, z) = (0, 1, 0, 0)
    np.testing.assert_allclose(quat_to_rotation([0, 1, 0, 0]), np.diag([1.0, -1.0, -1.0]),
                               atol=1e-15)


def test_pose_from_R_and_default_identity():
    R = rpy_to_rotation([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(qprr.pose([0, 0, 1], R=R)[:3, :3], R)
    np.testing.assert_array_equal(qprr.pose(), np.eye(4))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"quat": [1, 0, 0, 0], "rpy": [0, 0, 0]}, "give one rotation"),
    ({"quat": [0, 0, 0, 0]}, "is zero"),
    ({"quat": [1, 0, 0]}, "expected 4 numbers"),
    ({"rpy": [0, np.nan, 0]}, "NaN"),
    ({"R": np.ones((3, 3))}, "orthonormal"),
    ({"R": np.eye(4)}, "3×3"),
])
def test_pose_rejects_bad_rotations(kwargs, match):
    with pytest.raises(InputError, match=match):
        qprr.pose([0, 0, 0], **kwargs)


def test_bad_position_is_an_input_error():
    with pytest.raises(InputError, match="position"):
        qprr.pose([0, 0])


class _SpatialmathLike:
    """What spatialmath's SE3 offers: the matrix as ``.A``."""

    def __init__(self, g):
        self.A = g


def test_mink_se3_and_spatialmath_like_objects_are_poses():
    mink = pytest.importorskip("mink")
    robot = qprr.Robot.load("panda")
    g = robot.fk(robot.home)
    se3 = mink.SE3.from_matrix(g)
    np.testing.assert_allclose(as_pose(se3), g, atol=1e-12)
    np.testing.assert_allclose(qprr.lie.check_pose(se3), g, atol=1e-12)
    np.testing.assert_array_equal(qprr.lie.check_pose(_SpatialmathLike(g)), g)
    # every entry point goes through check_pose: the IK takes a mink.SE3 target
    q = qprr.ik(robot, se3, robot.home)
    assert qprr.lie.pose_error(robot.fk(q), g)[0] < 1e-9
    path = qprr.StraightLine(se3, _SpatialmathLike(g @ qprr.lie.exp(0.05 * np.ones(6))), 1.0)
    np.testing.assert_allclose(path.pose(0.0), g, atol=1e-12)


def test_unreadable_pose_object_says_what_is_accepted():
    with pytest.raises(NotRigidTransformError, match=r"as_matrix\(\) \(mink.SE3\)"):
        qprr.lie.check_pose(object(), "target")
    with pytest.raises(NotRigidTransformError, match="4×4"):
        qprr.lie.check_pose(np.eye(3), "target")


# -- θ(t₀) = IK(g*(t₀)) ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def panda():
    return qprr.Robot.load("panda")


def test_q0_none_solves_the_ik_of_the_start_pose(panda):
    q_true = panda.home + np.array([0.2, -0.1, 0.1, 0.15, -0.1, 0.2, 0.1])
    g0 = panda.fk(q_true)
    q0 = initial_configuration(panda, g0)
    dp, dr = qprr.lie.pose_error(panda.fk(q0), g0)
    assert dp < 1e-9 and dr < 1e-9


def test_q0_none_with_an_unreachable_pose_is_an_ik_error(panda):
    far = qprr.pose([3.0, 0.0, 0.5])
    with pytest.raises(qprr.IKError, match=r"initial configuration θ\(t₀\) = IK") as info:
        initial_configuration(panda, far, max_iter=20)
    assert isinstance(info.value, QprrError) and info.value.q.shape == (7,)


def test_q0_on_the_path_is_returned_silently(panda):
    g0 = panda.fk(panda.home)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q0 = initial_configuration(panda, g0, panda.home + 1e-6)
    np.testing.assert_array_equal(q0, panda.home + 1e-6)


def test_q0_off_the_path_warns_or_raises_when_strict(panda):
    g0 = panda.fk(panda.home)
    off = panda.home.copy()
    off[0] += 0.2  # the 0.2 rad: about 0.1 m at the flange
    with pytest.warns(QprrWarning, match="mm and .* mrad from the start of the path"):
        q0 = initial_configuration(panda, g0, off)
    np.testing.assert_array_equal(q0, off)
    assert issubclass(QprrWarning, UserWarning)
    with pytest.raises(QprrError, match="q0=None") as info:
        initial_configuration(panda, g0, off, strict=True)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(("shift", "warns"), [
    (np.array([0.9e-3, 0, 0]), False), (np.array([1.1e-3, 0, 0]), True)])
def test_the_one_millimetre_threshold(panda, shift, warns):
    g0 = panda.fk(panda.home)
    g0[:3, 3] += shift
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        initial_configuration(panda, g0, panda.home)
    assert any(issubclass(w.category, QprrWarning) for w in caught) == warns


def test_the_one_milliradian_threshold(panda):
    g0 = panda.fk(panda.home)
    for angle, warns in ((0.9e-3, False), (1.1e-3, True)):
        g = g0.copy()
        g[:3, :3] = g0[:3, :3] @ _rot([0, 0, 1], angle)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            initial_configuration(panda, g, panda.home)
        assert any(issubclass(w.category, QprrWarning) for w in caught) == warns
