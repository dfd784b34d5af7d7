"""A G-code program as a tool-path source: its moves on the in-process workpiece, split into
passes and sampled for the model (docs/model.md Section 9.5).

A **pass** is a feed move (G1/G2/G3) that removes material, consecutive collinear straight
moves merged; a plunge (a feed move without XY motion) joins the pass it enters. With
``passes: levels`` the material-removing feed moves at one Z level, from the helical, ramped
or plunging entry that descends to it (moves whose Z changes join the level that follows)
up to the next level, are one pass. Rapid moves must not cut (a rapid
into the material is a collision and refused, naming its line).

Pass ``k`` is evaluated at positions spaced at most ``analysis.sample_spacing_mm`` along its
path (start and end included; plunges are not sampled: the flank-cutting force model does not
describe end cutting). At each position: the in-process workpiece (the Z-map after every move
before it, :mod:`clampopt.toolpath.zmap`), the pass frame from the path's tangent and the
spindle's sense (:func:`clampopt.toolpath.source.pass_frame_rows`), the engagement from the
exact material left (:mod:`clampopt.toolpath.engagement`) and the feed per tooth from the
program's F and S.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clampopt.kernels.dexel import KIND_ARC, KIND_LINE
from clampopt.model.geometry import Box, MassProperties, Workpiece
from clampopt.model.removal import RemovedHeightField
from clampopt.registry import PASS_SOURCES
from clampopt.toolpath.engagement import SegmentIndex, engagement_at, point_and_tangent, sub_segment
from clampopt.toolpath.gcode import GcodeError, Move, Program, parse_program
from clampopt.toolpath.source import Engagement, PassSamples, pass_frame_rows, static_knots
from clampopt.toolpath.zmap import N_MOMENTS, ZMap, mass_properties

MM = 1e-3
#: a rapid move removing more than this is a collision (m^3; 0.001 mm^3)
RAPID_CUT_TOLERANCE_M3 = 1e-12
#: a feed move removing more than this cuts (m^3)
CUT_TOLERANCE_M3 = 1e-12
COLLINEAR_TOL = 1e-9
LEVEL_TOL_M = 1e-6
REMOVAL_MEMO_SIZE = 4


def segment_row(move: Move, zero_mm) -> np.ndarray:
    """A move (program mm) as a segment row (SI, workpiece frame; :mod:`clampopt.kernels.dexel`)."""
    z0 = np.asarray(zero_mm, float)
    p0 = (move.start_mm + z0) * MM
    p1 = (move.end_mm + z0) * MM
    row = np.zeros(12)
    row[1:4], row[4:7] = p0, p1
    if move.kind == "arc":
        row[0] = KIND_ARC
        row[7:9] = (move.center_mm + z0[:2]) * MM
        row[9] = move.radius_mm * MM
        row[10] = move.start_angle_rad
        row[11] = move.sweep_rad
    else:
        row[0] = KIND_LINE
    return row


def segment_extent(row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lower, upper) of the tip's path of a segment (arcs: their extreme points)."""
    pts = [row[1:4], row[4:7]]
    if row[0] == KIND_ARC:
        a0, sw = row[10], row[11]
        lo_a, hi_a = min(a0, a0 + sw), max(a0, a0 + sw)
        for k in range(int(math.floor(lo_a / (math.pi / 2))), int(math.ceil(hi_a / (math.pi / 2))) + 1):
            a = k * math.pi / 2
            if lo_a <= a <= hi_a:
                pts.append(np.array([row[7] + row[9] * math.cos(a), row[8] + row[9] * math.sin(a), row[3]]))
    p = np.array(pts)
    return p.min(axis=0), p.max(axis=0)


@dataclass(frozen=True)
class GcodePass:
    """One pass: the program's cutting moves it holds (indices into the cutting list)."""

    cutting: tuple[int, ...]
    z_m: float  # lowest tip height
    first_move: int  # index into the program's moves
    lines: tuple[int, int]  # first and last program line


