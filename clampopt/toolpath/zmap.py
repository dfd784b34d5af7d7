"""The in-process workpiece of a G-code program: a Z-map of the block (docs/model.md
Section 9.5).

A flat end mill on a 3-axis machine leaves no undercut, so the material is one interval per
column, from the block's base up to a height: a Z-map (one dexel per column, the form the
tri-dexel model takes when all cuts come from above) holds it exactly at its cell centres.
The cut of each move is the closed-form cover of :func:`clampopt.kernels.dexel.cover_height`;
the mass moments of the removed columns are summed exactly, so the mass, centre of mass
and inertia of the remaining material follow from the block's minus the removed ones. The
volume error is the sampling of the cut's outline by the cells: at most half a cell times the
outline length times the depth, and zero where the outline runs along cell edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from clampopt.kernels.dexel import remove_segment
from clampopt.model.geometry import Box, MassProperties, box_moments, mass_properties_from_moments

N_MOMENTS = 13  # V, S1 (3), S2 (3x3)


def moments_to_tuple(mom: np.ndarray):
    """(V, S1 (3,), S2 (3, 3)) of a flat moment vector (13,)."""
    return float(mom[0]), np.asarray(mom[1:4]), np.asarray(mom[4:13]).reshape(3, 3)


@dataclass
class ZMap:
    """Heights (m) of the material over the cells of the block's XY face."""

    block: Box
    height_m: np.ndarray  # (nx, ny)
    grid: np.ndarray  # (x_lo, y_lo, cell_x, cell_y, z_base)

    @classmethod
    def of_block(cls, block: Box, resolution_m: float) -> "ZMap":
        size = block.size_m
        nx = max(1, int(math.ceil(size[0] / resolution_m - 1e-9)))
        ny = max(1, int(math.ceil(size[1] / resolution_m - 1e-9)))
        grid = np.array([block.lower_m[0], block.lower_m[1], size[0] / nx, size[1] / ny, block.lower_m[2]])
        return cls(block, np.full((nx, ny), float(block.upper_m[2])), grid)

    def copy(self) -> "ZMap":
        return ZMap(self.block, self.height_m.copy(), self.grid.copy())

    @property
    def cell_m(self) -> tuple[float, float]:
        return float(self.grid[2]), float(self.grid[3])

    def cell_centres_m(self) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.height_m.shape
        return (self.grid[0] + (np.arange(nx) + 0.5) * self.grid[2],
                self.grid[1] + (np.arange(ny) + 0.5) * self.grid[3])

    def cut(self, segment: np.ndarray, tool_radius_m: float) -> np.ndarray:
        """Remove the swept volume of one segment; returns the removed volume moments (13,)."""
        mom = np.zeros(N_MOMENTS)
        remove_segment(self.height_m, self.grid, np.ascontiguousarray(segment, float), float(tool_radius_m), mom)
        return mom

    def removed_volume_m3(self) -> float:
        cx, cy = self.cell_m
        return float(np.sum(self.block.upper_m[2] - self.height_m) * cx * cy)


def block_moments(block: Box) -> np.ndarray:
    """Volume moments (13,) of the uncut block."""
    v, s1, s2 = box_moments(block.lower_m, block.upper_m)
    return np.concatenate([[v], s1, s2.ravel()])


def mass_properties(block: Box, density_kg_per_m3: float, removed_moments: np.ndarray) -> MassProperties:
    """Mass properties of the block minus removed material of volume moments (13,)
    (:func:`clampopt.model.geometry.mass_properties_from_moments`)."""
    v, s1, s2 = moments_to_tuple(block_moments(block) - removed_moments)
    return mass_properties_from_moments(density_kg_per_m3, v, s1, s2, block.volume_m3)
