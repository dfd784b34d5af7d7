"""The library calls behind the commands (clampopt.api), on the pocket example, against the
figures docs/results.md reports; every file goes to tmp_path."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from clampopt.api import (MissingPassesError, OptionError, optimize_options, parse_pass_range, run_modal,
                          run_optimize, run_optimize_passes, run_schedule, run_simulate, run_stability, run_static,
                          study_dir)
from tests.conftest import case_from, variant

PAPER_FIRST = [6830.0, 4330.0]
PAPER_LAST = [3843.0, 2180.0]


def test_static_pass_1_at_the_paper_forces(pocket, tmp_path):
    run = run_static(pocket, "first", PAPER_FIRST)
    p = run.solution.normal_force_n
    assert np.round(p[:6]) == pytest.approx([464, 392, 439, 2485, 1889, 1516], abs=1)
    assert run.over_yield == list(pocket.fixture.names)  # every contact exceeds P_y = 246 N
    assert run.default_path(tmp_path) == tmp_path / "pocket" / "pass-001" / "static.h5"
    path = run.write(tmp_path / "s" / "static.h5")
    run.plot(path)
    with h5py.File(path) as f:
        assert f.attrs["command"] == "static" and f.attrs["pass_index"] == 1
        assert f["static/normal_force_n"][()] == pytest.approx(p)
    assert path.with_suffix(".png").exists()


def test_modal_rigid_first_and_last_pass(pocket, tmp_path):
    first = run_modal(pocket, 1, PAPER_FIRST)
    assert first.model == "rigid" and first.sweep is None
    assert np.round(first.result.modes.frequencies_hz, 1) == pytest.approx(
        [205.9, 209.3, 298.9, 359.4, 406.2, 411.6], abs=0.051)
    last = run_modal(pocket, "last", PAPER_LAST)
    assert last.pass_index == 480 and last.result.modes.frequencies_hz[0] == pytest.approx(241.0, abs=0.05)
    path = first.write(tmp_path / "modal.h5")
    first.plot(tmp_path)  # a folder: plots named after the default file name
    with h5py.File(path) as f:
        assert f["modal/frequencies_hz"][()] == pytest.approx(first.result.modes.frequencies_hz)
    assert (tmp_path / "modal_participation.png").exists()
    with pytest.raises(OptionError, match="--model 'bogus': use one of rigid, flexible"):
        run_modal(pocket, 1, model="bogus")
    with pytest.raises(OptionError, match="--workpiece-stiffness"):
        run_modal(pocket, 1, workpiece_stiffness="soft")


def test_stability_at_the_paper_forces(pocket, tmp_path):
    run = run_stability(pocket, 1, PAPER_FIRST, criterion="liftoff-restraint")
    m, names = run.margins, list(pocket.fixture.names)
    assert not run.stable and m.limiting_check == "lift-off" and m.limiting_contact == "L2"
    assert m.liftoff_ratio[names.index("L2")] == pytest.approx(2.08, abs=0.005)
    assert m.restraint_load_factor == pytest.approx(1.48, abs=0.005)
    assert m.chatter_stable
    quasi = run_stability(pocket, 1, PAPER_FIRST, criterion="liftoff-restraint", quasi_static=True)
    assert quasi.margins.liftoff_ratio[names.index("L2")] == pytest.approx(1.297, abs=0.005)
    last = run_stability(pocket, "last", PAPER_LAST, criterion="default")
    assert last.stable and last.margins.liftoff_ratio[names.index("L2")] == pytest.approx(0.948, abs=5e-4)
    assert last.margins.restraint_load_factor == pytest.approx(3.186, abs=0.005)
    paper = run_stability(pocket, 1, PAPER_FIRST, criterion="paper")
    assert not paper.stable and np.all(paper.margins.slip_ratio > 1)  # local slip fails everywhere
    path = run.write(tmp_path / "st.h5")
    run.plot(path)
    with h5py.File(path) as f:
        assert not f["stability/stable"][()] and not f["stability"].attrs["quasi_static"]
    assert path.with_suffix(".png").exists()
    with pytest.raises(OptionError, match="--criterion 'strict': use one of .*paper"):
        run_stability(pocket, 1, criterion="strict")


def test_simulate_first_pass(pocket, tmp_path):
    run = run_simulate(pocket, 1, PAPER_FIRST)
    assert np.round(run.peak_cutting_force_n) == pytest.approx([953, 2482, 0], abs=1)
    names = list(pocket.fixture.names)
    dz = run.response.contact_displacement_m[..., 2].max(axis=(0, 1))
    assert dz[names.index("L2")] * 1e6 == pytest.approx(36.3, abs=0.05)
    assert run.chatter.stable and run.chatter.max_spectral_radius == pytest.approx(0.759, abs=5e-4)
    assert run.time_domain is None and run.lobes is None and run.nonlinear is None
    path = run.write(tmp_path / "sim.h5")
    run.plot(path)
    with h5py.File(path) as f:
        assert f["simulate/contact_displacement_m"].shape == run.response.contact_displacement_m.shape
        assert "simulate/chatter/spectral_radius" in f
    assert (tmp_path / "sim_cutting_force.png").exists() and (tmp_path / "sim_contact_motion.png").exists()



def test_simulate_lobes_by_both_methods(pocket_dict, tmp_path):
    """``simulate --lobes`` at 12 speeds with the configured method: the file records the
    method, the intervals and the speed below which they resolve the 1200 Hz tool mode less
    than 6 times a period (``6 x 1200 Hz x 60 / (4 flutes x 40)`` = 2700 rpm); the zeroth-order
    cross-check (not resolved at 40 intervals) agrees within 20 % everywhere and 3 % at the lowest depth."""
    curves = {}
    for method in ("fdm", "sd0"):
        case = case_from(variant(pocket_dict, lambda d: d["analysis"].update(
            chatter_method=method, lobes_min_rpm=4000, lobes_max_rpm=8000, lobes_speeds=12)))
        run = run_simulate(case, 480, PAPER_LAST, lobes=True)
        path = run.write(tmp_path / f"sim_{method}.h5")
        with h5py.File(path) as f:
            g = f["simulate/lobes"]
            assert g["method"][()].decode() == method and g["intervals_per_period"][()] == 40
            assert g["resolved_min_rpm"][()] == pytest.approx(2700.0, rel=1e-3)
            assert g["critical_depth_m"].attrs["units"] == "m" and f["simulate/chatter/method"][()].decode() == method
            curves[method] = g["critical_depth_m"][()], g["critical_depth_m_first"][()]
    for fdm, sd0 in zip(*curves.values()):
        np.testing.assert_allclose(sd0, fdm, rtol=0.2)  # sd0 at 40 intervals is up to 18 % off (docs/model.md 6.4)
        assert sd0.min() == pytest.approx(fdm.min(), rel=0.03)  # measured 1.6 % at these 12 speeds

def test_pass_ranges(pocket):
    assert parse_pass_range(pocket, "all") == list(range(1, 481))
    assert parse_pass_range(pocket, "2-4") == [2, 3, 4]
    assert parse_pass_range(pocket, "last") == [480]
    with pytest.raises(OptionError, match="--pass '4-2': empty range"):
        parse_pass_range(pocket, "4-2")
    with pytest.raises(OptionError, match="--pass"):
        parse_pass_range(pocket, "0")


def test_optimize_options_are_checked(pocket):
    with pytest.raises(OptionError, match="--method 'bogus': use one of pso, grid, rays"):
        optimize_options(pocket, method="bogus")
    with pytest.raises(OptionError, match="--refine"):
        optimize_options(pocket, refine="linear")
    with pytest.raises(OptionError, match="certified already"):
        optimize_options(pocket, refine="nonlinear")  # the example's criterion is the certified one
    with pytest.raises(OptionError, match="optimizer bounds"):
        optimize_options(pocket, lower_bound_n=9000.0, upper_bound_n=8000.0)
    o = optimize_options(pocket, "pso", particles=7)
    assert o.method == "pso" and o.settings.particles == 7


@pytest.mark.slow
def test_optimize_grid_first_pass(pocket, tmp_path):
    run = run_optimize(pocket, 1, optimize_options(pocket, method="grid", criterion="liftoff-restraint"))
    res = run.result
    assert run.stable and np.round(res.clamp_forces_n) == pytest.approx([2032, 9588], abs=1)
    assert res.norm_n == pytest.approx(9801, abs=1) and res.evaluations == 649
    assert res.margins.limiting_check == "lift-off" and res.margins.limiting_contact == "L2"
    path = run.write(tmp_path / "opt.h5")
    run.plot(path)
    with h5py.File(path) as f:
        assert f["optimize/method"][()].decode() == "grid"
        assert f["optimize/clamp_forces_n"][()] == pytest.approx(res.clamp_forces_n)
        assert "stability/liftoff_ratio" in f
    assert path.with_suffix(".png").exists() and (tmp_path / "opt_stability.png").exists()


@pytest.mark.slow
def test_schedule_collects_every_pass(pocket_dict, tmp_path):
    def edit(d):  # 2 levels x 2 stripes of 13 mm (4 passes; 2 levels x 16 stripes until issue 29)
        d["tool_path"]["pocket"] = {"lower_mm": [-100, 74, 140], "upper_mm": [100, 100, 150]}
        d["tool_path"]["radial_step_mm"] = 13.0
        d["cutting"]["radial_depth_mm"] = 13.0
        d["analysis"]["sample_spacing_mm"] = 100

    case = case_from(variant(pocket_dict, edit))
    with pytest.raises(MissingPassesError) as err:
        run_schedule(case, tmp_path)
    n = case.workpiece.tool_path.n_passes
    assert err.value.missing == list(range(1, n + 1))
    options = optimize_options(case, particles=2, max_iterations=1)
    done = []
    for run in run_optimize_passes(case, parse_pass_range(case, "all"), options, skip=lambda k: k == 3):
        run.write(run.default_path(tmp_path))
        done.append(run.pass_index)
    assert done == [k for k in range(1, n + 1) if k != 3]
    with pytest.raises(MissingPassesError, match="pass 3$"):
        run_schedule(case, tmp_path)
    run_optimize(case, 3, options).write(tmp_path / case.stem / "pass-003" / "optimize.h5")
    sched = run_schedule(case, tmp_path)
    assert sched.default_path() == study_dir(case, tmp_path) / "schedule.h5"
    assert list(sched.pass_index) == list(range(1, n + 1))
    means = sched.level_means_n()
    assert sorted(means) == [1, case.workpiece.tool_path.n_levels]
    path = sched.write(sched.default_path())
    sched.plot(path)
    with h5py.File(path) as f:
        assert f["schedule/clamp_forces_n"].shape == (n, 2)
        assert list(f["schedule/pass_index"][()]) == list(range(1, n + 1))
    assert path.with_suffix(".png").exists()


def test_one_rule_names_the_plots_of_every_result_file():
    """Issue 29: `simulate -o other.h5` overwrote cutting_force.png while `modal -o` prefixed its
    plots. Next to the default result file a plot keeps its name; next to NAME.h5 the command's
    name in it becomes NAME, or NAME_ is prefixed; two result files in a folder share no plot."""
    from clampopt.runs._common import plot_path

    d = Path("/r")
    assert plot_path(d / "simulate.h5", "simulate", "cutting_force.png") == d / "cutting_force.png"
    assert plot_path(d / "other.h5", "simulate", "cutting_force.png") == d / "other_cutting_force.png"
    assert plot_path(d / "modal.h5", "modal", "modal_participation.png") == d / "modal_participation.png"
    assert plot_path(d / "other.h5", "modal", "modal_participation.png") == d / "other_participation.png"
    assert plot_path(d / "other.h5", "stability", "stability.png") == d / "other.png"
    assert plot_path(d / "other.h5", "optimize", "optimize_stability.png") == d / "other_stability.png"
    names = {"simulate": ["lobes.png", "nonlinear.png", "time_domain.png", "cutting_force.png", "contact_motion.png"],
             "stability": ["stability.png", "checks_along_pass.png"], "modal": ["modal_participation.png"],
             "optimize": ["optimize.png", "optimize_stability.png", "optimize_checks_along_pass.png"]}
    for command, plots_ in names.items():
        seen = set()
        for stem in (command, "a", "b"):
            for n in plots_:
                p = plot_path(d / f"{stem}.h5", command, n)
                assert p not in seen, p
                seen.add(p)


def test_schedule_level_means_take_the_middle_level_of_three(pocket_dict):
    """Issue 29: with 3 levels the summary printed levels 1 and 3 (``n_levels // 2`` = 1); the
    first, middle and last level are 1, 2 and 3, each the mean of its own passes."""
    from clampopt.runs.schedule import ScheduleRun

    def edit(d):
        d["tool_path"]["pocket"]["lower_mm"] = [-100, -100, 135]  # 3 levels of 5 mm

    case = case_from(variant(pocket_dict, edit))
    tp = case.workpiece.tool_path
    assert tp.n_levels == 3
    rows = [{"pass_index": k, "level": tp.level_and_stripe(k)[0], "stable": True,
             "clamp_forces_n": [1000.0 * tp.level_and_stripe(k)[0] + k, 500.0]} for k in range(1, tp.n_passes + 1)]
    means = ScheduleRun(case, rows).level_means_n()
    assert sorted(means) == [1, 2, 3]
    for lv, m in means.items():
        ks = [r["pass_index"] for r in rows if r["level"] == lv]
        assert m[0] == pytest.approx(1000.0 * lv + np.mean(ks))
