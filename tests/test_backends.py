"""The fast path (native backends that keep a model between calls) against the qpsolvers path."""

from __future__ import annotations

import copy
import importlib.util

import numpy as np
import pytest

import qprr
import qprr.demo
from qprr.backends import (
    FAST_BACKENDS,
    DaqpBackend,
    FastBackend,
    OsqpBackend,
    ProxqpBackend,
    QpsolversBackend,
    fast_backend,
)
from qprr.errors import InfeasibleError, SolverError

RHO = 0.05
STEPS = 50
MODULES = {"daqp": "daqp", "proxqp": "proxsuite", "osqp": "osqp", "piqp": "piqp",
           "clarabel": "clarabel"}


def _installed(name: str) -> bool:
    return importlib.util.find_spec(MODULES[name]) is not None


NATIVE = [pytest.param(name, marks=pytest.mark.skipif(not _installed(name),
                                                       reason=f"{name} not installed"))
          for name in FAST_BACKENDS]


def _tol(name: str) -> float:
    return 1e-8 if name == "daqp" else 1e-6


def _walk(seed: int = 0, steps: int = STEPS, shape: tuple[int, int] = (6, 7)):
    """Jacobians and twists along a smooth random walk."""
    rng = np.random.default_rng(seed)
    J = rng.standard_normal(shape)
    xi = rng.standard_normal(shape[0])
    out = []
    for _ in range(steps):
        J = J + 0.02 * rng.standard_normal(shape)
        xi = xi + 0.02 * rng.standard_normal(shape[0])
        out.append((J.copy(), xi.copy()))
    return out


def _capping_limits(qdot: np.ndarray, k: int = 2) -> qprr.JointLimits:
    """Velocity limits that cap the k fastest joints of qdot at 70 % (so bounds get active)."""
    cap = 2.0 * np.abs(qdot) + 0.1
    fastest = np.argsort(-np.abs(qdot))[:k]
    cap[fastest] = 0.7 * np.abs(qdot[fastest])
    return qprr.JointLimits(np.full(qdot.size, -np.inf), np.full(qdot.size, np.inf), qdot_max=cap)


def _compare(name: str, fast: qprr.Solution, ref: qprr.Solution) -> None:
    assert fast.solver == name
    assert np.max(np.abs(fast.qdot - ref.qdot)) <= _tol(name) * max(1.0, np.max(np.abs(ref.qdot)))
    assert fast.deviation <= fast.tolerance  # qprr.solve's cross-check passed (it raises else)
    assert np.array_equal(fast.active, ref.active)


# --- answers equal to the qpsolvers path along a trajectory ---------------------------------


@pytest.mark.parametrize("name", NATIVE)
def test_damped_without_bounds(name: str) -> None:
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    for J, xi in _walk(1):
        _compare(name, qprr.solve(J, xi, variant, solver=fast),
                 qprr.solve(J, xi, variant, solver=name))
    assert (fast.builds, fast.updates) == (1, STEPS - 1)


@pytest.mark.parametrize("name", NATIVE)
def test_damped_with_active_bounds(name: str) -> None:
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    n_active = 0
    for J, xi in _walk(2):
        limits = _capping_limits(variant.closed_form(J, xi))
        sol = qprr.solve(J, xi, variant, limits=limits, solver=fast)
        _compare(name, sol, qprr.solve(J, xi, variant, limits=limits, solver=name))
        n_active += sol.n_active
    assert n_active >= STEPS  # bounds were active along the way
    assert (fast.builds, fast.updates) == (1, STEPS - 1)


@pytest.mark.parametrize("name", NATIVE)
def test_damped_with_inactive_bounds(name: str) -> None:
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    limits = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=100.0)
    for J, xi in _walk(3):
        sol = qprr.solve(J, xi, variant, limits=limits, solver=fast)
        assert sol.n_active == 0
        _compare(name, sol, qprr.solve(J, xi, variant, limits=limits, solver=name))


