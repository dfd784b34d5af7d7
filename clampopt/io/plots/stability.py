"""The figures of `clampopt stability`: the criteria's margins and the nonlinear checks along a pass."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from clampopt.io.plots.style import (FAILS, HOLDS, MARKERS, SCREEN, UM, _figure, _finite_top, _legend_right,
                                     _limit_line, _save, _title, plt)


def stability_stems(path, names, margins, front_mm, deciding: Sequence[str], headline: str = "Fixturing stability",
                    verdict: str = "", stable: bool | None = None) -> Path:
    """The paper's Figs. 9 and 10 (one stem per contact of the lift-off ``max Δ_z`` (23a)
    and local-slip ``max (|Q| − μP)`` (23b) left-hand sides, zero line marked) and the
    restraint load factor ``λ`` along the pass (check 3, ``λ ≥ 1`` holds), against the tool
    position in mm. ``deciding``: the checks that decide the criterion; the others are drawn in
    grey and say so, so a check that does not decide never makes a stable pass look failed.
    ``margins``: an object with ``liftoff_m``, ``slip_n`` and ``restraint_along_pass``."""
    fig, axes = _figure(1, 3, figsize=(14, 4.2))
    xs = np.arange(len(names))
    panels = (("lift-off", np.asarray(margins.liftoff_m, float) * 1e6, f"max Δ_z = d_z − δ_z ({UM})",
               "lift-off (23a, Fig. 9): above 0 the contact opens"),
              ("slip", np.asarray(margins.slip_n, float), "max |Q| − μP (N)",
               "local slip (23b, Fig. 10): above 0 the contact slips"))
    for ax, (check, v, ylabel, title) in zip(axes[0], panels):
        decides = check in deciding
        computed = np.isfinite(v)
        vv = np.where(computed, v, 0.0)
        for x, y, ok in zip(xs, vv, computed):
            colour = (FAILS if y > 0 else HOLDS) if decides else SCREEN
            ax.vlines(x, 0, y, color=colour, lw=2.2)
            ax.plot(x, y, "o", color=colour if ok else "none", mec=colour, ms=6)
        ax.axhline(0, color="k", lw=1)
        ax.set_xticks(xs, names)
        ax.set_xlabel("contact")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.set_title(title + ("" if decides else "\n(grey: does not decide under this criterion)"), fontsize=9,
                     color="k" if decides else SCREEN)
        if not np.any(computed):
            ax.text(0.5, 0.5, "not computed", transform=ax.transAxes, ha="center", color=SCREEN)
    ax = axes[0, 2]
    lam = np.asarray(margins.restraint_along_pass, float)
    x = np.asarray(front_mm, float)
    decides = "restraint" in deciding
    colour = "tab:blue" if decides else SCREEN
    ax.plot(x, lam, "o-", color=colour, ms=4)
    _limit_line(ax, 1.0, "")
    lo = min(np.nanmin(lam, initial=1.0) if np.any(np.isfinite(lam)) else 1.0, 1.0)
    hi = _finite_top(lam, 1.0)
    ax.axhspan(min(lo, 0.0), 1.0, color=FAILS, alpha=0.08, lw=0)
    ax.set_ylim(min(lo, 0.9) - 0.05 * (hi - lo + 0.1), hi + 0.08 * (hi - lo + 0.1))
    ax.set_xlabel("tool position along the pass (mm)")
    ax.set_ylabel("restraint load factor λ (1)")
    ax.grid(True, alpha=0.3)
    ax.set_title("restraint (check 3): below 1 (shaded) the workpiece slips as a whole"
                 + ("" if decides else "\n(grey: does not decide under this criterion)"), fontsize=9,
                 color="k" if decides else SCREEN)
    _title(fig, headline, verdict, stable)
    return _save(fig, path)


@dataclass(frozen=True)
class NonlinearAlongPass:
    """The nonlinear check at its sampled positions, for :func:`checks_along_pass`."""

    front_mm: np.ndarray  # (n_nl,)
    min_normal_force_n: np.ndarray  # (n_nl, n_c) after the entry transient
    stable_at: np.ndarray  # (n_nl,) bool


def checks_along_pass(path, names, front_mm, liftoff_ratio_along_pass, restraint_along_pass,
                      deciding: Sequence[str], nonlinear: NonlinearAlongPass | None = None,
                      headline: str = "Checks along the pass", verdict: str = "",
                      stable: bool | None = None) -> Path:
    """Every check against the tool position along the pass: the lift-off ratio
    ``d_z/δ_z`` of each contact (eq. (23a), 1 = the contact opens), the restraint load factor
    ``λ`` (check 3, 1 = limit) and, when run, the nonlinear check's lowest normal force per
    contact after the entry transient (check 4, 0 = separation) with its failing positions
    shaded. Contacts are distinguished by colour and marker."""
    x = np.asarray(front_mm, float)
    panels = ["lift-off", "restraint"] + (["nonlinear"] if nonlinear is not None else [])
    fig, axes = _figure(len(panels), 1, figsize=(10, 2.6 * len(panels) + 0.8), sharex=True)
    axes = axes[:, 0]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax = axes[0]
    ratio = np.asarray(liftoff_ratio_along_pass, float) if liftoff_ratio_along_pass is not None else None
    dec = "lift-off" in deciding
    if ratio is not None:
        for i, n in enumerate(names):
            ax.plot(x, ratio[:, i], marker=MARKERS[i % len(MARKERS)], ms=4, lw=1.0, color=colours[i % len(colours)],
                    label=n)
    else:
        ax.text(0.5, 0.5, "not in this result file", transform=ax.transAxes, ha="center", color=SCREEN)
    _limit_line(ax, 1.0, "")
    ax.set_ylabel("lift-off ratio d_z/δ_z (1)")
    ax.set_title("lift-off (23a): above 1 the contact opens" + ("" if dec else " — screen, does not decide"),
                 fontsize=9, color="k" if dec else SCREEN)
    ax.grid(True, alpha=0.3)
    _legend_right(ax, title="contact")
    ax = axes[1]
    lam = np.asarray(restraint_along_pass, float)
    dec = "restraint" in deciding
    ax.plot(x, lam, "o-", ms=4, color="tab:blue" if dec else SCREEN)
    _limit_line(ax, 1.0, "")
    hi = _finite_top(lam, 1.0)
    ax.set_ylim(0, hi * 1.08)
    ax.axhspan(0, 1.0, color=FAILS, alpha=0.08, lw=0)
    ax.set_ylabel("restraint λ (1)")
    ax.set_title("restraint (check 3): below 1 (shaded) the fixture cannot balance the load"
                 + ("" if dec else " — screen, does not decide"), fontsize=9, color="k" if dec else SCREEN)
    ax.grid(True, alpha=0.3)
    if nonlinear is not None:
        ax = axes[2]
        xn = np.asarray(nonlinear.front_mm, float)
        p = np.asarray(nonlinear.min_normal_force_n, float)
        for i, n in enumerate(names):
            ax.plot(xn, p[:, i], marker=MARKERS[i % len(MARKERS)], ms=4, lw=1.0, color=colours[i % len(colours)],
                    label=n)
        step = np.min(np.diff(np.unique(xn))) if len(np.unique(xn)) > 1 else 1.0
        for xi, ok in zip(xn, np.asarray(nonlinear.stable_at, bool)):
            if not ok:
                ax.axvspan(xi - step / 2, xi + step / 2, color=FAILS, alpha=0.12, lw=0)
        ax.axhline(0, color=FAILS, ls="--", lw=1.0)
        ax.set_ylim(bottom=0)
        ax.set_ylabel("min P after transient (N)")
        n_fail = int(np.sum(~np.asarray(nonlinear.stable_at, bool)))
        ax.set_title(f"nonlinear contact check (check 4): 0 = separation; shaded: the {n_fail} failing positions"
                     if n_fail else "nonlinear contact check (check 4): 0 = separation; holds at every position",
                     fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("tool position along the pass (mm)")
    _title(fig, headline, verdict, stable)
    return _save(fig, path)
