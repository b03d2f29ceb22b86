"""qprr.compare.config: levels, per-level settings and the validation of a CompareConfig."""

from __future__ import annotations

import pytest

import qprr
from qprr import compare
from qprr.backends import ACCURATE_SETTINGS


def test_level_settings_follow_qpbenchmark() -> None:
    for solver in ("daqp", "quadprog", "osqp", "proxqp", "piqp", "clarabel"):
        assert compare.level_settings(solver, "default") == {}
        assert compare.level_settings(solver, "accurate") == ACCURATE_SETTINGS[solver]
    assert compare.level_settings("osqp", "low_accuracy") == {"eps_abs": 1e-3, "eps_rel": 0.0}
    assert compare.level_settings("clarabel", "mid_accuracy") == {
        "tol_feas": 1e-6, "tol_gap_abs": 1e-6, "tol_gap_rel": 0.0}
    hi = compare.level_settings("proxqp", "high_accuracy")
    assert hi["eps_abs"] == 1e-9 and hi["check_duality_gap"] and hi["eps_duality_gap_abs"] == 1e-9
    assert compare.level_settings("piqp", "high_accuracy")["eps_duality_gap_rel"] == 0.0
    for level in compare.LEVELS[:4]:
        assert compare.level_settings("daqp", level) == {}
    assert compare.level_settings("osqp", "default", {"osqp": {"max_iter": 1}}) == {"max_iter": 1}


def test_unknown_names_are_input_errors() -> None:
    with pytest.raises(qprr.InputError, match="levels"):
        compare.run_comparison(compare.CompareConfig(levels=("ultra",)))
    with pytest.raises(qprr.InputError, match="robots"):
        compare.run_comparison(compare.CompareConfig(robots=("r2d2",)))
    with pytest.raises(qprr.InputError, match="solvers"):
        compare.CompareConfig(solvers=()).validate()


def test_a_solver_that_is_not_installed_is_refused_naming_the_installed_ones() -> None:
    config = compare.CompareConfig(solvers=("daqp", "no_such_solver"))
    with pytest.raises(qprr.InputError, match="'no_such_solver' not installed") as info:
        config.validate()
    assert info.value.argument == "solvers"
    for name in qprr.installed_backends():
        assert name in str(info.value)
    assert "\n" not in str(info.value)
    with pytest.raises(qprr.InputError, match="no_such_solver"):
        compare.run_comparison(config)


def test_installed_solvers_pass_validation() -> None:
    config = compare.CompareConfig(solvers=tuple(qprr.installed_backends()))
    assert config.validate() is config
    assert compare.CompareConfig().solver_names() == tuple(qprr.installed_backends())