@pytest.mark.parametrize("name", NATIVE)
def test_position_limits_along_an_integrated_trajectory(name: str) -> None:
    """Position and velocity limits at q, dt: joints run into their position limits."""
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    limits = qprr.JointLimits(np.full(7, -0.3), np.full(7, 0.3), qdot_max=2.0)
    q, dt = np.zeros(7), 0.02
    n_active = 0
    for J, xi in _walk(4):
        sol = qprr.solve(J, xi, variant, limits=limits, q=q, dt=dt, solver=fast)
        ref = qprr.solve(J, xi, variant, limits=limits, q=q, dt=dt, solver=name)
        _compare(name, sol, ref)
        n_active += sol.n_active
        q = q + dt * ref.qdot
    assert n_active > 0


@pytest.mark.parametrize("name", NATIVE)
def test_equality_form(name: str) -> None:
    """min ½xᵀWx s.t. Jx = ξ, without a box and with a box that holds one joint at a bound."""
    fast = FastBackend(name)
    W = np.diag(np.linspace(1.0, 2.0, 7))
    variant = qprr.Weighted(W=W)
    for J, xi in _walk(5):
        _compare(name, qprr.solve(J, xi, variant, solver=fast),
                 qprr.solve(J, xi, variant, solver=name))
    boxed = FastBackend(name)
    for J, xi in _walk(6):
        # Hold joint i at 90 % of its free value: the solution slides along the null space of J
        # (x0 + t·n), by |t| ≤ 0.1|x0_i|/|n_i|; the other joints keep room for that.
        x0 = variant.closed_form(J, xi)
        n = np.linalg.svd(J)[2][-1]
        i = int(np.argmax(np.abs(n)))
        cap = np.abs(x0) + 0.1 * abs(x0[i]) / abs(n[i]) + 1.0
        cap[i] = 0.9 * abs(x0[i])
        limits = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=cap)
        sol = qprr.solve(J, xi, variant, limits=limits, solver=boxed)
        assert sol.active[i]
        _compare(name, sol, qprr.solve(J, xi, variant, limits=limits, solver=name))
    assert boxed.builds == 1


@pytest.mark.parametrize("name", NATIVE)
def test_multipliers_match_qpsolvers(name: str) -> None:
    fast, ref = FastBackend(name), QpsolversBackend(name)
    for J, xi in _walk(7, steps=10):
        limits = _capping_limits(qprr.Damped(rho=RHO).closed_form(J, xi), k=3)
        qp = qprr.Damped(rho=RHO).qp(J, xi)
        lb, ub = limits.bounds()
        a = fast.solve(qp.P, qp.q, None, None, lb, ub)
        b = ref.solve(qp.P, qp.q, None, None, lb, ub)
        np.testing.assert_allclose(a.extras["z_box"], b.extras["z_box"], atol=1e-6)
        a = fast.solve(np.eye(7), np.zeros(7), J, xi, None, None)
        b = ref.solve(np.eye(7), np.zeros(7), J, xi, None, None)
        np.testing.assert_allclose(a.extras["y"], b.extras["y"], atol=1e-6)


@pytest.mark.parametrize("name", NATIVE)
def test_infinite_bounds(name: str) -> None:
    """Some joints unbounded (±1e20 from qprr.solve, or ±inf given directly)."""
    fast = FastBackend(name)
    exact = QpsolversBackend("daqp")
    variant = qprr.Damped(rho=RHO)
    for J, xi in _walk(8, steps=20):
        cap = 0.7 * np.abs(variant.closed_form(J, xi))
        cap[[1, 4]] = np.inf
        limits = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=cap)
        sol = qprr.solve(J, xi, variant, limits=limits, solver=fast)
        _compare(name, sol, qprr.solve(J, xi, variant, limits=limits, solver=exact))
        qp = variant.qp(J, xi)
        lb, ub = limits.bounds()  # with ±inf
        x = fast.solve(qp.P, qp.q, None, None, lb, ub).x
        assert np.max(np.abs(x - sol.qdot)) <= _tol(name)
    assert fast.builds == 1  # ±1e20 and ±inf are the same structure


# --- state: structure changes, failures, reset -------------------------------------------


