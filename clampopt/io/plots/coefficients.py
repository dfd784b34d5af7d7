"""The figure of `clampopt fit-coefficients`: mean force against feed per tooth, measured and
regressed, per direction."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.io.plots.style import _figure, _save


def regression(path, fit) -> Path:
    c_mm = fit.table.feed_per_tooth_m * 1e3
    fig, axes = _figure(figsize=(6.0, 3.8))
    ax = axes[0, 0]
    order = np.argsort(c_mm)
    for j, axis in enumerate("xyz"):
        f = fit.table.force_n[:, j]
        if not np.all(np.isfinite(f)):
            continue
        ax.plot(c_mm, f, f"C{j}o", ms=4, label=f"F_{axis} measured")
        ax.plot(c_mm[order], fit.predicted_n[order, j], f"C{j}-", lw=1,
                label=f"F_{axis} regression (R² {fit.r_squared[axis]:.4f})")
    ax.set_xlabel("feed per tooth (mm)")
    ax.set_ylabel("mean force on the tool (N)")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.legend(fontsize=7)
    return _save(fig, path)
