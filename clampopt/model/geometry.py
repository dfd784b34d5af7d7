"""Workpiece geometry, pass numbering and exact mass properties (docs/model.md Section 9).

The workpiece is a rectangular block; the pocket is removed level by level from the top,
each level in stripes of one radial step. Pass ``k`` (1-based, level-major) is analysed on
the block with passes ``1..k-1`` removed plus the part of its own stripe already cut at the
current cut front. All removed pieces are disjoint axis-aligned boxes, so mass, centre of
mass and inertia follow in closed form (no mesh, no quadrature error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clampopt.model.box import Box  # noqa: F401  (re-exported: the geometry's box)
from clampopt.model.removal import RemovedBoxes

AXES = {"x": 0, "y": 1, "z": 2}


def box_moments(lower_m, upper_m):
    """Volume moments of boxes (vectorised over a leading axis).

    Returns ``(V, S1, S2)``: ``V = int dV``, ``S1 = int r dV`` (…,3) and
    ``S2 = int r r^T dV`` (…,3,3), all about the frame origin.
    """
    lo = np.asarray(lower_m, float)
    hi = np.asarray(upper_m, float)
    length = hi - lo
    m0 = length  # int dx per axis
    m1 = (hi**2 - lo**2) / 2.0  # int x dx
    m2 = (hi**3 - lo**3) / 3.0  # int x^2 dx
    vol = np.prod(m0, axis=-1)
    s1 = np.empty(lo.shape)
    s2 = np.empty(lo.shape + (3,))
    for i in range(3):
        others = [j for j in range(3) if j != i]
        s1[..., i] = m1[..., i] * m0[..., others[0]] * m0[..., others[1]]
        s2[..., i, i] = m2[..., i] * m0[..., others[0]] * m0[..., others[1]]
        for j in others:
            k = 3 - i - j
            s2[..., i, j] = m1[..., i] * m1[..., j] * m0[..., k]
    return vol, s1, s2


@dataclass(frozen=True)
class MassProperties:
    """Mass, centre of mass (workpiece frame) and inertia tensor about the centre of mass."""

    mass_kg: float
    center_of_mass_m: np.ndarray
    inertia_kg_m2: np.ndarray
    removed_volume_fraction: float


def mass_properties_from_moments(density_kg_per_m3, vol, s1, s2, initial_volume_m3) -> MassProperties:
    """Mass properties from volume moments about the origin: ``J = tr(S) I - S`` with
    ``S = rho (S2 - V c c^T)`` the second moment about the centre ``c = S1 / V``."""
    c = s1 / vol
    s = density_kg_per_m3 * (s2 - vol * np.outer(c, c))
    inertia = np.trace(s) * np.eye(3) - s
    return MassProperties(
        mass_kg=float(density_kg_per_m3 * vol),
        center_of_mass_m=c,
        inertia_kg_m2=0.5 * (inertia + inertia.T),
        removed_volume_fraction=float(1.0 - vol / initial_volume_m3),
    )


def _signed_axis(direction: str) -> tuple[int, float]:
    """'+x' -> (0, +1.0), '-y' -> (1, -1.0)."""
    return AXES[direction[1]], (1.0 if direction[0] == "+" else -1.0)


@dataclass(frozen=True)
class ToolPath:
    """A pocket milled level by level from its top, each level in parallel stripes.

    ``pass_direction`` ('+x', '-x', '+y', '-y') is the feed direction of every pass;
    ``stripe_direction`` (perpendicular to it) is the direction in which successive stripes
    of a level advance, i.e. the side where the uncut material lies.
    """

    pocket: Box
    depth_per_level_m: float
    radial_step_m: float
    pass_direction: str
    stripe_direction: str
    tool_radius_m: float
    axial_depth_m: float

    source = "stripes"  # the tool-path source (a G-code program: clampopt.toolpath.passes)

    def description(self) -> str:
        return f"{self.n_levels} levels x {self.n_stripes} stripes, level-major"

    @property
    def feed_axis(self) -> tuple[int, float]:
        return _signed_axis(self.pass_direction)

    @property
    def across_axis(self) -> tuple[int, float]:
        return _signed_axis(self.stripe_direction)

    @property
    def n_levels(self) -> int:
        return max(1, math.ceil(self.pocket.size_m[2] / self.depth_per_level_m - 1e-9))

    @property
    def n_stripes(self) -> int:
        axis, _ = self.across_axis
        return max(1, math.ceil(self.pocket.size_m[axis] / self.radial_step_m - 1e-9))

    @property
    def n_passes(self) -> int:
        return self.n_levels * self.n_stripes

    def level_and_stripe(self, pass_index: int) -> tuple[int, int]:
        """Pass ``k`` (1-based) -> (level, stripe), both 1-based, level-major."""
        if not 1 <= pass_index <= self.n_passes:
            raise ValueError(f"pass {pass_index} outside 1..{self.n_passes}")
        level = (pass_index - 1) // self.n_stripes + 1
        return level, pass_index - (level - 1) * self.n_stripes

    def pass_label(self, pass_index: int) -> str:
        """Where pass ``k`` lies, for titles and tables: ``'level 3, stripe 1'``."""
        level, stripe = self.level_and_stripe(pass_index)
        return f"level {level}, stripe {stripe}"

    def stripe_box(self, pass_index: int) -> Box:
        """The material removed by the whole of pass ``k``."""
        level, stripe = self.level_and_stripe(pass_index)
        lo = self.pocket.lower_m.copy()
        hi = self.pocket.upper_m.copy()
        z_top = self.pocket.upper_m[2]
        hi[2] = z_top - (level - 1) * self.depth_per_level_m
        lo[2] = max(self.pocket.lower_m[2], z_top - level * self.depth_per_level_m)
        axis, sign = self.across_axis
        if sign > 0:
            lo[axis] = self.pocket.lower_m[axis] + (stripe - 1) * self.radial_step_m
            hi[axis] = min(self.pocket.upper_m[axis], lo[axis] + self.radial_step_m)
        else:
            hi[axis] = self.pocket.upper_m[axis] - (stripe - 1) * self.radial_step_m
            lo[axis] = max(self.pocket.lower_m[axis], hi[axis] - self.radial_step_m)
        return Box(lo, hi)

    def pass_start_end_m(self) -> tuple[float, float]:
        """Cut-front coordinate along the feed axis at the start and the end of a pass."""
        axis, sign = self.feed_axis
        lo, hi = self.pocket.lower_m[axis], self.pocket.upper_m[axis]
        return (lo, hi) if sign > 0 else (hi, lo)

    def partial_box(self, pass_index: int, front_m: float) -> Box | None:
        """The part of pass ``k``'s stripe already cut when the cut front is at ``front_m``."""
        box = self.stripe_box(pass_index)
        axis, sign = self.feed_axis
        start, _ = self.pass_start_end_m()
        lo, hi = box.lower_m.copy(), box.upper_m.copy()
        if sign > 0:
            hi[axis] = min(max(front_m, lo[axis]), hi[axis])
        else:
            lo[axis] = max(min(front_m, hi[axis]), lo[axis])
        if hi[axis] - lo[axis] <= 0.0:
            return None
        return Box(lo, hi)

    def fronts_m(self, spacing_m: float) -> np.ndarray:
        """Sampled cut-front positions along a pass, start and end included, spacing at most
        ``spacing_m``."""
        start, end = self.pass_start_end_m()
        n = max(2, math.ceil(abs(end - start) / spacing_m - 1e-9) + 1)
        return np.linspace(start, end, n)

    def tool_point_m(self, pass_index: int, front_m: float) -> np.ndarray:
        """Cutting point (tool axis, mid axial depth) at cut front ``front_m`` of pass ``k``.

        The tool's periphery on the uncut side touches the stripe's leading edge, so the
        tool axis sits one tool radius back from it; the force acts at mid axial depth."""
        box = self.stripe_box(pass_index)
        f_axis, _ = self.feed_axis
        a_axis, a_sign = self.across_axis
        point = np.zeros(3)
        point[f_axis] = front_m
        edge = box.upper_m[a_axis] if a_sign > 0 else box.lower_m[a_axis]
        point[a_axis] = edge - a_sign * self.tool_radius_m
        depth = min(self.axial_depth_m, box.size_m[2])
        point[2] = box.upper_m[2] - depth / 2.0
        return point

    def removed_boxes(self, pass_index: int, front_m: float | None = None) -> list[Box]:
        """Disjoint boxes removed before pass ``k`` (and of its own stripe up to ``front_m``):
        the full levels above its level, the earlier stripes of its level, the part of its
        own stripe behind the cut front. ``pass_index = n_passes + 1`` gives the whole pocket."""
        boxes = []
        if pass_index > self.n_passes:
            return [Box(self.pocket.lower_m.copy(), self.pocket.upper_m.copy())]
        level, stripe = self.level_and_stripe(pass_index)
        current = self.stripe_box(pass_index)
        if level > 1:
            lo = self.pocket.lower_m.copy()
            lo[2] = current.upper_m[2]
            boxes.append(Box(lo, self.pocket.upper_m.copy()))
        if stripe > 1:
            first = self.stripe_box(pass_index - stripe + 1)
            prev = self.stripe_box(pass_index - 1)
            lo, hi = np.minimum(first.lower_m, prev.lower_m), np.maximum(first.upper_m, prev.upper_m)
            boxes.append(Box(lo, hi))
        if front_m is not None:
            part = self.partial_box(pass_index, front_m)
            if part is not None:
                boxes.append(part)
        return boxes

    def mesh_planes(self, pass_index: int) -> tuple[set, set, set]:
        """Grid-line coordinates per axis of the FE mesh at pass ``k``: the faces of the pocket
        and of the stripes of passes ``k - 1`` and ``k``."""
        boxes = [self.pocket] + [self.stripe_box(j) for j in sorted({max(pass_index - 1, 1), pass_index})]
        return RemovedBoxes(tuple(boxes)).planes()

    def removed_before(self, pass_index: int) -> RemovedBoxes:
        """The material removed before pass ``k`` as the FE mesh sees it (``n_passes + 1``: the
        finished pocket; :mod:`clampopt.model.removal`)."""
        return RemovedBoxes(tuple(self.removed_boxes(pass_index)))