@pytest.mark.parametrize("name", NATIVE)
def test_dimension_and_structure_changes_rebuild(name: str) -> None:
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    cases = [_walk(9, steps=3)[-1], _walk(10, steps=3, shape=(6, 3))[-1], _walk(9, steps=3)[-1]]
    for J, xi in cases:  # 6×7, then 6×3, then 6×7 again
        _compare(name, qprr.solve(J, xi, variant, solver=fast),
                 qprr.solve(J, xi, variant, solver=name))
    assert fast.builds == 3
    J, xi = cases[0]
    limits = _capping_limits(variant.closed_form(J, xi))
    for kwargs in ({"limits": limits}, {}, {"limits": limits}):  # box appears and disappears
        _compare(name, qprr.solve(J, xi, variant, solver=fast, **kwargs),
                 qprr.solve(J, xi, variant, solver=name, **kwargs))
    weighted = qprr.Weighted()
    _compare(name, qprr.solve(J, xi, weighted, solver=fast),
             qprr.solve(J, xi, weighted, solver=name))  # equality rows appear
    assert fast.builds == 7


@pytest.mark.parametrize("name", NATIVE)
def test_infeasible_raises_and_recovers(name: str) -> None:
    fast = FastBackend(name)
    J, xi = _walk(11, steps=1)[0]
    xi = 10.0 * xi
    tiny = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=1e-3)
    wide = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=100.0)
    qprr.solve(J, xi, qprr.Weighted(), limits=wide, solver=fast)  # a model is set up ...
    with pytest.raises(SolverError) as info:  # ... then updated to an infeasible problem
        fast.solve(np.eye(7), np.zeros(7), J, xi, np.full(7, -1e-3), np.full(7, 1e-3))
    assert info.value.solver == name
    assert fast.updates == 0  # the failed update was not counted, the model was dropped
    with pytest.raises(InfeasibleError):
        qprr.solve(J, xi, qprr.Weighted(), limits=tiny, solver=fast)
    with pytest.raises(SolverError):  # an empty box
        fast.solve(np.eye(7), np.zeros(7), None, None, np.full(7, 1.0), np.full(7, -1.0))
    builds = fast.builds
    sol = qprr.solve(J, xi, qprr.Weighted(), solver=fast)  # state was dropped: rebuilt, right
    _compare(name, sol, qprr.solve(J, xi, qprr.Weighted(), solver=name))
    assert fast.builds == builds + 1


@pytest.mark.parametrize("name", NATIVE)
def test_reset_and_copy(name: str) -> None:
    fast = FastBackend(name)
    variant = qprr.Damped(rho=RHO)
    (J1, xi1), (J2, xi2) = _walk(12, steps=2)
    a = qprr.solve(J1, xi1, variant, solver=fast)
    fast.reset()
    b = qprr.solve(J1, xi1, variant, solver=fast)
    assert fast.builds == 2 and fast.updates == 0
    np.testing.assert_allclose(a.qdot, b.qdot, atol=_tol(name))
    clone = copy.deepcopy(fast)  # a copy starts without a model
    assert clone.builds == 0 and clone.settings == fast.settings
    _compare(name, qprr.solve(J2, xi2, variant, solver=clone),
             qprr.solve(J2, xi2, variant, solver=name))


def test_buffers_written_in_place_solve_as_copies_do() -> None:
    """The kernel writes each QP into DAQP's own H and f (``buffers``): the model is updated,
    not rebuilt, and every answer equals a fresh DAQP's on a copy of the same QP; a structure
    change after an in-place write (equality rows added) rebuilds from those arrays."""
    kept = DaqpBackend()
    assert kept.buffers(7) is None  # no model yet
    lb, ub = np.full(7, -0.6), np.full(7, 0.6)
    variant = qprr.Damped(rho=RHO)
    for J, xi in _walk(3, 20):
        buffers = kept.buffers(7)
        if buffers is None:
            qp = variant.qp(J, xi)
        else:
            P, q = buffers
            assert P.shape == (7, 7) and q.shape == (7,) and kept.buffers(6) is None
            qp = variant.qp_into(J, xi, P, q)
            assert qp.P is P and qp.q is q
        x = kept.solve_trusted(qp.P, qp.q, None, None, lb, ub).x
        fresh = DaqpBackend().solve_trusted(qp.P.copy(), qp.q.copy(), None, None, lb, ub).x
        assert np.max(np.abs(x - fresh)) <= 1e-13
    assert kept.builds == 1 and kept.updates == 19
    P, q = kept.buffers(7)  # type: ignore[misc]
    J, xi = _walk(4, 1)[0]
    P[...], q[...] = np.eye(7), np.zeros(7)
    x = kept.solve_trusted(P, q, J, xi, np.full(7, -50.0), np.full(7, 50.0)).x  # min ‖θ̇‖, Jθ̇ = ξ
    assert kept.builds == 2
    assert np.max(np.abs(x - np.linalg.pinv(J) @ xi)) <= 1e-10


