"""Chatter stability (clampopt.checks.chatter, docs/model.md Section 6.4): the force law behind H, the closed-form interval
averages, the B convention, and Insperger & Stépán's 1-DOF milling benchmark by the full discretisation (the
default, at the default 40 intervals) and by the zeroth-order semi-discretisation (200 intervals, the published
resolution), the two methods against each other, the small-gain depth in closed form, the continued lobe search
against the cold one, with the Altintas–Budak zero-order minimum for comparison."""

import time

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from clampopt.checks.chatter import (
    MillingCut,
    ModalSystem,
    _structure,
    critical_depth,
    directional_average,
    directional_coefficients,
    monodromy_spectral_radius,
    phi_functions,
    small_gain_depth,
    stability_lobes,
    zero_order_min_depth,
)

# Insperger & Stépán benchmark: 1-DOF tool in x, N = 2, slotting (down milling, a_e/D = 1)
K_T, K_N, N_TEETH = 6e8, 2e8, 2
F_N_HZ, ZETA, MASS_KG = 922.0, 0.011, 0.03993
STIFF = MASS_KG * (2 * np.pi * F_N_HZ) ** 2
SLOT = MillingCut.from_immersion(K_T, K_N, N_TEETH, 1.0, down_milling=True)
TOOL_X = ModalSystem.single_dof(MASS_KG, F_N_HZ, ZETA, "x")
# published critical depths (m) at 200 intervals per tooth period
PUBLISHED = {5000: 0.411e-3, 6000: 0.355e-3, 8000: 0.678e-3, 10000: 0.323e-3, 15000: 0.387e-3}
DEPTH_MAX = 5e-3


def first_principles_force(phi1, kt, kn, phi_st, phi_ex, n, d, a):
    """Force on the tool from h = dx sin + dy cos, F_t = K_t a h, F_n = K_n a h."""
    f = np.zeros(2)
    for j in range(n):
        p = phi1 + 2 * np.pi * j / n
        if not phi_st <= np.mod(p, 2 * np.pi) <= phi_ex:
            continue
        h = d[0] * np.sin(p) + d[1] * np.cos(p)
        ft, fn = kt * a * h, kn * a * h
        f += [-ft * np.cos(p) - fn * np.sin(p), ft * np.sin(p) - fn * np.cos(p)]
    return f


def test_directional_matrix_is_the_force_law():
    rng = np.random.default_rng(1)
    cut = MillingCut.from_immersion(K_T, K_N, 3, 0.4, down_milling=False)
    for phi1 in rng.uniform(-7, 7, 20):
        d, a = rng.normal(size=2) * 1e-5, 2e-3
        h = directional_coefficients(phi1, K_T, K_N, cut.phi_st_rad, cut.phi_ex_rad, 3)
        expect = first_principles_force(phi1, K_T, K_N, cut.phi_st_rad, cut.phi_ex_rad, 3, d, a)
        np.testing.assert_allclose(a * h @ d, expect, rtol=1e-12, atol=1e-12 * np.abs(expect).max())
    # Insperger's h(t) = sum g sin(phi) (K_t cos + K_n sin) = -H_xx
    phi = np.linspace(0.1, 3.0, 7)
    h = directional_coefficients(phi, K_T, K_N, 0.0, np.pi, 1)
    np.testing.assert_allclose(-h[:, 0, 0], np.sin(phi) * (K_T * np.cos(phi) + K_N * np.sin(phi)))


@pytest.mark.parametrize("ratio, down", [(1.0, True), (0.3, True), (0.05, False), (0.7, False)])
def test_interval_average_is_exact(ratio, down):
    cut = MillingCut.from_immersion(K_T, K_N, 3, ratio, down_milling=down)
    starts = np.linspace(-1.0, 7.0, 23)
    width = 0.37
    avg = directional_average(starts, width, cut)
    fine = (np.arange(20000) + 0.5) / 20000 * width
    num = directional_coefficients(starts[:, None] + fine, K_T, K_N, cut.phi_st_rad, cut.phi_ex_rad, 3).mean(axis=1)
    np.testing.assert_allclose(avg, num, atol=2e-4 * K_T)


