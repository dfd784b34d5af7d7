"""Plots written next to the result files (matplotlib, no screen needed).

One style for every figure (issue 18): the figure title says what was analysed (configuration,
pass, clamp forces, criterion) and, where there is one, the verdict in words, coloured green
(holds) or red (fails); units are symbols in parentheses (µm, N, Hz, mm); the tool position is
the cut-front coordinate along the pass in mm; limits and bounds are reference lines that say
what they are; legends sit outside the data (right of the axes or below the figure); curves
that can coincide are drawn as small multiples or with distinct markers; regions that fail are
shaded. Every function takes plain arrays (or objects with the named array attributes), so the
same figure is drawn from a run in memory and from its HDF5 file (``clampopt report``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from clampopt.io.results import atomic_path  # noqa: E402

HOLDS, FAILS, SCREEN = "#1a7f37", "#b42318", "0.55"  # verdict colours; a check that does not decide
MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*", "<", ">", "h", "p")
LINESTYLES = ("-", "--", "-.", ":")
UM = "µm"


def _save(fig, path: str | Path) -> Path:
    with atomic_path(path, suffix=".png.tmp") as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)
    return Path(path)


def _figure(nrows: int = 1, ncols: int = 1, figsize=(8, 4), **kw):
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained", squeeze=False, **kw)
    return fig, axes


def verdict_word(stable: bool | None) -> str:
    return "" if stable is None else ("STABLE" if stable else "UNSTABLE")


def _title(fig, headline: str, verdict: str = "", stable: bool | None = None) -> None:
    """Figure title: the headline (what was analysed), then the verdict line in its colour."""
    text = headline if not verdict else f"{headline}\n{verdict}"
    colour = "k" if stable is None else (HOLDS if stable else FAILS)
    fig.suptitle(text, fontsize=10, color=colour)


def _legend_right(ax, **kw):
    """Legend outside the axes, on their right."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
                  frameon=False, **kw)


def _legend_below(fig, handles, labels, ncol: int = 4):
    """Figure legend under the axes (constrained layout keeps it clear of them)."""
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8, frameon=False)


def _limit_line(ax, y: float, label: str, colour=FAILS, style="--", horizontal=True):
    (ax.axhline if horizontal else ax.axvline)(y, color=colour, lw=1.0, ls=style, label=label, zorder=1)


def _forces_label(names, forces) -> str:
    return ", ".join(f"{n} {f:.0f} N" for n, f in zip(names, forces))


def _finite_top(values, floor: float = 1.0) -> float:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(max(v.max(initial=floor), floor))


# ------------------------------------------------------------------------------------ static
def static_forces(path, names, normal_force_n, tangential_force_n, friction_coefficient, yield_force_n,
                  headline: str = "Static contact forces", zero_preload=None) -> Path:
    """Per-contact normal force ``P``, tangential force ``|Q|`` and friction limit ``μP``
    (docs/model.md Section 3.4), with the yield limit ``P_y`` of eq. (21) as a reference
    mark; linear axis in N, so every bar is readable and a contact without preload shows as
    such rather than driving a log axis to 10⁻⁶ N."""
    p = np.asarray(normal_force_n, float)
    q = np.linalg.norm(np.asarray(tangential_force_n, float).reshape(len(p), -1), axis=1)
    mu_p = np.asarray(friction_coefficient, float) * p
    p_y = np.broadcast_to(np.asarray(yield_force_n, float), p.shape)
    xs = np.arange(len(names))
    fig, axes = _figure(figsize=(9.5, 4.2))
    ax = axes[0, 0]
    w = 0.27
    ax.bar(xs - w, p, w, color="tab:blue", label="normal force P")
    ax.bar(xs, q, w, color="tab:orange", label="tangential force |Q|")
    ax.bar(xs + w, mu_p, w, color="tab:orange", alpha=0.35, hatch="//", edgecolor="tab:orange",
           label="friction limit μP (|Q| above it slips)")
    ax.hlines(p_y, xs - 1.5 * w, xs + 1.5 * w, colors="k", lw=2, label="contact yield limit P_y, eq. (21)")
    at_limit = q >= 0.999 * mu_p
    if np.any(at_limit & (p > 0)):
        ax.plot(xs[at_limit & (p > 0)], q[at_limit & (p > 0)], "kv", ms=5, ls="none",
                label="|Q| = μP: on the friction limit")
    top = max(p.max(initial=0), p_y.max(initial=0), q.max(initial=0)) * 1.12 or 1.0
    if zero_preload is not None:
        for i in np.flatnonzero(np.asarray(zero_preload, bool)):
            ax.text(xs[i], 0.03 * top, "no preload", rotation=90, ha="center", va="bottom", fontsize=8,
                    color=FAILS)
    ax.set_xticks(xs, names)
    ax.set_xlabel("contact")
    ax.set_ylabel("force (N)")
    ax.set_ylim(0, top)
    ax.grid(True, axis="y", alpha=0.3)
    _legend_right(ax)
    over = [n for n, pi, pyi in zip(names, p, p_y) if pi > pyi]
    note = (f"{len(over)} of {len(names)} contacts above their yield limit P_y"
            + (f" (P/P_y up to {np.max(p / p_y):.1f})" if over else "")
            + (f"; {int(np.sum(at_limit & (p > 0)))} on the friction limit" if np.any(at_limit & (p > 0)) else ""))
    _title(fig, headline, note)
    return _save(fig, path)


