"""The house style of every figure: plots written next to the result files (matplotlib, no screen needed).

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

from pathlib import Path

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

