"""qprr.Robot: loading, attributes, and the body/spatial Jacobians against finite differences.

FK itself is checked against the DH tables in ``test_models.py``; here the Jacobians are checked
against central differences of ``fk`` through the SE(3) logarithm, computed with
``scipy.linalg.logm`` (independent of qprr's own Lie-group code).
"""

from __future__ import annotations

import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest
import scipy.linalg
from helpers import robot
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import qprr
from qprr.robot import MODELS_DIR

ROBOTS = {"panda": 7, "ur5e": 6, "planar3r": 3}
FD_STEP = 1e-6
FD_TOL = 1e-6

SETTINGS = settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

# --- independent SE(3) helpers ------------------------------------------------------------


def se3_log(g: np.ndarray) -> np.ndarray:
    """Twist (v, ω) of a 4×4 rigid transform via the matrix logarithm (scipy)."""
    M = np.real(scipy.linalg.logm(g))
    return np.array([M[0, 3], M[1, 3], M[2, 3], M[2, 1], M[0, 2], M[1, 0]])


def hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def adjoint(g: np.ndarray) -> np.ndarray:
    R, p = g[:3, :3], g[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[:3, 3:] = hat(p) @ R
    Ad[3:, 3:] = R
    return Ad


def fd_jacobian(r: qprr.Robot, q: np.ndarray, frame: str, h: float = FD_STEP) -> np.ndarray:
    """Central differences: body log(g⁻¹ g(q ± h eᵢ)), spatial log(g(q ± h eᵢ) g⁻¹), over 2h."""
    g0 = r.fk(q)
    g0_inv = np.linalg.inv(g0)
    J = np.empty((6, r.n))
    for i in range(r.n):
        e = np.zeros(r.n)
        e[i] = h
        gp, gm = r.fk(q + e), r.fk(q - e)
        if frame == "body":
            J[:, i] = (se3_log(g0_inv @ gp) - se3_log(g0_inv @ gm)) / (2 * h)
        else:
            J[:, i] = (se3_log(gp @ g0_inv) - se3_log(gm @ g0_inv)) / (2 * h)
    return J


# --- loading ----------------------------------------------------------------------------


def test_available_models_lists_the_shipped_robots():
    assert set(ROBOTS) <= set(qprr.available_models())


@pytest.mark.parametrize("name", ROBOTS)
def test_load_by_name(name):
    r = qprr.Robot.load(name)
    assert isinstance(r, qprr.Robot)
    assert r.name == name
    assert r.n == ROBOTS[name]
    assert r.ee_site == "ee"
    assert len(r.joint_names) == r.n


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("as_str", [False, True])
def test_load_by_path_matches_load_by_name(name, as_str):
    path = MODELS_DIR / f"{name}.xml"
    r = qprr.Robot.load(str(path) if as_str else path)
    assert r.n == ROBOTS[name]
    q = robot(name).home
    np.testing.assert_array_equal(r.fk(q), robot(name).fk(q))
    np.testing.assert_array_equal(r.jacobian(q), robot(name).jacobian(q))


def test_unknown_name_lists_available_models():
    with pytest.raises(qprr.ModelError) as info:
        qprr.Robot.load("kuka_iiwa_does_not_exist")
    msg = str(info.value)
    assert "kuka_iiwa_does_not_exist" in msg
    for name in ROBOTS:
        assert name in msg
    assert isinstance(info.value, qprr.QprrError)


def test_missing_file_path_raises_model_error(tmp_path):
    with pytest.raises(qprr.ModelError, match="does not exist"):
        qprr.Robot.load(tmp_path / "nope.xml")


def test_unparseable_file_raises_model_error(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(qprr.ModelError):
        qprr.Robot.load(path)


def _write(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / f"{name}.xml"
    path.write_text(f"<mujoco model='{name}'><worldbody>{body}</worldbody></mujoco>")
    return path


FREE_BODY = """
<body name="floating">
  <freejoint name="float_base"/>
  <geom type="sphere" size="0.1"/>
  <site name="ee"/>
</body>"""

BALL_BODY = """
<body name="link1">
  <joint name="shoulder" type="hinge" axis="0 0 1"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
  <body name="link2" pos="0.3 0 0">
    <joint name="wrist_ball" type="ball"/>
    <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
    <site name="ee" pos="0.2 0 0"/>
  </body>
</body>"""


@pytest.mark.parametrize(("body", "joint"), [(FREE_BODY, "float_base"), (BALL_BODY, "wrist_ball")])
def test_free_or_ball_joint_raises_model_error(tmp_path, body, joint):
    path = _write(tmp_path, "unsupported", body)
    with pytest.raises(qprr.ModelError) as info:
        qprr.Robot.load(path)
    msg = str(info.value)
    assert joint in msg
    assert "hinge" in msg and "slide" in msg


NO_EE_BODY = """
<body name="link1">
  <joint name="j1" type="hinge" axis="0 0 1"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
  <site name="tool" pos="0.3 0 0"/>
  <site name="camera" pos="0.1 0 0"/>
</body>"""


def test_missing_ee_site_names_the_sites(tmp_path):
    path = _write(tmp_path, "no_ee", NO_EE_BODY)
    with pytest.raises(qprr.ModelError) as info:
        qprr.Robot.load(path)
    msg = str(info.value)
    assert "'ee'" in msg
    assert "tool" in msg and "camera" in msg


def test_ee_site_override(tmp_path):
    path = _write(tmp_path, "no_ee", NO_EE_BODY)
    r = qprr.Robot.load(path, ee_site="tool")
    assert r.n == 1
    assert r.ee_site == "tool"
    np.testing.assert_allclose(r.fk(np.zeros(1))[:3, 3], [0.3, 0.0, 0.0], atol=1e-12)
    with pytest.raises(qprr.ModelError, match="tool"):
        qprr.Robot.load("planar3r", ee_site="tool")


HINGE_SLIDE_BODY = """
<body name="carriage">
  <joint name="rail" type="slide" axis="1 0 0" range="-0.5 0.5"/>
  <geom type="box" size="0.05 0.05 0.05"/>
  <body name="arm" pos="0 0 0.1">
    <joint name="pivot" type="hinge" axis="0 1 0"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.02"/>
    <site name="ee" pos="0 0 0.4" euler="0.3 0 0"/>
  </body>
</body>"""


def test_slide_and_hinge_model_loads_with_default_limits(tmp_path):
    r = qprr.Robot.load(_write(tmp_path, "rail_arm", HINGE_SLIDE_BODY))
    assert r.n == 2
    assert r.joint_names == ["rail", "pivot"]
    np.testing.assert_array_equal(r.q_min, [-0.5, -np.inf])
    np.testing.assert_array_equal(r.q_max, [0.5, np.inf])
    np.testing.assert_array_equal(r.qdot_max, [np.inf, np.inf])
    q = np.array([0.2, 0.7])
    for frame in ("body", "spatial"):
        J = r.jacobian(q, frame=frame)
        np.testing.assert_allclose(J, fd_jacobian(r, q, frame), atol=FD_TOL)


# --- attributes ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_attributes_shapes_and_values(name):
    r = robot(name)
    n = ROBOTS[name]
    for attr in ("q_min", "q_max", "qdot_max", "torque_max", "kp", "kd", "home"):
        value = getattr(r, attr)
        assert isinstance(value, np.ndarray), attr
        assert value.shape == (n,), attr
        assert value.dtype == np.float64, attr
    assert np.all(r.q_min < r.q_max)
    assert np.all(np.isfinite(r.q_min)) and np.all(np.isfinite(r.q_max))
    assert np.all(r.qdot_max > 0) and np.all(np.isfinite(r.qdot_max))
    assert r.within_limits(r.home)


@pytest.mark.parametrize("name", ROBOTS)
def test_fk_is_a_rigid_transform(name):
    r = robot(name)
    g = r.fk(r.home)
    assert g.shape == (4, 4)
    R = g[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(g[3], [0.0, 0.0, 0.0, 1.0])


# --- Jacobians ----------------------------------------------------------------------------


def _check_jacobians(r: qprr.Robot, q: np.ndarray) -> None:
    Jb = r.jacobian(q, frame="body")
    Js = r.jacobian(q, frame="spatial")
    assert Jb.shape == Js.shape == (6, r.n)
    np.testing.assert_allclose(Jb, fd_jacobian(r, q, "body"), rtol=0, atol=FD_TOL)
    np.testing.assert_allclose(Js, fd_jacobian(r, q, "spatial"), rtol=0, atol=FD_TOL)
    g, Jb2 = r.fk_jacobian(q, frame="body")
    np.testing.assert_array_equal(g, r.fk(q))
    np.testing.assert_array_equal(Jb2, Jb)
    # J^s = Ad_g J^b.
    np.testing.assert_allclose(Js, adjoint(g) @ Jb, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobians_at_home(name):
    _check_jacobians(robot(name), robot(name).home)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobians_at_zero_configuration(name):
    r = robot(name)
    q = np.clip(np.zeros(r.n), r.q_min, r.q_max)
    _check_jacobians(r, q)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobians_at_random_configurations(name):
    r = robot(name)

    @SETTINGS
    @given(seed=st.integers(0, 2**32 - 1))
    def check(seed):
        q = r.random_configuration(np.random.default_rng(seed), margin=1e-3)
        _check_jacobians(r, q)

    check()


def test_planar3r_jacobian_is_tall_and_planar():
    r = robot("planar3r")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = r.random_configuration(rng)
        Jb = r.jacobian(q)
        assert Jb.shape == (6, 3)
        assert Jb.shape[0] > Jb.shape[1]
        # In-plane motion only: no v_z, ω_x, ω_y.
        np.testing.assert_allclose(Jb[[2, 3, 4]], 0.0, atol=1e-12)
        np.testing.assert_allclose(Jb[5], 1.0, atol=1e-12)
        assert np.linalg.matrix_rank(Jb) == 3 or abs(np.sin(q[1])) + abs(np.sin(q[2])) < 1e-6


def test_planar3r_stretched_out_body_jacobian():
    # All links along x, tip at (1.5, 0, 0): body-frame v_y of joint i is its distance to the tip.
    Jb = robot("planar3r").jacobian(np.zeros(3))
    np.testing.assert_allclose(Jb[1], [1.5, 1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(Jb[0], 0.0, atol=1e-12)


# --- bad input ----------------------------------------------------------------------------


def _bad_qs(n: int) -> list[tuple[str, object]]:
    nan = np.zeros(n)
    nan[0] = np.nan
    inf = np.zeros(n)
    inf[-1] = np.inf
    return [
        ("nan", nan),
        ("inf", inf),
        ("too long", np.zeros(n + 1)),
        ("too short", np.zeros(n - 1)),
        ("column", np.zeros((n, 1))),
        ("row", np.zeros((1, n))),
        ("scalar", 0.0),
    ]


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("method", ["fk", "jacobian", "fk_jacobian", "within_limits"])
def test_bad_q_raises_input_error(name, method):
    r = robot(name)
    for label, q in _bad_qs(r.n):
        if method == "fk" and label == "row":
            continue  # a (1, n) array is a batch of one for fk (tested below)
        with pytest.raises(qprr.InputError) as info:
            getattr(r, method)(q)
        assert isinstance(info.value, ValueError), label
        assert isinstance(info.value, qprr.QprrError), label
        assert info.value.argument == "q", label
        assert str(info.value).startswith("q:"), label


def test_bad_shape_message_names_expected_shape():
    with pytest.raises(qprr.InputError, match=r"\(7,\)"):
        robot("panda").fk(np.zeros(6))


@pytest.mark.parametrize("frame", ["world", "Body", ""])
def test_bad_frame_raises_input_error(frame):
    r = robot("ur5e")
    with pytest.raises(qprr.InputError, match="frame"):
        r.jacobian(r.home, frame=frame)


# --- MuJoCo Menagerie arms, URDF, end-effector frames, joint selection, keyframes ------------

DATA = Path(__file__).resolve().parent / "data"
MENAGERIE_UR5E = DATA / "menagerie" / "ur5e.xml"
MENAGERIE_PANDA = DATA / "menagerie" / "panda.xml"
URDF_ARM = DATA / "arm6.urdf"
PANDA_ARM = [f"joint{i}" for i in range(1, 8)]


def _plain(path: Path) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)


def test_menagerie_panda_hand_body_is_the_end_effector():
    r = qprr.Robot.load(MENAGERIE_PANDA, "hand")
    assert (r.ee, r.ee_kind, r.n) == ("hand", "body", 7)
    assert r.joint_names == PANDA_ARM  # the finger slides are not on the chain to the hand
    model, data = _plain(MENAGERIE_PANDA)
    key = model.key("home")
    np.testing.assert_array_equal(r.home, key.qpos[:7])
    assert r.home_source == "keyframe 'home'" and r.keyframe == "home"
    np.testing.assert_array_equal(r.ctrl_ref, key.ctrl)
    # Torque limits from forcerange, not from the position servos' ctrlrange (±2.9 rad).
    np.testing.assert_array_equal(r.torque_max, [87.0] * 4 + [12.0] * 3)
    # FK is MuJoCo's body frame with the fingers held at the keyframe.
    q = r.home + 0.1
    data.qpos[:] = key.qpos
    data.qpos[:7] = q
    mujoco.mj_kinematics(model, data)
    g = r.fk(q)
    np.testing.assert_allclose(g[:3, 3], data.xpos[model.body("hand").id], atol=1e-14)
    np.testing.assert_allclose(g[:3, :3], data.xmat[model.body("hand").id].reshape(3, 3),
                               atol=1e-14)
    _check_jacobians(r, q)


def test_menagerie_ur5e_needs_its_end_effector_named():
    with pytest.raises(qprr.ModelError) as info:
        qprr.Robot.load(MENAGERIE_UR5E)
    msg = str(info.value)
    assert "'ee'" in msg and "attachment_site" in msg and "wrist_3_link" in msg
    r = qprr.Robot.load(MENAGERIE_UR5E, "attachment_site")
    assert (r.ee_kind, r.n) == ("site", 6)
    np.testing.assert_array_equal(r.torque_max, [150.0] * 3 + [28.0] * 3)
    np.testing.assert_array_equal(r.qdot_max, np.full(6, np.inf))  # the file gives none
    assert np.linalg.svd(r.jacobian(r.home), compute_uv=False)[-1] > 0.1  # not singular
    _check_jacobians(r, r.home + 0.05)


def test_joint_selection_and_addresses():
    every = [*PANDA_ARM, "finger_joint1", "finger_joint2"]
    r = qprr.Robot.load(MENAGERIE_PANDA, "hand", joints=every[::-1])
    assert r.joint_names == every  # qpos order, whatever order they were given in
    np.testing.assert_array_equal(r.qpos_adr, np.arange(9))
    J = r.jacobian(r.home)
    np.testing.assert_array_equal(J[:, 7:], 0.0)  # the fingers do not move the hand
    some = qprr.Robot.load(MENAGERIE_PANDA, "hand", joints=["joint2", "joint4", "joint6"])
    q = np.array([0.1, -1.2, 1.4])
    full = qprr.Robot.load(MENAGERIE_PANDA, "hand")
    q7 = full.home.copy()
    q7[[1, 3, 5]] = q
    np.testing.assert_allclose(some.fk(q), full.fk(q7), atol=1e-15)
    np.testing.assert_allclose(some.jacobian(q), full.jacobian(q7)[:, [1, 3, 5]], atol=1e-15)
    with pytest.raises(qprr.ModelError, match="finger_joint1"):
        qprr.Robot.load(MENAGERIE_PANDA, "hand", joints=["joint1", "thumb"])


def test_home_choices():
    r = qprr.Robot.load(MENAGERIE_PANDA, "hand", home=np.full(7, 0.1) - [0, 0, 0, 2, 0, 0, 0])
    assert r.home_source == "argument" and r.home[3] == pytest.approx(-1.9)
    with pytest.raises(qprr.ModelError, match="'home'"):
        qprr.Robot.load(MENAGERIE_PANDA, "hand", home="ready")
    with pytest.raises(qprr.InputError):
        qprr.Robot.load(MENAGERIE_PANDA, "hand", home=np.zeros(9))
    assert qprr.Robot.load(URDF_ARM, "tool0").home_source == "zeros clipped to the limits"


CLASH = """
<body name="link1">
  <joint name="j1" type="hinge" axis="0 0 1"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
  <body name="tool" pos="0.3 0 0">
    <geom type="sphere" size="0.02"/>
  </body>
  <site name="tool" pos="0.1 0 0"/>
</body>"""


def test_site_wins_over_body_of_the_same_name(tmp_path):
    r = qprr.Robot.load(_write(tmp_path, "clash", CLASH), "tool")
    assert r.ee_kind == "site"
    np.testing.assert_allclose(r.fk(np.zeros(1))[:3, 3], [0.1, 0.0, 0.0], atol=1e-12)


def test_urdf_arm_loads_with_its_limits():
    r = qprr.Robot.load(URDF_ARM, "tool0")  # a fixed-joint link stays a body
    assert (r.n, r.ee_kind, r.model.nu) == (6, "body", 0)
    np.testing.assert_array_equal(r.torque_max, [80, 80, 40, 12, 12, 12])  # <limit effort>
    np.testing.assert_array_equal(r.qdot_max, [2, 2, 2.5, 3, 3, 3])  # <limit velocity>
    assert np.isinf(r.q_max[5])  # continuous joint
    # tool0 at x = 0.35 + 0.08 + 0.06 + 0.05, z = 0.1 + 0.1 + 0.4.
    np.testing.assert_allclose(r.fk(np.zeros(6))[:3, 3], [0.54, 0.0, 0.6], atol=1e-12)
    _check_jacobians(r, np.array([0.3, -0.4, 0.5, 0.6, -0.7, 0.8]))
    r2 = qprr.Robot.load(URDF_ARM, "tool0", qdot_max=1.5)
    np.testing.assert_array_equal(r2.qdot_max, np.full(6, 1.5))


def test_default_gains_from_effective_inertia_at_home():
    r = qprr.Robot.load(MENAGERIE_UR5E, "attachment_site")
    model, data = _plain(MENAGERIE_UR5E)
    data.qpos[:] = r.home
    mujoco.mj_forward(model, data)
    M = np.zeros((6, 6))  # column by column with mj_mulM (independent of arm_inertia's mj_fullM)
    for i, e in enumerate(np.eye(6)):
        col = np.zeros(6)
        mujoco.mj_mulM(model, data, col, e)
        M[:, i] = col
    m = 1.0 / np.diag(np.linalg.inv(M))
    w = r.bandwidth
    assert w == qprr.robot.DEFAULT_BANDWIDTH
    np.testing.assert_allclose(r.inertia, m, rtol=1e-12)
    np.testing.assert_allclose(r.kp, m * w**2, rtol=1e-12)
    np.testing.assert_allclose(r.kd, 2 * m * w, rtol=1e-12)
    # The property the choice rests on: every eigenvalue of M⁻¹K_p is below n ω².
    assert np.max(np.linalg.eigvals(np.linalg.solve(M, np.diag(r.kp))).real) <= 6 * w**2
    # The shipped models keep their tuned gains.
    assert np.isnan(robot("panda").bandwidth)


def test_batched_fk_and_pickling_with_a_selection():
    r = qprr.Robot.load(MENAGERIE_PANDA, "hand")
    qs = np.array([r.random_configuration(np.random.default_rng(k)) for k in range(5)])
    g = r.fk(qs)
    assert g.shape == (5, 4, 4)
    for k in range(5):
        np.testing.assert_array_equal(g[k], r.fk(qs[k]))
    assert r.fk(qs[:0]).shape == (0, 4, 4)
    with pytest.raises(qprr.InputError, match=r"\(K, 7\)"):
        r.fk(np.zeros((3, 9)))
    with pytest.raises(qprr.InputError):
        r.fk(np.full((2, 7), np.nan))
    r2 = pickle.loads(pickle.dumps(r))
    np.testing.assert_array_equal(r2.fk(qs[1]), r.fk(qs[1]))
    np.testing.assert_array_equal(r2.jacobian(qs[2]), r.jacobian(qs[2]))


@pytest.mark.parametrize(("path", "ee", "kind"), [(MENAGERIE_PANDA, "hand", "body"),
                                                  (MENAGERIE_UR5E, "attachment_site", "site")])
def test_matches_mink_frames_and_keyframe(path, ee, kind):
    """mink (an independent MuJoCo IK library) sees the same frame, keyframe and Jacobian."""
    mink = pytest.importorskip("mink")
    r = qprr.Robot.load(path, ee)
    cfg = mink.Configuration(r.model)
    cfg.update_from_keyframe("home")
    np.testing.assert_array_equal(cfg.q, r.qpos_ref)
    np.testing.assert_allclose(cfg.get_transform_frame_to_world(ee, kind).as_matrix(),
                               r.fk(r.home), atol=1e-12)
    J = cfg.get_frame_jacobian(ee, kind)  # body Jacobian, rows (v, ω), all nv columns
    np.testing.assert_allclose(J[:, r.dof_adr], r.jacobian(r.home), atol=1e-12)


def test_chain_numerics_serve_a_selection_of_the_chain():
    full = robot("panda")
    some = qprr.Robot.load("panda", joints=["joint1", "joint2", "joint4"])
    for attr in ("home", "qdot_max", "kp", "kd", "torque_max", "q_min", "q_max"):
        np.testing.assert_array_equal(getattr(some, attr), getattr(full, attr)[[0, 1, 3]],
                                      err_msg=attr)
    np.testing.assert_array_equal(
        qprr.Robot.load(MENAGERIE_UR5E, "attachment_site", qdot_max=[1, 1, 1, 2, 2, np.inf])
        .qdot_max, [1, 1, 1, 2, 2, np.inf])
    with pytest.raises(qprr.InputError, match="qdot_max"):
        qprr.Robot.load(MENAGERIE_UR5E, "attachment_site", qdot_max=[1.0, 2.0])


def test_bandwidth_numeric_sets_the_default_gains():
    spec = mujoco.MjSpec.from_file(str(MENAGERIE_UR5E))
    spec.add_numeric(name="qprr_bandwidth", data=[20.0])
    r = qprr.Robot(name="ur5e_soft", model=spec.compile(), ee="attachment_site")
    ref = qprr.Robot.load(MENAGERIE_UR5E, "attachment_site")
    assert r.bandwidth == 20.0
    np.testing.assert_allclose(r.kp, ref.kp * (20.0 / ref.bandwidth) ** 2, rtol=1e-12)
    np.testing.assert_allclose(r.kd, ref.kd * (20.0 / ref.bandwidth), rtol=1e-12)