def test_modal_system_from_components():
    shapes = np.array([[0.5, 0.0], [0.1, -0.3]])
    s = ModalSystem.from_components(tool_x=(1.0, 2.0, 3.0), tool_y=(4.0, 5.0, 6.0),
                                    workpiece_freqs_hz=[100.0, 200.0], workpiece_zetas=0.02,
                                    workpiece_shapes=shapes)
    assert s.n_dof == 4
    np.testing.assert_allclose(np.diag(s.mass_kg), [1, 4, 1, 1])
    np.testing.assert_allclose(np.diag(s.stiffness_n_per_m)[2:], (2 * np.pi * np.array([100, 200])) ** 2)
    np.testing.assert_allclose(np.diag(s.damping_n_s_per_m)[2:], 2 * 0.02 * 2 * np.pi * np.array([100, 200]))
    np.testing.assert_allclose(s.B, [[1, 0], [0, 1], [-0.5, -0.1], [0.0, 0.3]])


def test_workpiece_mode_sign_convention():
    """A workpiece mode sees -F and enters r with -: alone it behaves like the same tool
    mode; a tool and an identical workpiece oscillator in series halve the critical depth
    (m r'' + c r' + k r = 2 F)."""
    wp = ModalSystem.from_components(workpiece_freqs_hz=[F_N_HZ], workpiece_zetas=[ZETA],
                                     workpiece_shapes=[[1 / np.sqrt(MASS_KG)], [0.0]])
    rpm, depth = 10000, 0.3e-3
    r_tool = monodromy_spectral_radius(TOOL_X, rpm, depth, SLOT, 40)
    r_wp = monodromy_spectral_radius(wp, rpm, depth, SLOT, 40)
    assert r_wp == pytest.approx(r_tool, rel=1e-9)
    both = ModalSystem.from_components(tool_x=(MASS_KG, 2 * ZETA * np.sqrt(STIFF * MASS_KG), STIFF),
                                       workpiece_freqs_hz=[F_N_HZ], workpiece_zetas=[ZETA],
                                       workpiece_shapes=[[1 / np.sqrt(MASS_KG)], [0.0]])
    a1 = critical_depth(TOOL_X, rpm, SLOT, 40, DEPTH_MAX, rtol=1e-6)
    a2 = critical_depth(both, rpm, SLOT, 40, DEPTH_MAX, rtol=1e-6)
    assert a2 == pytest.approx(a1 / 2, rel=1e-5)


def test_callable_directional_matches_closed_form():
    def h_fn(phi):
        return directional_coefficients(phi, K_T, K_N, SLOT.phi_st_rad, SLOT.phi_ex_rad, N_TEETH)

    r1 = monodromy_spectral_radius(TOOL_X, 8000, 0.6e-3, SLOT, 40)
    r2 = monodromy_spectral_radius(TOOL_X, 8000, 0.6e-3, (h_fn, N_TEETH), 40)
    assert r2 == pytest.approx(r1, rel=1e-3)


@pytest.fixture(scope="module")
def benchmark_depths():
    """Critical depths of the benchmark: the zeroth-order SD at 100 and 200 intervals, the full
    discretisation at the default 40 and at 80."""
    out = {}
    for rpm in PUBLISHED:
        for method, m in (("sd0", 100), ("sd0", 200), ("fdm", 40), ("fdm", 80)):
            out[method, rpm, m] = critical_depth(TOOL_X, rpm, SLOT, m, DEPTH_MAX, rtol=1e-5, return_kind=True,
                                                 method=method)
    return out


