"""The figure of `clampopt static`: contact forces against the friction and yield limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.io.plots.style import FAILS, _figure, _legend_right, _save, _title

#: a log force axis when a yield mark lies more than this factor above the largest force
LOG_AXIS_RATIO = 5.0
#: decades shown on a log force axis (its floor)
LOG_AXIS_DECADES = 4


def static_forces(path, names, normal_force_n, tangential_force_n, friction_coefficient, yield_force_n,
                  headline: str = "Static contact forces", zero_preload=None) -> Path:
    """Per-contact normal force ``P``, tangential force ``|Q|`` and friction limit ``μP``
    (docs/model.md Section 3.4), with the yield limit ``P_y`` of eq. (21) as a reference
    mark. A linear axis in N while the marks are within ``LOG_AXIS_RATIO`` of the largest force
    (every bar readable, a contact without preload shows as such); a log axis when a mark is
    further above (flat pads: ``P_y`` 55-87 kN against forces of a few kN would flatten every
    bar), its floor ``LOG_AXIS_DECADES`` decades below the top so that a contact without preload
    does not drive it to 10⁻⁶ N (it is labelled instead)."""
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
    forces_top = max(p.max(initial=0), q.max(initial=0), mu_p.max(initial=0))
    finite_py = p_y[np.isfinite(p_y)]
    log_axis = forces_top > 0 and finite_py.size > 0 and finite_py.max() > LOG_AXIS_RATIO * forces_top
    top = max(forces_top, finite_py.max(initial=0)) * (2.0 if log_axis else 1.12) or 1.0
    bottom = top * 10.0 ** -LOG_AXIS_DECADES if log_axis else 0.0
    if zero_preload is not None:
        for i in np.flatnonzero(np.asarray(zero_preload, bool)):
            ax.text(xs[i], bottom * 2 if log_axis else 0.03 * top, "no preload", rotation=90, ha="center",
                    va="bottom", fontsize=8, color=FAILS)
    ax.set_xticks(xs, names)
    ax.set_xlabel("contact")
    ax.set_ylabel("force (N)")
    if log_axis:
        ax.set_yscale("log")
        ax.set_ylabel("force, log scale (N)")
    ax.set_ylim(bottom, top)
    ax.grid(True, axis="y", alpha=0.3)
    _legend_right(ax)
    over = [n for n, pi, pyi in zip(names, p, p_y) if pi > pyi]
    note = (f"{len(over)} of {len(names)} contacts above their yield limit P_y"
            + (f" (P/P_y up to {np.max(p / p_y):.1f})" if over else "")
            + (f"; {int(np.sum(at_limit & (p > 0)))} on the friction limit" if np.any(at_limit & (p > 0)) else ""))
    _title(fig, headline, note)
    return _save(fig, path)