# -------------------------------------------------------------------------------------- modal
def participation(path, names, frequencies_hz, contact_participation, headline: str = "Contact participation",
                  model: str = "rigid", min_share: float = 0.05) -> Path:
    """Strain-energy share of each contact spring (summed over its three directions) in each
    mode (docs/model.md Section 4). Modes with less than ``min_share`` of their strain energy
    in the contacts (the flexible workpiece's own bending modes) are listed, not drawn."""
    share = np.asarray(contact_participation, float)
    share = share.sum(axis=2) if share.ndim == 3 else share
    f = np.asarray(frequencies_hz, float)
    keep = np.flatnonzero(share.sum(axis=1) >= min_share)
    left_out = [i for i in range(len(f)) if i not in set(keep)]
    shown = share[keep] if len(keep) else share[:1] * 0
    fig, axes = _figure(figsize=(2.2 + 0.75 * len(names), 1.4 + 0.42 * max(len(keep), 1)))
    ax = axes[0, 0]
    vmax = max(shown.max(initial=0.0), 1e-12)
    im = ax.imshow(shown, cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(keep)), [f"mode {i + 1}: {f[i]:.1f} Hz" for i in keep])
    for r in range(shown.shape[0]):
        for c in range(shown.shape[1]):
            ax.text(c, r, f"{shown[r, c]:.2f}", ha="center", va="center", fontsize=7,
                    color="w" if shown[r, c] < 0.6 * vmax else "k")
    ax.set_xlabel("contact")
    ax.set_ylabel("mode: natural frequency (Hz)")
    fig.colorbar(im, ax=ax, label="share of the mode's strain energy (1)")
    what = "rigid workpiece on contact springs" if model == "rigid" else "flexible FE workpiece on contact springs"
    note = what
    if left_out:
        note += (f"; modes {_mode_list(left_out)} ({f[left_out[0]]:.0f}–{f[left_out[-1]]:.0f} Hz) not shown: "
                 f"< {100 * min_share:g} % of their strain energy in the contacts")
    _title(fig, headline, note)
    return _save(fig, path)


def _mode_list(indices) -> str:
    """0-based mode indices -> '7–12' when consecutive, else '3, 7, 9' (1-based)."""
    idx = [i + 1 for i in indices]
    return f"{idx[0]}–{idx[-1]}" if len(idx) > 2 and idx == list(range(idx[0], idx[-1] + 1)) else \
        ", ".join(map(str, idx))


def modal_sweep(path, pass_index, frequencies_hz, tooth_frequency_hz: float, stripes_per_level: int,
                headline: str = "Fixture modes against pass") -> Path:
    """Natural frequencies against pass, with the tooth-passing frequency and its harmonics
    (labelled outside the axes, on the right, so no label sits on a curve)."""
    pass_index = np.asarray(pass_index)
    freq = np.asarray(frequencies_hz, float)
    fig, axes = _figure(figsize=(10, 4.8))
    ax = axes[0, 0]
    for k in range(freq.shape[1]):
        ax.plot(pass_index, freq[:, k], lw=1.5, ls=LINESTYLES[k // 10 % 4], label=f"mode {k + 1}")
    top = freq.max() * 1.1
    h = 1
    harmonics = []
    while h * tooth_frequency_hz <= top:
        ax.axhline(h * tooth_frequency_hz, color="k", ls=":", lw=0.9)
        harmonics.append(h * tooth_frequency_hz)
        h += 1
    sec = ax.secondary_yaxis("right")
    sec.set_yticks(harmonics, [f"{i + 1}× tooth {v:.0f} Hz" for i, v in enumerate(harmonics)], fontsize=7)
    sec.set_ylabel("tooth-passing harmonics (Hz)", fontsize=8)
    for b in range(stripes_per_level, int(pass_index[-1]), stripes_per_level or 1 << 30):
        ax.axvline(b + 0.5, color="0.88", lw=0.5, zorder=0)
    ax.set_xlabel("pass (thin grey lines: level boundaries)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_ylim(0, top)
    ax.set_xlim(pass_index[0], pass_index[-1])
    h, lab = ax.get_legend_handles_labels()
    _legend_below(fig, h, lab, ncol=min(len(lab), 8))
    _title(fig, headline, f"mode 1: {freq[0, 0]:.1f} Hz at pass {pass_index[0]}, {freq[-1, 0]:.1f} Hz at pass "
                          f"{pass_index[-1]}; dotted: tooth-passing frequency {tooth_frequency_hz:.1f} Hz and harmonics")
    return _save(fig, path)


# ------------------------------------------------------------------------------ forced response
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


# ---------------------------------------------------------------------------------- stability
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
        ax.set_title("certified search: holding norm along each direction", fontsize=9)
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


# -------------------------------------------------------------------------------------- lobes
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