@pytest.mark.parametrize("method, m", [("fdm", 40), ("sd0", 200)])
@pytest.mark.parametrize("rpm", sorted(PUBLISHED))
def test_published_benchmark(benchmark_depths, rpm, method, m):
    """Within 1 % of the published depths: the full discretisation at the default 40
    intervals, the zeroth-order SD at the published 200."""
    depth, kind = benchmark_depths[method, rpm, m]
    print(f"{method} {m}: {rpm} rpm: {depth * 1e3:.4f} mm ({kind}), published {PUBLISHED[rpm] * 1e3:.3f} mm "
          f"({(depth / PUBLISHED[rpm] - 1) * 100:+.2f} %)")
    assert depth == pytest.approx(PUBLISHED[rpm], rel=0.01)
    assert kind == "hopf"
    rho, mu = monodromy_spectral_radius(TOOL_X, rpm, 0.99 * depth, SLOT, m, return_eigenvalue=True, method=method)
    assert rho < 1 < monodromy_spectral_radius(TOOL_X, rpm, 1.01 * depth, SLOT, m, method=method)


def test_full_discretisation_converged_at_default_intervals(benchmark_depths):
    """40 -> 80 intervals changes the full discretisation's depth by < 1 % at every speed
    (measured 0.24 % at 5000 rpm, <= 0.06 % elsewhere), where the zeroth-order SD changes by
    11.5 % at 5000 rpm (5.5 natural periods a tooth period: the delayed chip spans few
    intervals a vibration, which the quintic interpolation follows and the mean of two
    samples does not)."""
    for rpm in PUBLISHED:
        a40, a80 = benchmark_depths["fdm", rpm, 40][0], benchmark_depths["fdm", rpm, 80][0]
        change = abs(a80 - a40) / a40
        print(f"{rpm} rpm: fdm 40 -> 80 intervals {change * 100:.3f} %")
        assert change < 0.01
    sd40 = critical_depth(TOOL_X, 5000, SLOT, 40, DEPTH_MAX, rtol=1e-5, method="sd0")
    sd80 = critical_depth(TOOL_X, 5000, SLOT, 80, DEPTH_MAX, rtol=1e-5, method="sd0")
    assert abs(sd80 - sd40) / sd40 > 0.05


def test_full_discretisation_agrees_with_extrapolated_zeroth_order(benchmark_depths):
    """Second method: the zeroth-order SD converges at second order (test below), so its
    Richardson extrapolation ``(4 a_200 - a_100) / 3`` estimates the converged depth; the
    full discretisation at 80 intervals agrees with it within 0.05 % at every speed
    (measured <= 0.02 %)."""
    for rpm in PUBLISHED:
        rich = (4 * benchmark_depths["sd0", rpm, 200][0] - benchmark_depths["sd0", rpm, 100][0]) / 3
        fdm = benchmark_depths["fdm", rpm, 80][0]
        print(f"{rpm} rpm: fdm {fdm * 1e3:.5f} mm, extrapolated sd0 {rich * 1e3:.5f} mm")
        assert fdm == pytest.approx(rich, rel=5e-4)


def test_zeroth_order_convergence(benchmark_depths):
    """The zeroth-order SD converges at second order in the interval length: 100 -> 200
    intervals changes the depth by < 1 % from 8000 rpm up; at 5000 and 6000 rpm (6-7
    natural periods per tooth period) by ~1.9 % and ~1.3 %, a factor ~4 more than 200 -> 400."""
    for rpm in PUBLISHED:
        a100, a200 = benchmark_depths["sd0", rpm, 100][0], benchmark_depths["sd0", rpm, 200][0]
        change = abs(a100 - a200) / a200
        print(f"{rpm} rpm: 100 -> 200 intervals {change * 100:.2f} %")
        assert change < (0.01 if rpm >= 8000 else 0.025)
        assert a100 > a200  # converges from above
    a100, a200 = benchmark_depths["sd0", 5000, 100][0], benchmark_depths["sd0", 5000, 200][0]
    a400 = critical_depth(TOOL_X, 5000, SLOT, 400, DEPTH_MAX, rtol=1e-5, depth_start_m=0.97 * a200, growth=1.05,
                          method="sd0")
    ratio = (a100 - a200) / (a200 - a400)
    print(f"5000 rpm: 400 intervals {a400 * 1e3:.4f} mm, error ratio {ratio:.2f}")
    assert 3.0 < ratio < 5.0


