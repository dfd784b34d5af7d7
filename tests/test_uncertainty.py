"""Uncertain inputs (issue 23, docs/robustness.md): the set's bad input, the robust answer
against random draws from the set it was not computed on, and the margins against the
homogeneity of a linear fixture."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import yaml

from clampopt.cli import main
from clampopt.io.config import parse_config
from clampopt.model.uncertainty import perturbed
from clampopt.runs.optimize import optimize_options, run_optimize
from clampopt.study.margins import REL_TOL, answer_margins
from clampopt.checks.stability import PassEvaluator

from .conftest import POCKET, ROOT, variant

SHOP_FLOOR = ROOT / "configs" / "uncertainty" / "shop-floor.yaml"


def _with(pocket_dict, **unc):
    return variant(pocket_dict, lambda d: d.update(uncertainty=unc))


@pytest.mark.parametrize("unc, field, text", [
    ({"friction_coefficient": [0.4, 0.3]}, "uncertainty.friction_coefficient", "lower 0.4 > upper 0.3"),
    ({"friction_coefficient": [0.0, 0.3]}, "uncertainty.friction_coefficient", "cannot exist"),
    ({"friction_coefficient": [20, 40]}, "uncertainty.friction_coefficient", "a percentage?"),
    ({"cutting_coefficients": -0.1}, "uncertainty.cutting_coefficients", "a scatter is not negative"),
    ({"spindle_frequency": 15}, "uncertainty.spindle_frequency", "a percentage? write 0.15"),
    ({"clamp_force_accuracy": 5}, "uncertainty.clamp_force_accuracy", "a percentage?"),
    ({"clamp_force_accuracy": [0.05, 0.02, 0.01]}, "uncertainty.clamp_force_accuracy", "one per clamp (2 clamps"),
    ({"friction": 0.2}, "uncertainty.friction", ""),
])
def test_bad_uncertainty_exits_2_naming_the_field(tmp_path, capsys, pocket_dict, unc, field, text):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(_with(pocket_dict, **unc)))
    code = main(["optimize", str(cfg), "--no-plots", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and field in err and text in err and "Traceback" not in err, err


def test_uncertainty_file_names_itself_in_its_errors(tmp_path, capsys):
    bad = tmp_path / "u.yaml"
    bad.write_text("uncertainty:\n  friction_coefficient: [0.3, 0.2]\n")
    code = main(["optimize", str(POCKET), "--uncertainty", str(bad), "--no-plots", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "u.yaml" in err and "friction_coefficient" in err


def test_no_section_is_the_deterministic_case(pocket, pocket_dict):
    """An omitted section, or one where every input is exact, is today's problem."""
    assert pocket.uncertainty is None
    exact = parse_config(yaml.safe_dump(_with(pocket_dict, cutting_coefficients=0.0)), "x.yaml")
    assert exact.uncertainty is None


@pytest.mark.slow
def test_robust_answer_holds_at_random_draws_the_deterministic_one_fails(pocket_dict):
    """Fast criterion, first pass, the shop-floor set: the robust answer holds at 60 draws
    from the whole set (monotone inputs included, seed 7; not the search's scenarios), at the
    force the actuators deliver, F (1 - accuracy); the deterministic answer fails at some."""
    d = _with(pocket_dict, **yaml.safe_load(SHOP_FLOOR.read_text())["uncertainty"])
    case = parse_config(yaml.safe_dump(d), "robust.yaml")
    o = optimize_options(case, criterion="liftoff-restraint", method="rays")
    robust = run_optimize(case, 1, o)
    det = run_optimize(parse_config(yaml.safe_dump(pocket_dict), "det.yaml"), 1, o)
    assert robust.result.stable and robust.robust.verified
    assert robust.result.norm_n > det.result.norm_n
    uset, rng = case.uncertainty, np.random.default_rng(7)
    fails_robust = fails_det = 0
    for _ in range(60):
        ev = PassEvaluator(perturbed(case, uset.draw(rng)), 1, "liftoff-restraint")
        fails_robust += not ev(uset.applied_forces_n(robust.result.clamp_forces_n), all_checks=True).stable
        fails_det += not ev(uset.applied_forces_n(det.result.clamp_forces_n), all_checks=True).stable
    assert fails_robust == 0
    assert fails_det > 0


