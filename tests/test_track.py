"""MuJoCo tracking of smooth joint references on the shipped robots (real simulation)."""

from __future__ import annotations

import copy
import warnings
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from qprr.errors import InputError, QprrError
from qprr.lie import rotation_angle, rotation_exp
from qprr.robot import Robot
from qprr.track import (
    SaturationError,
    SaturationWarning,
    SimulationError,
    TrackingLog,
    rotation_angles,
    track,
)
from qprr.trajectory import JointSpline, JointTrajectory

ROBOTS = ["panda", "ur5e", "planar3r"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> Robot:
    return Robot.load(request.param)


def smooth_samples(robot: Robot, duration: float = 1.0, amp: float = 0.2, omega: float = 1.0,
                   samples: int = 11) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ_k = θ_home + amp·sin(ω t_k + i), θ̇_k = amp·ω·cos(ω t_k + i) at a few samples."""
    t = np.linspace(0.0, duration, samples)
    phase = np.arange(robot.n, dtype=np.float64)
    q = robot.home + amp * np.sin(omega * t[:, None] + phase)
    qdot = amp * omega * np.cos(omega * t[:, None] + phase)
    return t, q, qdot


def smooth_reference(robot: Robot, **kw: float) -> JointSpline:
    return JointSpline(*smooth_samples(robot, **kw))


def test_tracks_smooth_reference(robot: Robot) -> None:
    log = track(robot, smooth_reference(robot))
    s = log.summary()
    print(f"\n{robot.name}: " + ", ".join(
        f"{k}={s[k]:.3g}" for k in (
            "rms_joint_error", "max_joint_error", "rms_position_error_planned",
            "max_position_error_planned", "rms_rotation_error_planned", "peak_torque",
            "max_torque_ratio", "real_time_factor")))
    assert isinstance(log, TrackingLog)
    assert len(log) == 1001 and log.n == robot.n
    assert log.t[0] == 0.0 and log.t[-1] == pytest.approx(1.0)
    for name in ("q", "qdot", "q_ref", "qdot_ref", "torque"):
        assert getattr(log, name).shape == (1001, robot.n)
    assert log.pose.shape == log.pose_planned.shape == (1001, 4, 4)
    assert log.pose_desired is None
    assert np.all(np.isnan(log.position_error_desired))
    # Loose bounds (measured values are far below, see the printout).
    assert s["rms_joint_error"] < 5e-3
    assert s["max_joint_error"] < 1e-2
    assert s["rms_position_error_planned"] < 5e-3
    assert s["max_position_error_planned"] < 1e-2
    assert s["rms_rotation_error_planned"] < np.radians(1.0)
    assert np.all(np.abs(log.torque) <= robot.torque_max + 1e-9)
    assert s["max_torque_ratio"] <= 1.0
    # Row 0 is the initial state θ*(t0), θ̇*(t0); the MuJoCo site pose agrees with robot.fk.
    np.testing.assert_allclose(log.q[0], log.q_ref[0], atol=1e-12)
    np.testing.assert_allclose(log.qdot[0], log.qdot_ref[0], atol=1e-12)
    k = 500
    np.testing.assert_allclose(log.pose[k], robot.fk(log.q[k]), atol=1e-12)
    assert log.position_error_planned[0] == pytest.approx(0.0, abs=1e-12)


def test_gravity_compensation_reduces_error(robot: Robot) -> None:
    ref = smooth_reference(robot)
    on = track(robot, ref, gravity_compensation=True).summary()
    off = track(robot, ref, gravity_compensation=False).summary()
    if robot.name == "planar3r":
        # All its hinge axes are parallel to gravity, so g(θ) = 0 and only the small Coriolis
        # feedforward differs: the errors are nearly the same.
        assert off["rms_joint_error"] == pytest.approx(on["rms_joint_error"], rel=0.2)
    else:
        assert off["rms_joint_error"] > 5 * on["rms_joint_error"]
        assert off["rms_position_error_planned"] > 5 * on["rms_position_error_planned"]


def test_trajectory_input_and_desired_motion() -> None:
    robot = Robot.load("planar3r")
    t, q, qdot = smooth_samples(robot, duration=0.3)
    traj = JointTrajectory(t=t, q=q, qdot=qdot, joint_names=robot.joint_names)
    spline = traj.spline()
    other = Robot.load("planar3r")  # its own MjData for the desired FK

    def desired(tk: float) -> np.ndarray:
        return other.fk(spline.q(tk))

    log = track(robot, traj, desired=desired)
    assert len(log) == 301
    assert log.pose_desired is not None and log.pose_desired.shape == (301, 4, 4)
    # The desired motion here is the FK of the plan, so both error measures coincide.
    np.testing.assert_allclose(log.position_error_desired, log.position_error_planned,
                               atol=1e-12)
    np.testing.assert_allclose(log.rotation_error_desired, log.rotation_error_planned,
                               atol=1e-9)
    s = log.summary()
    assert s["rms_position_error_desired"] == pytest.approx(s["rms_position_error_planned"])


def test_does_not_touch_robot_model_or_sim_state() -> None:
    robot = Robot.load("panda")
    dt = robot.model.opt.timestep
    log = track(robot, smooth_reference(robot, duration=0.2), sim_dt=0.002)
    assert log.dt == 0.002 and len(log) == 101
    assert robot.model.opt.timestep == dt
    assert robot.data.time == 0.0
    assert np.all(robot.data.ctrl == 0.0)


def test_duration_q0_progress_and_head() -> None:
    robot = Robot.load("ur5e")
    ref = smooth_reference(robot, duration=0.2)
    seen: list[float] = []
    q0 = ref.q(0.0) + 0.01
    log = track(robot, ref, duration=0.3, q0=q0, progress=seen.append)
    assert len(log) == 301 and log.duration == pytest.approx(0.3)
    np.testing.assert_allclose(log.q[0], q0)
    # Beyond t_end the reference holds its end value.
    np.testing.assert_allclose(log.q_ref[-1], ref.q(0.2))
    assert seen[-1] == 1.0 and seen == sorted(seen) and len(seen) > 10
    head = log.head(10)
    assert len(head) == 10 and head.torque.shape == (10, robot.n)
    assert head.torque_limit.shape == (robot.n,)


def test_torque_limits_saturate() -> None:
    robot = Robot.load("panda")
    with pytest.warns(SaturationWarning, match="torque limit"):
        log = track(robot, smooth_reference(robot, duration=0.2), torque_limits=2.0)
    assert np.all(np.abs(log.torque) <= 2.0 + 1e-12)
    s = log.summary()
    assert s["saturation_fraction"] > 0.5
    assert max(s["peak_torque_ratio"]) == pytest.approx(1.0)
    np.testing.assert_array_equal(log.torque_limit, np.full(robot.n, 2.0))


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"kp": -1.0}, "kp"),
        ({"kp": [100.0, 100.0]}, "kp"),
        ({"kp": np.nan}, "kp"),
        ({"kp": "stiff"}, "kp"),
        ({"kd": -0.5}, "kd"),
        ({"kd": np.full(4, 1.0)}, "kd"),
        ({"kd": [1.0, np.nan, 1.0]}, "kd"),
        ({"torque_limits": 0.0}, "torque_limits"),
        ({"sim_dt": 0.0}, "sim_dt"),
        ({"duration": -1.0}, "duration"),
        ({"q0": np.zeros(2)}, "q0"),
        ({"desired": 3.0}, "desired"),
        ({"desired": lambda t: np.eye(3)}, "desired"),
        ({"actuation": "servo"}, "actuation"),
        ({"feedforward": "computed"}, "feedforward"),
    ],
)
def test_bad_arguments_raise_input_error(kwargs: dict, argument: str) -> None:
    robot = Robot.load("planar3r")
    with pytest.raises(InputError) as err:
        track(robot, smooth_reference(robot, duration=0.05), **kwargs)
    assert err.value.argument == argument
    assert isinstance(err.value, ValueError)


def test_joint_count_mismatch() -> None:
    panda = Robot.load("panda")
    planar = Robot.load("planar3r")
    with pytest.raises(InputError) as err:
        track(planar, smooth_reference(panda, duration=0.05))
    assert err.value.argument == "reference"
    with pytest.raises(InputError):
        track(planar, object())


def test_unstable_simulation_raises_with_partial_log(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    base = Robot.load("planar3r")
    model = copy.copy(base.model)
    model.actuator_ctrllimited[:] = 0  # no actuator saturation, so high gains can diverge
    robot = Robot(name="planar3r_unlimited", model=model, ee_site="ee")
    assert np.all(np.isinf(robot.torque_max))
    with pytest.raises(SimulationError) as err:
        track(robot, smooth_reference(robot), kp=1e9, sim_dt=0.01)
    e = err.value
    assert isinstance(e, QprrError)
    assert isinstance(e.partial, TrackingLog)
    assert 0 < len(e.partial) < 101  # the full run would have 101 rows
    assert e.step == len(e.partial) - 1
    assert np.all(np.isfinite(e.partial.q)) and np.all(np.isfinite(e.partial.torque))
    assert e.partial.position_error_planned.shape == (len(e.partial),)
    assert "unstable" in str(e) and "MuJoCo:" in str(e)


def test_stable_default_gains_with_default_limits_at_coarse_step() -> None:
    # Saturated torques keep even absurd gains bounded on the real (torque-limited) model.
    robot = Robot.load("planar3r")
    with pytest.warns(SaturationWarning):
        log = track(robot, smooth_reference(robot, duration=0.2), kp=1e9, sim_dt=0.01)
    assert np.all(np.isfinite(log.q))
    assert log.summary()["saturation_fraction"] > 0.5
    with pytest.raises(SaturationError) as err:
        track(robot, smooth_reference(robot, duration=0.2), kp=1e9, sim_dt=0.01, strict=True)
    assert isinstance(err.value, QprrError)
    assert err.value.fraction > 0.5 and isinstance(err.value.partial, TrackingLog)


def test_rotation_angles_match_lie() -> None:
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([[0.0, 1e-9, 1e-5, np.pi - 1e-7, np.pi], rng.uniform(0, np.pi, 35)])
    Ra = np.array([rotation_exp(rng.normal(size=3)) for _ in range(40)])
    Rb = np.array([Ra[i] @ rotation_exp(axes[i] * angles[i]) for i in range(40)])
    got = rotation_angles(Ra, Rb)
    want = np.array([rotation_angle(Ra[i].T @ Rb[i]) for i in range(40)])
    np.testing.assert_allclose(got, want, atol=1e-7)
    np.testing.assert_allclose(got, angles, atol=1e-7)


def test_joint_without_motor_is_driven_through_qfrc_applied() -> None:
    spec = mujoco.MjSpec.from_file(str(Robot.load("planar3r").path))
    spec.delete(spec.actuators[2])
    robot = Robot(name="no_motor3", model=spec.compile(), ee_site="ee")
    from qprr.errors import ModelError

    with pytest.raises(ModelError, match="joint3"):
        track(robot, smooth_reference(robot, duration=0.05), actuation="motors")
    ref = smooth_reference(robot, duration=0.3)
    log = track(robot, ref)
    assert log.actuation == "applied"
    full = track(Robot.load("planar3r"), ref)
    assert full.actuation == "motors"
    # The same torques through qfrc_applied as through the motors: the same motion.
    np.testing.assert_allclose(log.q, full.q, atol=1e-9)
    assert robot.model.actuator_gainprm[0, 0] != 0.0  # the robot's own model is untouched


# --- real robots end to end: MuJoCo Menagerie arms (position servos) and a URDF arm ----------

DATA = Path(__file__).resolve().parent / "data"
FLOW_ARMS = {
    "menagerie_ur5e": (DATA / "menagerie" / "ur5e.xml", "attachment_site"),
    "menagerie_panda": (DATA / "menagerie" / "panda.xml", "hand"),
    "urdf_arm6": (DATA / "arm6.urdf", "tool0"),
}


def line_from_home(robot: Robot, duration: float = 2.0) -> Any:
    """A 10 cm + 20° screw line from the home pose (quintic timing)."""
    import qprr

    g0 = robot.fk(robot.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.06, 0.0, -0.08]
    g1[:3, :3] = g0[:3, :3] @ rotation_exp(np.radians(20.0) * np.array([0.48, -0.6, 0.64]))
    return qprr.StraightLine(g0, g1, duration, timing="quintic", interpolation="screw")


@pytest.fixture(scope="module", params=list(FLOW_ARMS))
def flow(request: pytest.FixtureRequest) -> tuple[Robot, Any, Any, Any]:
    import qprr

    path, ee = FLOW_ARMS[request.param]
    robot = Robot.load(path, ee)
    line = line_from_home(robot)
    limits = qprr.JointLimits.from_robot(robot)
    traj = qprr.resolved_rate(robot, line, robot.home, qprr.Damped(rho=0.02), dt=0.01,
                              limits=limits, gain=5.0)
    return robot, line, limits, traj


def test_flow_plans_the_line_within_limits(flow: tuple) -> None:
    robot, line, _, traj = flow
    assert traj.position_error.max() < 1e-3
    assert traj.rotation_error.max() < np.radians(0.1)
    g_end = robot.fk(traj.q[-1])
    assert np.linalg.norm(g_end[:3, 3] - line.pose(line.duration)[:3, 3]) < 1e-3
    assert np.all(traj.q >= robot.q_min) and np.all(traj.q <= robot.q_max)
    np.testing.assert_allclose(traj.q[0], robot.home)


def test_flow_ik_reaches_the_end_pose(flow: tuple) -> None:
    import qprr

    robot, line, limits, _ = flow
    g1 = line.pose(line.duration)
    q = qprr.ik(robot, g1, robot.home, limits=limits)
    assert robot.within_limits(q)
    np.testing.assert_allclose(robot.fk(q), g1, atol=1e-8)


def test_flow_tracks_with_default_gains_and_feedforward(flow: tuple) -> None:
    robot, line, _, traj = flow
    spline = traj.spline()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SaturationWarning)
        pd = track(robot, spline, desired=line.pose)
        ff = track(robot, spline, desired=line.pose, feedforward="inverse_dynamics")
    s, f = pd.summary(), ff.summary()
    print(f"\n{robot.name}: PD {1e3 * s['rms_position_error_desired']:.3f} mm rms vs desired, "
          f"feed-forward {1e3 * f['rms_position_error_planned']:.4f} mm rms vs planned, "
          f"saturation {s['saturation_fraction']:.2f}/{f['saturation_fraction']:.2f}")
    assert pd.actuation == ff.actuation == "applied"  # servos or no actuators: qfrc_applied
    assert ff.feedforward == "inverse_dynamics"
    assert s["rms_position_error_desired"] < 2e-3
    assert f["rms_position_error_planned"] < 1e-4
    assert f["rms_position_error_planned"] < 0.5 * s["rms_position_error_planned"]
    assert s["saturation_fraction"] < 0.05 and f["saturation_fraction"] < 0.05
    assert np.all(np.abs(pd.torque) <= robot.torque_max)


def test_applied_actuation_disables_only_the_arm_actuators() -> None:
    from qprr.actuation import Actuator

    robot = Robot.load(DATA / "menagerie" / "panda.xml", "hand")
    act = Actuator(robot, "auto", None)
    assert act.mode == "applied"
    assert act.disabled == [f"actuator{i}" for i in range(1, 8)]
    assert act.model is not robot.model
    np.testing.assert_array_equal(act.model.actuator_gainprm[:7], 0.0)
    assert act.model.actuator_gainprm[7, 0] == robot.model.actuator_gainprm[7, 0] != 0.0
    assert np.all(robot.model.actuator_gainprm[:7, 0] > 0)  # the robot's model is untouched


def test_gripper_is_held_by_its_own_actuator() -> None:
    robot = Robot.load(DATA / "menagerie" / "panda.xml", "hand")
    ref = JointSpline(np.array([0.0, 0.5]), np.array([robot.home, robot.home]),
                      np.zeros((2, 7)))
    log = track(robot, ref)
    assert log.summary()["max_joint_error"] < 1e-3  # holding home under gravity
    # In the tracking model the gripper's servo still works: ctrl 0 closes the fingers from
    # the keyframe's 0.04 m (ctrl 255, open).
    from qprr.actuation import Actuator

    act = Actuator(robot, "auto", None)
    data = mujoco.MjData(act.model)
    mujoco.mj_resetDataKeyframe(act.model, data, 0)
    np.testing.assert_allclose(data.qpos[7:9], 0.04)
    data.ctrl[7] = 0.0
    for _ in range(250):
        mujoco.mj_step(act.model, data)
    assert np.all(data.qpos[7:9] < 0.01)


class _NoAcceleration:
    """A JointReference without qddot (the feed-forward differentiates θ̇* instead)."""

    def __init__(self, spline: JointSpline) -> None:
        self._s = spline
        self.n, self.t_start, self.t_end = spline.n, spline.t_start, spline.t_end

    def q(self, t: Any) -> np.ndarray:
        return self._s.q(t)

    def qdot(self, t: Any) -> np.ndarray:
        return self._s.qdot(t)


def test_inverse_dynamics_feedforward_with_motors(robot: Robot) -> None:
    ref = smooth_reference(robot, duration=0.5)
    pd = track(robot, ref).summary()
    ff_log = track(robot, ref, feedforward="inverse_dynamics")
    ff = ff_log.summary()
    assert ff_log.actuation == "motors"
    assert ff["rms_joint_error"] < 0.2 * pd["rms_joint_error"]
    fd = track(robot, _NoAcceleration(ref), feedforward="inverse_dynamics").summary()
    assert fd["rms_joint_error"] < 0.2 * pd["rms_joint_error"]


def test_default_gains_stay_clear_of_the_chatter_of_diagonal_inertia_gains() -> None:
    """K = diag(M_ii) ω² overdrives the Panda's light, coupled wrist (eigenvalues of M⁻¹K up to
    ~13 ω²): the torques chatter between their limits. K = diag(1/(M⁻¹)_ii) ω², the default,
    keeps them below n ω² and tracks."""
    import qprr.model_info as mi

    robot = Robot.load(DATA / "menagerie" / "panda.xml", "hand")
    M = mi.arm_inertia(robot.model, robot.full_qpos(robot.home), robot.dof_adr)
    w = robot.bandwidth
    ref = JointSpline(np.array([0.0, 1.0]), np.array([robot.home, robot.home + 0.05]),
                      np.zeros((2, 7)))
    with pytest.warns(SaturationWarning):
        diag = track(robot, ref, kp=np.diag(M) * w**2, kd=2 * np.diag(M) * w).summary()
    assert diag["saturation_fraction"] > 0.9
    with warnings.catch_warnings():
        warnings.simplefilter("error", SaturationWarning)
        default = track(robot, ref).summary()
    assert default["saturation_fraction"] == 0.0
    assert default["rms_joint_error"] < 0.2 * diag["rms_joint_error"]


SCENE = """
<mujoco model="scene">
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <worldbody>
    <body name="box" pos="0.6 0.2 0.5">
      <freejoint name="box_free"/>
      <geom type="box" size="0.03 0.03 0.03" mass="0.2" contype="0" conaffinity="0"/>
    </body>
    <body name="link1" pos="0 0 0.2">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" contype="0" conaffinity="0"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" contype="0" conaffinity="0"/>
        <site name="tip" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.6 0.2 0.5 1 0 0 0 0.3 -0.5"/>
  </keyframe>
</mujoco>"""


def test_arm_in_a_scene_with_a_free_object(tmp_path: Path) -> None:
    path = tmp_path / "scene.xml"
    path.write_text(SCENE)
    robot = Robot.load(path, "tip")
    assert robot.joint_names == ["j1", "j2"]
    np.testing.assert_array_equal(robot.qpos_adr, [7, 8])  # after the box's 7 free-joint qpos
    np.testing.assert_array_equal(robot.dof_adr, [6, 7])
    np.testing.assert_array_equal(robot.home, [0.3, -0.5])
    ref = smooth_reference(robot, duration=0.5, amp=0.1)
    log = track(robot, ref)
    assert log.actuation == "applied"
    assert log.summary()["rms_position_error_planned"] < 1e-3
    np.testing.assert_allclose(log.pose[-1], robot.fk(log.q[-1]), atol=1e-12)