def test_small_gain_depth_closed_form_and_bound():
    """Eq. (10) for the 1-DOF benchmark in slotting: ``sup |H_xx| = (K_n + sqrt(K_t^2 + K_n^2)) / 2``
    (one tooth in the cut, ``K_t sin cos + K_n sin^2``) and ``||G||_inf = 1 / (2 k zeta sqrt(1 - zeta^2))``,
    so ``a_sg = 2 k zeta sqrt(1 - zeta^2) / (K_n + sqrt(K_t^2 + K_n^2))``; the cut is stable there at
    every speed, and every critical depth lies above it."""
    a_sg = small_gain_depth(TOOL_X, SLOT)
    closed = 2 * STIFF * ZETA * np.sqrt(1 - ZETA**2) / (K_N + np.hypot(K_T, K_N))
    assert a_sg == pytest.approx(closed, rel=1e-4)
    for rpm in np.linspace(3000, 30000, 7):
        assert monodromy_spectral_radius(TOOL_X, rpm, a_sg, SLOT, 40) < 1
    depths, _ = stability_lobes(TOOL_X, np.linspace(3000, 30000, 60), SLOT, 40, DEPTH_MAX)
    assert np.all(depths > a_sg)


def test_phi_functions():
    """The block exponential of eq. (8) for a scalar: ``phi_1 = (e^x - 1) / x``,
    ``phi_2 = (e^x - 1 - x) / x^2``; and the speed weights from the eigen-decomposition of
    ``A0`` equal those from the block exponential."""
    x = -0.7
    e = phi_functions(np.array([[x]]), 3)
    assert e[0][0, 0] == pytest.approx(np.exp(x), rel=1e-14)
    assert e[1][0, 0] == pytest.approx((np.exp(x) - 1) / x, rel=1e-13)
    assert e[2][0, 0] == pytest.approx((np.exp(x) - 1 - x) / x**2, rel=1e-12)
    from dataclasses import replace

    system = ModalSystem.from_components(tool_x=(0.5, 30.0, 2e7), tool_y=(0.4, 25.0, 3e7),
                                         workpiece_freqs_hz=[180.0, 420.0], workpiece_zetas=[0.02, 0.05],
                                         workpiece_shapes=[[0.3, -0.1], [0.2, 0.4]])
    st = _structure(system)
    polys = ([1.0, 0.0, -3.0, 2.0], [0.0, 0.0, 0.5, 0.0, 0.0, 0.25], [0.0, 1.0])
    for dt in (2e-5, 3e-4, 2e-3):  # |lambda dt| from 0.1 to 10: both branches of the scalar phi-functions
        e0, w = st.exp_weights(dt, polys)
        e0_ref, w_ref = replace(st, eig=None).exp_weights(dt, polys)
        np.testing.assert_allclose(e0, e0_ref, atol=1e-11 * np.abs(e0_ref).max())
        np.testing.assert_allclose(w, w_ref, atol=1e-11 * np.abs(w_ref).max())


