"""Criteria as registered objects (verdict, deciding checks, lexicographic ranking), the
registries behind config validation, and the conversion of the configuration to SI."""

from dataclasses import replace

import numpy as np
import pytest

from clampopt.checks.criteria import Checks, Criterion, Rank, get_criterion, improved
from clampopt.checks.stability import PassEvaluator, infeasible_margins
from clampopt.io.config import ConfigError
from clampopt.registry import CRITERIA, OPTIMIZERS, WORKPIECE_MODELS
from clampopt.study.optimize import Settings

from .conftest import case_from, variant


@pytest.fixture(scope="module")
def first(pocket):
    return PassEvaluator(pocket, 1, "liftoff-restraint")


def test_registry_names_and_alias():
    assert CRITERIA.names() == ("liftoff-restraint", "paper", "nonlinear")
    assert get_criterion("nonlinear").certified and not get_criterion("paper").certified
    assert CRITERIA.canonical("default") == "liftoff-restraint"
    assert get_criterion("default").name == "liftoff-restraint"
    assert get_criterion("paper").deciding_checks == ("lift-off", "slip")
    assert get_criterion("liftoff-restraint").deciding_checks == ("lift-off", "restraint")
    assert set(OPTIMIZERS.names()) == {"pso", "grid", "rays"}
    assert set(WORKPIECE_MODELS.names()) == {"rigid", "flexible"}
    with pytest.raises(ValueError, match="liftoff-restraint, paper, nonlinear"):
        get_criterion("strict")


def test_evaluator_accepts_name_alias_or_object(pocket, first):
    assert first.criterion == "liftoff-restraint"
    assert PassEvaluator(pocket, 1, "default", setup=first.setup).criterion == "liftoff-restraint"
    assert PassEvaluator(pocket, 1, setup=first.setup).criterion == "liftoff-restraint"  # config: default
    crit = get_criterion("paper")
    assert PassEvaluator(pocket, 1, crit, setup=first.setup).rule is crit


def test_paper_forces_first_pass_unstable_by_liftoff_at_l2(first):
    m = first([6830, 4330], all_checks=False)
    assert m.criterion == "liftoff-restraint"
    assert not m.stable
    assert (m.limiting_check, m.limiting_contact) == ("lift-off", "L2")
    assert m.utilization == pytest.approx(2.08, abs=0.005)
    assert m.restraint_load_factor == pytest.approx(1.48, abs=0.005)
    # the violation is the honest sum of excess utilisations (restraint holds: no term)
    assert m.violation == pytest.approx(float(np.sum(np.maximum(m.liftoff_ratio - 1, 0))))
    assert np.isnan(m.slip_ratio).all()  # slip does not decide: not computed in the inner loop


def test_paper_forces_last_pass_stable(pocket):
    m = PassEvaluator(pocket, 480)([3843, 2180])
    assert m.stable and m.violation == 0.0
    assert m.liftoff_ratio.max() == pytest.approx(0.948, abs=0.001)
    assert m.restraint_load_factor == pytest.approx(3.186, abs=0.005)


def test_stable_ranks_before_unstable_regardless_of_norm(first):
    stable, unstable = first([40000, 64000], all_checks=False), first([6830, 4330], all_checks=False)
    assert stable.stable and not unstable.stable
    assert np.linalg.norm(stable.clamp_forces_n) > np.linalg.norm(unstable.clamp_forces_n)
    assert first.rank_key(stable) < first.rank_key(unstable)


def test_smaller_violation_ranks_first_among_unstable(first):
    a, b = first([6830, 4330], all_checks=False), first([1000, 1000], all_checks=False)
    assert not a.stable and not b.stable and a.violation < b.violation
    assert first.rank_key(a) < first.rank_key(b)
    # equal violation: the smaller norm
    c = replace(a, clamp_forces_n=a.clamp_forces_n * 2)
    assert first.rank_key(a) < first.rank_key(c)


def test_rank_is_lexicographic_without_penalties(pocket, first):
    crit = first.rule
    m = first([6830, 4330], all_checks=False)
    infeasible = infeasible_margins(pocket, [100, 100], "default")
    assert infeasible.criterion == "liftoff-restraint" and infeasible.violation == np.inf
    lifted = replace(m, static_lifted=np.eye(8, dtype=bool)[0])
    unbounded = replace(m, liftoff_ratio=np.where(np.arange(8) == 0, np.inf, m.liftoff_ratio))
    chatter = replace(m, chatter_stable=False, chatter_spectral_radius=1.2, chatter_decides=True)
    keys = [crit.rank_key(x) for x in (m, unbounded, chatter, lifted, infeasible)]
    assert keys == sorted(keys)
    assert isinstance(keys[0], Rank) and keys[1].unbounded == 1
    assert m.liftoff_ratio[0] < 1 and keys[1].violation == pytest.approx(keys[0].violation)
    assert crit.violation(unbounded) == np.inf
    assert crit.violation(chatter) == pytest.approx(m.violation + 0.2)