@dataclass
class GcodeToolPath:
    """A program read, checked against the block and the machine-safe box, and split into passes."""

    program_path: str
    program_sha256: str
    program: Program
    block: Box
    tool_radius_m: float
    flutes: int
    spindle_speed_rpm: float
    resolution_m: float
    passes_mode: str
    rows: np.ndarray  # (n_moves, 12) every move
    move_moments: np.ndarray  # (n_moves, 13) removed by each move in program order
    cutting_moves: np.ndarray  # program move index of each cutting segment
    index: SegmentIndex
    passes: tuple[GcodePass, ...]
    levels_z_m: tuple[float, ...] = field(default=())
    #: removed_before's last results by pass (a Z-map replay is 0.4 s on the 1950-move pocket
    #: program, and a pass's reduction key, mesh and wall planes each ask for it)
    _removal_memo: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False, compare=False)
    #: the finished part (every move cut), kept from the build's own replay
    finished_part: RemovedHeightField | None = field(default=None, repr=False, compare=False)

    source = "gcode"

    # ----------------------------------------------------------------- the common interface
    @property
    def n_passes(self) -> int:
        return len(self.passes)

    @property
    def n_levels(self) -> int:
        return len(self.levels_z_m)

    @property
    def n_stripes(self) -> int:
        """Passes per level when every level has as many (the plots mark level boundaries),
        else the pass count (no boundary drawn)."""
        counts = {sum(1 for p in self.passes if abs(p.z_m - z) <= LEVEL_TOL_M) for z in self.levels_z_m}
        return counts.pop() if len(counts) == 1 else self.n_passes

    def level_and_stripe(self, pass_index: int) -> tuple[int, int]:
        """Pass ``k`` -> (its Z level, 1 = the highest; its rank within the level), 1-based."""
        if not 1 <= pass_index <= self.n_passes:
            raise ValueError(f"pass {pass_index} outside 1..{self.n_passes}")
        p = self.passes[pass_index - 1]
        level = 1 + sum(z > p.z_m + LEVEL_TOL_M for z in self.levels_z_m)
        rank = sum(1 for q in self.passes[:pass_index] if abs(q.z_m - p.z_m) <= LEVEL_TOL_M)
        return level, rank

    def pass_label(self, pass_index: int) -> str:
        """Where pass ``k`` lies, for titles and tables: a program has levels but no stripes,
        ``'level 3'`` (``passes: levels``, one pass a level) or ``'level 3, cut 2 of the level'``."""
        level, rank = self.level_and_stripe(pass_index)
        return f"level {level}" if self.passes_mode == "levels" else f"level {level}, cut {rank} of the level"

    def description(self) -> str:
        return (f"G-code program {self.program_path} ({len(self.program.moves)} moves; passes: {self.passes_mode}, "
                f"Z-map cells {self.resolution_m * 1e3:g} mm)")

    # ----------------------------------------------------------------- material
    def removed_moments_before(self, move_index: int) -> np.ndarray:
        return self.move_moments[:move_index].sum(axis=0)

    def zmap_before(self, move_index: int) -> ZMap:
        """The in-process workpiece before program move ``move_index``."""
        zm = ZMap.of_block(self.block, self.resolution_m)
        for k in range(move_index):
            if self.move_moments[k, 0] > 0:
                zm.cut(self.rows[k], self.tool_radius_m)
        return zm

    def removed_before(self, pass_index: int) -> RemovedHeightField:
        """The material removed before pass ``k`` as the FE mesh sees it (``n_passes + 1``: the
        finished part; :mod:`clampopt.model.removal`)."""
        if pass_index > self.n_passes and self.finished_part is not None:
            return self.finished_part
        memo = self._removal_memo
        if pass_index not in memo:
            memo[pass_index] = RemovedHeightField.of_zmap(self.zmap_before(self.pass_start_move(pass_index)))
            while len(memo) > REMOVAL_MEMO_SIZE:
                memo.popitem(last=False)
        memo.move_to_end(pass_index)
        return memo[pass_index]

    def zmap_at_pass(self, pass_index: int) -> ZMap:
        """The in-process workpiece at the start of pass ``k``, a copy to cut on (from
        :meth:`removed_before`'s memo: one replay of the program a pass)."""
        start = self.removed_before(pass_index)
        return ZMap(self.block, np.array(start.height_m), np.array(start.grid))

    def mesh_planes(self, pass_index: int) -> tuple[set, set, set]:
        """Grid-line coordinates per axis of the FE mesh at pass ``k``: the level floors and
        footprints of the material removed before pass ``k``, after it, and of the finished
        part (:meth:`~clampopt.model.removal.RemovedHeightField.planes`)."""
        out = (set(), set(), set())
        for k in sorted({pass_index, pass_index + 1, self.n_passes + 1}):
            for axis, planes in enumerate(self.removed_before(k).planes()):
                out[axis].update(planes)
        return out

    def pass_start_move(self, pass_index: int) -> int:
        return self.passes[pass_index - 1].first_move if pass_index <= self.n_passes else len(self.rows)

    # ----------------------------------------------------------------- sampling
    def pass_samples(self, pass_index: int, spacing_m: float, density_kg_per_m3: float) -> PassSamples:
        """The sampled positions of pass ``k`` (module docstring)."""
        p = self.passes[pass_index - 1]
        segs = [self.index.segments[c] for c in p.cutting]
        lengths = np.array([_xy_length(s) for s in segs])
        total = float(lengths.sum())
        ends = np.cumsum(lengths)
        n = max(2, math.ceil(total / spacing_m - 1e-9) + 1)
        path = np.linspace(0.0, total, n)
        zm = self.zmap_at_pass(pass_index)
        removed = self.removed_moments_before(p.first_move).copy()
        done_seg, done_u = 0, 0.0  # removal applied up to segment done_seg at parameter done_u
        points, masses, frames, engagements = [], [], [], []
        for s in path:
            k = int(min(np.searchsorted(ends, s - 1e-15), len(segs) - 1))
            while k < len(segs) - 1 and lengths[k] == 0.0:
                k += 1
            start = ends[k] - lengths[k]
            u = 0.0 if lengths[k] == 0 else float(np.clip((s - start) / lengths[k], 0.0, 1.0))
            # advance the Z-map to (k, u)
            while (done_seg, done_u) < (k, u):
                stop = u if done_seg == k else 1.0
                if stop > done_u:
                    removed += zm.cut(sub_segment(segs[done_seg], done_u, stop), self.tool_radius_m)
                if done_seg == k:
                    done_u = stop
                    break
                done_seg, done_u = done_seg + 1, 0.0
            tip, tangent = point_and_tangent(segs[k], u)
            move = self.program.moves[self.cutting_moves[p.cutting[k]]]
            cw = move.spindle == "cw"
            feed_tooth = move.feed_mm_per_min * MM / 60.0 / (self.flutes * self.spindle_speed_rpm / 60.0)
            if np.linalg.norm(tangent) == 0.0:
                frame = pass_frame_rows(_any_direction(segs, k), cw)
                eng = Engagement(np.zeros((0, 2)), 0.0, feed_tooth)
            else:
                frame = pass_frame_rows(tangent, cw)
                eng = engagement_at(self.index, p.cutting[k], u, frame, self.block, self.tool_radius_m, feed_tooth)
            point = tip.copy()
            point[2] += eng.axial_depth_m / 2.0
            points.append(point)
            masses.append(mass_properties(self.block, density_kg_per_m3, removed))
            frames.append(frame)
            engagements.append(eng)
        masses_t = tuple(masses)
        return PassSamples(path, np.array(points), masses_t, np.array(frames), tuple(engagements),
                           static_knots(masses_t))


