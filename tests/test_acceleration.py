"""Acceleration limits: JointLimits(qddot_max=), qprr.solve(qdot_prev=), and θ̇_prev carried by
Stepper, resolved_rate (every integrator) and waypoint_ik.

References: scipy's lsq_linear with the intersected box for the damped QP, and the planned
trajectories' own rates (stored, and implied by consecutive positions) against a·Δt.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import hsettings, raises_input, robot
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

import qprr
from qprr.constraints import Constraint
from qprr.robot import MODELS_DIR

SLACK = 1e-9


@hsettings(20)
@given(seed=st.integers(0, 2**31 - 1), a=st.floats(0.5, 20.0))
def test_the_box_is_intersected_and_the_qp_matches_lsq_linear(seed: int, a: float) -> None:
    rng = np.random.default_rng(seed)
    n = 7
    J, xi = rng.normal(size=(6, n)), rng.normal(size=6)
    q = rng.uniform(-1.0, 1.0, n)
    prev = rng.uniform(-0.5, 0.5, n)
    dt, rho = 0.02, 0.2
    lim = qprr.JointLimits(np.full(n, -2.0), np.full(n, 2.0), 1.0, qddot_max=a)
    sol = qprr.solve(J, xi, qprr.Damped(rho=rho), limits=lim, q=q, dt=dt, qdot_prev=prev)
    lb = np.maximum.reduce([np.full(n, -1.0), 0.95 * (-2.0 - q) / dt, prev - a * dt])
    ub = np.minimum.reduce([np.full(n, 1.0), 0.95 * (2.0 - q) / dt, prev + a * dt])
    np.testing.assert_allclose(sol.lb, lb, atol=1e-12)
    np.testing.assert_allclose(sol.ub, ub, atol=1e-12)
    ref = lsq_linear(np.vstack([J, rho * np.eye(n)]), np.concatenate([xi, np.zeros(n)]),
                     bounds=(lb, ub), method="bvls", tol=1e-14).x
    np.testing.assert_allclose(sol.qdot, ref, atol=1e-9)


def test_without_qdot_prev_there_is_no_acceleration_bound() -> None:
    rng = np.random.default_rng(1)
    J, xi = rng.normal(size=(6, 7)), rng.normal(size=6)
    plain = qprr.JointLimits(np.full(7, -3.0), np.full(7, 3.0), 2.0)
    accel = qprr.JointLimits(np.full(7, -3.0), np.full(7, 3.0), 2.0, qddot_max=0.1)
    a = qprr.solve(J, xi, qprr.Damped(), limits=plain, q=np.zeros(7), dt=0.01)
    b = qprr.solve(J, xi, qprr.Damped(), limits=accel, q=np.zeros(7), dt=0.01)
    np.testing.assert_allclose(a.qdot, b.qdot, atol=1e-12)  # (the same QP: round-off only)
    c = qprr.solve(J, xi, qprr.Damped(), limits=accel, q=np.zeros(7), dt=0.01,
                   qdot_prev=np.zeros(7))
    assert np.abs(c.qdot).max() <= 0.1 * 0.01 + SLACK


def test_an_empty_intersection_names_the_joint() -> None:
    names = [f"j{i}" for i in range(3)]
    lim = qprr.JointLimits(np.full(3, -1.0), np.full(3, 1.0), 1.0, names=names, qddot_max=5.0)
    with pytest.raises(qprr.InfeasibleError) as info:  # j1 at 3 rad/s cannot brake to 1
        qprr.solve(np.eye(3), np.zeros(3), qprr.Damped(), limits=lim, q=np.zeros(3), dt=0.01,
                   qdot_prev=[0.0, 3.0, 0.0])
    assert info.value.joints == ["j1"] and "j1" in str(info.value)


def test_bad_acceleration_limits_are_refused() -> None:
    raises_input("qddot_max", qprr.JointLimits, np.zeros(2), np.ones(2), qddot_max=-1.0)
    raises_input("qddot_max", qprr.JointLimits, np.zeros(2), np.ones(2), qddot_max=[1.0] * 3)
    lim = qprr.JointLimits(-np.ones(2), np.ones(2), qddot_max=1.0)
    raises_input("qdot_prev", qprr.solve, np.eye(2), np.zeros(2), qprr.Damped(), limits=lim,
                 q=np.zeros(2), dt=0.1, qdot_prev=[np.nan, 0.0])


class RateStep(Constraint):
    """A user constraint on the change of rate: |θ̇ − θ̇_prev| ≤ c (per step), via qdot_prev."""

    uses_qdot_prev = True

    def __init__(self, n: int, c: float) -> None:
        self._n, self.c = n, c

    @property
    def n(self) -> int:
        return self._n

    def rate_bounds(self, q, dt, out=None, *, qdot_prev=None):
        box = np.empty((2, self._n)) if out is None else out
        if qdot_prev is None:
            box[0], box[1] = -np.inf, np.inf
        else:
            box[0], box[1] = qdot_prev - self.c, qdot_prev + self.c
        return box[0], box[1]


def test_a_user_constraint_gets_the_previous_rate_on_every_entry_point() -> None:
    r = robot("planar3r")
    c = 0.02
    stepper = qprr.Stepper(r, qprr.Damped(rho=0.05), 0.01, limits=[RateStep(3, c)])
    xi = np.tile([0.2, 0.1, 0.0, 0.0, 0.0, 0.0], (8, 1))
    _, sols = stepper.run(r.home, xi, qdot0=np.zeros(3))
    rates = np.vstack([np.zeros(3), sols.qdot])
    assert np.abs(np.diff(rates, axis=0)).max() <= c + SLACK
    # solve() passes qdot_prev to it ...
    _, J = r.fk_jacobian(r.home, "body")
    sol = qprr.solve(J, xi[0], qprr.Damped(rho=0.05), limits=[RateStep(3, c)], q=r.home,
                     dt=0.01, qdot_prev=np.full(3, 0.5))
    assert np.abs(sol.qdot - 0.5).max() <= c + SLACK
    # ... and resolved_rate carries it from qdot0
    traj = qprr.resolved_rate(r, _jump(r, 0.05), r.home, qprr.Damped(rho=0.05), dt=0.01,
                              limits=[RateStep(3, c)], integrator="rk4")
    assert np.abs(np.diff(np.vstack([np.zeros(3), traj.qdot]), axis=0)).max() <= c + SLACK
    # step() carries it the same way, from the stepper's qdot0
    stepper2 = qprr.Stepper(r, qprr.Damped(rho=0.05), 0.01, limits=[RateStep(3, c)])
    qk = r.home
    for k in range(8):
        qk, sol = stepper2.step(qk, xi[k])
        np.testing.assert_allclose(sol.qdot, sols.qdot[k], atol=1e-12)
    np.testing.assert_allclose(stepper2.qdot_prev, stepper.qdot_prev, atol=1e-12)


def _jump(r: qprr.Robot, duration: float = 0.15) -> qprr.StraightLine:
    """A line at constant speed from t = 0: the twist jumps from the rest rate qdot0 = 0."""
    g0 = r.fk(r.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.06, 0.04, -0.03]
    return qprr.StraightLine(g0, g1, duration=duration, timing="linear")


@pytest.mark.parametrize("integrator", ["euler", "rk4", "rk45"])
@pytest.mark.parametrize("motion", ["path", "exact", "waypoints"])
def test_planned_rates_respect_the_acceleration_limit(integrator: str, motion: str) -> None:
    """path (log twists) and waypoints store the node rates (Stepper.rates_at chained from
    qdot0); "exact" stores the integration's own first-stage rates."""
    r = robot("panda")
    dt, a = 0.01, 4.0
    lim = qprr.JointLimits(r.q_min, r.q_max, r.qdot_max, qddot_max=a)
    path = _jump(r)
    target = path.sample(dt) if motion == "waypoints" else path
    twist = "exact" if motion == "exact" else "log"
    qdot0 = np.zeros(r.n)
    traj = qprr.resolved_rate(r, target, r.home, qprr.Damped(rho=0.05), dt=dt,
                              integrator=integrator, limits=lim, qdot0=qdot0, twist=twist)
    free = qprr.resolved_rate(r, target, r.home, qprr.Damped(rho=0.05), dt=dt,
                              integrator=integrator, qdot0=qdot0, twist=twist)
    stored = np.vstack([qdot0, traj.qdot])
    steps = np.diff(traj.t)
    assert (np.abs(np.diff(stored, axis=0)).max(axis=1)
            <= a * np.append(steps[0], steps) + SLACK).all()
    assert np.abs(np.diff(np.vstack([qdot0, free.qdot]), axis=0)).max() > 3 * a * dt  # it binds
    implied = np.vstack([qdot0, np.diff(traj.q, axis=0) / steps[:, None]])
    jumps = np.abs(np.diff(implied, axis=0)).max()
    # Euler: the step rates are the positions' differences; RK: within 3aΔt (guide page)
    assert jumps <= (1.0 if integrator == "euler" else 3.0) * a * dt + SLACK


