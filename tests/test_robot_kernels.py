"""Robot kernels the Stepper is built on: Robot.jacobian_into, Robot.last_pose, pickling.

NOTE: these tests belong in test_robot.py; they live here only because test_robot.py was being
changed by another engineer when the suite was split by module (move them when it is free).
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from helpers import robot
from kernel_helpers import DT, RHO, assert_same

import qprr
from qprr import lie
from qprr.stepper import Stepper


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_jacobian_into_and_last_pose(name):
    r = robot(name)
    rng = np.random.default_rng(1)
    out = np.full((6, r.n), np.nan)
    for _ in range(3):
        q = r.random_configuration(rng)
        g = r.fk(q)
        for frame in ("body", "spatial"):
            r.jacobian_into(q, out, frame)
            np.testing.assert_array_equal(out, r.jacobian(q, frame))
            np.testing.assert_array_equal(r.last_pose(), g)
        Jb, Js = r.jacobian(q, "body"), r.jacobian(q, "spatial")
        np.testing.assert_allclose(Js, lie.adjoint(g) @ Jb, atol=1e-12)
        # Central differences of g(q): g⁻¹ ∂g/∂θ_i = [J^b_i].
        h = 1e-6
        for i in range(r.n):
            e = np.zeros(r.n)
            e[i] = h
            d = lie.log(lie.inverse(r.fk(q - e)) @ r.fk(q + e)) / (2 * h)
            np.testing.assert_allclose(d, Jb[:, i], atol=1e-6)
        r.fk(q + 0.1)
        np.testing.assert_array_equal(r.last_pose(), r.fk(q + 0.1))


def test_pickled_robot_has_its_own_data():
    r = qprr.Robot.load("panda")
    rng = np.random.default_rng(6)
    q1, q2 = r.random_configuration(rng), r.random_configuration(rng)
    J1, g1 = r.jacobian(q1, "spatial"), r.fk(q1)
    for clone in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        assert clone.data is not r.data and clone.n == r.n
        np.testing.assert_array_equal(clone.jacobian(q1, "spatial"), J1)
        np.testing.assert_array_equal(clone.last_pose(), g1)
        # The clone's kernel writes into its own data, not the original's, and vice versa.
        r.fk(q1)
        out = np.empty((6, r.n))
        clone.jacobian_into(q2, out, "body")
        np.testing.assert_array_equal(out, r.jacobian(q2, "body"))
        r.fk(q1)
        np.testing.assert_array_equal(clone.last_pose(), r.fk(q2))
        r.fk(q1)
        np.testing.assert_array_equal(r.last_pose(), g1)
        np.testing.assert_array_equal(clone.data.qpos, q2)
        # A Stepper on the clone gives the original's answers.
        xi = np.array([0.1, 0.0, 0.05, 0.0, 0.2, -0.1])
        lim = qprr.JointLimits.from_robot(r)
        assert_same(Stepper(clone, qprr.Damped(rho=RHO), DT, limits=lim).rates(q1, xi),
                    Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).rates(q1, xi))