def pass_length_m(tp: GcodeToolPath, pass_index: int) -> float:
    """The sampled (XY) path length of pass ``k``."""
    return float(sum(_xy_length(tp.index.segments[c]) for c in tp.passes[pass_index - 1].cutting))


def _xy_length(seg: np.ndarray) -> float:
    """Path length sampled along a segment: its XY length (a plunge: 0)."""
    if seg[0] == KIND_ARC:
        return abs(seg[11]) * seg[9]
    return float(np.hypot(seg[4] - seg[1], seg[5] - seg[2]))


def _any_direction(segs, k) -> np.ndarray:
    """A feed direction for a plunge: the next moving segment's, else +x."""
    for s in segs[k:]:
        _, t = point_and_tangent(s, 0.0)
        if np.linalg.norm(t) > 0:
            return t
    return np.array([1.0, 0.0])


@dataclass(frozen=True)
class GcodeWorkpiece(Workpiece):
    """The block, its density and a G-code tool path (:class:`GcodeToolPath`)."""

    def at_pass(self, pass_index: int, front_m: float | None = None) -> MassProperties:
        """Mass properties at the start of pass ``k`` (``front_m``: not used for programs; the
        positions inside a pass come with :meth:`GcodeToolPath.pass_samples`)."""
        if front_m is not None:
            raise ValueError("a G-code pass has no cut front: use its sampled positions")
        tp = self.tool_path
        return mass_properties(self.block, self.density_kg_per_m3,
                               tp.removed_moments_before(tp.pass_start_move(pass_index)))

    def after_all_passes(self) -> MassProperties:
        tp = self.tool_path
        return mass_properties(self.block, self.density_kg_per_m3, tp.move_moments.sum(axis=0))