def test_verdict_from_checks():
    names = ("A", "B")
    base = dict(names=names, liftoff_m=np.array([-1e-6, -1e-6]), liftoff_ratio=np.array([0.5, 0.9]),
                liftoff_ratio_along_pass=np.array([[0.5, 0.2], [0.1, 0.9]]), slip_ratio=np.array([1.5, 0.2]),
                slip_ratio_along_pass=np.array([[1.5, 0.2], [0.1, 0.1]]), restraint_load_factor=2.0,
                static_lifted=np.zeros(2, bool), chatter_spectral_radius=0.5, chatter_stable=True)
    lr, paper = get_criterion("liftoff-restraint"), get_criterion("paper")
    v = lr.verdict(Checks(**base))
    assert v.stable and (v.limiting_check, v.limiting_contact) == ("lift-off", "B") and v.utilization == 0.9
    assert v.worst_position_index.tolist() == [0, 1]
    v = paper.verdict(Checks(**base))
    assert not v.stable and (v.limiting_check, v.limiting_contact) == ("slip", "A")
    assert v.violation == pytest.approx(0.5) and v.worst_position_index.tolist() == [0, 1]
    v = lr.verdict(Checks(**{**base, "restraint_load_factor": 0.8}))
    assert not v.stable and v.limiting_check == "restraint" and v.violation == pytest.approx(0.25)
    v = lr.verdict(Checks(**{**base, "static_lifted": np.array([False, True])}))
    assert not v.stable and (v.limiting_check, v.limiting_contact) == ("static lift-off", "B")
    v = lr.verdict(Checks(**{**base, "chatter_spectral_radius": 1.1, "chatter_stable": False}))
    assert not v.stable and v.limiting_check == "chatter" and v.violation == pytest.approx(0.1)
    assert not lr.verdict(Checks(**{**base, "chatter_stable": None})).stable  # chatter not evaluated


def test_improved_by_class_or_relative_objective():
    stable = Rank(False, False, False, False, 0, 0.0, 1000.0)
    assert improved(Rank(True, False, False, False, 0, 0.1, 10.0), stable, 1e-3)
    assert not improved(stable, stable._replace(norm_n=999.5), 1e-3)
    assert improved(stable, stable._replace(norm_n=990.0), 1e-3)
    unstable = Rank(True, False, False, False, 1, 2.0, 10.0)
    assert improved(unstable, unstable._replace(unbounded=0, violation=5.0), 1e-3)
    assert not improved(unstable, unstable._replace(norm_n=5.0), 1e-3)


def test_a_new_criterion_is_one_class():
    class LiftoffOnly(Criterion):
        name = "liftoff-only"
        deciding_checks = ("lift-off",)

    checks = Checks(names=("A",), liftoff_m=np.array([-1.0]), liftoff_ratio=np.array([0.5]),
                    liftoff_ratio_along_pass=np.array([[0.5]]), slip_ratio=np.array([np.nan]),
                    slip_ratio_along_pass=np.zeros((1, 1)), restraint_load_factor=np.nan,
                    static_lifted=np.zeros(1, bool), chatter_spectral_radius=0.5, chatter_stable=True)
    assert LiftoffOnly().verdict(checks).stable


def test_result_file_names_and_describes_the_criterion(tmp_path, first):
    import h5py

    from clampopt.io.results import write_stability

    with h5py.File(tmp_path / "s.h5", "w") as f:
        write_stability(f, first([6830, 4330], all_checks=False), first.setup)
    with h5py.File(tmp_path / "s.h5") as f:
        assert f["stability/criterion"][()].decode() == "liftoff-restraint"
        assert f["stability"].attrs["criterion_description"] == CRITERIA.describe()["liftoff-restraint"]
        assert f["stability/violation"][()] == pytest.approx(1.0776, abs=1e-4)


# --------------------------------------------------------------------------- config


def test_si_conversion_once(pocket):
    a = pocket.analysis
    assert a.sample_spacing_m == pytest.approx(0.01)
    assert a.criterion == "nonlinear"  # the certified criterion, the example's default
    assert pocket.spec.analysis.criterion == "nonlinear"
    assert (a.steps_per_tooth, a.harmonics) == (64, 32)
    assert a.flexible.element_size_m == pytest.approx(0.025)
    assert a.flexible.patch_half_size_m == pytest.approx(0.010)
    assert pocket.material.youngs_modulus_pa == pytest.approx(70.3e9)
    assert pocket.material.yield_strength_pa == pytest.approx(500e6)
    assert pocket.workpiece_model == "rigid"
    assert pocket.tool_path.pass_direction == "+x"


@pytest.mark.parametrize("section,field,value,names", [
    ("analysis", "criterion", "strict", "liftoff-restraint, paper"),
    ("optimizer", "method", "newton", "pso, grid"),
    ("workpiece", "model", "elastic", "rigid, flexible"),
])
def test_named_choices_validated_against_registries(pocket_dict, section, field, value, names):
    with pytest.raises(ConfigError) as exc:
        case_from(variant(pocket_dict, lambda d: d[section].update({field: value})))
    assert f"{section}.{field}" in str(exc.value) and names in str(exc.value)
    assert "Value error" not in str(exc.value)


def test_every_schema_field_is_described():
    from pydantic import BaseModel

    from clampopt.io import schema

    models = [m for m in vars(schema).values() if isinstance(m, type) and issubclass(m, BaseModel)
              and m.__module__ == schema.__name__]
    assert len(models) > 15
    for m in models:
        for name, f in m.model_fields.items():
            assert f.description, f"{m.__name__}.{name} has no description"


def test_settings_are_the_schema(pocket):
    s = Settings.from_spec(pocket.spec.optimizer, particles=8, seed=None)
    assert s.particles == 8 and s.seed == 0 and s.upper_bound_n == 8000.0
    assert pocket.optimizer == Settings.from_spec(pocket.spec.optimizer)
    with pytest.raises(ValueError, match="lower_bound_n < upper_bound_n"):
        Settings.from_spec(pocket.spec.optimizer, lower_bound_n=9000.0)


def test_resolve_pass_names_the_field(pocket):
    with pytest.raises(ValueError, match=r"^pass 481: this tool path has passes 1\.\.480"):
        pocket.resolve_pass("481")
    with pytest.raises(ValueError, match="^pass 'middle'"):
        pocket.resolve_pass("middle")
