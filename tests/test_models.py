"""MJCF model checks against the independent DH reference in ``tests/dh.py``.

Uses plain ``mujoco`` only (no qprr import).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

TESTS_DIR = Path(__file__).resolve().parent
MODELS_DIR = TESTS_DIR.parent / "models"

# Load the DH reference by path so this works with or without tests/__init__.py.
_spec = importlib.util.spec_from_file_location("qprr_tests_dh", TESTS_DIR / "dh.py")
dh = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dh)

TWO_PI = 2 * np.pi

# Published data: joint names, position limits (rad), velocity limits (rad/s), torques (N m).
SPECS = {
    "panda": dict(
        fk=dh.panda_fk,
        joints=[f"joint{i}" for i in range(1, 8)],
        q_min=[-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
        q_max=[2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        qdot_max=[2.1750] * 4 + [2.6100] * 3,
        tau_max=[87] * 4 + [12] * 3,
    ),
    "ur5e": dict(
        fk=dh.ur5e_fk,
        joints=["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"],
        q_min=[-TWO_PI] * 6,
        q_max=[TWO_PI] * 6,
        qdot_max=[np.pi] * 6,
        tau_max=[150, 150, 150, 28, 28, 28],
    ),
    "planar3r": dict(
        fk=dh.planar3r_fk,
        joints=["joint1", "joint2", "joint3"],
        q_min=[-np.pi] * 3,
        q_max=[np.pi] * 3,
        qdot_max=[2.0] * 3,
        tau_max=[20] * 3,
    ),
}
CUSTOM_NUMERICS = ("qprr_qdot_max", "qprr_kp", "qprr_kd", "qprr_home")
N_SAMPLES = 50
TOL = 1e-9

_cache: dict[str, mujoco.MjModel] = {}


def load(name: str) -> mujoco.MjModel:
    if name not in _cache:
        _cache[name] = mujoco.MjModel.from_xml_path(str(MODELS_DIR / f"{name}.xml"))
    return _cache[name]


def numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    assert nid >= 0, f"missing <numeric name={name!r}>"
    adr, size = model.numeric_adr[nid], model.numeric_size[nid]
    return np.array(model.numeric_data[adr : adr + size])


def qpos_index(model: mujoco.MjModel, joints: list[str]) -> np.ndarray:
    return np.array([model.jnt_qposadr[model.joint(j).id] for j in joints])


@pytest.fixture(params=list(SPECS), ids=list(SPECS))
def robot(request):
    name = request.param
    return name, load(name), SPECS[name]


def test_site_pose_matches_dh(robot):
    name, model, spec = robot
    data = mujoco.MjData(model)
    site = model.site("ee").id
    idx = qpos_index(model, spec["joints"])
    lo, hi = np.array(spec["q_min"]), np.array(spec["q_max"])
    rng = np.random.default_rng(0)
    worst_p = worst_r = 0.0
    for _ in range(N_SAMPLES):
        q = rng.uniform(lo, hi)
        data.qpos[:] = 0.0
        data.qpos[idx] = q
        mujoco.mj_kinematics(model, data)
        T = spec["fk"](q)
        p_err = np.linalg.norm(data.site_xpos[site] - T[:3, 3])
        r_err = np.linalg.norm(data.site_xmat[site].reshape(3, 3) - T[:3, :3])
        worst_p, worst_r = max(worst_p, p_err), max(worst_r, r_err)
    assert worst_p <= TOL, f"{name}: position error {worst_p:.3e} m"
    assert worst_r <= TOL, f"{name}: rotation error {worst_r:.3e}"


def test_zero_pose_matches_dh(robot):
    # The DH zero configuration must be the MJCF zero configuration.
    _, model, spec = robot
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    T = spec["fk"](np.zeros(model.nq))
    site = model.site("ee").id
    np.testing.assert_allclose(data.site_xpos[site], T[:3, 3], atol=TOL)
    np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), T[:3, :3], atol=TOL)


def test_joints_and_limits(robot):
    _, model, spec = robot
    n = len(spec["joints"])
    assert model.njnt == model.nq == model.nv == n
    for j, lo, hi in zip(spec["joints"], spec["q_min"], spec["q_max"], strict=True):
        jnt = model.joint(j)
        assert jnt.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.jnt_limited[jnt.id], j
        np.testing.assert_allclose(jnt.range, [lo, hi], rtol=0, atol=1e-12, err_msg=j)


def test_actuators(robot):
    _, model, spec = robot
    assert model.nu == model.njnt
    for j, tau in zip(spec["joints"], spec["tau_max"], strict=True):
        act = model.actuator(j)
        assert model.actuator_trntype[act.id] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_trnid[act.id, 0] == model.joint(j).id
        assert act.gear[0] == 1.0
        assert model.actuator_ctrllimited[act.id]
        np.testing.assert_allclose(act.ctrlrange, [-tau, tau], atol=1e-12)


def test_custom_numerics(robot):
    _, model, spec = robot
    n = model.nq
    vals = {k: numeric(model, k) for k in CUSTOM_NUMERICS}
    for k, v in vals.items():
        assert v.shape == (n,), k
    np.testing.assert_allclose(vals["qprr_qdot_max"], spec["qdot_max"], atol=1e-12)
    assert np.all(vals["qprr_kp"] > 0) and np.all(vals["qprr_kd"] > 0)
    home = vals["qprr_home"]
    assert np.all(home > np.array(spec["q_min"])) and np.all(home < np.array(spec["q_max"]))


def test_options_and_no_contacts(robot):
    _, model, spec = robot
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(model.body_mass[1:] > 0)
    # Arm geoms never collide (with each other or the floor), at any configuration.
    data = mujoco.MjData(model)
    idx = qpos_index(model, spec["joints"])
    rng = np.random.default_rng(1)
    for _ in range(10):
        data.qpos[idx] = rng.uniform(spec["q_min"], spec["q_max"])
        mujoco.mj_forward(model, data)
        assert data.ncon == 0


# --- the Menagerie test data and the CLI on model files ---------------------------------------

DATA_DIR = TESTS_DIR / "data"
MENAGERIE = {"ur5e.xml": "BSD-3-Clause", "panda.xml": "Apache-2.0"}


@pytest.mark.parametrize("name", list(MENAGERIE))
def test_menagerie_copies_keep_their_headers_and_have_no_meshes(name):
    path = DATA_DIR / "menagerie" / name
    head = path.read_text(encoding="utf-8")[:1200]
    assert "MuJoCo Menagerie" in head and "commit" in head and MENAGERIE[name] in head
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nmesh == 0 and model.nkey >= 1
    assert model.key("home").id == 0


def test_cli_models_file_describes_chain_and_end_effector(capsys):
    import json

    from qprr.cli import main

    panda = DATA_DIR / "menagerie" / "panda.xml"
    assert main(["models", str(panda), "--ee", "hand", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["ee"] == "hand" and row["ee_kind"] == "body" and row["joints"] == 7
    assert row["held_joints"] == ["finger_joint1", "finger_joint2"]
    assert row["actuation"] == "applied" and row["home_source"] == "keyframe 'home'"
    assert main(["models", str(panda), "--ee", "hand", "--joints", "joint1,joint2"]) == 0
    out = capsys.readouterr().out
    assert "planned joints       2: joint1 joint2" in out
    # Without --ee the file's lack of an 'ee' site is an error that lists the candidates.
    assert main(["models", str(DATA_DIR / "menagerie" / "ur5e.xml")]) == 2
    assert "attachment_site" in capsys.readouterr().err


def test_cli_demo_on_a_menagerie_file_with_its_end_effector(tmp_path, capsys):
    from qprr.cli import main

    ur5e = DATA_DIR / "menagerie" / "ur5e.xml"
    argv = ["demo", "--robot", str(ur5e), "--ee", "attachment_site", "--short", "--quiet",
            "--strict", "--plot", ""]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "ur5e" in out and "joint limits held                       True" in out


@pytest.mark.parametrize(("name", "ee"), [("ur5e.xml", "attachment_site"), ("panda.xml", "hand")])
def test_video_of_a_menagerie_arm(tmp_path, name, ee):
    """render_video maps the planned joints into the model's qpos (the Panda's 7 into 9, the
    fingers at the keyframe) and draws a mesh-free arm's collision geoms, not an empty scene
    (the Panda has only its fingertip pads left)."""
    import imageio.v3 as iio

    import qprr
    from qprr.render import render_video

    robot = qprr.Robot.load(DATA_DIR / "menagerie" / name, ee)
    qs = robot.home + np.linspace(0.0, 0.3, 8)[:, None]
    video = render_video(robot, qs, tmp_path / "arm.gif", times=np.linspace(0.0, 0.7, 8),
                         fps=10, width=160, height=120, shadows=False)
    frames = iio.imread(video, index=None).astype(float)
    assert frames.shape[0] >= 7
    assert frames[0].std() > (5.0 if name == "ur5e.xml" else 0.1)  # not a blank background
    assert np.abs(frames[-1] - frames[0]).mean() > 0.01  # the arm moved