@pytest.mark.parametrize("name", NATIVE)
def test_unconstrained_backend_call(name: str) -> None:
    J, xi = _walk(13, steps=1)[0]
    qp = qprr.Damped(rho=RHO).qp(J, xi)
    res = FastBackend(name).solve(qp.P, qp.q, None, None, None, None)
    assert res.status == "solved"
    np.testing.assert_allclose(res.x, np.linalg.solve(qp.P, -qp.q), atol=_tol(name))


@pytest.mark.skipif(not (_installed("osqp") and _installed("proxqp")), reason="needs osqp, proxqp")
def test_initvals_are_accepted() -> None:
    J, xi = _walk(14, steps=1)[0]
    qp = qprr.Damped(rho=RHO).qp(J, xi)
    x = np.linalg.solve(qp.P, -qp.q)
    for backend in (OsqpBackend(), ProxqpBackend()):
        res = backend.solve(qp.P, qp.q, None, None, None, None, initvals=x + 0.1)
        np.testing.assert_allclose(res.x, x, atol=1e-6)


# --- construction -------------------------------------------------------------------------


@pytest.mark.skipif(not _installed("daqp"), reason="daqp not installed")
def test_construction() -> None:
    backend = FastBackend("daqp")
    assert isinstance(backend, DaqpBackend) and isinstance(backend, qprr.Backend)
    assert backend.exact and backend.tolerance == 1e-8
    assert qprr.get_backend(backend) is backend
    assert DaqpBackend(settings={"iter_limit": 500}).settings == {"iter_limit": 500}
    assert isinstance(fast_backend("daqp"), DaqpBackend)
    assert set(FastBackend._registry) == set(FAST_BACKENDS)
    with pytest.raises(SolverError):
        FastBackend("no-such-solver")
    with pytest.raises(SolverError):
        DaqpBackend("osqp")


def test_factory_falls_back_to_qpsolvers() -> None:
    for name in FAST_BACKENDS:
        if _installed(name):
            backend = fast_backend(name)
            assert isinstance(backend, FastBackend) and backend.name == name
            assert backend.exact == (name == "daqp")
    if "quadprog" in qprr.installed_backends():
        backend = fast_backend("quadprog")
        assert isinstance(backend, QpsolversBackend) and backend.name == "quadprog"
        with pytest.raises(SolverError):
            FastBackend("quadprog")


# --- regressions: qprr's accurate settings on the native path ------------------------------
#
# Problems from a sweep (/tmp, 3360 problems) that failed on the native path before it applied
# OSQP's per-problem tolerances and NATIVE_SETTINGS. Robot Jacobians at these configurations.

