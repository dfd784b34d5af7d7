"""The figures of `clampopt simulate`: the milling force, the contact motion, the time domain
along a pass and the stability lobes."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from clampopt.io.plots.style import (FAILS, HOLDS, LINESTYLES, UM, _figure, _legend_below, _legend_right, _save,
                                     _title, plt)


def cutting_force(path, time_s, force_n, revolutions: int = 2, headline: str = "Milling force") -> Path:
    """Cutting force on the workpiece over ``revolutions`` revolutions (the paper's Fig. 7)."""
    n = len(time_s)
    dt = time_s[1] - time_s[0]
    t = np.arange(n * revolutions) * dt
    f = np.tile(force_n, (revolutions, 1))
    fig, axes = _figure(figsize=(9, 3.8))
    ax = axes[0, 0]
    for j, name in enumerate("xyz"):
        if np.any(f[:, j] != 0):
            ax.plot(t * 1e3, f[:, j], ls=LINESTYLES[j], label=f"F_{name}")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("force on the workpiece (N)")
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    peak = np.abs(force_n).max(axis=0)
    _title(fig, headline, f"peak |F_x| {peak[0]:.0f} N, |F_y| {peak[1]:.0f} N, |F_z| {peak[2]:.0f} N "
                          f"(workpiece frame)")
    return _save(fig, path)


@dataclass(frozen=True)
class MotionRun:
    """One curve set of :func:`contact_motion`: a pass at one tool position."""

    label: str  # e.g. 'pass 1, tool at -100 mm'
    time_s: np.ndarray  # (n_t,) one revolution
    contact_displacement_m: np.ndarray  # (n_t, n_c, 3) dynamic d_i, local frames
    static_approach_m: np.ndarray  # (n_c,) delta_z: lift-off when d_z reaches it


def contact_motion(path, names, runs: Sequence[MotionRun], revolutions: int = 2,
                   headline: str = "Dynamic motion at the contacts") -> Path:
    """Dynamic motion at each contact over two revolutions (the paper's Figs. 11-18): the
    normal component ``d_z`` (> 0 towards lift-off) and ``|d_t|``, with each run's static
    approach ``δ_z`` as the lift-off line (``d_z = δ_z``: the contact opens, eq. (23a))."""
    n_c = len(names)
    cols = 4
    rows = int(np.ceil(n_c / cols))
    fig, axes = _figure(rows, cols, figsize=(3.3 * cols, 2.5 * rows + 0.9), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(n_c):
        ax = axes[i // cols][i % cols]
        for r, run in enumerate(runs):
            c = colours[r % len(colours)]
            t = np.asarray(run.time_s)
            tt = np.arange(len(t) * revolutions) * (t[1] - t[0]) * 1e3
            dd = np.tile(np.asarray(run.contact_displacement_m)[:, i, :], (revolutions, 1)) * 1e6
            ax.plot(tt, dd[:, 2], lw=1.3, color=c, label=f"{run.label}: normal d_z")
            ax.plot(tt, np.hypot(dd[:, 0], dd[:, 1]), lw=0.8, ls="--", color=c, label=f"{run.label}: tangential |d_t|")
            ax.axhline(run.static_approach_m[i] * 1e6, color=c, lw=1.0, ls=":",
                       label=f"{run.label}: static approach δ_z (lift-off line)")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(names[i], fontsize=9)
        ax.grid(True, alpha=0.3)
        if i % cols == 0:
            ax.set_ylabel(f"displacement ({UM})")
        if i // cols == rows - 1 or i + cols >= n_c:
            ax.set_xlabel("time (ms)")
    for j in range(n_c, rows * cols):
        axes[j // cols][j % cols].axis("off")
    h, lab = axes[0][0].get_legend_handles_labels()
    _legend_below(fig, h, lab, ncol=len(runs))
    lifted = [n for i, n in enumerate(names)
              if any(np.max(np.asarray(r.contact_displacement_m)[:, i, 2]) >= r.static_approach_m[i] for r in runs)]
    note = ("linear response: d_z reaches δ_z (lift-off) at " + ", ".join(lifted)) if lifted else \
        "linear response: d_z stays below δ_z at every contact (no lift-off)"
    _title(fig, headline, note, stable=not lifted)
    return _save(fig, path)


def _envelope(x, y, bins: int = 300):
    """Per chunk of consecutive samples: mean x, min y, max y (a readable band for a signal
    that oscillates thousands of times along the axis)."""
    n = len(x) // bins * bins if len(x) >= 2 * bins else len(x)
    k = max(n // bins, 1)
    xs = np.asarray(x[:n]).reshape(-1, k)
    ys = np.asarray(y[:n]).reshape(-1, k)
    return xs.mean(axis=1), ys.min(axis=1), ys.max(axis=1)


def time_domain(path, names, front_mm, contact_displacement_m, static_approach_m, cutting_force_n,
                headline: str = "Time domain over the pass") -> Path:
    """``simulate --time-domain``: the transient of the whole pass with the regenerative chip
    (docs/model.md Section 6.2) against the tool position along the pass: the band of the
    resultant cutting force and, per contact, the band of the normal motion ``d_z`` (its
    minimum and maximum over short stretches of the pass) with the lift-off line ``δ_z``."""
    from matplotlib.ticker import MaxNLocator

    n_c = len(names)
    x = np.asarray(front_mm, float)
    d = np.asarray(contact_displacement_m, float)[..., 2] * 1e6
    cols = 4
    rows = int(np.ceil(n_c / cols)) + 1
    fig = plt.figure(figsize=(13, 2.3 * rows + 0.6), layout="constrained")
    gs = fig.add_gridspec(rows, cols)
    axf = fig.add_subplot(gs[0, :])
    xe, lo, hi = _envelope(x, np.linalg.norm(np.asarray(cutting_force_n, float), axis=-1))
    axf.fill_between(xe, lo, hi, color="0.6", lw=0)
    axf.set_ylabel("|F| on the workpiece (N)")
    axf.set_xlabel("tool position along the pass (mm)")
    axf.grid(True, alpha=0.3)
    axf.set_title("resultant cutting force, min–max band (entry ramped over one tool radius)", fontsize=9)
    lifted, h, lab = [], [], []
    for i in range(n_c):
        ax = fig.add_subplot(gs[1 + i // cols, i % cols], sharex=axf)
        xe, lo, hi = _envelope(x, d[:, i])
        ax.fill_between(xe, lo, hi, color="tab:blue", alpha=0.5, lw=0, label="normal d_z, min–max band")
        ax.axhline(static_approach_m[i] * 1e6, color=FAILS, ls="--", lw=1.0, label="static approach δ_z (lift-off)")
        if d[:, i].max() >= static_approach_m[i] * 1e6:
            lifted.append(names[i])
        ax.set_title(names[i], fontsize=9, color=FAILS if names[i] in lifted else "k")
        ax.grid(True, alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        if i % cols == 0:
            ax.set_ylabel(f"d_z ({UM})")
        if i // cols == (n_c - 1) // cols:
            ax.set_xlabel("tool position along the pass (mm)")
        if i == 0:
            h, lab = ax.get_legend_handles_labels()
    _legend_below(fig, h, lab, ncol=2)
    note = ("d_z reaches δ_z (lift-off) at " + ", ".join(lifted)) if lifted else \
        f"peak d_z {d.max():.1f} {UM}; below δ_z at every contact (no lift-off)"
    _title(fig, headline, note, stable=not lifted)
    return _save(fig, path)




def lobes(path, speeds_rpm, curves: dict, operating_rpm: float, operating_depth_m: float,
          mode_speeds_rpm: Sequence[tuple[float, str]] = (), depth_cap_m: float = 0.05,
          headline: str = "Stability lobes") -> Path:
    """Stability lobes (critical axial depth against spindle speed, docs/model.md Section 6.4)
    as small multiples, one panel per pass, so curves that coincide do not hide each other;
    the unstable region above each curve is shaded, speeds with no instability up to the
    search cap are drawn at the cap (triangles), flip boundaries are marked, the operating
    point is a star, and the speeds whose tooth frequency meets a fixture mode are labelled
    on the top axis (``m1``: mode 1 at the tooth frequency, ``m1/2``: at its second harmonic)."""
    speeds = np.asarray(speeds_rpm, float)
    cap = depth_cap_m * 1e3
    n = len(curves)
    fig, axes = _figure(1, n, figsize=(5.2 * n, 4.6), sharey=True)
    top = cap * 1.08
    op_depth = operating_depth_m * 1e3
    verdicts = []
    for ax, (label, (depth, kind)) in zip(axes[0], curves.items()):
        d = np.asarray(depth, float) * 1e3
        unbounded = ~np.isfinite(d)
        dd = np.where(unbounded, cap, d)
        ax.fill_between(speeds, dd, top, where=~unbounded | np.r_[False, ~unbounded[:-1]] | np.r_[~unbounded[1:], False],
                        color=FAILS, alpha=0.12, lw=0, label="unstable (chatter)")
        ax.plot(speeds, dd, "-", lw=1.2, color="tab:blue", label="critical depth")
        ax.plot(speeds, dd, ".", ms=2.5, color="tab:blue")
        flip = np.array([k == "flip" for k in kind]) & ~unbounded
        if np.any(flip):
            ax.plot(speeds[flip], dd[flip], "o", mfc="none", ms=4, color="tab:purple", label="flip (period-doubling)")
        if np.any(unbounded):
            ax.plot(speeds[unbounded], np.full(unbounded.sum(), cap), "^", ms=4, color=HOLDS,
                    label=f"stable to the {cap:.0f} mm search cap")
        ax.plot([operating_rpm], [op_depth], "*", color="k", ms=13, label="operating point")
        i_op = int(np.argmin(np.abs(speeds - operating_rpm)))
        finite = np.isfinite(d)
        lowest = float(np.min(d[finite])) if np.any(finite) else np.inf
        at_op = d[i_op]
        chatters = np.isfinite(at_op) and op_depth >= at_op
        verdicts.append(not chatters)
        ax.set_title(f"{label}: min {lowest:.1f} mm at {speeds[finite][np.argmin(d[finite])]:.0f} rpm; "
                     f"at {operating_rpm:.0f} rpm {at_op:.1f} mm" if np.any(finite) else f"{label}: stable everywhere",
                     fontsize=9)
        ax.set_xlabel("spindle speed (rpm)")
        ax.set_ylim(0, top)
        ax.set_xlim(speeds[0], speeds[-1])
        ax.grid(True, alpha=0.3)
        _mode_ticks(ax, mode_speeds_rpm, speeds)
    axes[0, 0].set_ylabel("critical axial depth (mm)")
    h, lab = axes[0, 0].get_legend_handles_labels()
    seen = dict(zip(lab, h))
    for a in axes[0, 1:]:
        for hh, ll in zip(*a.get_legend_handles_labels()):
            seen.setdefault(ll, hh)
    _legend_below(fig, list(seen.values()), list(seen.keys()), ncol=6)
    ok = all(verdicts)
    _title(fig, headline, f"operating point {operating_rpm:.0f} rpm, a_p {op_depth:g} mm: "
                          + ("chatter-free in every pass shown" if ok else "CHATTERS"), stable=ok)
    return _save(fig, path)


def _mode_ticks(ax, mode_speeds_rpm, speeds) -> None:
    """Dashed verticals at the resonance speeds, labelled on a top axis (close ones merged)."""
    pts = sorted((s, lab) for s, lab in mode_speeds_rpm if speeds[0] <= s <= speeds[-1])
    for s, _ in pts:
        ax.axvline(s, color="0.6", lw=0.6, ls="--", zorder=0)
    merged: list[list] = []
    span = speeds[-1] - speeds[0]
    for s, lab in pts:
        if merged and s - merged[-1][0] < 0.03 * span:
            merged[-1][1].append(lab)
        else:
            merged.append([s, [lab]])
    sec = ax.secondary_xaxis("top")
    sec.set_xticks([m[0] for m in merged], [",".join(m[1]) for m in merged], fontsize=6, rotation=90)
    sec.set_xlabel("fixture mode at the tooth frequency (m1) or its 2nd harmonic (m1/2)", fontsize=7)
