"""Writes ``pocket-offset.nc``: the pocket of configs/pocket.yaml (200 x 200 x 150 mm, from the
block's top face at z = 150 mm) cleared by offset contours instead of stripes.

Per 5 mm level: a helical entry at the pocket's centre (two turns of radius 6 mm, G3 full
circles by I/J with Z), then seven rounded-square contours from the centre outwards, counter-
clockwise (climb milling with M3: the uncut material is on the right of the feed), 12.47 mm
apart (half-sizes 12.47 ... 87.3 mm: the last one leaves the walls at +-100 mm), corner arcs of
radius 5 mm (G3 by R), joined by straight step-overs along +x; then a rapid retract. Tool
Ø25.4 mm, S2500, F6000 mm/min (0.6 mm a tooth on 4 flutes), as the stripes. Program zero:
the top face's centre (G54 = workpiece (0, 0, 150) mm).

    python configs/programs/pocket_offset.py > configs/programs/pocket-offset.nc
"""

from __future__ import annotations

TOOL_RADIUS = 12.7
HALF_WIDTH = 100.0  # pocket half-size
LEVELS, LEVEL_DEPTH = 30, 5.0
LOOPS = 7
CORNER = 5.0  # corner arc radius of the contours
HELIX_RADIUS, HELIX_TURNS = 6.0, 2
FEED, PLUNGE_FEED, SPEED = 6000, 1500, 2500
SAFE_Z = 5.0  # above the top face (program Z = 0)


def f(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".") if abs(v) > 5e-5 else "0"


def contour(h: float) -> list[str]:
    """One counter-clockwise rounded square of half-size h from (h, 0) back to (h, 0)."""
    c = min(CORNER, h)
    return [f"G1 Y{f(h - c)}",
            f"G3 X{f(h - c)} Y{f(h)} R{f(c)}",
            f"G1 X{f(-h + c)}",
            f"G3 X{f(-h)} Y{f(h - c)} R{f(c)}",
            f"G1 Y{f(-h + c)}",
            f"G3 X{f(-h + c)} Y{f(-h)} R{f(c)}",
            f"G1 X{f(h - c)}",
            f"G3 X{f(h)} Y{f(-h + c)} R{f(c)}",
            "G1 Y0"]


def program() -> str:
    last = HALF_WIDTH - TOOL_RADIUS
    halves = [last * (j + 1) / LOOPS for j in range(LOOPS)]
    out = ["%", "O1701 (pocket 200 x 200 x 150 mm: offset contours, helical entry; clampopt example)",
           "G21 G90 G17 G94 G40 G49 G80", "G54", "T1 M6", f"S{SPEED} M3 M8", f"G0 Z{f(SAFE_Z)}"]
    for level in range(1, LEVELS + 1):
        top, bottom = -(level - 1) * LEVEL_DEPTH, -level * LEVEL_DEPTH
        out += [f"(level {level}: z {f(bottom)})", f"G0 X{f(HELIX_RADIUS)} Y0", f"G0 Z{f(top + 1.0)}",
                f"G1 Z{f(top)} F{PLUNGE_FEED}"]
        for turn in range(1, HELIX_TURNS + 1):
            z = top - LEVEL_DEPTH * turn / HELIX_TURNS
            out.append(f"G3 X{f(HELIX_RADIUS)} Y0 Z{f(z)} I{f(-HELIX_RADIUS)} J0 F{FEED}")
        out.append(f"G3 X{f(HELIX_RADIUS)} Y0 I{f(-HELIX_RADIUS)} J0")  # a full turn at the level: a flat floor
        for h in halves:
            out.append(f"G1 X{f(h)} Y0")
            out += contour(h)
        out.append(f"G0 Z{f(SAFE_Z)}")
    out += ["M9", "M5", "M30", "%"]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(program(), end="")
