"""What a tool-path source hands the model for one pass (docs/model.md Sections 5 and 9.5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.model.geometry import MassProperties


@dataclass(frozen=True)
class Engagement:
    """The cutter's engagement at one tool position: the tooth-angle arcs ``arcs_rad`` (n, 2)
    in the pass frame's convention (``phi`` from ``+y_p`` towards the feed ``+x_p``; a tooth
    cuts while ``arcs[i, 0] <= phi mod 2 pi <= arcs[i, 1]``), the axial depth of cut (m) and
    the feed per tooth (m). No arc: an air cut (zero force)."""

    arcs_rad: np.ndarray
    axial_depth_m: float
    feed_per_tooth_m: float

    @property
    def in_air(self) -> bool:
        return self.arcs_rad.shape[0] == 0 or self.axial_depth_m <= 0.0

    @property
    def immersion_rad(self) -> float:
        """Total engaged angle."""
        return float(np.sum(self.arcs_rad[:, 1] - self.arcs_rad[:, 0])) if self.arcs_rad.size else 0.0


def pass_frame_rows(feed_xy, spindle_cw: bool) -> np.ndarray:
    """Rows ``x_p, y_p, z_p`` of the pass frame for a feed direction (workpiece XY) and a
    spindle turning clockwise seen from above (M3; ``z_p = +z``) or counter-clockwise (M4;
    ``z_p = -z``): the teeth sweep ``+y_p -> +x_p -> -y_p``, clockwise seen from ``+z_p``,
    ``y_p = z_p x x_p`` (docs/model.md Section 5)."""
    f = np.array([feed_xy[0], feed_xy[1], 0.0], float)
    f /= np.linalg.norm(f)
    z = np.array([0.0, 0.0, 1.0 if spindle_cw else -1.0])
    return np.stack([f, np.cross(z, f), z])


@dataclass(frozen=True)
class PassSamples:
    """Sampled tool positions of a pass, start and end included.

    ``path_m`` (n_pos,): the position along the pass (the stripe's cut-front coordinate, a
    program's path length from the pass start); ``tool_point_m`` (n_pos, 3): where the cutting
    force acts (tool axis, mid axial depth); ``masses``: the in-process workpiece there;
    ``frames`` (n_pos, 3, 3): pass frames; ``engagement``: per position; ``static_knots``:
    positions where the statics is solved exactly (linear in ``path_m`` in between)."""

    path_m: np.ndarray
    tool_point_m: np.ndarray
    masses: tuple[MassProperties, ...]
    frames: np.ndarray
    engagement: tuple[Engagement, ...]
    static_knots: np.ndarray

    @property
    def n_positions(self) -> int:
        return len(self.path_m)


def static_knots(masses, rel_change: float = 5e-4) -> np.ndarray:
    """Positions where the statics is solved exactly along a pass (linear in the position in
    between; docs/model.md Section 9.5): the start, the end, and where the mass leaves the
    band ``rel_change`` about the last knot's, the last position inside the band and, if it
    is still outside the band of that one, the position itself."""
    knots = [0]
    for i in range(1, len(masses)):
        m = masses[i].mass_kg
        ref = masses[knots[-1]].mass_kg
        if abs(m - ref) <= rel_change * ref:
            continue
        if i - 1 > knots[-1]:
            knots.append(i - 1)
        if abs(m - masses[knots[-1]].mass_kg) > rel_change * m:
            knots.append(i)
    if knots[-1] != len(masses) - 1:
        knots.append(len(masses) - 1)
    return np.array(knots, int)
