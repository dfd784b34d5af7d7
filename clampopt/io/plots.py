"""Plots written next to the result files (matplotlib, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from clampopt.io.results import atomic_path  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    with atomic_path(path, suffix=".png.tmp") as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    plt.close(fig)
    return Path(path)


def static_forces(path, names, sol, friction_coefficient, yield_force_n, title: str = "") -> Path:
    """Per-contact normal force, tangential force, friction limit and yield limit."""
    xs = np.arange(len(names))
    q = np.linalg.norm(sol.tangential_force_n, axis=1)
    mu_p = np.asarray(friction_coefficient) * sol.normal_force_n
    p_y = np.asarray(yield_force_n)
    fig, ax = plt.subplots(figsize=(8, 4.2))
    w = 0.27
    ax.bar(xs - w, sol.normal_force_n, w, label="normal force P")
    ax.bar(xs, q, w, label="tangential force |Q|")
    ax.bar(xs + w, mu_p, w, label="friction limit mu P", alpha=0.6)
    ax.plot(xs, p_y, "k_", markersize=22, mew=2, label="yield limit P_y (21)")
    ax.set_xticks(xs, names)
    ax.set_ylabel("force (N)")
    ax.set_yscale("log")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "Static contact forces under clamping")
    return _save(fig, path)


def modal_sweep(path, sweep, tooth_frequency_hz: float, stripes_per_level: int, title: str = "") -> Path:
    """Natural frequencies against pass, with the tooth-passing frequency and its harmonics."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k in range(sweep.frequencies_hz.shape[1]):
        ax.plot(sweep.pass_index, sweep.frequencies_hz[:, k], lw=1.5, label=f"mode {k + 1}")
    top = sweep.frequencies_hz.max() * 1.1
    h = 1
    while h * tooth_frequency_hz <= top:
        ax.axhline(h * tooth_frequency_hz, color="k", ls="--", lw=0.8, alpha=0.6)
        ax.text(sweep.pass_index[-1], h * tooth_frequency_hz, f" {h}x tooth {h * tooth_frequency_hz:.0f} Hz",
                va="center", fontsize=7)
        h += 1
    for b in range(stripes_per_level, int(sweep.pass_index[-1]), stripes_per_level):
        ax.axvline(b + 0.5, color="0.85", lw=0.5, zorder=0)
    ax.set_xlabel("pass")
    ax.set_ylabel("natural frequency (Hz)")
    ax.set_ylim(0, top)
    ax.legend(fontsize=7, ncol=3, loc="lower left")
    ax.set_title(title or "Fixture modes against pass")
    return _save(fig, path)


def participation(path, names, modes, title: str = "") -> Path:
    """Strain-energy share of each contact (summed over directions) in each mode."""
    share = modes.contact_participation.sum(axis=2)
    fig, ax = plt.subplots(figsize=(1 + 0.7 * len(names), 0.5 + 0.45 * share.shape[0]))
    im = ax.imshow(share, cmap="viridis", vmin=0, vmax=max(share.max(), 1e-12), aspect="auto")
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(share.shape[0]), [f"{f:.1f} Hz" for f in modes.frequencies_hz])
    for i in range(share.shape[0]):
        for j in range(share.shape[1]):
            ax.text(j, i, f"{share[i, j]:.2f}", ha="center", va="center", fontsize=7,
                    color="w" if share[i, j] < 0.6 * share.max() else "k")
    fig.colorbar(im, ax=ax, label="strain-energy share")
    ax.set_title(title or "Contact participation per mode")
    return _save(fig, path)