REGRESSIONS = {
    # ProxQP PROXQP_DUAL_INFEASIBLE (eps_dual_inf 1e-4 > λ_min(P) = 1e-6), no constraint.
    "proxqp-dual-infeasible": (
        "panda", qprr.Damped(rho=1e-3), None,
        [1.3307614498829543, -1.143508544003618, 2.1044765834486525, -1.4463334168122266,
         -1.16058947909207, 1.5760308239151724, -2.7331988335805004],
        [0.6878815402780306, -0.3348608626900543, 0.17695115431190953, 0.454809421213372,
         0.04732605414092247, -0.37427960561237766]),
    # PIQP PIQP_DUAL_INFEASIBLE, no constraint.
    "piqp-dual-infeasible": (
        "panda", qprr.Damped(rho=1e-3), None,
        [0.5464309549951629, -0.571460183352051, -0.628024539539517, -0.39919639528161355,
         -1.581012608511478, 2.3319155354663796, -2.4104646900775126],
        [0.1330361967187558, 0.036152683834387654, -0.12223378837007429,
         -0.0004505811220870514, 0.06640915412586332, -0.1303309394531843]),
    # PIQP PIQP_MAX_ITER_REACHED: residuals of a 975-wide box stall above eps_abs=1e-13.
    "piqp-max-iter-wide-box": (
        "ur5e", qprr.Damped(rho=1e-3), 975.2724749691035,
        [-3.3399901287906393, 1.8824829548845816, -2.636204760247111, 1.537049101381288,
         6.225974025279726, -3.3398466494687757],
        [-0.3201501000282027, -0.019237721802230632, 0.7424091883351507, -0.2524921850841096,
         -0.14928958474311668, -0.14191069449584243]),
    # ProxQP and PIQP MAX_ITER_REACHED: cond(J) = 1583, multipliers ≈ 3e5 (eps_rel = 0).
    "max-iter-equality": (
        "panda", qprr.MoorePenrose(), None,
        [0.0500736275755127, 0.6811978307759836, -1.2028513378499774, -0.6269436502813295,
         -1.6600533373316895, 3.673273690074209, 2.7275888068332557],
        [0.6313963000515542, -0.4162376014125267, 0.17307018626046067, 0.40378052965377215,
         -0.002086815767703781, -0.3516128730451923]),
    # OSQP without per-problem tolerances: an inactive box, so no polishing, and the ADMM
    # point of eps_abs = 1e-10 is 1.3e-5 off (λ_min(P) = 1e-6): CrossCheckError.
    "osqp-unpolished": (
        "panda", qprr.Damped(rho=1e-3), 38.865126128294236,
        [0.5924351314493794, 1.6303188571193177, -2.478551692360576, -1.5708815833768273,
         1.4144472534512338, 0.6506448115894637, -0.648608516001425],
        [-0.3810679135556044, -0.13908899837289498, 0.40621550267372564, 0.04001298323312493,
         0.6810877145471235, -0.23206188494930458]),
}


@pytest.fixture(scope="module")
def robots() -> dict[str, qprr.Robot]:
    return {name: qprr.Robot.load(name) for name in ("panda", "ur5e")}


@pytest.mark.parametrize("case", sorted(REGRESSIONS))
@pytest.mark.parametrize("name", NATIVE)
def test_sweep_regressions(name: str, case: str, robots: dict[str, qprr.Robot]) -> None:
    model, variant, qdot_max, q, xi = REGRESSIONS[case]
    J = robots[model].jacobian(np.array(q))
    n = J.shape[1]
    limits = (None if qdot_max is None else
              qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), qdot_max=qdot_max))
    sol = qprr.solve(J, np.array(xi), variant, limits=limits, solver=fast_backend(name))
    ref = qprr.solve(J, np.array(xi), variant, limits=limits, solver=QpsolversBackend("daqp"))
    assert sol.n_active == 0
    assert np.max(np.abs(sol.qdot - ref.qdot)) <= _tol(name) * max(1.0, np.abs(ref.qdot).max())


@pytest.mark.parametrize("name", NATIVE)
def test_resolved_rate_reuses_one_backend(name: str, robots: dict[str, qprr.Robot]) -> None:
    """The trajectory use: one backend along 320 Euler steps on the Panda with its limits,
    Damped(ρ = 1e-3), where the limits do not bind (OSQP used to fail the cross-check at
    step 0, its ADMM point not polished)."""
    robot = robots["panda"]
    fast = fast_backend(name)
    traj = qprr.resolved_rate(robot, qprr.demo.demo_path(robot, 0.4), robot.home,
                              qprr.Damped(rho=1e-3), dt=0.01,
                              limits=qprr.JointLimits.from_robot(robot), solver=fast)
    assert len(traj.t) > 300
    assert fast.updates >= len(traj.t)  # one model, updated along the way