@pytest.mark.slow
def test_margins_of_a_linear_fixture_follow_its_homogeneity(tmp_path):
    """Flat pads are linear (P = 2 a E* delta, constant k_t) and without gravity nothing but
    the clamps and the cutting force loads the part, so every linear check is homogeneous of
    degree one in (F, cutting force): growing the cutting force by c is the same as dropping
    the clamps to 1/c, and the answer scales exactly with the cutting coefficients
    (sensitivity 1). Chatter is independent of F here (linear contacts) and far from its
    limit (a_p / a_lim 0.41)."""
    d = yaml.safe_load((ROOT / "configs" / "pocket-pads.yaml").read_text())
    d["gravity"] = False
    d["fixture"].pop("min_locator_force_n", None)
    case = parse_config(yaml.safe_dump(d), "pads-no-gravity.yaml")
    forces = np.array([3000.0, 3000.0, 4000.0, 2500.0])
    m = answer_margins(case, 1, forces, "liftoff-restraint", certified=False)
    assert not m.cutting_force_capped
    assert m.cutting_force_factor * m.clamp_drop_factor == pytest.approx(1.0, abs=0.011)
    assert m.sensitivity["cutting_coefficients"] == pytest.approx(1.0, abs=0.06)
    assert m.sensitivity["spindle_frequency"] == pytest.approx(0.0, abs=0.06)  # chatter does not decide


def test_the_certificate_is_not_integrated_again_for_the_margins(pocket, certified_first_pass):
    """The certified answer's certificate is the margins' full check on the nominal inputs:
    told so, the margins skip that check and the confirmations of the two factors where
    they are exactly 1 (a minimal answer), with the same figures to the last digit."""
    _, res = certified_first_pass
    f, active = res.clamp_forces_n, res.active_positions
    cold = answer_margins(pocket, 1, f, "nonlinear", certified=True, active_positions=active)
    told = answer_margins(pocket, 1, f, "nonlinear", certified=True, active_positions=active, certificate_holds=True)
    assert (cold.cutting_force_factor, cold.clamp_drop_factor) == (1.0, 1.0)
    assert (told.cutting_force_factor, told.clamp_drop_factor, told.sensitivity) == (
        cold.cutting_force_factor, cold.clamp_drop_factor, cold.sensitivity)
    assert told.checks == cold.checks - 3


@pytest.mark.slow
def test_optimize_with_an_uncertainty_file_records_the_set(tmp_path, capsys):
    """``--uncertainty``: the answer over the set, its margins in the terminal, the HDF5 file
    (the set's text in the configuration text, so in the digest) and the report; a continued
    pass reads its predecessor's scenario set back from the file."""
    from clampopt.io.robust_results import read_scenarios

    code = main(["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--method", "rays",
                 "--uncertainty", str(SHOP_FLOOR), "--no-plots", "--quiet"])
    text = capsys.readouterr().out
    assert code == 0 and "the answer holds over the set" in text and "sensitivity of ||F||" in text
    out = tmp_path / "results" / "pocket" / "pass-001" / "optimize.h5"
    with h5py.File(out) as f:
        assert f["optimize/robust/verified"][()]
        rows = f["optimize/robust/scenarios"][()]
        assert rows.shape[1] == len(f["optimize/robust/scenario_columns"][()])
        assert f["optimize/margins/cutting_force_factor"][()] > 1.0 > f["optimize/margins/clamp_drop_factor"][()]
        assert "# --uncertainty shop-floor.yaml:" in f.attrs["config_yaml"]
    assert len(read_scenarios(out)) == len(rows)
    assert main(["report", str(tmp_path / "results" / "pocket")]) == 0
    page = (tmp_path / "results" / "pocket" / "report.html").read_text()
    assert "Margins and uncertain inputs" in page and 'data-key="pass-1-over-set">holds' in page


