"""The figure of `clampopt static`: contact forces against the friction and yield limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.io.plots.style import FAILS, _figure, _legend_right, _save, _title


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