@pytest.mark.skipif(not _installed("osqp"), reason="osqp not installed")
def test_osqp_tolerances_per_problem(monkeypatch: pytest.MonkeyPatch) -> None:
    """eps_abs/eps_rel from osqp_tolerances at setup and on every update; the residual check
    gets the tolerances OSQP ran with. With settings you pass, they are used as is."""
    import qprr.backends.osqp as osqp_module
    from qprr.backends import ACCURATE_SETTINGS, osqp_tolerances

    checked: list[dict[str, float]] = []
    real_check = osqp_module.osqp_residual_check

    def spy(info, settings, *args):
        checked.append(dict(settings))
        return real_check(info, settings, *args)

    monkeypatch.setattr(osqp_module, "osqp_residual_check", spy)
    fast = OsqpBackend()
    assert fast.per_problem_tolerances
    for k, (J, xi) in enumerate(_walk(15, steps=4)):
        variant = qprr.Damped(rho=1e-3 if k % 2 else 0.3)  # λ_min(P) = ρ²: 1e-6, then 0.09
        qp = variant.qp(J, xi)
        lb, ub = _capping_limits(variant.closed_form(J, xi)).bounds()
        res = fast.solve(qp.P, qp.q, None, None, lb, ub)
        want = osqp_tolerances(qp.P, qp.q, None, fast.settings, fast.tolerance)
        assert (res.extras["eps_abs"], res.extras["eps_rel"]) == (want["eps_abs"],
                                                                 want["eps_rel"])
        assert fast._model.settings.eps_abs == want["eps_abs"]  # the native model's own
        assert fast._model.settings.eps_rel == want["eps_rel"]
        assert checked[-1] == want
        assert res.extras["warm"] == (k > 0)
    assert len(checked) == 4
    assert copy.deepcopy(fast).per_problem_tolerances
    mine = OsqpBackend(settings=dict(ACCURATE_SETTINGS["osqp"]))
    assert not mine.per_problem_tolerances
    res = mine.solve(qp.P, qp.q, None, None, lb, ub)
    assert res.extras["eps_abs"] == ACCURATE_SETTINGS["osqp"]["eps_abs"]
    assert not copy.deepcopy(mine).per_problem_tolerances


@pytest.mark.skipif(not _installed("osqp"), reason="osqp not installed")
def test_osqp_polished_point_with_large_residuals_raises(robots: dict[str, qprr.Robot]) -> None:
    """With OSQP's default sigma (1e-6 ≈ λ_min(P)) the polished point of this Panda problem
    keeps a dual residual of 5e-8 > 1e-10: SolverError, not the point (as through qpsolvers)."""
    from qprr.backends import ACCURATE_SETTINGS

    J = robots["panda"].jacobian(np.array(
        [1.1833788119204196, 0.34784233268777465, -1.9456571996853032, -0.08558683645559118,
         1.663732331550705, 2.5186712150094257, -1.334519198558856]))
    xi = np.array([-0.08387431257548517, -0.2016048759953898, -0.15406401312586057,
                   0.227042173547674, -0.010668260985403709, -0.160415110300114])
    variant = qprr.DampedWeighted(
        W=np.array([1.2704408286107314, 0.9932601909245102, 1.8631652481997312,
                    1.5560087924526942, 1.3970061852988673, 1.465924865445405,
                    1.5199803495898039]),
        Wx=np.array([2.3992129301239307, 1.8229301810154246, 0.5282305133485589,
                     1.526640712451684, 1.0625024834663916, 1.9886139553170765]),
        rho=1e-3)
    cap = np.array([5.23689354355779, 1.3052054386645204, 4.538979218094834,
                    1.4462193449468133, 1.492245116838698, 0.402471732898937,
                    4.531644865770355])
    qp = variant.qp(J, xi)
    loose = OsqpBackend(settings={**ACCURATE_SETTINGS["osqp"], "sigma": 1e-6,
                                  "polish_refine_iter": 3})
    with pytest.raises(SolverError, match="residuals"):
        loose.solve(qp.P, qp.q, None, None, -cap, cap)
    x = OsqpBackend().solve(qp.P, qp.q, None, None, -cap, cap).x  # qprr's settings: right
    ref = QpsolversBackend("daqp").solve(qp.P, qp.q, None, None, -cap, cap).x
    assert np.max(np.abs(x - ref)) <= 1e-7


@pytest.mark.skipif(not (_installed("proxqp") and _installed("piqp")),
                    reason="needs proxqp, piqp")
