"""The extension points: the worked variant and constraint of docs/guide/extending.md behave
as their equations say in every entry point (solve, Stepper, resolved_rate, compare)."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

import qprr
from qprr.compare import LIMIT_FACTORIES

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


def run_example(name: str, folder: Path) -> dict:
    """Run docs/examples/<name> with its figure written into ``folder`` (not docs/figures)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("QPRR_FIGURES", str(folder))
        return runpy.run_path(str(EXAMPLES / name), run_name="example")


@pytest.fixture(scope="module")
def variant_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = run_example("extend_variant.py", tmp_path_factory.mktemp("figures"))
    yield out
    qprr.variants.VARIANTS.pop("manipulability_damped", None)


@pytest.fixture(scope="module")
def constraint_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = run_example("extend_constraint.py", tmp_path_factory.mktemp("figures"))
    yield out
    LIMIT_FACTORIES.pop("braking", None)


def test_new_variant_is_its_closed_form_everywhere(variant_run: dict) -> None:
    v, robot = variant_run["variant"], variant_run["robot"]
    J = variant_run["J"]
    rho = v.damping(J)
    assert v.rho < rho < v.rho_max  # near the singularity, between ρ_min and ρ_max
    xi = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.2])
    # its closed form is the damped one at ρ(J), and the QP meets it
    np.testing.assert_allclose(v.closed_form(J, xi), qprr.Damped(rho=rho).closed_form(J, xi),
                               rtol=0, atol=1e-14)
    sol = variant_run["sol"]
    assert sol.deviation <= sol.tolerance and sol.fallback is None
    # with a bound active, the free-joint closed form uses the ρ of the full J
    free = qprr.Damped(rho=rho).closed_form(J, xi)
    j = int(np.argmax(np.abs(free)))
    cap = np.full(robot.n, np.inf)
    cap[j] = 0.5 * abs(free[j])
    lim = qprr.JointLimits(np.full(robot.n, -np.inf), np.full(robot.n, np.inf), cap)
    bounded = qprr.solve(J, xi, v, limits=lim)
    assert bounded.active[j] and bounded.deviation <= bounded.tolerance
    ref = qprr.solve(J, xi, qprr.Damped(rho=rho), limits=lim)
    np.testing.assert_allclose(bounded.qdot, ref.qdot, rtol=0, atol=1e-12)
    sols = variant_run["sols"]
    assert (sols.deviation <= sols.tolerance).all()
    assert variant_run["traj"].position_error.max() < 1e-4
    qp_rows = [r for r in variant_run["rows"] if r["record"] == "qp"]
    assert qp_rows and all(r["status"] == "solved" for r in qp_rows)
    assert {r["variant"] for r in qp_rows} == {"manipulability_damped"}


def test_new_constraint_bounds_the_rates_everywhere(constraint_run: dict) -> None:
    braking, robot = constraint_run["braking"], constraint_run["robot"]
    sol = constraint_run["sol"]
    q = constraint_run["q"]
    _, ub = braking.rate_bounds(q, 0.01)
    assert sol.active[3] and sol.qdot[3] == pytest.approx(ub[3], abs=1e-12)
    assert ub[3] == pytest.approx(0.05 / 0.3)
    traj = constraint_run["traj"]
    for k in range(len(traj.t) - 1):  # every stored rate within the braking box at its θ_k
        lo, hi = braking.rate_bounds(traj.q[k], 0.01)
        assert (traj.qdot[k] <= hi + 1e-9).all() and (traj.qdot[k] >= lo - 1e-9).all()
    assert (traj.q[:, 3] <= robot.q_max[3]).all()
    sols = constraint_run["sols"]
    assert (sols.n_active > 0).sum() > 10 and (sols.deviation <= sols.tolerance).all()
    qp_rows = [r for r in constraint_run["rows"] if r["record"] == "qp"]
    assert qp_rows and all(r["status"] == "solved" for r in qp_rows)
    assert {r["limits"] for r in qp_rows} == {"braking"}


def test_constraints_that_leave_no_rate_are_infeasible() -> None:
    robot = qprr.Robot.load("panda")
    q = robot.home.copy()
    q[3] = robot.q_max[3] - 0.05

    class Forward(qprr.constraints.Constraint):
        """θ̇_4 ≥ 1: contradicts a velocity limit of 0.5."""

        n = robot.n

        def rate_bounds(self, q, dt, out=None):
            lb = np.full(self.n, -np.inf)
            lb[3] = 1.0
            return lb, np.full(self.n, np.inf)

    vel = qprr.JointLimits(robot.q_min, robot.q_max, 0.5, names=robot.joint_names)
    with pytest.raises(qprr.InfeasibleError, match=r"joint4|panda_joint4|joint 4") as info:
        qprr.solve(robot.jacobian(q), np.zeros(6), qprr.Damped(), limits=[vel, Forward()],
                   q=q, dt=0.01)
    assert len(info.value.joints) == 1


def test_a_constraint_must_be_one() -> None:
    with pytest.raises(qprr.InputError, match="limits"):
        qprr.solve(np.eye(6), np.zeros(6), qprr.Damped(), limits=[{"qdot_max": 1.0}])
