"""Every contact law of ``clampopt.registry.CONTACT_LAWS`` through the seam the solvers use
(:class:`clampopt.model.contact.ContactLaws`, docs/model.md Section 2): calculus identities
for all laws, the flat pad's closed forms (Johnson, Contact Mechanics, 1985, Section 3.8:
the rigid flat punch), the compiled kernels against their numpy references per law, a
mixed fixture, and the example's spherical-tip results unchanged."""

import math

import numpy as np
import pytest

from clampopt.kernels.contact import series_normal_force, series_normal_force_reference
from clampopt.model import contact as ct
from clampopt.model.contact_laws import FlatPad, MaterialPair, MeasuredSpring, SphericalTip
from clampopt.registry import CONTACT_LAWS

E_W, NU_W, SY_W, E_F, NU_F = 70.3e9, 0.354, 500e6, 201e9, 0.296  # Al 7075, steel 1018 (Table 3)
PAIR = MaterialPair(E_W, NU_W, SY_W, E_F, NU_F)
K_W = 5.9e7  # the example's workpiece local stiffness
BODY = {"body_radius_m": 0.02, "length_m": 0.03}

#: one example element of every registered law (the test below fails when a law is added
#: without an entry here)
EXAMPLES = {
    "spherical-tip": lambda: SphericalTip.from_element(PAIR, tip_radius_m=19.8e-3, **BODY),
    "flat-pad": lambda: FlatPad.from_element(PAIR, pad_radius_m=0.01, **BODY),
    "measured-spring": lambda: MeasuredSpring.from_element(PAIR, normal_stiffness_n_per_m=2.0e8,
                                                           tangential_stiffness_n_per_m=8.0e7, rated_load_n=25e3),
}
P_N = np.array([10.0, 246.0, 1000.0, 6830.0])


def one_law(name, k_w=K_W):
    law = EXAMPLES[name]()
    return ct.contact_laws([law] * len(P_N), np.full((len(P_N), 3), k_w), np.full(len(P_N), 0.35))


def test_every_registered_law_has_an_example():
    assert set(CONTACT_LAWS.names()) == set(EXAMPLES)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_law_calculus(name):
    """dPi_c/dP = delta (normal) and dPi_c/dQ_j = delta_j, k = dP/d delta, the inverse law,
    positivity and separation; central differences with relative step 1e-6 (error ~1e-11)."""
    laws = one_law(name)
    zero_q = np.zeros((len(P_N), 2))
    energy = lambda p, q=zero_q: laws.complementary_energy_j(np.column_stack([q, p]))  # noqa: E731
    h = 1e-6 * P_N
    d_energy = (energy(P_N + h) - energy(P_N - h)) / (2 * h)
    delta = laws.normal_approach_m(P_N)
    assert d_energy == pytest.approx(delta, rel=1e-8)
    # tangential: dPi/dQ_x = Q_x times the tangential compliance (the tangential deformation)
    q = np.column_stack([0.2 * P_N, 0.1 * P_N])
    hq = np.column_stack([1e-6 * P_N, np.zeros(len(P_N))])
    d_q = (energy(P_N, q + hq) - energy(P_N, q - hq)) / (2 * hq[:, 0])
    assert d_q == pytest.approx(q[:, 0] * laws.tangential_compliance_m_per_n(P_N)[:, 0], rel=1e-8)
    # stiffness = derivative of the force of the approach
    dd = 1e-6 * delta
    k_num = (laws.normal_force_n(delta + dd) - laws.normal_force_n(delta - dd)) / (2 * dd)
    assert laws.stiffness_n_per_m(P_N)[:, 2] == pytest.approx(k_num, rel=1e-7)
    assert laws.normal_force_n(delta) == pytest.approx(P_N, rel=1e-12)  # inverse
    assert np.all(energy(P_N) > 0) and np.all(laws.stiffness_n_per_m(P_N) > 0)
    assert np.all(laws.normal_force_n(-delta) == 0.0)  # separation
    assert np.all(laws.normal_force_n(np.zeros(len(P_N))) == 0.0)
    assert np.all(laws.yield_force_n > 0)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_kernel_against_reference_per_law(name):
    """The compiled inverse normal law equals its numpy reference for each law (separation
    included)."""
    laws = one_law(name)
    d = np.outer([-1.0, 0.0, 0.5, 1.0, 2.0], laws.normal_approach_m(P_N))
    got = series_normal_force(np.ascontiguousarray(d), laws.normal_power_compliance,
                              laws.normal_linear_compliance_m_per_n)
    ref = series_normal_force_reference(d, laws.normal_power_compliance, laws.normal_linear_compliance_m_per_n)
    assert got == pytest.approx(ref, rel=1e-14, abs=0)


