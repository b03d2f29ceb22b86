"""Short reprs, CSV / npz / pandas export of trajectories and logs, Waypoints.pose, and
track(desired=...) with paths and waypoints; summaries that say why a metric is missing."""

import dataclasses

import numpy as np
import pytest

import qprr
from qprr.demo import demo_path
from qprr.errors import MissingDependencyError
from qprr.extras import installed
from qprr.records import MissingSummaryError
from qprr.reprs import short_repr, summarize


@pytest.fixture(scope="module")
def run():
    robot = qprr.Robot.load("panda")
    path = demo_path(robot, 0.25)
    traj = qprr.resolved_rate(robot, path, robot.home, qprr.Damped(rho=0.02), dt=0.02,
                              limits=qprr.JointLimits.from_robot(robot))
    log = qprr.track(robot, traj, desired=path, duration=0.5)
    return robot, path, traj, log


def test_reprs_are_one_short_line(run):
    robot, path, traj, log = run
    objects = [traj, traj.spline(), log, path, path.sample(0.01), path.segments[0],
               path.segments[1], qprr.JointLine(robot.home, robot.home + 0.1, 1.0),
               qprr.JointSplineMotion(np.array([0.0, 1.0, 2.0]),
                                      np.stack([robot.home, robot.home + 0.1, robot.home]))]
    for obj in objects:
        text = repr(obj)
        assert "\n" not in text and len(text) < 300, text
        assert text.startswith(type(obj).__name__ + "("), text
    assert "samples=101" in repr(traj) and "n=7" in repr(traj)
    assert "desired=True" in repr(log) and "robot='panda'" in repr(log)


def test_short_repr_summarises_arrays_by_shape():
    class Thing:
        W = np.eye(300)
        rho = 0.25
        v = np.array([1.0, 2.0])
        names = tuple(f"j{i}" for i in range(9))

    text = short_repr(Thing(), ["W", "rho", "v", "names"])
    assert text == "Thing(W=<300×300 float64>, rho=0.25, v=[1, 2], names=<9 items>)"
    assert summarize("x" * 100).endswith("...'")
    assert len(short_repr(Thing(), {f"f{i}": 1.0 for i in range(100)})) <= 240


def test_trajectory_csv_is_exact_and_named(run, tmp_path):
    _, _, traj, _ = run
    out = traj.to_csv(tmp_path / "traj.csv")
    header = out.read_text().splitlines()[0].split(",")
    assert header == (["t"] + [f"q_{j}" for j in traj.joint_names]
                      + [f"qdot_{j}" for j in traj.joint_names])
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], traj.t)  # bitwise: 17 significant digits
    np.testing.assert_array_equal(data[:, 1:8], traj.q)
    np.testing.assert_array_equal(data[:, 8:], traj.qdot)


def test_trajectory_npz_round_trip_is_bitwise(run, tmp_path):
    _, _, traj, _ = run
    path = traj.save(tmp_path / "traj")
    assert path.suffix == ".npz"
    back = qprr.JointTrajectory.load(path)
    for f in dataclasses.fields(traj):
        a, b = getattr(traj, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape
            assert a.tobytes() == b.tobytes(), f.name
        else:
            assert a == b and type(a) is type(b), f.name
    assert back.pose_desired is not None


def test_tracking_log_npz_round_trip_and_csv(run, tmp_path):
    _, _, _, log = run
    back = qprr.TrackingLog.load(log.save(tmp_path / "log.npz"))
    for f in dataclasses.fields(log):
        a, b = getattr(log, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.tobytes() == b.tobytes(), f.name
        else:
            assert a == b and type(a) is type(b), f.name
    csv = log.to_csv(tmp_path / "log.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert "torque_joint1" in header and "position_error_desired" in header
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, header.index("q_ref_joint3")], log.q_ref[:, 2])


def test_loading_the_wrong_kind_says_so(run, tmp_path):
    _, _, traj, _ = run
    path = traj.save(tmp_path / "t.npz")
    with pytest.raises(qprr.InputError, match=r"holds a JointTrajectory.*JointTrajectory.load"):
        qprr.TrackingLog.load(path)
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(qprr.InputError, match="not a file saved by qprr"):
        qprr.JointTrajectory.load(tmp_path / "other.npz")


def test_to_dataframe_or_a_one_line_extra_error(run):
    _, _, traj, _ = run
    if installed("pandas"):
        df = traj.to_dataframe()
        assert list(df.columns) == list(traj.columns()) and len(df) == len(traj)
        np.testing.assert_array_equal(df["q_joint2"].to_numpy(), traj.q[:, 1])
    else:
        with pytest.raises(MissingDependencyError, match=r"pip install 'qprr\[dataframe\]'"):
            traj.to_dataframe()


def test_waypoints_pose_is_interpolate_and_paths_agree(run):
    _, path, _, _ = run
    wp = path.sample(0.01)
    ts = np.array([0.0, 0.013, 0.5, wp.t_end])
    np.testing.assert_array_equal(wp.pose(ts), wp.interpolate(ts))
    for t in ts:
        np.testing.assert_allclose(wp.pose(t), path.pose(t), atol=1e-4)
    assert wp.t_start == 0.0 and wp.t_end == pytest.approx(path.duration)


def test_track_accepts_waypoints_and_paths_as_desired(run):
    robot, path, traj, log = run
    by_waypoints = qprr.track(robot, traj, desired=path.sample(0.005), duration=0.5)
    s_path, s_wp = log.summary(), by_waypoints.summary()
    assert s_wp["rms_position_error_desired"] == pytest.approx(
        s_path["rms_position_error_desired"], rel=0.05)


def test_summary_says_why_a_metric_is_missing(run):
    robot, _, traj, _ = run
    s = qprr.track(robot, traj, duration=0.2).summary()
    assert "rms_position_error_desired" not in s
    assert "desired=" in s.missing["rms_position_error_desired"]
    with pytest.raises(MissingSummaryError, match="no desired task-space motion"):
        s["rms_position_error_desired"]
    with pytest.raises(KeyError, match="no such summary field"):
        s["no_such_metric"]
    assert np.isfinite(s["rms_joint_error"])
    joint = qprr.JointLine(robot.home, robot.home + 0.1, 1.0)
    js = qprr.JointTrajectory(t=[0.0, 1.0], q=[robot.home, robot.home + 0.1],
                              qdot=np.zeros((2, 7))).summary()
    assert "max_position_error" in js.missing and joint.n == 7