@pytest.mark.slow
def test_every_pass_of_a_range_has_its_margins_unless_told_not_to(tmp_path):
    """Margins in every answer (issue 23): each pass of a range carries them, and an answer
    that is its own minimum sits on its limit: the clamps cannot drop and the cutting force
    cannot grow by more than the 1 % bracket; ``--no-margins`` leaves them out."""
    args = ["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--no-plots", "--quiet"]
    assert main([*args, "--pass", "1-2"]) == 0
    for k in (1, 2):
        with h5py.File(tmp_path / "results" / "pocket" / f"pass-{k:03d}" / "optimize.h5") as f:
            m = f["optimize/margins"]
            assert 1.0 <= m["cutting_force_factor"][()] <= 1.0 + 2 * REL_TOL
            assert 1.0 - 2 * REL_TOL <= m["clamp_drop_factor"][()] <= 1.0
            assert len(m["sensitivity"][()]) == len(m["sensitivity_inputs"][()])
    assert main([*args, "--pass", "1-2", "--no-margins"]) == 0
    with h5py.File(tmp_path / "results" / "pocket" / "pass-002" / "optimize.h5") as f:
        assert "margins" not in f["optimize"]


def test_deterministic_answer_fails_over_the_set_in_stability(tmp_path, capsys, pocket_dict):
    """``stability`` with an uncertainty set decides over it: the deterministic fast optimum
    (on its limit at the nominal inputs) fails at a scenario of the shop-floor set, exit 3."""
    code = main(["stability", str(POCKET), "--criterion", "liftoff-restraint", "--clamp-forces", "2100,10000",
                 "--uncertainty", str(SHOP_FLOOR), "--no-plots", "-o", str(tmp_path / "s.h5")])
    out = capsys.readouterr().out
    assert code == 3 and "limiting: uncertainty set at the scenario mu 0.28" in out


def test_a_stiffer_contact_scenario_raises_every_fixture_frequency_by_its_square_root(pocket):
    """Every compliance of every contact divided by c (and every element and workpiece
    stiffness times c) leaves the static contact forces unchanged (compatibility scales
    uniformly) and multiplies the linearised stiffness by c: the rigid-body frequencies rise by
    sqrt(c) exactly, and a density factor r lowers them by sqrt(r) without gravity."""
    from dataclasses import replace as dc_replace

    from clampopt.model.uncertainty import SEARCHED, Scenario
    from clampopt.runs.modal import run_modal

    def frequencies(case):
        return run_modal(case, 1, [7845.0, 15161.0], model="rigid").result.modes.frequencies_hz

    base = frequencies(pocket)
    f = np.ones(len(SEARCHED))
    f[SEARCHED.index("contact_stiffness")] = 1.2
    stiff = frequencies(perturbed(pocket, Scenario(factors=tuple(f))))
    assert stiff == pytest.approx(base * np.sqrt(1.2), rel=1e-6)
    weightless = dc_replace(pocket, gravity_m_per_s2=0.0)
    f = np.ones(len(SEARCHED))
    f[SEARCHED.index("density")] = 1.1
    heavy = frequencies(perturbed(weightless, Scenario(factors=tuple(f))))
    assert heavy == pytest.approx(frequencies(weightless) / np.sqrt(1.1), rel=1e-6)


def test_a_sensitivity_without_a_holding_force_is_said_in_words():
    """An input whose 10 % rise leaves no clamp force up to 20 x holding (the thin wall's
    spindle-mode frequency: the mode moves onto a lobe that chatters at any clamping) is
    said as such, not as "+inf", and ranked first."""
    from clampopt.study.margins import AnswerMargins

    m = AnswerMargins("nonlinear", 1.03, False, 0.971, {"friction_coefficient": -0.65,
                                                          "spindle_frequency": float("inf")}, 10, 1.0)
    text = m.lines()[1]
    assert "inf" not in text
    assert text.split(": ", 1)[1].startswith("spindle_frequency: +10 % holds at no force up to x20")


@pytest.mark.parametrize("boundary", [1.005, 1.03, 1.3, 6.5, 19.0, 25.0])
def test_a_walk_that_looks_at_its_limit_brackets_the_same_boundary_in_fewer_checks(boundary):
    """A monotone verdict (fails below ``boundary``, holds from it): the walk with its look at
    the limit brackets the boundary as the walk through every step does, and when nothing up
    to the limit holds it stops after PROBE_AFTER + 1 checks instead of every doubling step."""
    from clampopt.study.margins import PROBE_AFTER, _walk

    calls = []

    def holds_at(x):
        calls.append(x)
        return x >= boundary

    a, b = _walk(holds_at, False, up=True, limit=20.0, probe=True)
    if boundary > 20.0:
        assert (a, b) == (20.0, None) and len(calls) == PROBE_AFTER + 1
    else:
        assert a < boundary <= b and b / a < 2.0
        assert calls.count(20.0) <= 1  # the limit's verdict is kept, not asked again
        plain = []
        assert _walk(lambda x: plain.append(x) or x >= boundary, False, up=True, limit=20.0) == (a, b)
        assert len(calls) <= len(plain) + 1


