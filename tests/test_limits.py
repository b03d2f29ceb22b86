"""qprr.JointLimits (qprr/limits.py): construction, the box formula, the configuration checks
(q outside the limits), and rate_bounds against bounds (bitwise, with and without ``out``)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import hsettings, robot
from hypothesis import given
from hypothesis import strategies as st
from kernel_helpers import DT, reference_bounds

import qprr

# --- JointLimits ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_from_robot(name):
    r = robot(name)
    lim = qprr.JointLimits.from_robot(r)
    np.testing.assert_array_equal(lim.q_min, r.q_min)
    np.testing.assert_array_equal(lim.q_max, r.q_max)
    np.testing.assert_array_equal(lim.qdot_max, r.qdot_max)
    assert lim.n == r.n
    assert list(lim.names) == r.joint_names
    assert lim.gain == 0.95
    assert lim.joint_name(0) == r.joint_names[0]
    assert qprr.JointLimits.from_robot(r, velocity=False).qdot_max is None
    assert qprr.JointLimits.from_robot(r, gain=0.5).gain == 0.5


def test_constructor_validation():
    ones = np.ones(3)
    with pytest.raises(qprr.InputError, match="q_min > q_max"):
        qprr.JointLimits(ones, -ones)
    with pytest.raises(qprr.InputError):
        qprr.JointLimits(np.ones(3), np.ones(4))
    with pytest.raises(qprr.InputError, match="NaN"):
        qprr.JointLimits(np.array([np.nan, 0, 0]), ones)
    for gain in (0.0, -0.1, 1.5, np.nan):
        with pytest.raises(qprr.InputError, match="gain"):
            qprr.JointLimits(-ones, ones, gain=gain)
    for qd in (0.0, -1.0, np.array([1.0, 0.0, 1.0]), np.nan):
        with pytest.raises(qprr.InputError, match="qdot_max"):
            qprr.JointLimits(-ones, ones, qd)
    with pytest.raises(qprr.InputError, match="names"):
        qprr.JointLimits(-ones, ones, names=["a", "b"])
    lim = qprr.JointLimits(-ones, ones, 2.0)  # scalar velocity limit broadcasts
    np.testing.assert_array_equal(lim.qdot_max, [2.0, 2.0, 2.0])
    assert lim.joint_name(1) == "joint 1"


@hsettings(60)
@given(
    name=st.sampled_from(["panda", "ur5e", "planar3r"]),
    seed=st.integers(0, 2**32 - 1),
    dt=st.floats(1e-4, 0.1),
    gain=st.floats(0.01, 1.0),
    velocity=st.booleans(),
)
def test_bounds_formula(name, seed, dt, gain, velocity):
    r = robot(name)
    rng = np.random.default_rng(seed)
    q = r.random_configuration(rng)
    k = rng.integers(r.n)
    q[k] = r.q_max[k] if rng.random() < 0.5 else r.q_min[k]  # a joint exactly at a limit
    lim = qprr.JointLimits.from_robot(r, velocity=velocity, gain=gain)
    lb, ub = lim.bounds(q, dt)
    qd = r.qdot_max if velocity else np.full(r.n, np.inf)
    lb_ref, ub_ref = reference_bounds(r.q_min, r.q_max, qd, gain, q, dt)
    np.testing.assert_allclose(lb, lb_ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(ub, ub_ref, rtol=1e-14, atol=0)
    assert np.all(lb <= 0.0) and np.all(ub >= 0.0)  # θ̇ = 0 is always allowed
    # Any θ̇ in the box keeps an Euler step inside the limits.
    x = rng.uniform(lb, ub)
    assert r.within_limits(q + dt * x, tol=1e-12)
    assert r.within_limits(q + dt * lb, tol=1e-12) and r.within_limits(q + dt * ub, tol=1e-12)


def test_velocity_only_limits_need_no_configuration():
    lim = qprr.JointLimits(np.full(3, -np.inf), np.full(3, np.inf), [1.0, 2.0, 3.0])
    lb, ub = lim.bounds()
    np.testing.assert_array_equal(lb, [-1.0, -2.0, -3.0])
    np.testing.assert_array_equal(ub, [1.0, 2.0, 3.0])


def test_position_limits_need_q_and_dt():
    r = robot("planar3r")
    lim = qprr.JointLimits.from_robot(r)
    J = r.jacobian(r.home)
    for kwargs in ({}, {"q": r.home}, {"dt": 0.01}):
        with pytest.raises(qprr.InputError, match="q/dt"):
            qprr.solve(J, np.zeros(6), qprr.Damped(), limits=lim, **kwargs)
    with pytest.raises(qprr.InputError, match="q"):
        qprr.solve(J, np.zeros(6), qprr.Damped(), limits=lim, q=np.zeros(4), dt=0.01)
    with pytest.raises(qprr.InputError, match="limits"):
        qprr.solve(J, np.zeros(6), qprr.Damped(), limits=qprr.JointLimits.from_robot(robot("ur5e")),
                   q=r.home, dt=0.01)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nonfinite_q_with_limits_raises_input_error(bad):
    r = robot("panda")
    q = r.home.copy()
    q[0] = bad
    with pytest.raises(qprr.InputError) as info:
        qprr.solve(r.jacobian(r.home), 0.1 * np.ones(6), qprr.Damped(),
                   limits=qprr.JointLimits.from_robot(r), q=q, dt=0.01)
    assert info.value.argument == "q"


def test_q_outside_limits_raises_infeasible_with_joint_names():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    q = r.home.copy()
    q[3] = 0.5  # joint4 ∈ [-3.0718, -0.0698]
    q[5] = -1.0  # joint6 ∈ [-0.0175, 3.7525]
    with pytest.raises(qprr.InfeasibleError) as info:
        qprr.solve(r.jacobian(r.home), 0.1 * np.ones(6), qprr.Damped(), limits=lim, q=q, dt=0.01)
    err = info.value
    assert err.joints == ["joint4", "joint6"]
    np.testing.assert_array_equal(err.values, [0.5, -1.0])
    assert "joint4" in str(err) and "joint6" in str(err)
    assert isinstance(err, qprr.QprrError)
    # Round-off beyond a limit (below the slack) is accepted, and clipped.
    q = r.home.copy()
    q[0] = r.q_max[0] + 1e-12
    lb, ub = lim.bounds(q, 0.01)
    assert ub[0] == 0.0 and lb[0] < 0.0


# --- JointLimits.rate_bounds is JointLimits.bounds -----------------------------------------


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


@hsettings(60)
@given(
    name=st.sampled_from(["panda", "ur5e", "planar3r"]),
    seed=st.integers(0, 2**32 - 1),
    dt=st.floats(1e-4, 0.1),
    gain=st.floats(0.01, 1.0),
    kind=st.sampled_from(["position", "velocity", "both"]),
    use_out=st.booleans(),
)
def test_rate_bounds_is_bounds_bitwise(name, seed, dt, gain, kind, use_out):
    r = robot(name)
    rng = np.random.default_rng(seed)
    n = r.n
    qd = rng.uniform(0.2, 3.0, n)
    lim = {
        "position": qprr.JointLimits(r.q_min, r.q_max, None, gain=gain),
        "velocity": qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), qd, gain=gain),
        "both": qprr.JointLimits(r.q_min, r.q_max, qd, gain=gain),
    }[kind]
    q = r.random_configuration(rng)
    j = int(rng.integers(n))
    q[j] = r.q_max[j] if rng.random() < 0.5 else r.q_min[j]  # a joint exactly at a limit
    cases = [q]
    off = q.copy()
    off[(j + 1) % n] = r.q_max[(j + 1) % n] + 1e-12  # beyond a limit by round-off
    cases.append(off)
    vel = np.full(n, np.inf) if kind == "position" else qd
    for qq in cases:
        lb, ub = lim.bounds(qq, dt)
        # max(−q̇max, γ(q_min − q)/dt) ≤ θ̇ ≤ min(q̇max, γ(q_max − q)/dt), q clipped first
        qc = qq if kind == "velocity" else np.clip(qq, r.q_min, r.q_max)
        pos = kind != "velocity"
        np.testing.assert_allclose(
            lb, np.maximum(-vel, gain * (r.q_min - qc) / dt) if pos else -vel, rtol=1e-14, atol=0)
        np.testing.assert_allclose(
            ub, np.minimum(vel, gain * (r.q_max - qc) / dt) if pos else vel, rtol=1e-14, atol=0)
        out = np.full((2, n), np.nan) if use_out else None
        lb2, ub2 = lim.rate_bounds(qq, dt, out=out)
        assert _bits(lb2) == _bits(lb) and _bits(ub2) == _bits(ub)
        assert lb2.shape == ub2.shape == (n,)
        if use_out:
            assert np.shares_memory(lb2, out) and np.shares_memory(ub2, out)
            assert _bits(out[0]) == _bits(lb) and _bits(out[1]) == _bits(ub)
    if kind != "velocity":
        far = q.copy()
        far[j] = r.q_min[j] - 1e-3
        with pytest.raises(qprr.InfeasibleError):
            lim.bounds(far, dt)
        with pytest.raises(qprr.InfeasibleError) as info:
            lim.rate_bounds(far, dt, out=np.empty((2, n)) if use_out else None)
        assert info.value.joints == [lim.joint_name(j)]


def test_rate_bounds_returns_fresh_rows_without_out():
    lim = qprr.JointLimits.from_robot(robot("ur5e"))
    q = robot("ur5e").home
    a = lim.rate_bounds(q, DT)
    b = lim.rate_bounds(q, DT)
    assert not np.shares_memory(a[0], b[0])
    a[0][:] = 123.0  # the caller owns them: the limits' cache is untouched
    assert _bits(lim.rate_bounds(q, DT)[0]) == _bits(lim.bounds(q, DT)[0])
    vel = qprr.JointLimits(np.full(3, -np.inf), np.full(3, np.inf), [1.0, 2.0, 3.0])
    lb, _ = vel.rate_bounds(np.zeros(3), DT)
    lb[:] = 0.0
    assert vel.bounds()[0].tolist() == [-1.0, -2.0, -3.0]
