"""The figure of `clampopt toolpath` (``toolpath.png``): a tool path's passes in plan, the in-process workpiece at a pass (height
map) with that pass's path, and the cutter's engagement along it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clampopt.io.plots.style import _save, plt


def toolpath_figure(path: str | Path, run, title: str = "") -> Path:
    """Four panels: passes (start -> end, coloured by level), height map at the pass start with
    the pass's sampled path, entry/exit angles and axial depth along the pass."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 10))
    ax = axes[0, 0]
    levels = run.pass_level
    cmap = plt.get_cmap("viridis")
    top = max(int(levels.max()), 1)
    tp = run.case.tool_path
    if tp.source == "stripes":
        for a, b, lv in zip(run.pass_start_m, run.pass_end_m, levels):
            ax.plot([a[0] * 1e3, b[0] * 1e3], [a[1] * 1e3, b[1] * 1e3], color=cmap((lv - 1) / max(top - 1, 1)),
                    lw=0.6)
    else:  # every cutting move of the program, arcs as polylines
        for p, lv in zip(tp.passes, levels):
            xy = np.concatenate([_polyline(tp.index.segments[c]) for c in p.cutting])
            ax.plot(xy[:, 0] * 1e3, xy[:, 1] * 1e3, color=cmap((lv - 1) / max(top - 1, 1)), lw=0.5)
    pts = run.samples.tool_point_m * 1e3
    line = pass_line_m(run) * 1e3  # the path itself: a helix or an arc is not its samples' polygon
    ax.plot(line[:, 0], line[:, 1], "r-", lw=1.5, label=f"pass {run.pass_index}")
    ax.plot(pts[:, 0], pts[:, 1], "r.", ms=3, label="its sampled positions")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{len(levels)} passes (colour: level 1..{top})")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[0, 1]
    h = run.height_map_m.T * 1e3
    ext = [run.map_x_m[0] * 1e3, run.map_x_m[-1] * 1e3, run.map_y_m[0] * 1e3, run.map_y_m[-1] * 1e3]
    im = ax.imshow(h, origin="lower", extent=ext, cmap="terrain", aspect="equal")
    fig.colorbar(im, ax=ax, label="material height z (mm)")
    ax.plot(line[:, 0], line[:, 1], "r-", lw=1.0)
    ax.set_xlabel("x (mm)")
    ax.set_title(f"in-process workpiece at the start of pass {run.pass_index}")
    s = run.samples.path_m * 1e3
    ax = axes[1, 0]
    arcs = np.degrees(run.arc_angles_rad())
    for j in range(arcs.shape[1]):
        ax.plot(s, arcs[:, j, 0], "b.", ms=3, label="entry" if j == 0 else None)
        ax.plot(s, arcs[:, j, 1], "r.", ms=3, label="exit" if j == 0 else None)
    ax.set_ylim(-5, 185)
    ax.set_xlabel("position along the pass (mm)")
    ax.set_ylabel("tooth angle (deg, from +y_p towards the feed)")
    ax.set_title("engaged arcs")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(s, [e.axial_depth_m * 1e3 for e in run.samples.engagement], "k-")
    ax.set_xlabel("position along the pass (mm)")
    ax.set_ylabel("axial depth of cut (mm)")
    ax.set_title("axial depth")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def pass_line_m(run) -> np.ndarray:
    """XY points (m) of the pass as cut: a program's pass through its segments (arcs and helices
    every 10 degrees, :func:`_polyline`), not the polygon of its sampled positions; a stripe is
    straight, its sampled positions are the line."""
    tp = run.case.tool_path
    if tp.source == "stripes":
        return np.asarray(run.samples.tool_point_m)[:, :2]
    p = tp.passes[run.pass_index - 1]
    return np.concatenate([_polyline(tp.index.segments[c]) for c in p.cutting])


def _polyline(seg) -> np.ndarray:
    """XY points (m) along a segment row: its ends, an arc every 10 degrees."""
    if seg[0] == 0.0:
        return np.array([seg[1:3], seg[4:6]])
    n = max(2, int(np.ceil(abs(seg[11]) / np.radians(10))) + 1)
    a = seg[10] + np.linspace(0.0, seg[11], n)
    return np.stack([seg[7] + seg[9] * np.cos(a), seg[8] + seg[9] * np.sin(a)], axis=1)
