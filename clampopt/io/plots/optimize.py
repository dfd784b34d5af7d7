"""The figures of `clampopt optimize` and `clampopt schedule`: the optimiser's convergence and
the clamp-force schedule, the nonlinear normal forces per revolution."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from clampopt.io.plots.style import (FAILS, HOLDS, LINESTYLES, MARKERS, SCREEN, UM, _figure, _forces_label,
                                     _legend_below, _legend_right, _limit_line, _save, _title, plt)


# ---------------------------------------------------------------------------------- optimiser
@dataclass(frozen=True)
class DirectionSearch:
    """The certified search's scan of directions, for :func:`convergence`."""

    directions: np.ndarray  # (n_dir, n_clamps) unit vectors
    holding_norm_n: np.ndarray  # (n_dir,) inf: nothing better along it
    clamp_names: tuple


def convergence(path, history_norm_n, history_stable, clamp_names, clamp_forces_n, method: str, stable: bool,
                upper_bound_n: float, headline: str = "Convergence", search: DirectionSearch | None = None) -> Path:
    """The search's progress (the paper's Fig. 8): ``‖F_c‖`` of the best candidate after each
    iteration (PSO), refinement (grid) or accepted step (rays, certified search); candidates
    that are still unstable are crosses. With the certified search's scan, a second panel
    shows the holding norm along each searched direction, the answer marked."""
    hist = np.asarray(history_norm_n, float)
    ok = np.asarray(history_stable, bool)
    n_panels = 2 if search is not None and len(search.directions) else 1
    fig, axes = _figure(1, n_panels, figsize=(6.5 * n_panels, 4.0))
    ax = axes[0, 0]
    it = np.arange(1, len(hist) + 1)
    ax.plot(it, hist, "-", color="0.5", lw=1)
    if np.any(ok):
        ax.plot(it[ok], hist[ok], "o", color=HOLDS, ms=5, ls="none", label="best candidate, stable")
    if np.any(~ok):
        ax.plot(it[~ok], hist[~ok], "x", color=FAILS, ms=7, ls="none", label="best candidate, unstable")
    from matplotlib.ticker import MaxNLocator

    ceiling_norm = upper_bound_n * np.sqrt(len(clamp_names))
    top = max(hist.max(initial=0.0), ceiling_norm if not stable else 0.0)
    ax.set_ylim(0, top * 1.15 or 1.0)
    ax.set_xlim(0.5, max(len(hist), 1) + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if not stable:
        _limit_line(ax, ceiling_norm, f"‖F_c‖ with every clamp at the {upper_bound_n:.0f} N ceiling")
    x_label = {"pso": "PSO iteration", "grid": "grid refinement"}.get(method, "accepted step of the search")
    ax.set_xlabel(x_label)
    ax.set_ylabel("‖F_c‖ of the best candidate (N)")
    ax.grid(True, alpha=0.3)
    if len(hist) == 1:
        ax.text(0.5, 0.5, "the search kept one candidate", transform=ax.transAxes, ha="center", fontsize=8,
                color=SCREEN)
    if n_panels == 1:
        _legend_right(ax)
    else:
        h, lab = ax.get_legend_handles_labels()
        ax.legend(h, lab, loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, frameon=False, ncol=2)
    if n_panels == 2:
        ax = axes[0, 1]
        d = np.asarray(search.directions, float)
        hn = np.asarray(search.holding_norm_n, float)
        if d.shape[1] == 2:
            xd = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
            ax.set_xlabel(f"direction angle atan({search.clamp_names[1]}/{search.clamp_names[0]}) (°)")
        else:
            xd = np.arange(1, len(d) + 1)
            ax.set_xlabel("searched direction (index)")
        order = np.argsort(xd)
        fin = np.isfinite(hn[order])
        ax.plot(xd[order][fin], hn[order][fin], "o", color="tab:blue", ms=4, label="holding ‖F_c‖ found along it")
        if np.any(~fin):
            ax.plot(xd[order][~fin], np.full((~fin).sum(), 0.0), "|", color=SCREEN, ms=10,
                    label="not better than the incumbent")
        if d.shape[1] == 2:
            f = np.asarray(clamp_forces_n, float)
            ax.plot(np.degrees(np.arctan2(f[1], f[0])), np.linalg.norm(f), "*", color=HOLDS if stable else FAILS,
                    ms=14, label="the answer")
        ax.set_ylim(bottom=0)
        ax.set_ylabel("holding ‖F_c‖ (N)")
        ax.grid(True, alpha=0.3)
        ax.set_title("search by rays: holding norm along each direction", fontsize=9)
        _legend_right(ax)
    forces = _forces_label(clamp_names, clamp_forces_n)
    verdict = (f"answer {forces}, ‖F_c‖ {np.linalg.norm(clamp_forces_n):.0f} N: STABLE" if stable else
               f"NO STABLE clamp forces found up to {upper_bound_n:.0f} N; least-violating candidate {forces}")
    _title(fig, headline, verdict, stable)
    return _save(fig, path)


@dataclass(frozen=True)
class Series:
    """An extra curve on the schedule plot (e.g. a step schedule, constant forces)."""

    label: str
    pass_index: np.ndarray  # (n,)
    values_n: np.ndarray  # (n,) or (n, n_clamps)
    style: dict = field(default_factory=dict)  # matplotlib keywords (ls, color, drawstyle, ...)


def schedule(path, pass_index, forces, names, stripes_per_level: int, stable=None, lower_bound_n=None,
             upper_bound_n=None, extra: Sequence[Series] = (), headline: str = "Clamping schedule") -> Path:
    """Clamp force against pass (the clamping schedule) with ``‖F_c‖``, the optimiser's
    per-clamp bounds as reference lines (a clamp on its lower bound is marked: that is the
    bound, not a physical minimum), level boundaries, passes without stable forces, and any
    ``extra`` series (step schedule, constant forces)."""
    pass_index = np.asarray(pass_index)
    forces = np.asarray(forces, float)
    fig, axes = _figure(figsize=(11, 4.6))
    ax = axes[0, 0]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, name in enumerate(names):
        ax.step(pass_index, forces[:, j], where="mid", lw=1.3, color=colours[j % len(colours)], label=name)
    ax.step(pass_index, np.linalg.norm(forces, axis=1), where="mid", lw=1.0, color="k", ls="--", label="‖F_c‖")
    if lower_bound_n is not None:
        lo = np.broadcast_to(np.asarray(lower_bound_n, float), (len(names),))
        for value in sorted(set(np.round(lo, 6))):
            who = [n for n, v in zip(names, lo) if np.isclose(v, value)]
            ax.axhline(value, color="0.4", ls=":", lw=1.2,
                       label=f"optimiser lower bound {value:.0f} N ({', '.join(who)})")
        on = forces <= lo[None, :] * 1.001 + 1e-9
        for j, name in enumerate(names):
            if np.any(on[:, j]):
                ax.plot(pass_index[on[:, j]], forces[on[:, j], j], "o", mfc="none", ms=5,
                        color=colours[j % len(colours)], label=f"{name} on its lower bound")
    if upper_bound_n is not None:
        hi = np.broadcast_to(np.asarray(upper_bound_n, float), (len(names),))
        if np.any(forces >= 0.5 * hi.min()):
            ax.axhline(hi.min(), color=FAILS, ls=":", lw=1.2, label=f"optimiser upper bound {hi.min():.0f} N")
    for s in extra:
        v = np.asarray(s.values_n, float)
        v = v[:, None] if v.ndim == 1 else v
        for j in range(v.shape[1]):
            lab = s.label if v.shape[1] == 1 else f"{s.label}: {names[j]}"
            colour = {"color": colours[j % len(colours)]} if v.shape[1] == len(names) else {}
            ax.plot(s.pass_index, v[:, j], **{"lw": 1.6, "drawstyle": "steps-mid", **colour, **s.style}, label=lab)
    if stable is not None and np.any(~np.asarray(stable, bool)):
        bad = ~np.asarray(stable, bool)
        ax.plot(pass_index[bad], forces[bad].max(axis=1), "x", color=FAILS, ms=7, ls="none",
                label="no stable forces found")
    for b in range(stripes_per_level, int(pass_index.max()), stripes_per_level or 1 << 30):
        ax.axvline(b + 0.5, color="0.88", lw=0.6, zorder=0)
    ax.set_xlabel("pass (thin grey lines: level boundaries)")
    ax.set_ylabel("minimum clamp force (N)")
    ax.set_ylim(bottom=0)
    ax.grid(True, axis="y", alpha=0.3)
    _legend_right(ax)
    n_ok = int(np.sum(stable)) if stable is not None else len(pass_index)
    norm = np.linalg.norm(forces, axis=1)
    note = (f"{n_ok} of {len(pass_index)} passes stable; ‖F_c‖ {norm[0]:.0f} N at pass {pass_index[0]}, "
            f"{norm[-1]:.0f} N at pass {pass_index[-1]}")
    _title(fig, headline, note, stable=None if stable is None else bool(np.all(stable)))
    return _save(fig, path)


# ---------------------------------------------------------------------------------- nonlinear
def nonlinear(path, names, min_normal_force_per_rev_n, max_normal_force_per_rev_n, static_normal_force_n,
              mean_position, transient_revolutions: int = 0, headline: str = "Nonlinear contact simulation",
              verdict: str = "", stable: bool | None = None) -> Path:
    """Nonlinear check at one position (docs/model.md Section 7.5): per contact, the band of
    the normal force between its minimum and maximum in each revolution, with the static
    preload (normal forces are never negative: the axis starts at 0, where the contact
    separates); and the drift of the workpiece's mean position (centre of mass, averaged over
    each revolution) from the first revolution."""
    pmin = np.asarray(min_normal_force_per_rev_n, float)
    pmax = np.asarray(max_normal_force_per_rev_n, float)
    n_rev, n_c = pmin.shape
    rev = np.arange(1, n_rev + 1)
    cols = 4
    rows = int(np.ceil(n_c / cols))
    fig = plt.figure(figsize=(13, 2.2 * rows + 3.2), layout="constrained")
    gs = fig.add_gridspec(rows + 1, cols, height_ratios=[1] * rows + [1.3])
    first = None
    for i, name in enumerate(names):
        ax = fig.add_subplot(gs[i // cols, i % cols], sharex=first)
        first = first or ax
        lost = pmin[:, i] <= 0
        ax.fill_between(rev, pmin[:, i], pmax[:, i], color="tab:blue", alpha=0.35, lw=0, label="min–max P in the revolution")
        ax.plot(rev, pmin[:, i], color="tab:blue", lw=1.0)
        ax.axhline(static_normal_force_n[i], color="k", ls="--", lw=0.9, label="static preload P_static")
        if np.any(lost):
            ax.plot(rev[lost], np.zeros(lost.sum()), "v", color=FAILS, ms=4, ls="none", label="P = 0: separated")
        if transient_revolutions:
            ax.axvspan(0.5, transient_revolutions + 0.5, color="0.9", lw=0, zorder=0, label="entry transient (not judged)")
        ax.set_ylim(0, max(pmax[:, i].max(), static_normal_force_n[i]) * 1.1 or 1.0)
        ax.set_title(name + (" — separates" if np.any(lost[transient_revolutions:]) else ""), fontsize=9,
                     color=FAILS if np.any(lost[transient_revolutions:]) else "k")
        ax.grid(True, alpha=0.3)
        if i % cols == 0:
            ax.set_ylabel("P (N)")
        ax.set_xlabel("revolution")
    handles, labels = {}, {}
    for a in fig.axes:
        for h, lab in zip(*a.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    ax = fig.add_subplot(gs[rows, :])
    mean = np.asarray(mean_position, float)
    for j, (lab, ls) in enumerate(zip(("u_x", "u_y", "u_z"), LINESTYLES)):
        ax.plot(rev, (mean[:, j] - mean[0, j]) * 1e6, ls=ls, marker=MARKERS[j], ms=3, label=lab)
    ax.set_xlabel("revolution")
    ax.set_ylabel(f"mean position − first revolution ({UM})")
    ax.set_title("drift of the workpiece: centre-of-mass translation, averaged over each revolution", fontsize=9)
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    _legend_below(fig, list(handles.values()), list(handles.keys()), ncol=4)
    _title(fig, headline, verdict, stable)
    return _save(fig, path)