@pytest.mark.slow
def test_zero_order_minimum_and_lobes():
    a_zoa = zero_order_min_depth(STIFF, ZETA, K_T, K_N, N_TEETH, 0.0, np.pi, "x")
    assert a_zoa == pytest.approx(2 * STIFF * ZETA * (1 + ZETA) / (N_TEETH * K_N / 4), rel=1e-12)

    speeds = np.linspace(5000, 20000, 200)
    t0 = time.perf_counter()
    depth, kind = stability_lobes(TOOL_X, speeds, SLOT, 40, DEPTH_MAX)
    elapsed = time.perf_counter() - t0
    print(f"stability lobes: 200 speeds x 40 intervals in {elapsed:.2f} s")
    assert np.all(np.isfinite(depth)) and np.all(depth > 0)
    assert set(kind) <= {"hopf", "flip"} and "flip" in set(kind)
    assert np.all(depth > a_zoa)

    # bottoms of the Hopf lobes (local minima below twice the global one), refined at 100 intervals
    i = np.where((depth[1:-1] < depth[:-2]) & (depth[1:-1] < depth[2:]))[0] + 1
    i = [j for j in i if depth[j] < 2 * depth.min()]
    assert len(i) >= 4
    step = speeds[1] - speeds[0]
    for j in i:
        res = minimize_scalar(lambda n: critical_depth(TOOL_X, n, SLOT, 100, DEPTH_MAX, rtol=1e-4,
                                                       depth_start_m=0.9 * depth[j], growth=1.2),
                              bounds=(speeds[j] - step, speeds[j] + step), method="bounded",
                              options={"xatol": 5.0})
        print(f"lobe bottom {res.x:.0f} rpm: {res.fun * 1e3:.4f} mm, zero-order {a_zoa * 1e3:.4f} mm "
              f"({(1 - a_zoa / res.fun) * 100:.1f} % below)")
        assert a_zoa < res.fun < a_zoa / 0.9


def test_two_dof_sanity():
    w = 2 * np.pi * 600.0
    osc = (0.5, 2 * 0.02 * 0.5 * w, 0.5 * w * w)
    system = ModalSystem.from_components(tool_x=osc, tool_y=osc)
    cut = MillingCut.from_immersion(8e8, 3e8, 4, 0.5, down_milling=True)
    rho0 = monodromy_spectral_radius(system, 7000, 0.0, cut, 40)
    assert rho0 < 1
    assert rho0 == pytest.approx(np.exp(-0.02 * w * cut.tooth_period_s(7000)), rel=1e-9)
    depth, kind = critical_depth(system, 7000, cut, 40, 0.05, rtol=1e-5, return_kind=True)
    # a Hopf (complex-pair) boundary at 1.03 mm: the spectral radius brackets it below
    assert 0 < depth < 0.05 and kind == "hopf"
    assert monodromy_spectral_radius(system, 7000, 0.98 * depth, cut, 40) < 1
    assert monodromy_spectral_radius(system, 7000, 1.02 * depth, cut, 40) > 1


def test_errors_and_stable_case():
    undamped = ModalSystem.from_components(tool_x=(1.0, 0.0, 1e6))
    with pytest.raises(ValueError, match="not asymptotically stable"):
        critical_depth(undamped, 5000, SLOT)
    # no engagement at all: never unstable
    air = MillingCut(K_T, K_N, 2, 1.0, 1.0 - 1e-12)
    depth, kinds = stability_lobes(TOOL_X, [5000.0], MillingCut(K_T, K_N, 2, 0.0, 0.0), 20, 1e-3)
    assert depth[0] == np.inf and kinds[0] == "none"
    assert monodromy_spectral_radius(TOOL_X, 5000, 1e-3, air, 20) < 1


@pytest.mark.slow
def test_lowest_boundary_below_flip_islands():
    """Low-immersion up milling has unstable flip islands below stable bands: the bracket walk
    must report the lowest unstable depth (checked against a fine depth scan)."""
    cut = MillingCut.from_immersion(K_T, K_N, N_TEETH, 0.05, down_milling=False)
    speeds = np.linspace(5000, 20000, 200)[[7, 26, 45, 96, 181]]
    depth, kind = stability_lobes(TOOL_X, speeds, cut, 40, 0.05, check_every=1)
    grid = np.geomspace(5e-5, 0.05, 800)
    for n, a, k in zip(speeds, depth, kind):
        rho = np.array([monodromy_spectral_radius(TOOL_X, n, g, cut, 40) for g in grid])
        first = grid[np.argmax(rho >= 1)]
        assert a == pytest.approx(first, rel=0.015), (n, a, first)
    assert "flip" in set(kind)


