"""Plots written next to the result files (matplotlib, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .results import atomic_path  # noqa: E402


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
