"""Per-clamp actuator limits (``min_force_n``, ``max_force_n``, ``piston_area_mm2``) and
``contact_yield: enforce`` as a constraint of ``optimize`` (docs/model.md Sections 2 and 8).

Reference figures of pass 1 (liftoff-restraint, rays; docs/results.md): C1 2038 N, C2 9587 N,
|F| 9801.5 N, max P/P_y 38.9 with P_y = 246 N (Al 7075, 19.8 mm tips)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from clampopt.checks.criteria import with_yield
from clampopt.checks.stability import PassEvaluator
from clampopt.cli import main
from clampopt.runs.optimize import optimize_options, run_optimize
from clampopt.study.certify import NonlinearOracle

from .conftest import case_from, variant, write_config

UNCONSTRAINED_NORM_N = 9801.5  # pass 1, liftoff-restraint, rays (tests/test_optimize.py: grid 9801 N)


def clamp(d, name):
    return next(c for c in d["fixture"]["contacts"] if c["name"] == name)


def run(args, capsys):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("label,edit,text", [
    ("locator", lambda d: d["fixture"]["contacts"][0].update(max_force_n=500),
     "max_force_n: only a clamp has an actuator (L1 is a locator)"),
    ("empty range", lambda d: clamp(d, "C1").update(min_force_n=3000, max_force_n=2000),
     "C1: min_force_n 3000 N must be below max_force_n 2000 N"),
    ("negative area", lambda d: clamp(d, "C1").update(piston_area_mm2=-5), "piston_area_mm2"),
])
def test_bad_actuator_fields_exit_2(tmp_path, capsys, pocket_dict, label, edit, text):
    code, _, err = run(["static", write_config(tmp_path, variant(pocket_dict, edit)), "--no-plots",
                        "-o", tmp_path / "s.h5"], capsys)
    assert code == 2 and text in err and "Traceback" not in err


def test_clamp_bounds_and_pressure(pocket_dict):
    def edit(d):
        clamp(d, "C1").update(min_force_n=3000, piston_area_mm2=1000)
        clamp(d, "C2").update(max_force_n=9000)
    fx = case_from(variant(pocket_dict, edit)).fixture
    lo, hi = fx.clamp_bounds(1000, 64000)
    np.testing.assert_array_equal(lo, [3000, 1000])
    np.testing.assert_array_equal(hi, [64000, 9000])
    p = fx.supply_pressure_bar([5000, 5000])  # 5000 N / 1000 mm^2 = 5 MPa = 50 bar
    assert p[0] == pytest.approx(50.0, rel=1e-12) and np.isnan(p[1])
    assert fx.capped_clamps([5000, 9000]) == ["C2 at its max_force_n 9000 N"]


@pytest.mark.slow
def test_tight_range_is_respected(pocket_dict):
    """C2 capped below its unconstrained optimum (9587 N) and C1 raised above its (2038 N):
    the answer keeps both limits and cannot beat the unconstrained norm."""
    def edit(d):
        clamp(d, "C1")["min_force_n"] = 3000
        clamp(d, "C2")["max_force_n"] = 9300
    case = case_from(variant(pocket_dict, edit))
    res = run_optimize(case, 1, optimize_options(case, "rays", "liftoff-restraint")).result
    assert res.stable
    assert res.clamp_forces_n[0] >= 3000 and res.clamp_forces_n[1] <= 9300 * (1 + 1e-12)
    assert res.norm_n >= UNCONSTRAINED_NORM_N * (1 - 1e-3)


@pytest.mark.slow
def test_unreachable_range_exits_4_naming_the_clamp(tmp_path, capsys, pocket_dict):
    def edit(d):
        clamp(d, "C1").update(max_force_n=1500, piston_area_mm2=500)
        clamp(d, "C2").update(max_force_n=1500)
    out = tmp_path / "o.h5"
    code, _, err = run(["optimize", write_config(tmp_path, variant(pocket_dict, edit)), "--criterion",
                        "liftoff-restraint", "--method", "rays", "--no-plots", "-o", out, "--quiet"], capsys)
    assert code == 4
    assert "C1 at its max_force_n 1500 N" in err and "C2 at its max_force_n 1500 N" in err
    with h5py.File(out) as f:
        np.testing.assert_array_equal(f["optimize/clamp_upper_bound_n"][()], [1500, 1500])
        # 1500 N on 500 mm^2: 3 MPa = 30 bar; C2 has no piston
        p = f["optimize/clamp_pressure_bar"][()]
        assert p[0] == pytest.approx(30.0, rel=1e-9) and np.isnan(p[1])
        assert f["optimize/yield_utilization"].shape == (8,)


def yield_variant(pocket_dict, yield_mpa, mode):
    def edit(d):
        d["workpiece"]["material"]["yield_strength_mpa"] = yield_mpa
        d["fixture"]["contact_yield"] = mode
    return case_from(variant(pocket_dict, edit))


def test_enforce_makes_the_yield_limit_a_constraint_of_the_criterion(pocket_dict):
    """At the unconstrained optimum (C2 = 9588 N on a clamp tip): with S_y = 1650 MPa
    P_y = 8857 N (eq. (21), P_y ~ S_y^3), C2 exceeds it by 8 %: 'report' holds, 'enforce'
    fails on contact yield at C2 with that excess as its violation (the statics are the same,
    uncapped)."""
    f = [2038, 9588]
    rep = PassEvaluator(yield_variant(pocket_dict, 1650, "report"), 1, "liftoff-restraint")(f)
    enf_case = yield_variant(pocket_dict, 1650, "enforce")
    p_y = enf_case.fixture.laws.yield_force_n[-1]
    assert p_y == pytest.approx(246.0 * (1650 / 500) ** 3, rel=0.01)
    enf = PassEvaluator(enf_case, 1, "liftoff-restraint")(f)
    assert rep.stable and not enf.stable
    np.testing.assert_allclose(enf.yield_utilization, rep.yield_utilization, rtol=1e-12)
    assert enf.yield_utilization[-1] == pytest.approx(9588 / p_y, rel=1e-6)
    assert (enf.limiting_check, enf.limiting_contact) == ("contact yield", "C2")
    assert enf.violation == pytest.approx(np.maximum(enf.yield_utilization - 1, 0).sum(), rel=1e-9)
    # ranked by the violation: less excess ranks first
    ev = PassEvaluator(enf_case, 1, "liftoff-restraint")
    assert ev.rank_key(ev([2038, 9000])) < ev.rank_key(enf)
    # the certified criterion's margins take the same verdict
    cert = with_yield(rep.__class__(**{**rep.__dict__, "yield_enforced": True}))
    assert not cert.stable and cert.limiting_check == "contact yield"
    # a yield limit far above the forces changes nothing (S_y 2000 MPa: P_y 15.8 kN)
    hi = PassEvaluator(yield_variant(pocket_dict, 2000, "enforce"), 1, "liftoff-restraint")(f)
    assert hi.stable and np.nanmax(hi.yield_utilization) < 1


def test_nonlinear_oracle_rejects_forces_above_the_yield_limit(pocket_dict):
    """The certified search's oracle: 'enforce' rejects forces that exceed P_y (the pocket's
    246 N tips under kN clamp forces) without changing the nonlinear check itself."""
    case = yield_variant(pocket_dict, 500, "enforce")
    ev = PassEvaluator(case, 1, "liftoff-restraint")
    oracle = NonlinearOracle(case, ev.setup)
    assert not oracle.within_yield(np.full(8, 300.0)) and oracle.within_yield(np.full(8, 200.0))
    assert oracle.check([6830, 4330]) == (False, 0)


@pytest.mark.slow
def test_enforce_on_the_pocket_exits_4_with_contact_yield(tmp_path, capsys, pocket_dict):
    cfg = write_config(tmp_path, variant(pocket_dict, lambda d: d["fixture"].update(contact_yield="enforce")))
    code, _, err = run(["optimize", cfg, "--criterion", "liftoff-restraint", "--method", "pso", "--particles",
                        "6", "--max-iterations", "3", "--upper-bound-ceiling-n", "12000", "--no-plots",
                        "-o", tmp_path / "o.h5", "--quiet"], capsys)
    assert code == 4 and "contact yield" in err
