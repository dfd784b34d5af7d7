"""The built-in stripe generator as a tool-path source, and written out as G-code
(docs/model.md Sections 9.5 and 9.6).

The generator's pass ``k`` is its stripe: positions along the feed axis at the cut front, the
pass frame of :func:`clampopt.model.cutting.pass_frame`, the engagement of the configured
radial depth (one arc, :func:`clampopt.model.cutting.engagement_angles`) and axial depth
(capped by the level), the exact box-removal mass properties.

:func:`stripe_program` writes the same path as a program: per pass a rapid to the start above
the block, a plunge at a quarter of the feed to the level (a feed move: where the generator's
cutter overlaps the pocket's walls, as on a closed pocket, it cuts them), the stripe at the feed, a rapid retract; tool
centre and tip as the generator's cutting point (the tool axis one radius back from the
stripe's leading edge, the tip at the level's bottom). M3 when the generator's pass frame has
``z_p = +z`` (clockwise seen from above), else M4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.registry import PASS_SOURCES
from clampopt.toolpath.source import Engagement, PassSamples

#: clearance of the rapid approach above the block's top face (mm)
CLEARANCE_MM = 5.0


@PASS_SOURCES.register("stripes", "the built-in stripe generator (tool_path: in the configuration)")
def stripe_pass_samples(case, pass_index: int, spacing_m: float) -> PassSamples:
    """The generator's pass ``k`` sampled every ``spacing_m`` at most (start and end included)."""
    from clampopt.model.cutting import engagement_angles, pass_frame

    tp, wp, cut = case.workpiece.tool_path, case.workpiece, case.cutting
    fronts = tp.fronts_m(spacing_m)
    stripe = tp.stripe_box(pass_index)
    depth = min(cut.axial_depth_m, float(stripe.size_m[2]))
    frame = pass_frame(tp.pass_direction, tp.stripe_direction, cut.down_milling).rotation
    st, ex = engagement_angles(cut.radial_depth_m, cut.diameter_m, cut.down_milling)
    eng = Engagement(np.array([[st, ex]]), depth, cut.feed_per_tooth_m)
    masses = tuple(wp.at_pass(pass_index, s) for s in fronts)
    n = len(fronts)
    return PassSamples(fronts, np.array([tp.tool_point_m(pass_index, s) for s in fronts]), masses,
                       np.broadcast_to(frame, (n, 3, 3)).copy(), (eng,) * n, np.array([0, n - 1]))


@dataclass(frozen=True)
class StripeIdealisation:
    """How the stripe generator's path differs from one a machine could cut (issue 29). Its tool
    axis runs on the pocket boundary: the first stripe of a level has the axis one radius back
    from its leading edge, on the pocket's wall, and a pass runs from wall to wall along the feed.
    A cutter following it sweeps ``swept_mm`` (lower, upper per axis): one radius beyond
    ``pocket_mm`` at both ends of every pass (a pocket one diameter longer along the feed) and on
    the side of the first stripe, and a level's first stripe engages the whole diameter (the
    wall's material too) where the model books the configured radial depth. Stripes after the
    first are as booked."""

    pocket_mm: np.ndarray  # (2, 3) lower, upper
    swept_mm: np.ndarray  # (2, 3) the cutter's reach along the path
    booked_immersion_deg: float  # the model's engagement at every stripe
    first_stripe_immersion_deg: float  # a real cutter on the first stripe of a level

    def note(self) -> str:
        p, s = self.pocket_mm, self.swept_mm
        box = lambda b: " x ".join(f"[{b[0, i]:g}, {b[1, i]:g}]" for i in range(2))  # noqa: E731
        return (f"the stripe generator is an idealisation: its tool axis runs on the pocket boundary, so a "
                f"cutter following it (toolpath --gcode) sweeps {box(s)} mm in x, y against the configured "
                f"pocket {box(p)} mm, and each level's first stripe engages {self.first_stripe_immersion_deg:.0f}° "
                f"of the cutter where the model books {self.booked_immersion_deg:.0f}° (later stripes as booked)")