def test_continued_lobes_equal_the_cold_search_with_islands():
    """Low-immersion up milling, 200 speeds: the continued search (continuation from the
    neighbouring speed, cold next to flip boundaries and at every 10th speed, all cold once a
    check finds an island below the continued boundary) gives the cold search's lowest
    boundary at every speed, islands included (measured: 65 flip boundaries; without the
    checks 23 speeds would report the upper boundary)."""
    cut = MillingCut.from_immersion(K_T, K_N, N_TEETH, 0.05, down_milling=False)
    speeds = np.linspace(5000, 20000, 200)
    cold, cold_kind = stability_lobes(TOOL_X, speeds, cut, 40, 0.05, check_every=1)
    cont, cont_kind = stability_lobes(TOOL_X, speeds, cut, 40, 0.05)
    np.testing.assert_allclose(cont, cold, rtol=5e-3)
    assert np.sum(cold_kind == "flip") > 20


# --------------------------------------------------------------------------- the fixtured example


def _spindle(k_n_per_m, f_hz=1200.0, zeta=0.05):
    axis = {"natural_frequency_hz": f_hz, "stiffness_n_per_m": k_n_per_m, "damping_ratio": zeta}
    return {"spindle": {"x": dict(axis), "y": dict(axis)}}


def test_example_operating_point_and_softer_spindle():
    """The example at 2500 rpm is chatter-free; a spindle ten times softer chatters."""
    from pathlib import Path

    from clampopt.checks.chatter import pass_chatter
    from clampopt.io.config import load_config, modified
    from clampopt.model.response import pass_dynamics, pass_setup

    case = load_config(Path(__file__).resolve().parents[1] / "configs" / "pocket.yaml")
    setup = pass_setup(case, 1, spacing_m=0.1)
    base = pass_chatter(case, setup, pass_dynamics(case, setup, [6830, 4330]))
    assert base.stable and 0 < base.max_spectral_radius < 1
    soft = modified(case, _spindle(5e6))
    s_setup = pass_setup(soft, 1, spacing_m=0.1)
    worse = pass_chatter(soft, s_setup, pass_dynamics(soft, s_setup, [6830, 4330]))
    assert not worse.stable and worse.max_spectral_radius > base.max_spectral_radius