def test_native_settings_reach_the_solvers() -> None:
    """ACCURATE_SETTINGS (ProxQP's default_rho, PIQP's rho_init, eps_dual_inf, the caps) are set
    on the native models, and stay set through updates."""
    from qprr.backends import ACCURATE_SETTINGS, PiqpBackend

    walk = _walk(16, steps=2)
    for backend in (ProxqpBackend(), PiqpBackend()):
        want = dict(ACCURATE_SETTINGS[backend.name])
        assert backend.settings == want
        for J, xi in walk:
            qp = qprr.Damped(rho=1e-3).qp(J, xi)
            backend.solve(qp.P, qp.q, None, None, None, None)
            for key, value in want.items():
                assert getattr(backend._model.settings, key) == value, key
        assert backend.updates == 1
    prox = ProxqpBackend()
    prox.solve(qp.P, qp.q, None, None, None, None)
    assert prox._model.results.info.rho == 1e-12  # the proximal step it ran with
    # qpsolvers' spelling of ProxQP's settings is accepted too
    alias = ProxqpBackend(settings={**ACCURATE_SETTINGS["proxqp"], "rho": 1e-11})
    alias.solve(qp.P, qp.q, None, None, None, None)
    assert alias._model.settings.default_rho == 1e-11
    assert alias._model.results.info.rho == 1e-11


@pytest.mark.skipif(not _installed("proxqp"), reason="proxqp not installed")
def test_warm_failure_is_retried_on_a_fresh_model(robots: dict[str, qprr.Robot]) -> None:
    """Two feasible problems of one structure (6 equality rows and a box) in a row: ProxQP
    warm-started from the first reported PROXQP_PRIMAL_INFEASIBLE on the second, which a fresh
    model solves."""
    panda = robots["panda"]
    J1 = panda.jacobian(np.array(
        [0.9567329168152177, 0.809635983433127, -1.253340966110664, -0.5171926908466369,
         -0.7536020053300354, 2.6441225609360504, -2.543042922306266]))
    xi1 = np.array([-0.34111241667850056, 0.18905712730576785, -0.20132560692065773,
                    -0.16383227614627896, 0.29984219217576547, 0.24551223208125705])
    W = np.array([1.8579303732844872, 0.7607904626770265, 1.17841359064801,
                  2.7282738391245656, 0.7942824532730903, 1.717059228358227, 2.720789583931607])
    wide = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), qdot_max=59.91598539392151)
    q2 = np.array([-0.7556526563444335, 0.6923111640687494, 2.4853685460548243,
                   -0.4889379836963097, 1.3131313009962695, 1.0732736428951148,
                   -1.1382018257384339])
    xi2 = np.array([-0.05944604047551992, 0.0009863720820588104, -0.10691978925036748,
                    -0.13884927620161305, -0.04421294697564212, -0.1298804536725661])
    fast = ProxqpBackend()
    qprr.solve(J1, xi1, qprr.Weighted(W=W), limits=wide, solver=fast)
    robot_limits = qprr.JointLimits.from_robot(panda)
    sol = qprr.solve(panda.jacobian(q2), xi2, qprr.MoorePenrose(), limits=robot_limits, q=q2,
                     dt=0.01, solver=fast)
    assert (fast.builds, fast.updates) == (2, 0)  # the warm call failed, the retry solved
    ref = qprr.solve(panda.jacobian(q2), xi2, qprr.MoorePenrose(), limits=robot_limits, q=q2,
                     dt=0.01, solver="daqp")
    assert np.max(np.abs(sol.qdot - ref.qdot)) <= 1e-6 * max(1.0, np.abs(ref.qdot).max())