def test_a_walk_without_its_probe_finds_a_window_that_fails_again_above():
    """Under ``contact_yield: enforce`` the verdict holds in a window of clamp scales (below it
    a contact separates, above it one yields): the margins walk up without looking at the limit
    (which fails too) and find the window's lower end, as before the probe."""
    from clampopt.study.margins import _holding_scale

    window = lambda sc, f: 1.05 <= f[0] <= 3.0  # noqa: E731
    assert _holding_scale(window, None, np.array([1.0]), False) == pytest.approx(1.05, rel=0.011)
    assert _holding_scale(window, None, np.array([1.0]), False, probe=True) == float("inf")  # why not there


def test_the_flexible_workpiece_takes_the_scenarios_inputs(flex):
    """On the reduced FE workpiece (the coarse flexible pocket, weightless, position 0): a
    density factor r scales its mass matrix and lowers every mode of the part on its contacts
    by sqrt(r) exactly; a contact-stiffness factor moves each mode by its share of contact
    strain energy, as first-order perturbation theory gives it (d omega^2 = phi^T dK phi for
    mass-normalised modes, a second method), not by the rigid body's uniform factor: the part's
    own bending modes barely move."""
    from dataclasses import replace as dc_replace

    import clampopt.checks.nonlinear_flexible as nf
    from clampopt.model.statics import solve_static
    from clampopt.model.uncertainty import SEARCHED, Scenario
    from clampopt.model.workpiece_models import decision_setup

    forces = np.array([7845.0, 15316.0])

    def on_contacts(case):
        setup = decision_setup(case, 1)
        static = solve_static(setup.problems[0], forces)
        return nf.modal_arbiter(case, setup, 0, static, cutoff_hz=np.inf), static

    def scenario(name, value):
        f = np.ones(len(SEARCHED))
        f[SEARCHED.index(name)] = value
        return Scenario(factors=tuple(f))

    weightless = dc_replace(flex, gravity_m_per_s2=0.0)
    base, static = on_contacts(weightless)
    heavy, _ = on_contacts(perturbed(weightless, scenario("density", 1.1)))
    assert heavy.omega2 == pytest.approx(base.omega2 / 1.1, rel=1e-9)
    stiff, static_c = on_contacts(perturbed(weightless, scenario("contact_stiffness", 1.2)))
    dk = static_c.stiffness_n_per_m.ravel() - static.stiffness_n_per_m.ravel()
    b = base.wrench.T @ base.phi  # contact displacements of each mode
    assert stiff.omega2 == pytest.approx(base.omega2 + np.einsum("ki,k,ki->i", b, dk, b), rel=5e-3)
    share = np.einsum("ki,k,ki->i", b, static.stiffness_n_per_m.ravel(), b) / base.omega2
    assert share.max() < 0.99 and share.min() < 0.05  # the mesh carries a part of every mode's energy
    rise = stiff.omega2 / base.omega2
    assert rise.max() < 1.2 and rise.min() < 1.01


def test_a_set_no_force_within_the_bounds_holds_exits_4_naming_the_input(tmp_path, capsys):
    """A friction range down to 0.05 leaves no clamp force up to a 30 kN ceiling that holds the
    pocket's first pass (the nominal answer is ~17 kN): exit 4, and the message names the input
    that makes the set infeasible before the search's own words."""
    unc = tmp_path / "unc.yaml"
    unc.write_text("uncertainty:\n  friction_coefficient: [0.05, 0.35]\n")
    code = main(["optimize", str(POCKET), "--criterion", "liftoff-restraint", "--method", "rays", "--uncertainty",
                 str(unc), "--upper-bound-ceiling-n", "30000", "--no-plots", "--no-margins", "--quiet",
                 "-o", str(tmp_path / "o.h5")])
    err = capsys.readouterr()
    text = err.out + err.err
    assert code == 4, text
    words = "no clamp forces within the bounds hold over the uncertainty set: infeasible because of " \
            "friction_coefficient (at 0.05)"
    assert words in text and text.index(words) < text.index("no stable clamp forces up to the bound ceiling"), text
