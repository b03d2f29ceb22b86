"""The damped objective in residual form, x = (θ̇, r), for long chains (qprr/residual.py).

The kernel solves it from RESIDUAL_MIN_JOINTS joints on; here each answer is compared with the
θ̇ form's (the same kernel with the threshold raised), with bounds active, on every installed
backend, with weights, a preferred rate, Stepper.run and resolved_rate.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kernel_helpers import FailingBackend, Perturbing

import qprr
import qprr.residual as residual
from qprr.backends import EXACT_BACKENDS, installed_backends
from qprr.residual import RESIDUAL_MIN_JOINTS, ResidualForm

N = 30  # joints: above the threshold, small enough to be quick
AXES = ([0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def chain(tmp_path_factory: pytest.TempPathFactory) -> qprr.Robot:
    """A serial chain of N hinges (links of 1/N m, axes z, y, x in turn, the site ``ee`` at the
    tip), built with MuJoCo's model editing API (mjSpec) and saved as MJCF."""
    link = 1.0 / N
    spec = mujoco.MjSpec()
    spec.compiler.degree = False  # (ranges in radians)
    body = spec.worldbody
    for i in range(N):
        body = body.add_body(name=f"b{i}", pos=[0.0, 0.0, 0.0 if i == 0 else link])
        body.add_joint(name=f"j{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=AXES[i % 3],
                       range=[-3.0, 3.0])
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, link],
                      size=[0.01, 0.0, 0.0], mass=0.1)
    body.add_site(name="ee", pos=[0.0, 0.0, link])
    spec.compile()
    path = tmp_path_factory.mktemp("chain") / "chain.xml"
    path.write_text(spec.to_xml())
    return qprr.Robot.load(path)


@pytest.fixture
def theta_form(monkeypatch: pytest.MonkeyPatch):
    """A function that calls fn(*args, **kwargs) with the kernel on the θ̇ form at every n."""
    def run(fn, *args, **kwargs):
        with monkeypatch.context() as m:
            m.setattr(residual, "RESIDUAL_MIN_JOINTS", 10**9)
            return fn(*args, **kwargs)
    return run


def problem(chain: qprr.Robot, seed: int) -> tuple[np.ndarray, np.ndarray, qprr.JointLimits]:
    """J^b at a random configuration, a twist, and velocity limits at half the free answer's
    magnitude (most bounds active)."""
    rng = np.random.default_rng(seed)
    J = chain.fk_jacobian(rng.uniform(-1.0, 1.0, N))[1]
    xi = rng.normal(size=6)
    free = qprr.Damped(rho=0.05).closed_form(J, xi)
    limits = qprr.JointLimits(np.full(N, -np.inf), np.full(N, np.inf),
                              qdot_max=np.maximum(0.5 * np.abs(free), 1e-3))
    return J, xi, limits


def test_the_kernel_chooses_the_form_by_variant_and_size() -> None:
    n = RESIDUAL_MIN_JOINTS
    assert ResidualForm.of(qprr.Damped(rho=0.05), n) is not None
    assert ResidualForm.of(qprr.DampedWeighted(W=np.ones(n), rho=0.1, Wx=np.ones(6)),
                           n) is not None
    assert ResidualForm.of(qprr.Damped(rho=0.05), n - 1) is None  # (the Panda's 7: θ̇ form)
    assert ResidualForm.of(qprr.Damped(rho=0.0), n) is None  # (no damping: P singular)
    assert ResidualForm.of(qprr.AdaptiveDamped(0.05, 0.1), n) is None  # (ρ depends on J)
    assert ResidualForm.of(qprr.MoorePenrose(), n) is None
    assert ResidualForm.of(qprr.Weighted(W=np.ones(n)), n) is None
    kernel = qprr.Stepper(qprr.Robot.load("panda"), qprr.Damped(rho=0.05), 0.001).kernel
    assert kernel.residual is None


@pytest.mark.parametrize("backend", installed_backends())
def test_the_residual_form_has_the_theta_forms_answer(chain: qprr.Robot, backend: str,
                                                       theta_form) -> None:
    tol = 1e-9 if backend in EXACT_BACKENDS else 1e-6
    for seed in range(3):
        J, xi, limits = problem(chain, seed)
        v = qprr.Damped(rho=0.05)
        sol = qprr.solve(J, xi, v, limits=limits, solver=backend)  # (cross-checked)
        ref = theta_form(qprr.solve, J, xi, v, limits=limits, solver=backend)
        assert sol.fallback is None
        assert sol.qdot.shape == (N,)
        assert sol.n_active == ref.n_active > N // 2
        np.testing.assert_allclose(sol.qdot, ref.qdot, rtol=0, atol=tol * max(
            1.0, float(np.abs(ref.qdot).max())))


def test_the_box_multipliers_are_the_theta_forms(chain: qprr.Robot) -> None:
    J, xi, limits = problem(chain, 3)
    v = qprr.Damped(rho=0.05)
    lb, ub = limits.rate_bounds(np.zeros(N), 0.001)
    kernel = qprr.kernel.Kernel(v, [], qprr.fast_backend("daqp"), N)
    assert kernel.residual is not None
    result = kernel.solve(J, xi, lb, ub)
    P, q = v.qp(J, xi)[:2]
    z = result.extras["z_box"]
    assert z.shape == (N,) and result.extras["y"] is None
    # stationarity of the θ̇ form: Pθ̇ + q + z = 0, z ≠ 0 only at the active bounds
    np.testing.assert_allclose(P @ result.x + q + z, 0.0, atol=1e-9)
    at_bound = np.isclose(result.x, lb, atol=1e-9) | np.isclose(result.x, ub, atol=1e-9)
    assert at_bound.sum() > N // 2 and not np.any(np.abs(z[~at_bound]) > 1e-9)


