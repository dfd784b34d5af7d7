"""Every plot of every command, rendered for the example (cheaper analysis settings: three
sampled positions, twelve lobe speeds, two levels), checked as a reader would: a title, both
axes labelled with their unit (or a count such as 'contact', 'pass', 'revolution'), legends
and titles clear of every axes' data area, and tick labels that do not run into each other
(matplotlib's tight bounding boxes after a draw). Regressions of issue 18 are caught here."""

from __future__ import annotations

import re

import numpy as np
import pytest

from clampopt.api import (optimize_options, plot_comparison, run_modal, run_optimize, run_schedule, run_simulate,
                          run_stability, run_static)
from clampopt.io import plots
from tests.conftest import case_from, variant

UNIT = re.compile(r"\([^()]*\)\s*$")  # '... (N)', '... (µm)', '... (1)'
COUNTS = ("contact", "revolution", "pass", "PSO iteration", "grid refinement", "accepted step", "searched direction",
          "mode")


def _axes_of(fig):
    """The data axes: visible, with axes drawn, not colour bars."""
    return [ax for ax in fig.axes if ax.get_visible() and ax.axison and not hasattr(ax, "_colorbar")]


def _label_ok(text: str) -> bool:
    return bool(text.strip()) and (bool(UNIT.search(text)) or text.startswith(COUNTS))


def _overlap(a, b, tol: float = 1.0) -> bool:
    return a.x0 + tol < b.x1 and b.x0 + tol < a.x1 and a.y0 + tol < b.y1 and b.y0 + tol < a.y1