def test_flat_pad_closed_forms():
    """Rigid flat punch of radius a (Johnson (3.39)): k_z = 2 a E*, in series with the
    element's axial E A / L and the workpiece's k_w; tangential 8 a / ((2-nu_w)/G_w +
    (2-nu_f)/G_f) in series with the element's lateral stiffness (short beam, L/d < 3:
    3 G A / (4 L)) and k_w; yield P_y = S_y pi a^2."""
    a = 0.01
    laws = one_law("flat-pad")
    estar = 1 / ((1 - NU_W**2) / E_W + (1 - NU_F**2) / E_F)
    g_w, g_f = E_W / (2 * (1 + NU_W)), E_F / (2 * (1 + NU_F))
    area, length = math.pi * 0.04**2 / 4, 0.03
    k_z = 1 / (1 / (2 * a * estar) + length / (E_F * area) + 1 / K_W)
    k_t = 1 / ((2 - NU_W) / g_w / (8 * a) + (2 - NU_F) / g_f / (8 * a) + 4 * length / (3 * g_f * area) + 1 / K_W)
    k = laws.stiffness_n_per_m(P_N)
    assert k[:, 2] == pytest.approx(np.full(4, k_z), rel=1e-13)
    assert k[:, 0] == pytest.approx(np.full(4, k_t), rel=1e-13)
    assert k[:, 1] == pytest.approx(np.full(4, k_t), rel=1e-13)
    assert laws.normal_approach_m(P_N) == pytest.approx(P_N / k_z, rel=1e-13)
    assert laws.yield_force_n == pytest.approx(np.full(4, SY_W * math.pi * a * a), rel=1e-15)  # 157.08 kN
    # the punch alone (rigid element and workpiece): P = 2 a E* delta
    rigid = ct.contact_laws([FlatPad.from_element(PAIR, pad_radius_m=a, body_radius_m=1.0, length_m=1e-12)],
                            np.full((1, 3), np.inf), [0.35])
    assert rigid.normal_force_n(np.array([1e-6]))[0] == pytest.approx(2 * a * estar * 1e-6, rel=1e-9)


def test_measured_spring_is_its_stiffness_in_series_with_the_workpiece():
    laws = one_law("measured-spring")
    k = laws.stiffness_n_per_m(P_N)
    assert k[:, 2] == pytest.approx(np.full(4, 1 / (1 / 2.0e8 + 1 / K_W)), rel=1e-14)
    assert k[:, 0] == pytest.approx(np.full(4, 1 / (1 / 8.0e7 + 1 / K_W)), rel=1e-14)
    assert laws.yield_force_n == pytest.approx(np.full(4, 25e3))


def test_mixed_fixture_keeps_each_contacts_law():
    """A fixture mixing the three laws: each contact's row equals the one-law fixture's."""
    names = sorted(EXAMPLES)
    mixed = ct.contact_laws([EXAMPLES[n]() for n in names], np.full((3, 3), K_W), np.full(3, 0.35))
    assert mixed.law_names == tuple(names)
    p = np.array([500.0, 2000.0, 7000.0])
    for i, n in enumerate(names):
        alone = one_law(n)
        assert mixed.stiffness_n_per_m(p)[i] == pytest.approx(alone.stiffness_n_per_m(np.full(4, p[i]))[0], rel=1e-15)
        d = alone.normal_approach_m(np.full(4, p[i]))[0]
        assert mixed.normal_approach_m(p)[i] == pytest.approx(d, rel=1e-15)
        assert mixed.normal_force_n(mixed.normal_approach_m(p))[i] == pytest.approx(p[i], rel=1e-12)


def test_spherical_tip_example_unchanged(pocket):
    """configs/pocket.yaml through the seam: the static forces and frequencies before and
    after the contact-law seam was introduced (recorded from commit 53838d0, pass 1, the
    nominal clamp forces 6830, 4330 N)."""
    from clampopt.model.modal import rigid_modal

    r = rigid_modal(pocket, 1, pocket.fixture.nominal_clamp_forces_n)
    expected_p = [464.2156186066533, 391.9449454035587, 438.7827833779688, 2485.447656575641,
                  1889.236466808911, 1515.9999509049455, 6829.999999999999, 4330.000000000001]
    expected_q = [[155.45058181775832, -47.258796285309344], [121.79778994299448, -63.1177573217398],
                  [136.07565782569472, -71.19256202922864], [159.95339643046418, -547.1085150172147],
                  [-31.8043745089815, -526.054180892403], [-62.86943849699714, -526.862197781989],
                  [-355.5179261770511, -1559.2682375491602], [33.502175792650476, -1515.1296492470094]]
    assert r.static.normal_force_n == pytest.approx(expected_p, rel=1e-9)
    assert r.static.tangential_force_n == pytest.approx(np.array(expected_q), rel=1e-9)
    assert r.modes.frequencies_hz == pytest.approx([205.8711683350723, 209.3048599834695, 298.8796015059426,
                                                    359.37145134333036, 406.1938942888792, 411.6169158439109],
                                                   rel=1e-12)
    assert pocket.fixture.laws.law_names == ("spherical-tip",) * 8


