"""``toolpath``: the tool path a case is evaluated on, its passes and the in-process workpiece
(docs/model.md Sections 9.5 and 9.6); the stripe generator written as G-code.

Computes no forces on the fixture: the pass start and end points of every pass, the removed
volume before each, and at the chosen pass the sampled positions with the cutter's
engagement (entry and exit angles of every arc, axial depth, feed per tooth) and the height
map of the in-process workpiece at its start.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.io import results
from clampopt.model.case import Case
from clampopt.registry import PASS_SOURCES
from clampopt.runs._common import OptionError, plot_base, resolve_pass
from clampopt.toolpath.source import PassSamples
from clampopt.toolpath.stripes import stripe_program
from clampopt.toolpath.zmap import ZMap

#: cell size of the height map drawn for the stripe generator (its removal is exact boxes)
STRIPE_MAP_CELL_M = 1e-3


@dataclass(frozen=True)
class ToolpathRun:
    """Every pass's start and end, and one pass in detail."""

    case: Case
    pass_index: int
    pass_start_m: np.ndarray  # (n_pass, 3) tool tip at the pass start
    pass_end_m: np.ndarray  # (n_pass, 3)
    pass_level: np.ndarray  # (n_pass,) Z level, 1 = the highest
    removed_volume_m3: np.ndarray  # (n_pass + 1,) before each pass, and after the last
    samples: PassSamples  # the chosen pass
    height_map_m: np.ndarray  # (nx, ny) material height at the chosen pass's start
    map_x_m: np.ndarray  # (nx,) cell centres
    map_y_m: np.ndarray  # (ny,)

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.default_path(self.case, self.pass_index, "toolpath", results_dir)

    def arc_angles_rad(self) -> np.ndarray:
        """(n_pos, n_arcs_max, 2) entry and exit angle of each engaged arc, nan-padded."""
        eng = self.samples.engagement
        width = max([1] + [e.arcs_rad.shape[0] for e in eng])
        out = np.full((len(eng), width, 2), np.nan)
        for i, e in enumerate(eng):
            out[i, :e.arcs_rad.shape[0]] = e.arcs_rad
        return out

    def write(self, path: str | Path) -> Path:
        """``toolpath.h5``: ``/toolpath`` (docs/hdf5.md)."""
        s = self.samples
        with results.result_file(path, self.case, "toolpath", self.pass_index) as f:
            g = f.create_group("toolpath")
            g.attrs["source"] = self.case.tool_path.source
            put = results.put
            put(g, "pass_index", np.arange(1, len(self.pass_level) + 1), "1", "every pass of the tool path")
            put(g, "pass_start_m", self.pass_start_m, "m", "tool tip at the start of each pass, workpiece frame")
            put(g, "pass_end_m", self.pass_end_m, "m", "tool tip at the end of each pass")
            put(g, "pass_level", self.pass_level, "1", "Z level of each pass, 1 = the highest")
            put(g, "removed_volume_m3", self.removed_volume_m3, "m^3",
                "material removed before each pass (last entry: after the last pass)")
            p = g.create_group("pass")
            p.attrs["pass_index"] = self.pass_index
            put(p, "path_m", s.path_m, "m", "position along the pass (stripes: cut-front coordinate)")
            put(p, "tool_point_m", s.tool_point_m, "m", "cutting point (tool axis, mid axial depth)")
            put(p, "frame", s.frames, "1", "pass frame rows x_p (feed), y_p, z_p (spindle axis) per position")
            put(p, "arc_angles_rad", self.arc_angles_rad(), "rad",
                "entry and exit tooth angle of each engaged arc (nan: no further arc), from +y_p towards +x_p")
            put(p, "immersion_rad", np.array([e.immersion_rad for e in s.engagement]), "rad", "total engaged angle")
            put(p, "axial_depth_m", np.array([e.axial_depth_m for e in s.engagement]), "m", "axial depth of cut")
            put(p, "feed_per_tooth_m", np.array([e.feed_per_tooth_m for e in s.engagement]), "m", "feed per tooth")
            put(p, "mass_kg", np.array([m.mass_kg for m in s.masses]), "kg", "in-process workpiece at each position")
            put(p, "removed_volume_fraction", np.array([m.removed_volume_fraction for m in s.masses]), "1",
                "of the block")
            w = g.create_group("workpiece")
            put(w, "height_m", self.height_map_m, "m", "material height over each cell at the pass start")
            put(w, "x_m", self.map_x_m, "m", "cell centres")
            put(w, "y_m", self.map_y_m, "m", "cell centres")
        return Path(path)

    def plot(self, path: str | Path) -> list[Path]:
        """``toolpath.png``: the passes in plan, the height map with the chosen pass, its engagement."""
        from clampopt.io.plots.toolpath import toolpath_figure

        out = plot_base(path, "toolpath.h5").with_suffix(".png")
        return [toolpath_figure(out, self, title=f"{self.case.stem}: tool path, pass {self.pass_index} of "
                                                 f"{len(self.pass_level)}")]