def test_time_domain_decays_below_and_grows_above_the_critical_depth():
    """Benchmark tool (1 DOF in x, 922 Hz) cutting the fixtured block, slotting, 10000 rpm:
    the time-domain simulation of `simulate` (regenerative chip) decays per tooth period at
    0.9 x the semi-discretisation critical depth of the same system and grows at 1.1 x."""
    from pathlib import Path

    from clampopt.checks.chatter import critical_depth, cutting_point_system, milling_cut
    from clampopt.io.config import load_config, modified
    from clampopt.model.response import pass_dynamics, pass_setup, time_domain

    case = load_config(Path(__file__).resolve().parents[1] / "configs" / "pocket.yaml")
    k_x = 0.03993 * (2 * np.pi * 922.0) ** 2
    bench = modified(case, {
        "spindle": {"x": {"natural_frequency_hz": 922.0, "stiffness_n_per_m": k_x, "damping_ratio": 0.011},
                    "y": {"natural_frequency_hz": 5000.0, "stiffness_n_per_m": 1e10, "damping_ratio": 0.05}},
        "tool": {"flutes": 2, "diameter_mm": 25.4},
        "cutting": {"spindle_speed_rpm": 10000.0, "radial_depth_mm": 25.4, "feed_rate_mm_per_s": 33.3,
                    "axial_depth_mm": 1.0},
        "tool_path": {"depth_per_level_mm": 1.0},  # a level no deeper than the cut (the path must be cuttable)
        "cutting_coefficients": {"tangential_cutting_n_per_mm2": 600.0, "radial_cutting_n_per_mm2": 200.0,
                                 "tangential_edge_n_per_mm": 0.0, "radial_edge_n_per_mm": 0.0},
    })
    setup = pass_setup(bench, 1, spacing_m=0.3)
    dyn = pass_dynamics(bench, setup, [6830, 4330])
    a_crit = critical_depth(cutting_point_system(bench, setup, dyn, 0), 10000.0, milling_cut(bench), 60)
    assert 0.2e-3 < a_crit < 0.6e-3
    growth = {}
    for factor in (0.9, 1.1):
        case = modified(bench, {"cutting": {"axial_depth_mm": factor * a_crit * 1e3},
                                "tool_path": {"depth_per_level_mm": factor * a_crit * 1e3}})
        c_setup = pass_setup(case, 1, spacing_m=0.3)
        td = time_domain(case, c_setup, pass_dynamics(case, c_setup, [6830, 4330]), steps_per_tooth=120,
                         revolutions_per_position=60, entry=False)
        n = td.steps_per_tooth
        tool = td.tool_displacement_m[: 60 * 2 * n, 0]
        regen = np.abs(tool[n:] - tool[:-n])  # |x(t) - x(t - T)|: zero on the periodic orbit
        per_tooth = regen[: (len(regen) // n) * n].reshape(-1, n).max(axis=1)
        growth[factor] = per_tooth[-10:].mean() / per_tooth[10:20].mean()
    assert growth[0.9] < 0.5 and growth[1.1] > 2.0


@pytest.mark.slow
def test_example_lobes_continued_equal_cold():
    """The example's first pass (8 DOF), 200 speeds over 500-8000 rpm: the continued search
    gives the cold search's boundary at every speed."""
    from pathlib import Path

    from clampopt.checks.chatter import cutting_point_system, milling_cut
    from clampopt.io.config import load_config
    from clampopt.model.response import pass_dynamics, pass_setup

    case = load_config(Path(__file__).resolve().parents[1] / "configs" / "pocket.yaml")
    setup = pass_setup(case, 1, spacing_m=0.1)
    system = cutting_point_system(case, setup, pass_dynamics(case, setup, [6830, 4330]), 0)
    speeds = np.linspace(500, 8000, 200)
    cold, cold_kind = stability_lobes(system, speeds, milling_cut(case), 40, check_every=1)
    cont, cont_kind = stability_lobes(system, speeds, milling_cut(case), 40)
    np.testing.assert_allclose(cont, cold, rtol=5e-3)
    assert np.all(np.isfinite(cold)) and cold.min() > small_gain_depth(system, milling_cut(case))


def test_the_lobe_accuracy_note_follows_the_measured_convergence(pocket):
    """Issue 29: the note was the speed below which the intervals give fewer than 6 a period of
    the fastest mode, whatever that mode does at the cut. It is now measured: the critical depth
    with twice the intervals. Near 1000 rpm 40 intervals are far off (docs/model.md 6.4: 18.2 mm
    against 13.7 at 80), at 5000 rpm (7 intervals a period of the 1200 Hz tool mode) within 1 %."""
    from clampopt.checks.chatter import lobe_convergence, pass_lobes
    from clampopt.cli.simulate import lobe_accuracy_note
    from clampopt.model.response import pass_dynamics, pass_setup

    setup = pass_setup(pocket, 1, spacing_m=0.1)
    dyn = pass_dynamics(pocket, setup, [6830, 4330])
    speeds = np.array([1000.0, 5000.0])
    depth, _ = pass_lobes(pocket, setup, dyn, speeds, intervals_per_period=40)
    conv = lobe_convergence(pocket, setup, dyn, speeds, depth, intervals_per_period=40, n_speeds=2)
    assert list(conv.speeds_rpm) == [1000.0, 5000.0]
    assert conv.change[0] > 0.1 and conv.change[1] < 0.01
    assert not conv.converged and conv.unresolved_below_rpm == 1000.0
    assert "not converged below 1000 rpm" in lobe_accuracy_note(conv)
    fine = lobe_convergence(pocket, setup, dyn, speeds[1:], depth[1:], intervals_per_period=40)
    assert fine.converged and lobe_accuracy_note(fine).startswith("lobes converged: 80 instead of 40 intervals")