@dataclass(frozen=True)
class Workpiece:
    """The uncut block, its density and its tool path."""

    block: Box
    density_kg_per_m3: float
    tool_path: ToolPath

    def mass_properties(self, removed: list[Box]) -> MassProperties:
        """Exact mass properties of the block minus the disjoint boxes ``removed``."""
        vol, s1, s2 = box_moments(self.block.lower_m, self.block.upper_m)
        if removed:
            rv, r1, r2 = box_moments(
                np.array([b.lower_m for b in removed]), np.array([b.upper_m for b in removed])
            )
            vol, s1, s2 = vol - rv.sum(), s1 - r1.sum(axis=0), s2 - r2.sum(axis=0)
        return mass_properties_from_moments(self.density_kg_per_m3, vol, s1, s2, self.block.volume_m3)

    def at_pass(self, pass_index: int, front_m: float | None = None) -> MassProperties:
        """Mass properties when pass ``k`` is at cut front ``front_m`` (None: before it starts)."""
        return self.mass_properties(self.tool_path.removed_boxes(pass_index, front_m))

    def after_all_passes(self) -> MassProperties:
        """Mass properties of the finished part (every pass removed)."""
        return self.mass_properties(self.tool_path.removed_boxes(self.tool_path.n_passes + 1))


def surface_distance_m(block: Box, point_m) -> tuple[float, int, float]:
    """Distance of a point from the nearest face of a block.

    Returns ``(distance, axis, side)``: the face is ``r[axis] = upper`` (side +1) or
    ``lower`` (side -1); distance is negative when the point is inside the solid."""
    p = np.asarray(point_m, float)
    best = (np.inf, 0, 1.0)
    for axis in range(3):
        for side, plane in ((-1.0, block.lower_m[axis]), (1.0, block.upper_m[axis])):
            d = abs(p[axis] - plane)
            # distance to the face rectangle (in-plane overshoot counts too)
            others = [j for j in range(3) if j != axis]
            over = [max(block.lower_m[j] - p[j], 0.0, p[j] - block.upper_m[j]) for j in others]
            dist = math.sqrt(d * d + sum(o * o for o in over))
            if dist < best[0]:
                best = (dist, axis, side)
    return best