def cutting_force(path, time_s, force_n, revolutions: int = 2, title: str = "") -> Path:
    """Cutting force on the workpiece over ``revolutions`` revolutions (the paper's Fig. 7)."""
    n = len(time_s)
    dt = time_s[1] - time_s[0]
    t = np.arange(n * revolutions) * dt
    f = np.tile(force_n, (revolutions, 1))
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for j, name in enumerate("xyz"):
        if np.any(f[:, j] != 0):
            ax.plot(t * 1e3, f[:, j], label=f"F_{name}")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("force on the workpiece (N)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "Milling force")
    return _save(fig, path)


def contact_motion(path, names, runs, revolutions: int = 2, title: str = "") -> Path:
    """Dynamic motion at each contact over two revolutions (the paper's Figs. 11-18).

    ``runs``: list of (label, time_s (n_t,), contact_displacement_m (n_t, n_c, 3))."""
    n_c = len(names)
    cols = 4
    rows = int(np.ceil(n_c / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), sharex=True, squeeze=False)
    for i in range(n_c):
        ax = axes[i // cols][i % cols]
        for label, t, d in runs:
            dt = t[1] - t[0]
            tt = np.arange(len(t) * revolutions) * dt * 1e3
            dd = np.tile(d[:, i, :], (revolutions, 1)) * 1e6
            line = ax.plot(tt, dd[:, 2], lw=1.2, label=f"{label} normal")[0]
            ax.plot(tt, np.hypot(dd[:, 0], dd[:, 1]), lw=0.8, ls="--", color=line.get_color(),
                    label=f"{label} |tangential|")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(names[i], fontsize=9)
        ax.grid(True, alpha=0.3)
        if i % cols == 0:
            ax.set_ylabel("displacement (um)")
        if i // cols == rows - 1:
            ax.set_xlabel("time (ms)")
    for j in range(n_c, rows * cols):
        axes[j // cols][j % cols].axis("off")
    axes[0][0].legend(fontsize=6)
    fig.suptitle(title or "Dynamic motion at the contacts (normal > 0: towards lift-off)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def stability_stems(path, names, margins, title: str = "") -> Path:
    """The paper's Figs. 9 and 10: one stem per contact of the lift-off (23a) and macro-slip
    (23b) left-hand sides, zero line marked; and the restraint load factor along the pass."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    xs = np.arange(1, len(names) + 1)
    for ax, values, label, scale in ((axes[0], margins.liftoff_m, "max Delta_z (um)", 1e6),
                                     (axes[1], margins.slip_n, "max |Q| - mu P (N)", 1.0)):
        v = np.nan_to_num(values * scale, nan=0.0)
        markers, stems, base = ax.stem(xs, v)
        colours = ["tab:red" if x > 0 else "tab:green" for x in v]
        markers.set_color("k")
        stems.set_color(colours)
        ax.axhline(0, color="k", lw=1)
        ax.set_xticks(xs, names)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("lift-off check (Fig. 9): above 0 lifts off", fontsize=9)
    axes[1].set_title("macro-slip check (Fig. 10): above 0 slips", fontsize=9)
    lam = margins.restraint_along_pass
    axes[2].plot(np.arange(1, len(lam) + 1), lam, "o-")
    axes[2].axhline(1, color="tab:red", lw=1)
    axes[2].set_xlabel("sampled tool position")
    axes[2].set_ylabel("restraint load factor")
    axes[2].set_title("restraint: below 1 the fixture cannot balance the load", fontsize=9)
    axes[2].grid(True, alpha=0.3)
    fig.suptitle(title or "Fixturing stability", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def convergence(path, res, title: str = "") -> Path:
    """Global best norm against iteration (the paper's Fig. 8)."""
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    it = np.arange(1, len(res.history_gbest_norm_n) + 1)
    ax.plot(it, res.history_gbest_norm_n, "o-", ms=3)
    unstable = ~res.history_gbest_stable
    if np.any(unstable):
        ax.plot(it[unstable], res.history_gbest_norm_n[unstable], "rx", label="best still unstable")
        ax.legend(fontsize=8)
    ax.set_xlabel("iteration" if res.method == "pso" else "grid refinement")
    ax.set_ylabel("||F_c|| of the global best (N)")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"Convergence ({res.method})", fontsize=10)
    ax.text(0.98, 0.95, f"F_c = [{', '.join(f'{f:.0f}' for f in res.clamp_forces_n)}] N", transform=ax.transAxes,
            ha="right", va="top", fontsize=9)
    return _save(fig, path)


def schedule(path, pass_index, forces, names, level, stable=None, title: str = "", steps=None, constant=None,
             lower_n=None, upper_n=None) -> Path:
    """The clamping schedule: each clamp's per-pass answer (thin), the step schedule (thick
    steps) and the constant forces (dashed), the norm of the answers, the optimiser's bounds
    (dotted) and the level boundaries (grey)."""
    pass_index, forces = np.asarray(pass_index), np.asarray(forces, float)
    fig, ax = plt.subplots(figsize=(11, 4.8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax.plot(pass_index, np.linalg.norm(forces, axis=1), color="0.35", lw=0.9, label="‖F‖ of the answers")
    for j, name in enumerate(names):
        c = colors[j % len(colors)]
        ax.plot(pass_index, forces[:, j], color=c, lw=0.8, alpha=0.8, label=f"{name}: per-pass answer")
        if steps is not None:
            ax.step(pass_index, steps[:, j], where="mid", color=c, lw=2.2, label=f"{name}: step schedule")
        if constant is not None:
            ax.axhline(constant[j], color=c, lw=1.2, ls="--", label=f"{name}: constant {constant[j]:.0f} N")
    top = float(np.nanmax(np.r_[np.linalg.norm(forces, axis=1), [] if constant is None else np.ravel(constant),
                                [] if steps is None else np.ravel(steps)]))
    if lower_n is not None:
        for lo in sorted(set(np.round(np.asarray(lower_n, float), 6))):
            ax.axhline(lo, color="k", lw=0.9, ls=":", label=f"optimiser lower bound {lo:.0f} N")
    if upper_n is not None:
        for hi in sorted(set(np.round(np.asarray(upper_n, float), 6))):
            if hi <= 1.3 * top:
                ax.axhline(hi, color="k", lw=0.9, ls="-.", label=f"upper bound {hi:.0f} N")
    if stable is not None and np.any(~np.asarray(stable)):
        bad = ~np.asarray(stable)
        ax.plot(pass_index[bad], forces[bad].max(axis=1), "rx", label="no stable forces found")
    level = np.asarray(level)
    for b in pass_index[1:][level[1:] != level[:-1]]:
        ax.axvline(b - 0.5, color="0.88", lw=0.6, zorder=0)
    ax.set_xlabel("pass (grey lines: level boundaries)")
    ax.set_ylabel("clamp force (N)")
    ax.set_xlim(pass_index.min() - 0.5, pass_index.max() + 0.5)
    ax.set_ylim(0, 1.08 * top)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.set_title(title or "Clamping schedule", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def nonlinear(path, names, result, title: str = "") -> Path:
    """Nonlinear check at one position: per-revolution min/max normal force of every contact
    and the drift of the mean position over the revolutions."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    rev = np.arange(1, result.min_normal_force_per_rev_n.shape[0] + 1)
    for i, name in enumerate(names):
        line = axes[0].plot(rev, result.min_normal_force_per_rev_n[:, i], "-", lw=1.2, label=name)[0]
        axes[0].plot(rev, result.max_normal_force_per_rev_n[:, i], ":", lw=0.8, color=line.get_color())
    axes[0].axhline(0, color="k", lw=0.8)
    axes[0].set_yscale("symlog", linthresh=10.0)
    axes[0].set_xlabel("revolution")
    axes[0].set_ylabel("normal force, min (solid) / max (dotted) (N)")
    axes[0].legend(fontsize=7, ncol=2)
    axes[0].grid(True, alpha=0.3)
    mean = result.mean_position
    for j, lab in enumerate(("u_x", "u_y", "u_z")):
        axes[1].plot(rev, (mean[:, j] - mean[0, j]) * 1e6, label=lab)
    axes[1].set_xlabel("revolution")
    axes[1].set_ylabel("mean position - first revolution (um)")
    axes[1].legend(fontsize=8)
    axes[1].grid(True, alpha=0.3)
    fig.suptitle(title or "Nonlinear contact simulation", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def lobes(path, speeds_rpm, curves, operating_rpm: float, operating_depth_m: float, mode_speeds_rpm=(),
          title: str = "") -> Path:
    """Stability lobes (critical axial depth against spindle speed) with the operating point
    and the spindle speeds whose tooth-passing frequency equals a fixture mode."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for label, (depth, kind) in curves.items():
        d = np.where(np.isfinite(depth), depth, np.nan) * 1e3
        line = ax.plot(speeds_rpm, d, lw=1.3, label=label)[0]
        flip = np.array([k == "flip" for k in kind])
        if np.any(flip):
            ax.plot(np.asarray(speeds_rpm)[flip], d[flip], ".", ms=3, color=line.get_color())
    ax.plot([operating_rpm], [operating_depth_m * 1e3], "r*", ms=12, label="operating point")
    for n in mode_speeds_rpm:
        if speeds_rpm[0] <= n <= speeds_rpm[-1]:
            ax.axvline(n, color="0.6", lw=0.7, ls="--")
    ax.set_xlabel("spindle speed (rpm)  (dashed: tooth frequency = a fixture mode; dots: flip boundary)")
    ax.set_ylabel("critical axial depth (mm)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "Stability lobes", fontsize=10)
    return _save(fig, path)