def stripe_idealisation(case) -> StripeIdealisation | None:
    """The difference of the stripe generator's path from a cuttable one (None for a program)."""
    from clampopt.model.cutting import engagement_angles

    tp, cut = case.workpiece.tool_path, case.cutting
    if tp.source != "stripes":
        return None
    r = cut.diameter_m / 2
    start, end = tp.pass_start_end_m()
    f_axis, _ = tp.feed_axis
    a_axis, a_sign = tp.across_axis
    axes = [tp.tool_point_m(k, start) for k in range(1, tp.n_stripes + 1)]
    swept = np.stack([tp.pocket.lower_m, tp.pocket.upper_m]).astype(float)
    swept[0, f_axis], swept[1, f_axis] = min(start, end) - r, max(start, end) + r
    across = [a[a_axis] for a in axes]
    swept[0, a_axis], swept[1, a_axis] = min(across) - r, max(across) + r
    first = tp.stripe_box(1)
    edge = first.upper_m[a_axis] if a_sign > 0 else first.lower_m[a_axis]
    block = case.workpiece.block
    # material under the first stripe's cutter: from its far side (or the block's face) to the edge
    far = axes[0][a_axis] - a_sign * r
    far = max(far, block.lower_m[a_axis]) if a_sign > 0 else min(far, block.upper_m[a_axis])
    a_e_real = abs(edge - far)
    booked = np.degrees(np.subtract(*engagement_angles(cut.radial_depth_m, cut.diameter_m, cut.down_milling)[::-1]))
    real = np.degrees(np.subtract(*engagement_angles(a_e_real, cut.diameter_m, cut.down_milling)[::-1]))
    pocket = np.stack([tp.pocket.lower_m, tp.pocket.upper_m])
    return StripeIdealisation(pocket * 1e3, swept * 1e3, float(booked), float(real))


def stripe_program(case, feed_mm_per_min: float | None = None, plunge_feed_mm_per_min: float | None = None) -> str:
    """The stripe generator's tool path of ``case`` as a G-code program (workpiece coordinates:
    program zero at the workpiece origin, G54)."""
    from clampopt.model.cutting import pass_frame

    tp, cut, block = case.workpiece.tool_path, case.cutting, case.workpiece.block
    feed = feed_mm_per_min or cut.feed_rate_m_per_s * 1e3 * 60.0
    plunge = plunge_feed_mm_per_min or feed / 4.0
    frame = pass_frame(tp.pass_direction, tp.stripe_direction, cut.down_milling).rotation
    spindle = "M3" if frame[2, 2] > 0 else "M4"
    safe_z = block.upper_m[2] * 1e3 + CLEARANCE_MM
    f_axis, _ = tp.feed_axis
    start, end = tp.pass_start_end_m()
    out = ["%", "O1700 (clampopt stripe generator: %d passes, %d levels x %d stripes)"
           % (tp.n_passes, tp.n_levels, tp.n_stripes),
           "G21 G90 G17 G94 G40 G49 G80", "G54", "T1 M6", f"S{cut.spindle_speed_rpm:g} {spindle}",
           f"G0 Z{safe_z:.4f}"]
    note = stripe_idealisation(case).note().replace("(", "[").replace(")", "]")  # no nested comments
    out[2:2] = [f"(note: {line})" for line in _wrap(note, 70)]
    for k in range(1, tp.n_passes + 1):
        level, stripe = tp.level_and_stripe(k)
        p0 = tp.tool_point_m(k, start)
        p1 = tp.tool_point_m(k, end)
        depth = min(cut.axial_depth_m, float(tp.stripe_box(k).size_m[2]))
        tip_z = (p0[2] - depth / 2.0) * 1e3
        out.append(f"(pass {k}: level {level} stripe {stripe})")
        out.append(f"G0 X{p0[0] * 1e3:.4f} Y{p0[1] * 1e3:.4f}")
        out.append(f"G1 Z{tip_z:.4f} F{plunge:g}")
        axis = "XY"[f_axis]
        out.append(f"G1 {axis}{p1[f_axis] * 1e3:.4f} F{feed:g}")
        out.append(f"G0 Z{safe_z:.4f}")
    out += ["M5", "M30", "%"]
    return "\n".join(out) + "\n"


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width)

