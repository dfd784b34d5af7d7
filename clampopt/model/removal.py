"""The material removed before a pass, as the finite-element mesh sees it (docs/model.md 4.2,
the **Mesh** item).

A tool path hands the mesh one of these (``removed_before(pass_index)``); the mesh is a
structured grid of hexahedra with grid lines through :meth:`planes`, and an element is
deleted when :meth:`removed_fraction` of its volume is more than a half.

* :class:`RemovedBoxes`, the stripe generator's disjoint boxes: with grid lines through every
  face, an element is wholly inside or wholly outside, so the deleted elements reproduce the
  removed volume exactly.
* :class:`RemovedHeightField`, a G-code program's Z-map (3-axis, every cut from above: each
  column's material from the block's base up to its height): grid lines at the heights that
  cover a share of the removed area (a level's floor) and at the edges of each such level's
  footprint, so a pocket with straight walls is again reproduced exactly; elsewhere (a rounded
  corner, a ramp) the element goes where more than half of it is cut, and
  :attr:`clampopt.fe.workpiece.FlexibleWorkpiece.volume_error` says how far the mesh is from
  the Z-map's volume. The decision's mass and centre of mass come from the Z-map itself (the
  mass update of :func:`clampopt.fe.decision.mass_along_pass`), so the mesh's rounding moves
  only the stiffness and the deformation's mass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.model.box import Box

#: a Z-map height is a level (a plane of the mesh) when at least this share of the removed
#: area lies at it or below (a floor, not a ramp or a cusp)
LEVEL_AREA_SHARE = 0.02
#: heights closer than this are one level (the tip height of a move written to a micrometre)
LEVEL_TOL_M = 1e-6


def _box_token(boxes) -> bytes:
    return b"".join(np.concatenate([b.lower_m, b.upper_m]).astype(float).tobytes() for b in boxes)


def _cell_range(centres: np.ndarray, lo: float, hi: float, origin: float, size: float) -> tuple[int, int]:
    """The cells whose centres lie in ``[lo, hi)``; the cell at the interval's middle when none
    does (an element narrower than a cell along this axis)."""
    i0, i1 = (int(v) for v in np.searchsorted(centres, [lo, hi]))
    if i1 > i0:
        return i0, i1
    i = int(np.clip(np.floor((0.5 * (lo + hi) - origin) / size), 0, len(centres) - 1))
    return i, i + 1


@dataclass(frozen=True)
class RemovedBoxes:
    """Disjoint boxes removed (the stripe generator, :meth:`clampopt.model.geometry.ToolPath.removed_boxes`)."""

    boxes: tuple[Box, ...]

    def planes(self) -> tuple[set, set, set]:
        """Grid-line coordinates per axis that make the removal exact: every face of every box."""
        out = (set(), set(), set())
        for b in self.boxes:
            for axis in range(3):
                out[axis].update([float(b.lower_m[axis]), float(b.upper_m[axis])])
        return out

    def slabs(self) -> tuple[Box, ...]:
        """Boxes whose faces against the block's faces bound its walls (``wall_intervals``)."""
        return self.boxes

    def removed_fraction(self, lower_m: np.ndarray, upper_m: np.ndarray) -> np.ndarray:
        """(n,) share of each element ``[lower, upper]`` (n, 3) removed: 1 where its centroid is in a
        box, else 0 (exact on a mesh through :meth:`planes`)."""
        c = 0.5 * (np.asarray(lower_m) + np.asarray(upper_m))
        inside = np.zeros(len(c), bool)
        for b in self.boxes:
            inside |= np.all((c >= b.lower_m) & (c <= b.upper_m), axis=1)
        return inside.astype(float)

    def removed_volume_m3(self) -> float:
        return float(sum(b.volume_m3 for b in self.boxes))

    def token(self) -> bytes:
        """What the mesh depends on, for the reduction's cache key."""
        return b"boxes" + _box_token(self.boxes)


