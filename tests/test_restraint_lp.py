"""The restraint check as a linear programme per instant (docs/model.md Section 7, check 3):
equal to ``scipy.optimize.linprog`` (HiGHS) instant by instant, and to the closed-form facets
of the Minkowski sum on the pocket example; chosen automatically above two clamps."""

from __future__ import annotations

import numpy as np
import pytest

from clampopt.checks.restraint import (FACET_MAX_CLAMPS, LinearRestraint, RestraintSet, fixture_restraint_set,
                                       linear_restraint, load_factor)
from clampopt.checks.stability import PassEvaluator
from clampopt.kernels.restraint import call_instant_lp_min, instant_lp_min_reference

from .conftest import case_from, variant

# four clamps beyond the paper's two: two more on the side faces (+y, +x) and two pressing
# down on the top face outside the pocket (x, y in [-100, 100] mm is removed)
EXTRA_CLAMPS = [("C3", [60, 150, -100]), ("C4", [150, 60, -100]), ("C5", [125, 125, 150]),
                ("C6", [-125, -125, 150])]


def with_clamps(pocket_dict, n_clamps: int) -> dict:
    """configs/pocket.yaml with ``n_clamps`` clamps (the paper's C1, C2 first)."""
    def edit(d):
        proto = dict(d["fixture"]["contacts"][-1])
        for name, pos in EXTRA_CLAMPS[:n_clamps - 2]:
            d["fixture"]["contacts"].append({**proto, "name": name, "position_mm": pos})
        d["fixture"]["clamp_forces_n"] = [6830, 4330] + [2000] * (n_clamps - 2)
    return variant(pocket_dict, edit)


def machining_loads(ev: PassEvaluator, forces):
    """The evaluator's machining wrench (n_pos, n_i, 6) and weight (n_pos, 6) at ``forces``."""
    r = ev._response(np.asarray(forces, float))
    inertial = -np.matmul(r.acceleration, ev._mass_t)
    return ev._cut_origin + np.matmul(inertial, ev._to_origin), ev._gravity[:, 0]


@pytest.fixture(scope="module")
def twelve(pocket_dict):
    case = case_from(with_clamps(pocket_dict, 6))
    return case, PassEvaluator(case, 1, "liftoff-restraint")


def test_twelve_contacts_use_the_lp_and_equal_linprog_at_20_random_instants(twelve):
    case, ev = twelve
    assert case.fixture.n_contacts == 12 and case.fixture.n_clamps == 6
    assert isinstance(ev.restraint, LinearRestraint)  # auto: above FACET_MAX_CLAMPS
    forces = np.array([6830, 4330, 2000, 2000, 2000, 2000], float)
    w_m, w_g = machining_loads(ev, forces)
    rng = np.random.default_rng(13)
    gi, ti = rng.integers(0, w_m.shape[0], 20), rng.integers(0, w_m.shape[1], 20)
    # each instant its own group: the kernel warm-starts from instant to instant
    lp = ev.restraint.programme(forces, w_g[gi], w_m[gi, ti][:, None], case.fixture.min_locator_force_n)
    ours = call_instant_lp_min(lp)
    ref = instant_lp_min_reference(lp)
    assert np.all(np.isfinite(ref)) and np.all(ref > 0)
    np.testing.assert_allclose(ours, ref, rtol=1e-6)
    # and the minimum over whole positions (64 instants each) through load_factor
    lam = load_factor(ev.restraint, forces, w_g[:2], w_m[:2])
    ref2 = instant_lp_min_reference(ev.restraint.programme(forces, w_g[:2], w_m[:2]))
    np.testing.assert_allclose(lam, ref2, rtol=1e-6)


def test_lp_equals_closed_form_facets_on_the_pocket(pocket):
    """Two independent formulations of one check: the facets of the Minkowski sum
    (:func:`restraint_set`, selectable as the cross-check) and the LP per instant (the default)."""
    ev = PassEvaluator(pocket, 1, "liftoff-restraint")
    assert FACET_MAX_CLAMPS == 0 and isinstance(ev.restraint, LinearRestraint)
    forces = [6830, 4330]
    w_m, w_g = machining_loads(ev, forces)
    facets = load_factor(fixture_restraint_set(pocket.fixture, pocket.analysis.friction_facets, "facets"),
                         forces, w_g, w_m)
    lp = load_factor(ev.restraint, forces, w_g, w_m)
    np.testing.assert_allclose(lp, facets, rtol=1e-6)
    assert facets.min() == pytest.approx(1.48, abs=0.005)  # docs/results.md figure, pass 1 at the nominal forces


def test_weight_alone_not_held_gives_minus_inf_and_no_load_gives_inf(pocket):
    """``inf`` when no machining load is applied; ``-inf`` when even lambda = 0 is infeasible:
    a 1 MN upward load on a block held by 1 N side clamps (no contact on the top face pulls
    it down; friction at the side clamps gives at most 2 x 0.35 N)."""
    lr = linear_restraint(pocket.fixture, 8)
    no_load = np.zeros((1, 3, 6))
    assert load_factor(lr, [6830, 4330], np.zeros((1, 6)), no_load)[0] == np.inf
    upward = np.array([[0, 0, 1e6, 0, 0, 0.0]])
    assert load_factor(lr, [1.0, 1.0], upward, no_load + 1.0)[0] == -np.inf


def test_method_choice(pocket):
    assert isinstance(fixture_restraint_set(pocket.fixture, 8, "lp"), LinearRestraint)
    assert isinstance(fixture_restraint_set(pocket.fixture, 8, "auto"), LinearRestraint)  # LP for every fixture
    assert isinstance(fixture_restraint_set(pocket.fixture, 8, "facets"), RestraintSet)
    with pytest.raises(ValueError, match="auto, facets, lp"):
        fixture_restraint_set(pocket.fixture, 8, "simplex")


def test_grid_refuses_above_three_clamps(tmp_path, capsys, pocket_dict):
    from clampopt.cli import main

    from .conftest import write_config

    cfg = write_config(tmp_path, with_clamps(pocket_dict, 4))
    code = main(["optimize", str(cfg), "--method", "grid", "--criterion", "liftoff-restraint", "--no-plots",
                 "-o", str(tmp_path / "o.h5")])
    err = capsys.readouterr().err
    assert code == 2 and "--method grid handles up to three clamps; this fixture has 4" in err
    assert not (tmp_path / "o.h5").exists()