@pytest.mark.skipif(not _installed("daqp"), reason="daqp not installed")
def test_retry_only_after_a_warm_failure(monkeypatch: pytest.MonkeyPatch) -> None:
    """A failed warm call is retried once on a fresh model; a failed fresh call is not."""
    fast = DaqpBackend()
    (J1, xi1), (J2, xi2) = _walk(17, steps=2)
    qp1, qp2 = qprr.Damped(rho=RHO).qp(J1, xi1), qprr.Damped(rho=RHO).qp(J2, xi2)
    fast.solve(qp1.P, qp1.q, None, None, None, None)
    calls = []

    class FlakyModel:
        """The kept daqp.Model, whose next solve reports an iteration limit."""

        def __init__(self, model) -> None:
            self.model = model

        def update(self, **kwargs):
            return self.model.update(**kwargs)

        def solve(self):
            calls.append("warm")
            return np.full(qp2.q.size, np.nan), 0.0, -4, {}

    fast._model = FlakyModel(fast._model)
    res = fast.solve(qp2.P, qp2.q, None, None, None, None)
    assert calls == ["warm"] and res.extras["retried"] and not res.extras["warm"]
    assert (fast.builds, fast.updates) == (2, 0)
    assert not isinstance(fast._model, FlakyModel)  # the retry built a fresh model
    np.testing.assert_allclose(res.x, np.linalg.solve(qp2.P, -qp2.q), atol=1e-8)
    real_solve = fast._solve

    def flaky(initvals):
        calls.append(initvals)
        if len(calls) == 1:
            raise SolverError("daqp", "not solved (injected)")
        return real_solve(initvals)

    monkeypatch.setattr(fast, "_solve", flaky)
    calls.clear()
    fast.reset()
    with pytest.raises(SolverError, match="injected"):
        fast.solve(qp2.P, qp2.q, None, None, None, None)  # a fresh model fails: no retry
    assert len(calls) == 1 and fast._key is None


def test_needs_a_constraint_lists_every_backend_qpsolvers_routes_to_lsqr() -> None:
    """qpsolvers' solver modules that call solve_unconstrained (SciPy's LSQR) on a problem
    without constraints are the ones QpsolversBackend gives an inactive box."""
    from pathlib import Path

    import qpsolvers

    from qprr.backends import NEEDS_A_CONSTRAINT

    solvers = Path(qpsolvers.__file__).parent / "solvers"
    routed = {p.stem.removesuffix("_") for p in solvers.glob("*_.py")
              if "solve_unconstrained(" in p.read_text(encoding="utf-8")}
    assert routed, "qpsolvers' solver modules were not found"
    assert routed <= NEEDS_A_CONSTRAINT, sorted(routed - NEEDS_A_CONSTRAINT)


def test_only_backends_that_check_their_answers_skip_the_kernels_check():
    """qprr's own backends check x themselves (``checks_results``); a subclass with its own
    solve or solve_trusted does not inherit the claim, so the kernel checks its answers."""
    from qprr.backends import QpsolversBackend
    from qprr.fastpath import DaqpBackend

    assert DaqpBackend.checks_results and QpsolversBackend.checks_results

    class Nan(DaqpBackend):
        def solve_trusted(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
            result = super().solve_trusted(P, q, A, b, lb, ub, initvals)
            result.x = np.full_like(result.x, np.nan)
            return result

    assert not Nan.checks_results and not qprr.Backend.checks_results
    J = np.vstack([np.eye(3), np.zeros((3, 3))])
    with pytest.raises(qprr.SolverError, match="NaN or inf"):
        qprr.solve(J, np.ones(6), qprr.Damped(rho=0.1), solver=Nan(), fallback=False)


def test_solve_same_matrices_is_solve_trusted_unless_a_backend_keeps_a_factorization():
    """The twin-row hint: by default the plain solve_trusted (a backend of the user's needs
    nothing new); DAQP updates q and the bounds only and keeps its factorization, with the same
    answer; a subclass overriding it does not inherit ``checks_results``."""
    from qprr.backends import QpsolversBackend
    from qprr.fastpath import DaqpBackend

    rng = np.random.default_rng(4)
    J = rng.normal(size=(6, 7))
    P, lb, ub = J.T @ J + 0.01 * np.eye(7), -np.full(7, 0.3), np.full(7, 0.3)
    q1, q2 = -J.T @ rng.normal(size=6), -J.T @ rng.normal(size=6)
    plain = QpsolversBackend("daqp")
    daqp = DaqpBackend()
    daqp.solve_trusted(P, q1, None, None, lb, ub)
    again = daqp.solve_same_matrices(P, q2, None, None, lb, ub)
    assert daqp.factorizations_kept == 1
    np.testing.assert_allclose(again.x, plain.solve_same_matrices(P, q2, None, None, lb, ub).x,
                               rtol=0, atol=1e-12)
    assert np.isclose(np.abs(again.x).max(), 0.3)  # (a bound active: the active set moved)

    class Own(DaqpBackend):
        def solve_same_matrices(self, P, q, A, b, lb, ub):  # type: ignore[override]
            return self.solve_trusted(P, q, A, b, lb, ub)

    assert not Own.checks_results
