"""Contact laws (docs/model.md Section 2) against the literature closed forms (Hertz and
Mindlin as in Johnson, Contact Mechanics, 1985, Sections 4.2 and 7.2), numerical calculus
and the example's published numbers. The checks go through :class:`ContactLaws`, the
object the static solver, the dynamics and the checks evaluate; the scalar helpers of
``clampopt.model.contact`` are exercised only through it."""

import numpy as np
import pytest

from clampopt.model import contact as ct
from clampopt.model.contact_laws import build_contact_laws

E_W, NU_W, E_F, NU_F = 70.3e9, 0.354, 201e9, 0.296  # Al 7075 workpiece, steel 1018 element
TIP_R, BODY_D, BODY_L, K_W = 19.8e-3, 0.04, 0.03, 5.9e7  # the example's element and k_w


def estar_pa(e1, nu1, e2, nu2):
    """Johnson (4.22): 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2."""
    return 1.0 / ((1 - nu1**2) / e1 + (1 - nu2**2) / e2)


def hertz_approach_ref_m(p, r, estar):
    """Johnson (4.23): sphere on flat, delta = (9 P^2 / (16 R E*^2))^(1/3)."""
    return (9 * p**2 / (16 * r * estar**2)) ** (1 / 3)


def laws_of(n, e_w=E_W, nu_w=NU_W, e_f=E_F, nu_f=NU_F, length=BODY_L, k_w=K_W, mu=0.35):
    return build_contact_laws(
        workpiece_modulus_pa=e_w, workpiece_poisson=nu_w, workpiece_yield_pa=500e6,
        surface_radius_m=np.full(n, np.inf), element_modulus_pa=np.full(n, e_f), element_poisson=np.full(n, nu_f),
        tip_radius_m=np.full(n, TIP_R), element_diameter_m=np.full(n, BODY_D), element_length_m=np.full(n, length),
        workpiece_stiffness_n_per_m=np.full((n, 3), k_w), friction_coefficient=np.full(n, mu))


def test_effective_values_of_the_example(pocket):
    laws = pocket.fixture.laws
    assert laws.radius_m == pytest.approx(np.full(8, TIP_R), rel=1e-15)  # flat faces: R = R_f
    assert laws.modulus_pa == pytest.approx(np.full(8, estar_pa(E_W, NU_W, E_F, NU_F)), rel=1e-14)
    assert laws.modulus_pa[0] == pytest.approx(58.89e9, rel=1e-4)  # by hand from Table 3
    assert ct.effective_radius_m(0.1, 0.1) == pytest.approx(0.05)  # two equal spheres: R/2


P_RANGE = np.array([10.0, 246.0, 1000.0, 6830.0])


def test_series_normal_law_is_hertz_plus_element_plus_workpiece():
    """The solver's normal law: Hertz approach in series with the element's axial spring
    E A / L and the workpiece spring k_w (docs/model.md Section 2, eq. (13))."""
    laws = laws_of(len(P_RANGE))
    axial = E_F * np.pi * BODY_D**2 / 4 / BODY_L  # 8.42e9 N/m
    expected = hertz_approach_ref_m(P_RANGE, TIP_R, estar_pa(E_W, NU_W, E_F, NU_F)) + P_RANGE / axial + P_RANGE / K_W
    assert laws.normal_approach_m(P_RANGE) == pytest.approx(expected, rel=1e-12)
    # the compiled inverse law (what the nonlinear checks call) recovers P from the approach
    assert laws.normal_force_n(expected) == pytest.approx(P_RANGE, rel=1e-10)
    assert laws.normal_force_n(-expected) == pytest.approx(np.zeros(4), abs=0)  # lost contact


def test_hertz_alone_and_its_stiffness():
    """With the element and the workpiece rigid (k_w = inf, a 1 nm element: compliance
    ~1e-17 m/N against >= 1e-10 m/N, i.e. < 1e-7 relative) the law is Hertz alone; its
    stiffness is the derivative of the approach (central difference, step 1e-6 P:
    truncation ~1e-12) and 2 E* a."""
    laws = laws_of(len(P_RANGE), length=1e-9, k_w=np.inf)
    estar = estar_pa(E_W, NU_W, E_F, NU_F)
    assert laws.normal_approach_m(P_RANGE) == pytest.approx(hertz_approach_ref_m(P_RANGE, TIP_R, estar), rel=1e-7)
    h = 1e-6 * P_RANGE
    dd = (hertz_approach_ref_m(P_RANGE + h, TIP_R, estar) - hertz_approach_ref_m(P_RANGE - h, TIP_R, estar)) / (2 * h)
    k = laws.stiffness_n_per_m(P_RANGE)
    assert k[:, 2] == pytest.approx(1 / dd, rel=1e-7)
    a = (3 * P_RANGE * TIP_R / (4 * estar)) ** (1 / 3)  # Johnson (4.22)
    assert k[:, 2] == pytest.approx(2 * estar * a, rel=1e-7)