def _mixed_case(pocket_dict):
    """The example with flat rest pads under the base (L1-L3), a measured spring at L6 and
    spherical tips elsewhere."""
    from .conftest import case_from, variant

    def edit(d):
        d["fixture"]["elements"]["pad"] = {"law": "flat-pad", "pad_radius_mm": 10, "body_radius_mm": 20,
                                           "length_mm": 30}
        d["fixture"]["elements"]["spring"] = {"law": "measured-spring", "normal_stiffness_n_per_m": 2e8,
                                              "tangential_stiffness_n_per_m": 8e7}
        for c in d["fixture"]["contacts"][:3]:
            c["element"] = "pad"
        d["fixture"]["contacts"][5]["element"] = "spring"
    return case_from(variant(pocket_dict, edit))


@pytest.mark.slow
def test_mixed_fixture_static_minimum_against_slsqp(pocket_dict):
    """Mixed laws: the barrier solver's minimum of eq. (16) is not beaten by SLSQP on the
    same energy and constraints (a second method)."""
    from clampopt.model.statics import solve_static, static_problem

    from .test_statics import assert_no_lower_energy_by_slsqp

    case = _mixed_case(pocket_dict)
    assert case.fixture.laws.law_names == ("flat-pad",) * 3 + ("spherical-tip",) * 2 + ("measured-spring",) + (
        "spherical-tip",) * 2
    pr = static_problem(case.fixture, case.workpiece.at_pass(1), case.gravity_m_per_s2)
    fc = np.array([5000.0, 3000.0])
    sol = solve_static(pr, fc)
    assert_no_lower_energy_by_slsqp(pr, fc, sol)
    # the deformations follow each contact's own law
    assert sol.normal_approach_m[:3] == pytest.approx(sol.normal_force_n[:3] / sol.stiffness_n_per_m[:3, 2], rel=1e-13)


def test_mixed_fixture_nonlinear_rest_state(pocket_dict):
    """Without a cutting load the nonlinear contact simulation stays at the static state of
    a mixed fixture: its force routine (the compiled laws, linear and Hertz) reproduces the
    static solver's forces from their approaches."""
    from clampopt.checks.nonlinear import simulate_nonlinear
    from clampopt.model.response import pass_setup
    from clampopt.model.statics import solve_static

    case = _mixed_case(pocket_dict)
    setup = pass_setup(case, 1)
    fc = np.array([6830.0, 4330.0])
    sol = solve_static(setup.problems[0], fc)
    r = simulate_nonlinear(case, setup, 0, fc, revolutions=3, constant_load=np.zeros(6))
    assert np.abs(r.normal_force_n - sol.normal_force_n).max() <= 1e-6 * 7000
    assert np.abs(r.initial_residual_n).max() < 1e-8 * 7000
    assert r.stable and not r.separated


@pytest.mark.slow
@pytest.mark.parametrize("config,pass_,expected", [
    # the regenerative arbiter (issue 22) moved the first passes' answers: [7685, 15161] -> [7845, 15161]
    # (+0.4 % in |F|) and C3 3514 -> 3530 N (+0.2 %): the exact-angle cutting force no longer smears
    # the tooth-exit jump over one sample (docs/model.md Section 7.5)
    ("pocket.yaml", "first", [7845.0, 15161.0]),
    ("pocket.yaml", "last", [4453.0, 1000.0]),  # C2 on its 1000 N lower bound (the pass searched on its own)
    ("pocket-pads.yaml", "first", [2470.0, 2455.0, 3530.0, 1657.0]),  # flat pads, C2 on its actuator minimum
])
def test_certified_optimum_of_the_examples(tmp_path, config, pass_, expected):
    """``clampopt optimize`` (certified criterion, rays, each pass searched on its own:
    ``--global-search-every 1``): the spherical-tip example's optimum is the one before the
    contact-law seam; the four-clamp pad example gives docs/results.md's figures."""
    import h5py

    from clampopt.cli import main

    from .conftest import ROOT

    out = tmp_path / "o.h5"
    assert main(["optimize", str(ROOT / "configs" / config), "--pass", pass_, "--no-plots", "--quiet",
                 "--global-search-every", "1", "-o", str(out)]) == 0
    with h5py.File(out) as f:
        assert f["optimize/clamp_forces_n"][()].tolist() == expected
        assert bool(f["optimize/stable"][()])