def test_weights_and_a_preferred_rate_in_residual_form(chain: qprr.Robot, theta_form) -> None:
    rng = np.random.default_rng(7)
    J, xi, limits = problem(chain, 4)
    v = qprr.DampedWeighted(W=rng.uniform(0.5, 2.0, N), rho=0.1, Wx=rng.uniform(0.5, 2.0, 6))
    z = rng.normal(scale=0.3, size=N)
    sol = qprr.solve(J, xi, v, limits=limits, qdot_pref=z, solver="daqp")
    ref = theta_form(lambda: qprr.solve(J, xi, v, limits=limits, qdot_pref=z, solver="daqp"))
    assert sol.n_active == ref.n_active > 0
    np.testing.assert_allclose(sol.qdot, ref.qdot, atol=1e-10)


def test_stepper_run_keeps_one_model_of_the_residual_form(chain: qprr.Robot,
                                                          theta_form) -> None:
    rng = np.random.default_rng(1)
    xi = 0.1 * rng.normal(size=(200, 6))
    q0 = np.full(N, 0.3)
    limits = qprr.JointLimits(np.full(N, -3.0), np.full(N, 3.0), qdot_max=0.3)

    def run() -> tuple[np.ndarray, qprr.Solutions, qprr.Stepper]:
        stepper = qprr.Stepper(chain, qprr.Damped(rho=0.05), 0.001, limits=limits)
        q, sols = stepper.run(q0, xi)
        return q, sols, stepper

    q, sols, stepper = run()
    q_ref, sols_ref, reference = theta_form(run)
    assert stepper.kernel.residual is not None and reference.kernel.residual is None
    backend = stepper.kernel.backend
    assert backend._key[0] == N + 6  # the kept model is the residual form's
    assert backend.updates == len(xi) - 1  # one model for the run, no retry
    assert sols.active.any() and np.array_equal(sols.active, sols_ref.active)
    np.testing.assert_allclose(sols.qdot, sols_ref.qdot, atol=1e-10)
    np.testing.assert_allclose(q, q_ref, atol=1e-12)


def test_resolved_rate_on_a_long_chain(chain: qprr.Robot, theta_form) -> None:
    q0 = np.full(N, 0.2)
    g0 = chain.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.03, -0.02, 0.02]
    path = qprr.StraightLine(g0, g1, duration=0.2)
    limits = qprr.JointLimits(np.full(N, -3.0), np.full(N, 3.0), qdot_max=0.5)

    def plan() -> qprr.JointTrajectory:
        return qprr.resolved_rate(chain, path, q0, qprr.Damped(rho=0.05), dt=0.002,
                                  limits=limits, gain=5.0)

    traj, ref = plan(), theta_form(plan)
    assert traj.n_active.max() > 0
    np.testing.assert_allclose(traj.qdot, ref.qdot, atol=1e-10)
    np.testing.assert_allclose(traj.q, ref.q, atol=1e-12)
    assert traj.position_error.max() < 1e-3


def test_a_refused_or_wrong_residual_form_answer_gets_the_failure_policy(
        chain: qprr.Robot, theta_form) -> None:
    J, xi, limits = problem(chain, 5)
    v = qprr.Damped(rho=0.05)
    ref = theta_form(lambda: qprr.solve(J, xi, v, limits=limits, solver="daqp"))
    refused = qprr.solve(J, xi, v, limits=limits, solver=FailingBackend())
    assert refused.solver == "daqp" and refused.fallback.startswith("always_fails: ")
    shrunk = Perturbing(bad=0, shift=0.0, scale=0.999)  # (0.999 x: within the box, not optimal)
    wrong = qprr.solve(J, xi, v, limits=limits, solver=shrunk)
    assert wrong.fallback is not None and "deviates from the closed form" in wrong.fallback
    for sol in (refused, wrong):
        np.testing.assert_allclose(sol.qdot, ref.qdot, atol=1e-9)
    with pytest.raises(qprr.CrossCheckError):
        qprr.solve(J, xi, v, limits=limits, solver=Perturbing(bad=0, shift=0.0, scale=0.999),
                   fallback=False)


def test_stepper_step_in_the_spatial_frame(chain: qprr.Robot, theta_form) -> None:
    rng = np.random.default_rng(2)
    xi = 0.5 * rng.normal(size=(50, 6))
    limits = qprr.JointLimits(np.full(N, -3.0), np.full(N, 3.0), qdot_max=0.2)

    def steps() -> tuple[np.ndarray, list[qprr.Solution]]:
        stepper = qprr.Stepper(chain, qprr.Damped(rho=0.05), 0.001, limits=limits,
                               frame="spatial")
        q, sols = np.full(N, 0.3), []
        for twist in xi:
            q, sol = stepper.step(q, twist)
            sols.append(sol)
        return q, sols

    (q, sols), (q_ref, refs) = steps(), theta_form(steps)
    assert sum(s.n_active for s in sols) > 0
    assert [s.n_active for s in sols] == [s.n_active for s in refs]
    np.testing.assert_allclose([s.qdot for s in sols], [s.qdot for s in refs], atol=1e-10)
    np.testing.assert_allclose(q, q_ref, atol=1e-12)