def test_waypoint_ik_carries_the_previous_rate() -> None:
    r = robot("planar3r")
    g0 = r.fk(r.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.03, 0.02, 0.0]
    path = qprr.StraightLine(g0, g1, duration=0.1, timing="linear")
    a, dt = 2.0, 0.01
    lim = qprr.JointLimits(r.q_min, r.q_max, qddot_max=a)
    traj = qprr.waypoint_ik(r, path, r.home, qprr.Damped(rho=0.05), dt=dt, limits=lim)
    stored = np.vstack([np.zeros(3), traj.qdot])
    assert np.abs(np.diff(stored, axis=0)).max() <= a * dt + SLACK


def test_from_robot_reads_the_custom_numeric(tmp_path, capsys) -> None:
    text = (MODELS_DIR / "planar3r.xml").read_text()
    text = text.replace('<numeric name="qprr_qdot_max" data="2 2 2"/>',
                        '<numeric name="qprr_qdot_max" data="2 2 2"/>\n'
                        '    <numeric name="qprr_qddot_max" data="5 4 3"/>')
    path = tmp_path / "planar3r_acc.xml"
    path.write_text(text)
    r = qprr.Robot.load(path)
    np.testing.assert_array_equal(r.qddot_max, [5.0, 4.0, 3.0])
    lim = qprr.JointLimits.from_robot(r)
    np.testing.assert_array_equal(lim.qddot_max, [5.0, 4.0, 3.0])
    assert lim.uses_qdot_prev
    assert qprr.JointLimits.from_robot(r, acceleration=False).qddot_max is None
    assert robot("planar3r").qddot_max is None  # the shipped models declare none
    from qprr.cli import main  # `qprr models FILE` says what it read

    assert main(["models", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["qddot_max"] == [5.0, 4.0, 3.0]
    assert main(["models", str(path)]) == 0
    assert "acceleration limits" in capsys.readouterr().out
    assert not qprr.JointLimits.from_robot(robot("planar3r")).uses_qdot_prev


@pytest.mark.parametrize("backend", sorted(qprr.installed_backends()))
@hsettings(4)
@given(name=st.sampled_from(["panda", "ur5e", "planar3r"]), seed=st.integers(0, 2**31 - 1))
def test_acceleration_bound_on_the_shipped_robots(backend: str, name: str, seed: int) -> None:
    """Every backend: the damped QP under the robot's limits and a binding acceleration bound
    against lsq_linear with the intersected box."""
    r = robot(name)
    rng = np.random.default_rng(seed)
    q = r.random_configuration(rng, margin=0.2)
    _, J = r.fk_jacobian(q, "body")
    xi = rng.normal(size=6) * 0.3
    rho, dt = 0.1, 0.01
    prev = rng.uniform(-0.2, 0.2, r.n)
    lim = qprr.JointLimits.from_robot(r)
    lim = qprr.JointLimits(lim.q_min, lim.q_max, lim.qdot_max, names=lim.names, qddot_max=5.0)
    sol = qprr.solve(J, xi, qprr.Damped(rho=rho), limits=lim, q=q, dt=dt, qdot_prev=prev,
                     solver=backend)
    assert (np.abs(sol.qdot - prev) <= 5.0 * dt + SLACK).all()
    ref = lsq_linear(np.vstack([J, rho * np.eye(r.n)]), np.concatenate([xi, np.zeros(r.n)]),
                     bounds=(sol.lb, sol.ub), method="bvls", tol=1e-14).x
    atol = 1e-9 if backend in ("daqp", "quadprog") else 1e-5
    np.testing.assert_allclose(sol.qdot, ref, atol=atol)
