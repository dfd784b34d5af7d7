"""Engagement of the cutter from the in-process workpiece (docs/model.md Section 9.5).

At a tool position the material the cutter meets is the block minus the swept volume of
every move before it, the current one up to the position: this is queried exactly (the
closed-form cover of each earlier segment, :func:`clampopt.kernels.dexel.material_top`,
through a bucket index of the segments), not on the Z-map's cells, so entry and exit angles do
not depend on the Z-map's resolution. The rim's half that advances into the material
(tooth angles ``0..pi`` of the pass frame) is sampled and the changes refined by bisection
(:func:`clampopt.kernels.dexel.engagement`); the axial depth is the deepest material over the
engaged arcs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clampopt.kernels.dexel import engagement as engagement_kernel
from clampopt.model.geometry import Box
from clampopt.toolpath.source import Engagement

#: rim samples over the half turn 0..pi (a run of one sample at 0 or pi is a touched wall)
RIM_SAMPLES = 361
#: material thinner than this above the tip is not cut (m)
MIN_DEPTH_M = 1e-6
MAX_ARCS = 16
BUCKET_M = 0.005
NO_SEGMENT = np.full(12, -1.0)


def sub_segment(seg: np.ndarray, u0: float, u1: float) -> np.ndarray:
    """The part ``u0..u1`` (fractions of the parameter) of a segment row."""
    out = seg.copy()
    z0, z1 = seg[3], seg[6]
    out[3], out[6] = z0 + u0 * (z1 - z0), z0 + u1 * (z1 - z0)
    if seg[0] == 0.0:
        for i, j in ((1, 4), (2, 5)):
            out[i], out[j] = seg[i] + u0 * (seg[j] - seg[i]), seg[i] + u1 * (seg[j] - seg[i])
    else:
        a0 = seg[10] + u0 * seg[11]
        a1 = seg[10] + u1 * seg[11]
        out[10], out[11] = a0, a1 - a0
        out[1], out[2] = seg[7] + seg[9] * math.cos(a0), seg[8] + seg[9] * math.sin(a0)
        out[4], out[5] = seg[7] + seg[9] * math.cos(a1), seg[8] + seg[9] * math.sin(a1)
    return out


def point_and_tangent(seg: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Tip position (3,) and XY unit tangent (2,) (zeros for a plunge) at parameter ``u``."""
    z = seg[3] + u * (seg[6] - seg[3])
    if seg[0] == 0.0:
        p = np.array([seg[1] + u * (seg[4] - seg[1]), seg[2] + u * (seg[5] - seg[2]), z])
        t = np.array([seg[4] - seg[1], seg[5] - seg[2]])
    else:
        a = seg[10] + u * seg[11]
        p = np.array([seg[7] + seg[9] * math.cos(a), seg[8] + seg[9] * math.sin(a), z])
        t = np.sign(seg[11]) * np.array([-math.sin(a), math.cos(a)])
    n = float(np.linalg.norm(t))
    return p, (t / n if n > 1e-12 else np.zeros(2))


@dataclass(frozen=True)
class SegmentIndex:
    """The cutting segments of a program in order, bucketed by the XY area their cut can reach."""

    segments: np.ndarray  # (n, 12)
    bucket_start: np.ndarray  # (n_buckets + 1,)
    bucket_items: np.ndarray  # segment ids, ascending within a bucket
    index: np.ndarray  # (x_lo, y_lo, size, nbx, nby)

    @classmethod
    def build(cls, segments: np.ndarray, block: Box, tool_radius_m: float, bucket_m: float = BUCKET_M):
        segs = np.ascontiguousarray(segments, float).reshape(-1, 12)
        lo, hi = block.lower_m[:2], block.upper_m[:2]
        nb = np.maximum(np.ceil((hi - lo) / bucket_m).astype(int), 1)
        lists: list[list[int]] = [[] for _ in range(int(nb[0] * nb[1]))]
        for k, s in enumerate(segs):
            if s[0] == 0.0:
                b0 = np.minimum(s[1:3], s[4:6])
                b1 = np.maximum(s[1:3], s[4:6])
            else:
                b0, b1 = s[7:9] - s[9], s[7:9] + s[9]
            i0 = np.clip(np.floor((b0 - tool_radius_m - lo) / bucket_m).astype(int), 0, nb - 1)
            i1 = np.clip(np.floor((b1 + tool_radius_m - lo) / bucket_m).astype(int), 0, nb - 1)
            if np.any(b1 + tool_radius_m < lo) or np.any(b0 - tool_radius_m > hi):
                continue
            for i in range(i0[0], i1[0] + 1):
                for j in range(i0[1], i1[1] + 1):
                    lists[i * nb[1] + j].append(k)
        start = np.zeros(len(lists) + 1, np.int64)
        start[1:] = np.cumsum([len(x) for x in lists])
        items = np.array([k for x in lists for k in x], np.int64)
        return cls(segs, start, items, np.array([lo[0], lo[1], bucket_m, nb[0], nb[1]], float))


def engagement_at(index: SegmentIndex, position: int, u: float, frame: np.ndarray, block: Box,
                  tool_radius_m: float, feed_per_tooth_m: float) -> Engagement:
    """Engagement at parameter ``u`` of cutting segment ``position`` of ``index`` with the pass
    frame rows ``frame`` (3, 3): the material left by segments ``0..position-1`` and by this
    one up to ``u``."""
    seg = index.segments[position]
    tip, _ = point_and_tangent(seg, u)
    extra = sub_segment(seg, 0.0, u) if u > 0 else NO_SEGMENT
    arcs = np.zeros((MAX_ARCS, 2))
    box = np.array([block.lower_m[0], block.lower_m[1], block.upper_m[0], block.upper_m[1], block.lower_m[2]])
    n, depth = engagement_kernel(tip, np.ascontiguousarray(frame[0, :2]), np.ascontiguousarray(frame[1, :2]),
                                 index.segments, int(position), extra, index.bucket_start, index.bucket_items,
                                 index.index, float(tool_radius_m), float(block.upper_m[2]), box, RIM_SAMPLES,
                                 MIN_DEPTH_M, arcs)
    return Engagement(arcs[:n].copy(), float(depth) if n else 0.0, float(feed_per_tooth_m))
