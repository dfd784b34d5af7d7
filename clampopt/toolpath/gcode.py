"""G-code reader: the ISO 6983 / common-controller subset that milling CAM output uses
(docs/model.md Section 9.5).

Read: ``G0 G1 G2 G3`` (arcs in the XY plane, ``G17``; centre by ``I J`` or by ``R``; a full
circle by ``I J`` with the end at the start; helical arcs with ``Z``), ``G20``/``G21``
(inch/mm), ``G90``/``G91`` (absolute/incremental), ``G90.1``/``G91.1`` (arc centres absolute
or incremental, incremental by default), ``G94`` (feed per minute), ``F``, ``S``,
``M3``/``M4``/``M5``, ``T``/``M6`` with a single tool, ``N`` words, ``( )`` and ``;``
comments, ``%`` and ``O`` lines. Accepted because they do not change the tool's path:
coolant ``M7 M8 M9``, program stops and end ``M0 M1 M2 M30`` (reading stops at the end),
``G4`` dwell, ``G40`` (compensation off), ``G43``/``G49`` with ``H`` (tool-length offset: the
programmed Z is the tool tip's), ``G49``, ``G80`` (no cycle), ``G61``/``G64`` (path
control), one work offset ``G54``–``G59`` (its offset is the configuration's
``program_zero_mm``). Refused, with the line number, the word and what is supported, is
anything else that changes the motion: cutter compensation ``G41``/``G42``, canned cycles
``G73``–``G89``, rotation ``G68``, scaling ``G51``, ``G28``/``G30`` reference returns,
``G52``/``G92`` offsets, ``G18``/``G19`` planes, ``G93``/``G95`` feed modes, subprograms
``M98``/``M99``, macros ``G65`` and ``#`` variables, block delete ``/``, and any word not in
the lists above.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

INCH_MM = 25.4
#: |end - centre| and |start - centre| of an arc may differ by this much (mm)
ARC_RADIUS_TOLERANCE_MM = 0.005
MAX_PROGRAM_BYTES = 16 * 1024 * 1024
MAX_MOVES = 200_000

SUPPORTED = ("G0 G1 G2 G3 (G17 arcs by I/J or R), G4, G17, G20 G21, G40, G43 G49 (with H), G54-G59 (one), "
             "G61 G64, G80, G90 G91, G90.1 G91.1, G94, F S T N H P, M0 M1 M2 M3 M4 M5 M6 M7 M8 M9 M30")

_REFUSED_G = {
    18: "the XZ plane (G18): only XY arcs (G17) are supported",
    19: "the YZ plane (G19): only XY arcs (G17) are supported",
    28: "reference-point return (G28) moves through machine coordinates the program does not give",
    30: "reference-point return (G30) moves through machine coordinates the program does not give",
    41: "cutter-radius compensation (G41) changes the tool path: post the program with compensation off "
        "(tool-centre output)",
    42: "cutter-radius compensation (G42) changes the tool path: post the program with compensation off "
        "(tool-centre output)",
    51: "scaling (G51) changes the tool path",
    52: "local coordinate offset (G52) changes the tool path",
    65: "macro calls (G65) are not read",
    68: "coordinate rotation (G68) changes the tool path",
    92: "coordinate offset (G92) changes the tool path",
    93: "inverse-time feed (G93): only feed per minute (G94) is supported",
    95: "feed per revolution (G95): only feed per minute (G94) is supported",
}
_CANNED = set(range(73, 90)) - {80}  # G73..G89 canned cycles (G80 cancels them: accepted)
_ACCEPTED_G = {4, 17, 20, 21, 40, 43, 49, 54, 55, 56, 57, 58, 59, 61, 64, 80, 90, 91, 94}
_ACCEPTED_M = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30}
_REFUSED_M = {98: "subprogram calls (M98) are not read", 99: "subprogram returns (M99) are not read"}
_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")


class GcodeError(ValueError):
    """A program that cannot be read: ``line`` (1-based, 0: the whole program), ``word``."""

    def __init__(self, line: int, word: str, message: str):
        self.line, self.word = line, word
        where = f"line {line}: {word}: " if line else ""
        super().__init__(f"{where}{message}")


@dataclass(frozen=True)
class Move:
    """One motion block in program coordinates (mm).

    ``kind``: ``rapid`` (G0), ``line`` (G1) or ``arc`` (G2/G3, XY plane, Z linear in the swept
    angle: a helix when Z changes). Arcs carry their centre (x, y), their radius and the signed
    swept angle ``sweep_rad`` (negative clockwise, G2; ``±2π`` a full circle)."""

    kind: str
    start_mm: np.ndarray
    end_mm: np.ndarray
    line: int
    feed_mm_per_min: float = 0.0
    spindle_rpm: float = 0.0
    spindle: str = "off"  # cw (M3), ccw (M4), off (M5)
    center_mm: np.ndarray | None = None
    radius_mm: float = 0.0
    sweep_rad: float = 0.0

    @property
    def length_mm(self) -> float:
        """Path length of the tool tip (helix: sqrt(arc^2 + dz^2))."""
        dz = float(self.end_mm[2] - self.start_mm[2])
        if self.kind == "arc":
            return math.hypot(abs(self.sweep_rad) * self.radius_mm, dz)
        return float(np.linalg.norm(self.end_mm - self.start_mm))

    @property
    def word(self) -> str:
        """The motion word of the block: G0, G1, G2 (clockwise) or G3."""
        return {"rapid": "G0", "line": "G1"}.get(self.kind, "G2" if self.sweep_rad < 0 else "G3")

    @property
    def start_angle_rad(self) -> float:
        d = self.start_mm[:2] - self.center_mm
        return math.atan2(d[1], d[0])


@dataclass(frozen=True)
class Program:
    """The moves of a program, in program coordinates (mm), and what else it declared."""

    moves: tuple[Move, ...]
    tool_number: int | None
    work_offset: str | None  # "G54" … or None
    n_lines: int
    spindle_speeds_rpm: tuple[float, ...] = field(default=())


def _number(word: str, text: str, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise GcodeError(line, word, "not a number") from None
    if not math.isfinite(value):
        raise GcodeError(line, word, "not a finite number")
    return value


def _strip_comments(raw: str, line: int) -> str:
    out, depth = [], 0
    for ch in raw:
        if ch == "(":
            if depth:
                raise GcodeError(line, "(", "nested comment")
            depth = 1
        elif ch == ")":
            if not depth:
                raise GcodeError(line, ")", "')' without '('")
            depth = 0
        elif ch == ";" and not depth:
            break
        elif not depth:
            out.append(ch)
    if depth:
        raise GcodeError(line, "(", "comment not closed on its line")
    return "".join(out)


def _words(text: str, line: int) -> list[tuple[str, float, str]]:
    """(letter, value, as written) of a block; anything that is not a word is refused."""
    if "#" in text:
        raise GcodeError(line, "#", f"macro variables are not read; supported: {SUPPORTED}")
    if text.lstrip().startswith("/"):
        raise GcodeError(line, "/", "block delete (optional blocks) is not read: remove or keep the blocks")
    words, pos = [], 0
    for m in _WORD.finditer(text):
        gap = text[pos:m.start()]
        if gap.strip():
            raise GcodeError(line, gap.strip().split()[0], f"not a G-code word; supported: {SUPPORTED}")
        letter = m.group(1).upper()
        words.append((letter, _number(letter, m.group(2), line), f"{letter}{m.group(2)}"))
        pos = m.end()
    rest = text[pos:]
    if rest.strip():
        raise GcodeError(line, rest.strip().split()[0], f"not a G-code word; supported: {SUPPORTED}")
    return words


class _State:
    def __init__(self):
        self.position = np.zeros(3)
        self.inch = False
        self.absolute = True
        self.arc_absolute = False
        self.motion: int | None = None
        self.feed_mm_per_min = 0.0
        self.spindle_rpm = 0.0
        self.spindle = "off"
        self.tool: int | None = None
        self.tool_loaded: int | None = None
        self.work_offset: str | None = None
        self.known = [False, False, False]  # axis positions given since the start


def _arc(state: _State, start, end, words: dict, clockwise: bool, line: int, written: dict) -> tuple:
    """Centre, radius and signed sweep of a G2/G3 block (XY plane)."""
    scale = INCH_MM if state.inch else 1.0
    if "K" in words:
        raise GcodeError(line, written["K"], "K is the centre offset of G18/G19 arcs; only XY arcs (G17) are supported")
    has_ij = "I" in words or "J" in words
    if has_ij and "R" in words:
        raise GcodeError(line, written["R"], "give the arc centre by I/J or by R, not both")
    chord = end[:2] - start[:2]
    if has_ij:
        off = np.array([words.get("I", 0.0), words.get("J", 0.0)]) * scale
        center = off if state.arc_absolute else start[:2] + off
        r0 = float(np.linalg.norm(start[:2] - center))
        r1 = float(np.linalg.norm(end[:2] - center))
        if r0 <= 0:
            raise GcodeError(line, "I/J", "the arc centre is at its start point")
        if abs(r0 - r1) > ARC_RADIUS_TOLERANCE_MM:
            raise GcodeError(line, "I/J", f"the arc's end is {r1:.4f} mm from its centre, its start {r0:.4f} mm "
                             f"(allowed difference {ARC_RADIUS_TOLERANCE_MM} mm)")
        radius = r0
    elif "R" in words:
        r_signed = words["R"] * scale
        radius = abs(r_signed)
        d = float(np.linalg.norm(chord))
        if d < 1e-9:
            raise GcodeError(line, written["R"], "a full circle cannot be given by R (its centre is undefined): "
                             "use I/J, or two half circles")
        if radius < d / 2 - ARC_RADIUS_TOLERANCE_MM:
            raise GcodeError(line, written["R"], f"radius {radius:g} mm is below half the chord {d / 2:g} mm")
        h = math.sqrt(max(radius * radius - d * d / 4, 0.0))
        mid = (start[:2] + end[:2]) / 2
        normal = np.array([-chord[1], chord[0]]) / d  # left of the chord
        # minor arc (R > 0): centre on the side that makes the sweep < 180 degrees
        side = -1.0 if clockwise else 1.0
        if r_signed < 0:
            side = -side
        center = mid + side * h * normal
    else:
        raise GcodeError(line, "G2" if clockwise else "G3", "an arc needs its centre: I/J or R")
    a0 = math.atan2(start[1] - center[1], start[0] - center[0])
    a1 = math.atan2(end[1] - center[1], end[0] - center[0])
    sweep = a1 - a0
    if clockwise:
        while sweep >= -1e-12:
            sweep -= 2 * math.pi
    else:
        while sweep <= 1e-12:
            sweep += 2 * math.pi
    if float(np.linalg.norm(chord)) > 1e-9 or not has_ij:
        # not a full circle: the sweep is within (-2pi, 0) or (0, 2pi)
        if abs(abs(sweep) - 2 * math.pi) < 1e-9:
            sweep = 0.0
    return center, radius, sweep


def parse_program(text: str) -> Program:
    """Read a program (see the module docstring); :class:`GcodeError` names the line."""
    if len(text.encode("utf-8", "replace")) > MAX_PROGRAM_BYTES:
        raise GcodeError(0, "", f"the program is over {MAX_PROGRAM_BYTES // (1024 * 1024)} MiB")
    st = _State()
    moves: list[Move] = []
    speeds: list[float] = []
    lines = text.splitlines()
    percent_seen = 0
    for number, raw in enumerate(lines, start=1):
        if any(ord(c) < 32 and c not in "\t\r" for c in raw):
            raise GcodeError(number, repr(raw[:20]), "control characters in the program")
        body = _strip_comments(raw, number).strip()
        if not body:
            continue
        if body.startswith("%"):
            percent_seen += 1
            if percent_seen >= 2:
                break  # the end-of-program marker
            continue
        if body[0] in "oO" and re.fullmatch(r"[oO]\s*\d+", body):
            continue  # program number
        words = _words(body, number)
        if _block(st, words, number, moves, speeds):
            break
        if len(moves) > MAX_MOVES:
            raise GcodeError(number, "", f"more than {MAX_MOVES} moves")
    return Program(tuple(moves), st.tool_loaded if st.tool_loaded is not None else st.tool, st.work_offset,
                   len(lines), tuple(speeds))


def _block(st: _State, words, line: int, moves: list, speeds: list) -> bool:
    """Apply one block; True at the program end (M2/M30)."""
    g_words = [(v, w) for letter, v, w in words if letter == "G"]
    m_words = [(v, w) for letter, v, w in words if letter == "M"]
    axes: dict = {}
    written: dict = {}
    unknown: list[str] = []
    motion_here = None
    for letter, value, w in words:
        if letter in "XYZIJKR":
            if letter in axes:
                raise GcodeError(line, w, f"{letter} given twice in one block")
            axes[letter] = value
            written[letter] = w
        elif letter == "F":
            if value <= 0:
                raise GcodeError(line, w, "the feed must be positive")
            st.feed_mm_per_min = value * (INCH_MM if st.inch else 1.0)
        elif letter == "S":
            if value < 0:
                raise GcodeError(line, w, "the spindle speed must not be negative")
            st.spindle_rpm = value
            speeds.append(value)
        elif letter == "T":
            t = int(value)
            if st.tool_loaded is not None and t != st.tool_loaded:
                raise GcodeError(line, w, f"a second tool (T{st.tool_loaded} is loaded): one tool per program is "
                                 "supported")
            st.tool = t
        elif letter in "NHP":
            continue  # sequence numbers; length-offset register; dwell time
        elif letter in "GM":
            continue
        else:
            unknown.append(w)
    for value, w in g_words:
        code = round(value, 1)
        whole = int(code)
        if code != whole:
            if code in (90.1, 91.1):
                st.arc_absolute = code == 90.1
                continue
            raise GcodeError(line, w, f"not supported; supported: {SUPPORTED}")
        if whole in (0, 1, 2, 3):
            if motion_here is not None:
                raise GcodeError(line, w, f"two motion words in one block (G{motion_here} and {w})")
            motion_here = whole
        elif whole in _REFUSED_G:
            raise GcodeError(line, w, _REFUSED_G[whole])
        elif whole in _CANNED:
            raise GcodeError(line, w, "canned cycles (G73-G89) are not read: post the program with cycles "
                             f"expanded into G0/G1 moves; supported: {SUPPORTED}")
        elif whole in _ACCEPTED_G:
            if whole == 20:
                st.inch = True
            elif whole == 21:
                st.inch = False
            elif whole == 90:
                st.absolute = True
            elif whole == 91:
                st.absolute = False
            elif 54 <= whole <= 59:
                name = f"G{whole}"
                if st.work_offset is not None and st.work_offset != name:
                    raise GcodeError(line, w, f"a second work offset ({st.work_offset} is in force): one work "
                                     "offset per program is supported (its zero is gcode.program_zero_mm)")
                st.work_offset = name
        else:
            raise GcodeError(line, w, f"not supported; supported: {SUPPORTED}")
    end = False
    for value, w in m_words:
        code = int(value) if value == int(value) else -1
        if code in _REFUSED_M:
            raise GcodeError(line, w, _REFUSED_M[code])
        if code not in _ACCEPTED_M:
            raise GcodeError(line, w, f"not supported; supported: {SUPPORTED}")
        if code == 3:
            st.spindle = "cw"
        elif code == 4:
            st.spindle = "ccw"
        elif code == 5:
            st.spindle = "off"
        elif code == 6:
            st.tool_loaded = st.tool
        elif code in (2, 30):
            end = True
    if unknown:
        raise GcodeError(line, unknown[0], f"word {unknown[0][0]} is not read; supported: {SUPPORTED}")
    if motion_here is not None:
        st.motion = motion_here
    moving = any(k in axes for k in "XYZ")
    if any(k in axes for k in "IJKR") and st.motion not in (2, 3):
        k = next(k for k in "IJKR" if k in axes)
        raise GcodeError(line, written[k], "arc words outside an arc block (G2/G3)")
    if moving or (motion_here in (2, 3) and any(k in axes for k in "IJ")):
        if st.motion is None:
            raise GcodeError(line, next(written[k] for k in "XYZ" if k in axes),
                             "a coordinate before any motion word (G0/G1/G2/G3)")
        scale = INCH_MM if st.inch else 1.0
        start = st.position.copy()
        target = start.copy()
        known_before = all(st.known)
        for i, k in enumerate("XYZ"):
            if k in axes:
                target[i] = axes[k] * scale if st.absolute else start[i] + axes[k] * scale
                st.known[i] = True
        if not known_before:
            # the tool's position before the program is not known: positioning rapids until every
            # axis has been given (the usual G0 X Y, then G43 Z H) are not moves of the path
            if st.motion != 0:
                raise GcodeError(line, f"G{st.motion}", "a feed move from an unknown position (the tool's position "
                                 "before the program is not known): position every axis with G0 first")
            st.position = target
            return end
        if st.motion != 0 and st.feed_mm_per_min <= 0:
            raise GcodeError(line, f"G{st.motion}", "a feed move before any feed rate F")
        common = dict(line=line, feed_mm_per_min=st.feed_mm_per_min, spindle_rpm=st.spindle_rpm, spindle=st.spindle)
        if st.motion in (2, 3):
            center, radius, sweep = _arc(st, start, target, axes, st.motion == 2, line, written)
            if sweep != 0.0:
                moves.append(Move("arc", start, target, center_mm=center, radius_mm=radius, sweep_rad=sweep,
                                  **common))
        elif np.any(target != start):
            moves.append(Move("rapid" if st.motion == 0 else "line", start, target, **common))
        st.position = target
    return end