@PASS_SOURCES.register("gcode", "a G-code program (tool_path_gcode: in the configuration)")
def gcode_pass_samples(case, pass_index: int, spacing_m: float) -> PassSamples:
    """The program's pass ``k`` sampled every ``spacing_m`` at most (:meth:`GcodeToolPath.pass_samples`)."""
    return case.tool_path.pass_samples(pass_index, spacing_m, case.workpiece.density_kg_per_m3)


# --------------------------------------------------------------------------- building


def _check_safe_box(rows, moves, safe_lower_m, safe_upper_m):
    for row, mv in zip(rows, moves):
        lo, hi = segment_extent(row)
        if np.any(lo < safe_lower_m - 1e-12) or np.any(hi > safe_upper_m + 1e-12):
            axis = int(np.argmax(np.maximum(safe_lower_m - lo, hi - safe_upper_m)))
            name = "XYZ"[axis]
            where = lo[axis] if lo[axis] < safe_lower_m[axis] else hi[axis]
            raise GcodeError(mv.line, mv.word,
                             f"the move reaches {name} = {where * 1e3:.3f} mm (workpiece frame), outside the "
                             f"machine-safe box {name} {safe_lower_m[axis] * 1e3:g}..{safe_upper_m[axis] * 1e3:g} mm "
                             "(gcode.safe_box_mm)")


def build_gcode_tool_path(path: Path, zero_mm, block: Box, tool_radius_m: float, flutes: int,
                          spindle_speed_rpm: float, resolution_m: float, passes_mode: str,
                          safe_lower_m, safe_upper_m, text: str | None = None) -> GcodeToolPath:
    """Read the program at ``path`` and check it (GcodeError naming the line, OSError when it
    cannot be read)."""
    if text is None:
        raw = path.read_bytes()
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise GcodeError(0, "", "the program is not UTF-8/ASCII text") from None
    program = parse_program(text)
    moves = program.moves
    if not moves:
        raise GcodeError(0, "", "the program has no motion (no G0/G1/G2/G3 move from a known position)")
    rows = np.array([segment_row(m, zero_mm) for m in moves])
    _check_safe_box(rows, moves, np.asarray(safe_lower_m, float), np.asarray(safe_upper_m, float))
    zm = ZMap.of_block(block, resolution_m)
    moments = np.zeros((len(moves), N_MOMENTS))
    for k, (row, mv) in enumerate(zip(rows, moves)):
        moments[k] = zm.cut(row, tool_radius_m)
        if moments[k, 0] > (RAPID_CUT_TOLERANCE_M3 if mv.kind == "rapid" else 0.0):
            if mv.kind == "rapid":
                raise GcodeError(mv.line, "G0", f"a rapid move cuts {moments[k, 0] * 1e9:.3f} mm^3 of material "
                                 "(collision): rapids must stay clear of the workpiece")
            if mv.spindle == "off":
                raise GcodeError(mv.line, mv.word, "a feed move cuts material with the spindle off (M3 or M4 before it)")
            if abs(mv.spindle_rpm - spindle_speed_rpm) > 1e-6 * spindle_speed_rpm:
                raise GcodeError(mv.line, f"S{mv.spindle_rpm:g}",
                                 f"the program cuts at S{mv.spindle_rpm:g} rpm but cutting.spindle_speed_rpm is "
                                 f"{spindle_speed_rpm:g}: one spindle speed, the configuration's, is supported")
    cutting_moves = np.array([k for k, m in enumerate(moves) if m.kind != "rapid"], int)
    index = SegmentIndex.build(rows[cutting_moves] if len(cutting_moves) else np.zeros((0, 12)), block,
                               tool_radius_m)
    passes = _split_passes(moves, rows, moments, cutting_moves, passes_mode)
    if not passes:
        raise GcodeError(0, "", "the program never cuts the workpiece (no feed move removes material from the "
                         "block: check gcode.program_zero_mm)")
    levels = tuple(sorted({round(p.z_m / LEVEL_TOL_M) * LEVEL_TOL_M for p in passes}, reverse=True))
    return GcodeToolPath(str(path), hashlib.sha256(text.encode()).hexdigest(), program, block, tool_radius_m,
                         flutes, spindle_speed_rpm, resolution_m, passes_mode, rows, moments, cutting_moves, index,
                         tuple(passes), levels, finished_part=RemovedHeightField.of_zmap(zm))


