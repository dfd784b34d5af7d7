"""An axis-aligned box (m): the block, a pocket, a removed stripe, a slab of a level."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """Axis-aligned box ``lower_m <= r <= upper_m`` (m)."""

    lower_m: np.ndarray
    upper_m: np.ndarray

    @property
    def size_m(self) -> np.ndarray:
        return self.upper_m - self.lower_m

    @property
    def volume_m3(self) -> float:
        return float(np.prod(self.size_m))

    def contains(self, point_m, tol_m: float = 0.0) -> bool:
        p = np.asarray(point_m, float)
        return bool(np.all(p >= self.lower_m - tol_m) and np.all(p <= self.upper_m + tol_m))