@dataclass(frozen=True)
class RemovedHeightField:
    """The material above a Z-map's heights removed (a G-code program, :class:`clampopt.toolpath.zmap.ZMap`)."""

    block: Box
    height_m: np.ndarray  # (nx, ny) material height per cell
    grid: np.ndarray  # (x_lo, y_lo, cell_x, cell_y, z_base)

    def __post_init__(self) -> None:  # shared by a tool path's memo: nobody may change it
        for name in ("height_m", "grid"):
            a = np.array(getattr(self, name), float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def of_zmap(cls, zmap) -> "RemovedHeightField":
        return cls(zmap.block, zmap.height_m, zmap.grid)

    @property
    def _top_m(self) -> float:
        return float(self.block.upper_m[2])

    def _cell_edges(self) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.height_m.shape
        return (self.grid[0] + np.arange(nx + 1) * self.grid[2], self.grid[1] + np.arange(ny + 1) * self.grid[3])

    def levels_m(self) -> np.ndarray:
        """Heights below the top at which at least :data:`LEVEL_AREA_SHARE` of the removed
        cells lie (descending; heights binned to :data:`LEVEL_TOL_M`): the floors of the
        levels cut, not a ramp's or a cusp's many heights."""
        h = self.height_m[self.height_m < self._top_m - LEVEL_TOL_M]
        if h.size == 0:
            return np.zeros(0)
        bins, counts = np.unique(np.round(h / LEVEL_TOL_M), return_counts=True)
        return (bins[counts >= LEVEL_AREA_SHARE * h.size] * LEVEL_TOL_M)[::-1]

    def slabs(self) -> tuple[Box, ...]:
        """Per level ``H_j`` (descending from the top ``H_0``), the bounding box of the cells at
        or below it, from ``H_j`` up to ``H_{j-1}``: the level's footprint."""
        xe, ye = self._cell_edges()
        out, above = [], self._top_m
        for level in self.levels_m():
            ii, jj = np.nonzero(self.height_m <= level + LEVEL_TOL_M)
            lo = np.array([xe[ii.min()], ye[jj.min()], level])
            hi = np.array([xe[ii.max() + 1], ye[jj.max() + 1], above])
            out.append(Box(lo, hi))
            above = float(level)
        return tuple(out)

    def planes(self) -> tuple[set, set, set]:
        """Each level's floor and the edges of its footprint (:meth:`slabs`)."""
        return RemovedBoxes(self.slabs()).planes()

    def removed_fraction(self, lower_m: np.ndarray, upper_m: np.ndarray) -> np.ndarray:
        """(n,) share of each element ``[lower, upper]`` (n, 3) above the heights of the Z-map
        cells whose centres lie in its XY footprint (along an axis where none does, the cell at
        its middle)."""
        lower_m, upper_m = np.asarray(lower_m, float), np.asarray(upper_m, float)
        nx, ny = self.height_m.shape
        cx = self.grid[0] + (np.arange(nx) + 0.5) * self.grid[2]
        cy = self.grid[1] + (np.arange(ny) + 0.5) * self.grid[3]
        out = np.zeros(len(lower_m))
        columns = np.round(np.concatenate([lower_m[:, :2], upper_m[:, :2]], axis=1), 12)
        keys, inverse = np.unique(columns, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        order = np.argsort(inverse, kind="stable")
        groups = np.split(order, np.cumsum(np.bincount(inverse, minlength=len(keys)))[:-1])
        for c, (x0, y0, x1, y1) in enumerate(keys):
            i0, i1 = _cell_range(cx, x0, x1, self.grid[0], self.grid[2])
            j0, j1 = _cell_range(cy, y0, y1, self.grid[1], self.grid[3])
            h = self.height_m[i0:i1, j0:j1].ravel()
            members = groups[c]
            z0, z1 = lower_m[members, 2], upper_m[members, 2]
            cut = np.clip(z1[:, None] - np.maximum(h[None, :], z0[:, None]), 0.0, None)
            out[members] = cut.mean(axis=1) / (z1 - z0)
        return out

    def removed_volume_m3(self) -> float:
        return float(np.sum(self._top_m - self.height_m) * self.grid[2] * self.grid[3])

    def height_at_m(self, xy_m) -> float:
        """The material's height over the cell holding the point ``xy_m`` (a point outside the
        block: the nearest edge cell)."""
        nx, ny = self.height_m.shape
        i = int(np.clip(np.floor((xy_m[0] - self.grid[0]) / self.grid[2]), 0, nx - 1))
        j = int(np.clip(np.floor((xy_m[1] - self.grid[1]) / self.grid[3]), 0, ny - 1))
        return float(self.height_m[i, j])

    def token(self) -> bytes:
        return (b"zmap" + _box_token([self.block]) + self.grid.astype(float).tobytes()
                + np.ascontiguousarray(self.height_m, float).tobytes())