def _split_passes(moves, rows, moments, cutting_moves, mode: str) -> list[GcodePass]:
    position = {int(m): i for i, m in enumerate(cutting_moves)}
    passes: list[GcodePass] = []
    current: list[int] = []  # program move indices
    pending: list[int] = []  # plunges waiting for the pass they enter

    def close():
        if current:
            z = min(min(rows[m][3], rows[m][6]) for m in current)
            passes.append(GcodePass(tuple(position[m] for m in current), float(z), current[0],
                                    (moves[current[0]].line, moves[current[-1]].line)))
            current.clear()

    for k, mv in enumerate(moves):
        if mv.kind == "rapid" or moments[k, 0] <= CUT_TOLERANCE_M3:
            continue
        row = rows[k]
        entry = _is_plunge(row) or (mode == "levels" and abs(row[6] - row[3]) > LEVEL_TOL_M)
        if entry:  # plunges (and, by level, ramps and helices) enter the pass that follows
            pending.append(k)
            continue
        z = min(row[3], row[6])
        if mode == "levels":
            if current and abs(_level_of(rows, current) - z) > LEVEL_TOL_M:
                close()
        elif current and (pending or current[-1] != k - 1 or not _collinear(rows[current[-1]], row)):
            close()
        current.extend(pending)
        pending.clear()
        current.append(k)
    if pending:  # a final plunge alone is a pass of its own (not sampled: no XY motion)
        current.extend(pending)
    close()
    return [p for p in passes if any(_xy_len_row(rows[cutting_moves[c]]) > 0 for c in p.cutting)]


def _level_of(rows, moves) -> float:
    """The Z level of a pass's moves: the height of its moves at constant Z."""
    flat = [rows[m][3] for m in moves if abs(rows[m][6] - rows[m][3]) <= LEVEL_TOL_M and not _is_plunge(rows[m])]
    return min(flat) if flat else min(min(rows[m][3], rows[m][6]) for m in moves)


def _is_plunge(row) -> bool:
    return row[0] == KIND_LINE and math.hypot(row[4] - row[1], row[5] - row[2]) < 1e-12


def _xy_len_row(row) -> float:
    return abs(row[11]) * row[9] if row[0] == KIND_ARC else math.hypot(row[4] - row[1], row[5] - row[2])


def _collinear(a, b) -> bool:
    """Straight moves, ``b`` starting where ``a`` ends, along the same direction."""
    if a[0] != KIND_LINE or b[0] != KIND_LINE or np.linalg.norm(a[4:7] - b[1:4]) > 1e-9:
        return False
    da, db = a[4:7] - a[1:4], b[4:7] - b[1:4]
    na, nb = np.linalg.norm(da), np.linalg.norm(db)
    return na > 0 and nb > 0 and float(np.dot(da, db) / (na * nb)) > 1 - COLLINEAR_TOL