def check_figure(fig, name: str) -> None:
    """The layout rules of issue 18, on a drawn figure."""
    fig.draw_without_rendering()  # the layout and every text's extent, without rasterising
    r = fig.canvas.get_renderer()
    sup = fig._suptitle.get_text() if fig._suptitle is not None else ""
    assert sup.strip(), f"{name}: no title"
    axes = _axes_of(fig)
    assert axes, f"{name}: no axes"
    sup_x = fig._supxlabel.get_text() if fig._supxlabel is not None else ""
    sup_y = fig._supylabel.get_text() if fig._supylabel is not None else ""
    for ax in axes:
        xl = ax.get_xlabel() or sup_x or next((o.get_xlabel() for o in ax.get_shared_x_axes().get_siblings(ax)
                                               if o.get_xlabel()), "")
        yl = ax.get_ylabel() or sup_y or next((o.get_ylabel() for o in axes
                                               if o.get_ylabel() and _same_row(o, ax, r)), "")
        assert _label_ok(xl), f"{name}: x axis label {xl!r} has no unit"
        assert _label_ok(yl), f"{name}: y axis label {yl!r} has no unit"
    areas = [(ax, ax.get_window_extent(r)) for ax in axes]
    legends = [lg for lg in [ax.get_legend() for ax in fig.axes] + list(fig.legends) if lg is not None]
    texts = [("title", fig._suptitle)] + [("legend", lg) for lg in legends]
    for ax in axes:
        texts += [("axes title", t) for t in (ax.title, ax._left_title, ax._right_title) if t.get_text()]
        texts += [("axis label", lab) for lab in (ax.xaxis.label, ax.yaxis.label) if lab.get_text()]
    boxes = [(kind, t, t.get_window_extent(r)) for kind, t in texts]
    for kind, t, box in boxes:
        for ax, area in areas:
            if kind in ("axes title", "axis label") and (t in (ax.title, ax._left_title, ax._right_title,
                                                               ax.xaxis.label, ax.yaxis.label)):
                continue
            assert not _overlap(box, area), f"{name}: {kind} {_text(t)!r} overlaps the data of an axes"
    for i, (k1, t1, b1) in enumerate(boxes):
        for k2, t2, b2 in boxes[i + 1:]:
            if "legend" in (k1, k2) or "title" in (k1, k2):
                assert not _overlap(b1, b2), f"{name}: {k1} {_text(t1)!r} overlaps {k2} {_text(t2)!r}"
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            labels = [t.get_window_extent(r) for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
            for i, a in enumerate(labels):
                for b in labels[i + 1:]:
                    assert not _overlap(a, b, tol=0.5), f"{name}: tick labels run into each other"


def _same_row(a, b, r) -> bool:
    ea, eb = a.get_window_extent(r), b.get_window_extent(r)
    return abs(ea.y0 - eb.y0) < 2 and abs(ea.y1 - eb.y1) < 2


def _text(t) -> str:
    if hasattr(t, "get_texts"):
        return "legend: " + ", ".join(x.get_text() for x in t.get_texts())[:60]
    return t.get_text()[:60]


@pytest.fixture
def checked(monkeypatch):
    """Every figure a plot function saves goes through :func:`check_figure` first."""
    seen: dict[str, object] = {}
    save = plots._save

    def checking_save(fig, path):
        check_figure(fig, str(path))
        seen[str(path)] = fig
        return save(fig, path)

    for module in (plots, plots.static, plots.modal, plots.response, plots.stability, plots.optimize):
        monkeypatch.setattr(module, "_save", checking_save)  # each family module imported it by name
    return seen


@pytest.mark.slow
def test_every_plot_has_title_units_and_clear_layout(pocket_dict, tmp_path, checked):
    def edit(d):
        d["tool_path"]["pocket"]["lower_mm"] = [-100, -100, 140]  # 2 levels: 32 passes
        d["analysis"].update(sample_spacing_mm=100, lobes_speeds=12)
        d["analysis"].setdefault("flexible", {})["element_size_mm"] = 50

    case = case_from(variant(pocket_dict, edit))
    last = case.workpiece.tool_path.n_passes
    out = tmp_path / "plots"
    for k in (1, last):
        d = out / f"pass-{k}"
        run_static(case, k).plot(d / "static.h5")
        run_modal(case, k).plot(d / "modal.h5")
        run_stability(case, k, criterion="liftoff-restraint").plot(d / "stability.h5")
    run_modal(case, "all").plot(out / "modal_sweep.h5")
    run_modal(case, 1, model="flexible").plot(out / "flex" / "modal.h5")
    stab = run_stability(case, 1)  # the certified criterion: the nonlinear check decides
    stab.plot(out / "cert" / "stability.h5")
    sims = [run_simulate(case, k, time_domain=(k == 1), lobes=(k == 1), nonlinear=(k == 1)) for k in (1, last)]
    sims[0].plot(out / "pass-1" / "simulate.h5")
    sims[1].plot(out / f"pass-{last}" / "simulate.h5", cutting_force=False)
    plot_comparison(sims, out)
    options = optimize_options(case, method="rays")
    for k in (1, 2):
        run = run_optimize(case, k, options)
        run.write(run.default_path(out))
        run.plot(out / f"opt-{k}" / "optimize.h5")
    nothing = run_optimize(case, 1, optimize_options(case, method="pso", criterion="paper", particles=4,
                                                     max_iterations=2, upper_bound_ceiling_n=20000.0))
    assert not nothing.stable  # local slip (23b) cannot be met: the figure must say so
    nothing.plot(out / "paper" / "optimize.h5")
    sched = run_schedule(case, out, passes=[1, 2])
    sched.plot(out / "schedule.h5")
    names = {p.rsplit("/", 1)[-1] for p in checked}
    assert names >= {"static.png", "modal_participation.png", "modal_sweep.png", "stability.png",
                     "checks_along_pass.png", "cutting_force.png", "contact_motion.png", "time_domain.png",
                     "nonlinear.png", "lobes.png", f"contact_motion_1_{last}.png", "optimize.png",
                     "optimize_stability.png", "optimize_checks_along_pass.png", "schedule.png"}
    assert len(checked) >= 24
    titles = {p.rsplit("/", 2)[-2] + "/" + p.rsplit("/", 1)[-1]: f._suptitle.get_text() for p, f in checked.items()}
    assert "NO STABLE" in titles["paper/optimize.png"]
    assert "flexible" in titles["flex/modal_participation.png"]
    assert "UNSTABLE" in titles["cert/stability.png"] or "STABLE" in titles["cert/stability.png"]


def test_the_layout_check_catches_what_issue_18_lists(tmp_path, checked):
    """The check itself: a legend on the data, an axis without unit and crowded ticks fail."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="curve")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("force (N)")
    fig.suptitle("title")
    check_figure(fig, "good")
    ax.legend(loc="center")
    with pytest.raises(AssertionError, match="legend"):
        check_figure(fig, "legend on the data")
    ax.get_legend().remove()
    ax.set_ylabel("force")
    with pytest.raises(AssertionError, match="no unit"):
        check_figure(fig, "no unit")
    ax.set_ylabel("force (N)")
    ax.set_xticks(np.linspace(0, 1, 60), [f"{v:.3f}" for v in np.linspace(0, 1, 60)])
    with pytest.raises(AssertionError, match="tick labels"):
        check_figure(fig, "crowded ticks")
    plt.close(fig)


def test_the_nonlinear_figure_and_table_quote_the_same_position(pocket):
    """One definition of the worst position (failing first, then the lowest normal force
    relative to the preload, then the drift) for the plot and the table."""
    from clampopt.checks.nonlinear_result import NonlinearPassResult

    class R:
        def __init__(self, p_static, drift):
            self.static_normal_force_n, self.max_drift_per_rev_m = np.array(p_static), drift

    res = NonlinearPassResult(positions=np.arange(3), min_normal_force_n=np.array([[0.0, 50], [0.0, 50], [10, 50]]),
                              slip_per_rev_m=np.zeros((3, 2)), separation_events=np.zeros((3, 2)),
                              drift_per_rev_m=np.zeros((3, 3)), contact_drift_per_rev_m=np.zeros((3, 2)),
                              stable_at=np.array([False, False, True]),
                              results=(R([100, 100], 1e-6), R([100, 100], 5e-6), R([100, 100], 9e-6)))
    assert res.worst() == 1  # both fail with a separated contact; the second drifts more


def test_contact_motion_shows_the_worst_liftoff_of_the_contact_it_names():
    """Issue 29: the plot showed the position of the largest |d_z| of any contact and titled it
    with the contacts that lift off there. The position shown is where the contact closest to
    lift-off (largest d_z/δ_z, eq. (23a)) comes closest: here contact 0 moves most (40 µm
    against a 100 µm preload approach, and 60 µm into the surface) at position 0, while contact 1
    reaches 1.5 δ_z at position 2."""
    from clampopt.runs.simulate import worst_liftoff

    n_pos, n_t, n_c = 3, 8, 2
    d = np.zeros((n_pos, n_t, n_c, 3))
    delta = np.full((n_pos, n_c), 100e-6)
    delta[:, 1] = 10e-6
    phase = np.sin(np.linspace(0, 2 * np.pi, n_t, endpoint=False))
    d[0, :, 0, 2] = 40e-6 * phase - 20e-6  # |d_z| up to 60 µm: the largest, no lift-off (0.2)
    d[1, :, 1, 2] = 9e-6 * phase  # 0.9 of lift-off
    d[2, :, 1, 2] = 15e-6 * phase  # 1.5: lifts off
    assert int(np.argmax(np.abs(d[..., 2]).max(axis=(1, 2)))) == 0  # the old rule's position
    p, c, ratio = worst_liftoff(d, delta)
    assert (p, c) == (2, 1) and ratio == pytest.approx(1.5)
    delta[2, 1] = 0.0  # no preload: open at any d_z > 0
    assert worst_liftoff(d, delta)[:2] == (2, 1) and worst_liftoff(d, delta)[2] == np.inf


def test_static_plot_keeps_the_forces_readable_next_to_far_yield_marks(monkeypatch, tmp_path):
    """Issue 29: flat pads' yield limits (55-87 kN) above contact forces of 0.3-5 kN flattened
    every bar on a linear axis. Then the axis is logarithmic and the smallest force still spans
    a good part of it; with the spherical tips' P_y (246 N, below the forces) it stays linear."""
    shown = {}
    monkeypatch.setattr(plots.static, "_save", lambda fig, path: shown.setdefault("fig", fig))
    names = ["L1", "L2", "L3", "C1"]
    p = np.array([300.0, 1200.0, 0.0, 5000.0])
    q = np.stack([0.1 * p, 0.05 * p], axis=1)
    plots.static_forces(tmp_path / "s.png", names, p, q, 0.25, np.array([55e3, 60e3, 70e3, 87e3]),
                        zero_preload=p == 0)
    ax = shown.pop("fig").axes[0]
    assert ax.get_yscale() == "log"
    lo, hi = np.log10(ax.get_ylim())
    assert (np.log10(300.0) - lo) / (hi - lo) > 0.25  # the smallest preload is a visible bar
    plots.static_forces(tmp_path / "s.png", names, p, q, 0.25, 246.0)
    assert shown["fig"].axes[0].get_yscale() == "linear"