def test_mindlin_to_hertz_stiffness_ratio_for_like_materials():
    """Mindlin (1949) for two bodies of the same material: k_t / k_n = 2 (1 - nu)/(2 - nu),
    independent of the load (Johnson, Contact Mechanics, eq. (7.40) with (4.22)); the
    element and the workpiece made rigid as above."""
    for nu in (0.3, 0.354):
        laws = laws_of(len(P_RANGE), e_w=E_F, nu_w=nu, e_f=E_F, nu_f=nu, length=1e-9, k_w=np.inf)
        k = laws.stiffness_n_per_m(P_RANGE)
        # 1e-7: the 1 nm element's residual compliance (see test_hertz_alone_and_its_stiffness)
        assert k[:, 0] / k[:, 2] == pytest.approx(np.full(4, 2 * (1 - nu) / (2 - nu)), rel=1e-7)
        assert k[:, 1] == pytest.approx(k[:, 0], rel=1e-15)


def test_tangential_series_stiffness_of_the_example(pocket):
    """At the example's contacts each spring is the contact law in series with the element
    (short element, L/d = 0.75 < 3: shear stiffness 3 G A / (4 L), eq. (15)) and k_w:
    removing k_w changes every compliance by exactly 1/k_w, whatever the contact law."""
    laws = pocket.fixture.laws
    p = np.full(8, 1000.0)
    k_ex = laws.stiffness_n_per_m(p)
    rigid = laws.with_workpiece_stiffness(np.inf).stiffness_n_per_m(p)
    # 1/k(k_w) - 1/k(inf) = 1/k_w in every direction (series springs, eq. (13))
    assert 1 / k_ex - 1 / rigid == pytest.approx(np.full((8, 3), 1 / K_W), rel=1e-9)
    g_f = E_F / (2 * (1 + NU_F))
    lateral = 3 * g_f * (np.pi * BODY_D**2 / 4) / (4 * BODY_L)  # 2.44e9 N/m
    assert laws.element_stiffness_n_per_m[:, 0] == pytest.approx(np.full(8, lateral), rel=1e-12)


def test_element_stiffness_switches_at_l_over_d_3():
    """Eq. (15): axial E A / L; lateral 3 E I / L^3 (cantilever, I = pi d^4/64) from L/d = 3,
    the short-beam 3 G A / (4 L) below."""
    e, nu, d = 201e9, 0.296, 0.04
    g = e / (2 * (1 + nu))
    area, inertia = np.pi * d**2 / 4, np.pi * d**4 / 64
    for ratio in (2.999, 3.0, 3.001):
        length = ratio * d
        lateral, axial = ct.element_stiffness_n_per_m(e, nu, d, length)
        assert axial == pytest.approx(e * area / length)
        if ratio >= 3:
            assert lateral == pytest.approx(3 * e * inertia / length**3)
        else:
            assert lateral == pytest.approx(3 * g * area / (4 * length))


def test_series_combination():
    assert ct.series_stiffness(2.0, 2.0) == pytest.approx(1.0)
    assert ct.series_stiffness(3.0, np.inf) == pytest.approx(3.0)
    assert ct.series_stiffness(1.0, 2.0, 2.0) == pytest.approx(0.5)


def test_yield_force_of_the_example(pocket):
    """P_y where the mean Hertz pressure P / (pi a^2), a from Johnson (4.22), reaches S_y;
    docs/model.md Section 2 gives about 246 N for the example."""
    py = pocket.fixture.laws.yield_force_n
    estar = estar_pa(E_W, NU_W, E_F, NU_F)
    a = (3 * py * TIP_R / (4 * estar)) ** (1 / 3)
    assert py / (np.pi * a * a) == pytest.approx(np.full(8, 500e6), rel=1e-12)
    assert py == pytest.approx(np.full(8, 246.0), abs=0.5)  # published to the newton


def test_series_normal_law_inverse():
    laws = build_contact_laws(
        workpiece_modulus_pa=E_W, workpiece_poisson=NU_W, workpiece_yield_pa=500e6,
        surface_radius_m=np.array([np.inf, np.inf]), element_modulus_pa=np.array([E_F, E_F]),
        element_poisson=np.array([NU_F, NU_F]), tip_radius_m=np.array([19.8e-3, 19.8e-3]),
        element_diameter_m=np.array([0.04, 0.04]), element_length_m=np.array([0.03, 0.03]),
        workpiece_stiffness_n_per_m=np.array([[5.9e7] * 3, [np.inf] * 3]),
        friction_coefficient=np.array([0.35, 0.35]))
    p = np.array([[300.0, 5000.0]])
    d = laws.normal_approach_m(p)
    assert laws.normal_force_n(d) == pytest.approx(p, rel=1e-10)
    # the linearised series stiffness is the derivative of the series law (central
    # difference with a 1 nm step on ~10-100 um approaches: error ~1e-8)
    h = 1e-9
    k_num = (laws.normal_force_n(d + h) - laws.normal_force_n(d - h)) / (2 * h)
    assert laws.stiffness_n_per_m(p[0])[:, 2] == pytest.approx(k_num[0], rel=1e-5)
    assert laws.normal_force_n(np.array([-1e-6, -1e-6])) == pytest.approx([0.0, 0.0])