def _stripe_height_map(case: Case, pass_index: int):
    """The stripe generator's material height at the start of a pass, on a 1 mm grid (exact boxes)."""
    wp = case.workpiece
    zm = ZMap.of_block(wp.block, STRIPE_MAP_CELL_M)
    x, y = zm.cell_centres_m()
    h = zm.height_m
    for box in wp.tool_path.removed_boxes(pass_index):
        ix = (x >= box.lower_m[0]) & (x <= box.upper_m[0])
        iy = (y >= box.lower_m[1]) & (y <= box.upper_m[1])
        h[np.ix_(ix, iy)] = np.minimum(h[np.ix_(ix, iy)], box.lower_m[2])
    return h, x, y


def _pass_ends(case: Case):
    tp, wp = case.tool_path, case.workpiece
    n = tp.n_passes
    if tp.source == "stripes":
        start, end = tp.pass_start_end_m()
        depth = [min(case.cutting.axial_depth_m, float(tp.stripe_box(k).size_m[2])) / 2 for k in range(1, n + 1)]
        a = np.array([tp.tool_point_m(k, start) - [0, 0, d] for k, d in zip(range(1, n + 1), depth)])
        b = np.array([tp.tool_point_m(k, end) - [0, 0, d] for k, d in zip(range(1, n + 1), depth)])
        removed = [wp.at_pass(k).removed_volume_fraction for k in range(1, n + 1)]
        removed.append(wp.after_all_passes().removed_volume_fraction)
        return a, b, np.array(removed) * wp.block.volume_m3
    segs = tp.index.segments
    a = np.array([segs[p.cutting[0]][1:4] for p in tp.passes])
    b = np.array([segs[p.cutting[-1]][4:7] for p in tp.passes])
    cum = np.concatenate([[0.0], np.cumsum(tp.move_moments[:, 0])])
    removed = [cum[p.first_move] for p in tp.passes] + [cum[-1]]
    return a, b, np.array(removed)


def run_toolpath(case: Case, pass_index: int | str = 1) -> ToolpathRun:
    """The passes of ``case``'s tool path and pass ``pass_index`` in detail (no forces)."""
    k = resolve_pass(case, pass_index)
    tp = case.tool_path
    samples = PASS_SOURCES.get(tp.source)(case, k, case.analysis.sample_spacing_m)
    if tp.source == "stripes":
        h, x, y = _stripe_height_map(case, k)
    else:
        zm = tp.zmap_at_pass(k)
        h = zm.height_m
        x, y = zm.cell_centres_m()
    a, b, removed = _pass_ends(case)
    levels = np.array([tp.level_and_stripe(j)[0] for j in range(1, tp.n_passes + 1)])
    return ToolpathRun(case, k, a, b, levels, removed, samples, h, x, y)


def export_gcode(case: Case) -> str:
    """The stripe generator's tool path of ``case`` as a G-code program
    (:func:`clampopt.toolpath.stripes.stripe_program`); :class:`OptionError` for a case whose
    tool path is already a program."""
    if case.tool_path.source != "stripes":
        raise OptionError(f"--gcode writes the stripe generator's tool path as G-code; this configuration's tool "
                          f"path is the program {case.tool_path.program_path}")
    return stripe_program(case)


__all__ = ["ToolpathRun", "export_gcode", "run_toolpath"]
