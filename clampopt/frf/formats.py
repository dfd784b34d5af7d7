"""FRF file formats, one reader a format in :data:`FRF_FORMATS` (docs/measured.md): UFF
dataset 58 / 58b (ASCII and binary, through pyuff), CutPro-style text (``.frf``, ``.txt``:
frequency, real, imaginary) and CSV (frequency with real and imaginary, or magnitude and
phase in degrees). A reader returns :class:`~clampopt.frf.data.MeasuredFRF` values in the SI
unit of their form; where the file does not say the form or the unit, ``units`` must
(``m/N``, ``mm/N``, ``m/s/N``, ``m/s^2/N``, ``g/N``, ...)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from clampopt.frf.data import G_M_PER_S2, FrfInputError, MeasuredFRF, checked
from clampopt.registry import FRF_FORMATS

#: numerator units: (form, factor to SI)
NUMERATOR_UNITS = {
    "m": ("receptance", 1.0), "mm": ("receptance", 1e-3), "um": ("receptance", 1e-6), "µm": ("receptance", 1e-6),
    "m/s": ("mobility", 1.0), "mm/s": ("mobility", 1e-3),
    "m/s^2": ("accelerance", 1.0), "m/s2": ("accelerance", 1.0), "m/s²": ("accelerance", 1.0),
    "mm/s^2": ("accelerance", 1e-3), "g": ("accelerance", G_M_PER_S2),
}
#: denominator units: factor to newtons
DENOMINATOR_UNITS = {"n": 1.0, "kn": 1e3, "lbf": 4.4482216152605}
#: UFF 58 ordinate specific data types: 8 displacement, 11 velocity, 12 acceleration
UFF_FORMS = {8: "receptance", 11: "mobility", 12: "accelerance"}
UFF_FRF = 4  # function type 4: frequency response function


def parse_units(text: str, where: str) -> tuple[str, float]:
    """``"m/s^2/N"`` -> (form, factor to SI); :class:`FrfInputError` naming ``where``."""
    t = text.strip().replace(" ", "")
    num, _, den = t.rpartition("/")
    if not num or den.lower() not in DENOMINATOR_UNITS or num.lower() not in {k.lower() for k in NUMERATOR_UNITS}:
        raise FrfInputError(f"{where}: units {text!r}: a response unit over a force unit, e.g. m/N, mm/N, m/s/N, "
                            f"m/s^2/N, g/N (responses {', '.join(NUMERATOR_UNITS)}; forces N, kN, lbf)")
    form, factor = next(v for k, v in NUMERATOR_UNITS.items() if k.lower() == num.lower())
    return form, factor / DENOMINATOR_UNITS[den.lower()]


def _lab(s) -> str:
    return str(s or "").strip()


@FRF_FORMATS.register("uff", "UFF dataset 58 / 58b, ASCII or binary (pyuff)")
class UffReader:
    """UFF dataset 58 / 58b (pyuff): every dataset of function type 4 (FRF); the form from the
    ordinate's specific data type (8, 11, 12) or its unit label, the unit from the labels."""

    suffixes = (".uff", ".unv")

    def read(self, path: Path, units: str | None = None) -> list[MeasuredFRF]:
        import pyuff

        try:
            uff = pyuff.UFF(str(path))
            types = list(uff.get_set_types())
        except Exception as exc:  # pyuff raises bare Exceptions on malformed files
            raise FrfInputError(f"{path}: not a readable UFF file ({exc})") from None
        out = []
        for i, t in enumerate(types):
            if int(t) != 58:
                continue
            try:
                s = uff.read_sets(i)
            except Exception as exc:
                raise FrfInputError(f"{path}: dataset {i + 1} (58): unreadable ({exc})") from None
            if int(s.get("func_type", 0)) != UFF_FRF:
                continue
            where = f"{path}: dataset {i + 1} (58, {_lab(s.get('id1')) or 'FRF'})"
            if units:
                form, factor = parse_units(units, f"{where} with --units")
            else:
                num, den = _lab(s.get("ordinate_axis_units_lab")), _lab(s.get("orddenom_axis_units_lab"))
                try:
                    form, factor = parse_units(f"{num}/{den}", where)
                except FrfInputError:
                    form = UFF_FORMS.get(int(s.get("ordinate_spec_data_type", 0)))
                    raise FrfInputError(f"{where}: units {num or '?'} / {den or '?'} not recognised"
                                        + (f" (the dataset says {form})" if form else "")
                                        + ": give --units, e.g. m/N, m/s^2/N or g/N") from None
            direction = {1: "x", 2: "y", 3: "z"}.get(abs(int(s.get("rsp_dir", 0) or 0)), "")
            out.append(checked(MeasuredFRF(np.asarray(s["x"], float), np.asarray(s["data"], complex) * factor,
                                           form, where, direction, _lab(s.get("id1")))))
        if not types:
            raise FrfInputError(f"{path}: no UFF dataset found: not a UFF file, or truncated")
        if not out:
            kinds = sorted({int(t) for t in types})
            raise FrfInputError(f"{path}: no FRF dataset (58 with function type 4); datasets found: "
                                f"{', '.join(map(str, kinds))}")
        return out


_NUMBER = re.compile(r"^[\s,;]*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _columns(path: Path, delimiter=None) -> tuple[list[str], np.ndarray, int]:
    """Header words and the numeric rows (n, k) of a text table; the first data line's number."""
    lines = path.read_text(errors="replace").splitlines()
    header, rows, first = [], [], 0
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        if not _NUMBER.match(line):
            if rows:
                raise FrfInputError(f"{path}: line {n}: {line.strip()[:40]!r} among the numbers")
            header.append(line)
            continue
        parts = [p for p in re.split(r"[,\s;]+" if delimiter is None else delimiter, line.strip()) if p]
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise FrfInputError(f"{path}: line {n}: {line.strip()[:60]!r}: numbers only") from None
        first = first or n
        if len(rows[-1]) != len(rows[0]):
            raise FrfInputError(f"{path}: line {n}: {len(rows[-1])} columns, the first data line has {len(rows[0])}")
    if not rows:
        raise FrfInputError(f"{path}: no numeric rows")
    return header, np.array(rows, float), first


@FRF_FORMATS.register("text", "CutPro-style text: frequency, real, imaginary a line")
class TextReader:
    """CutPro-style text: comment or header lines, then ``frequency real imaginary`` per line
    (``Freq Hz``, ``Real m/N``, ``Imag m/N``); the unit from the header where it names one."""

    suffixes = (".frf", ".txt", ".dat")

    def read(self, path: Path, units: str | None = None) -> list[MeasuredFRF]:
        header, rows, _ = _columns(path)
        if rows.shape[1] < 3:
            raise FrfInputError(f"{path}: {rows.shape[1]} columns: frequency (Hz), real and imaginary parts")
        form, factor = parse_units(units or _header_units(header, path), f"{path}" + (" with --units" if units else ""))
        return [checked(MeasuredFRF(rows[:, 0], (rows[:, 1] + 1j * rows[:, 2]) * factor, form, str(path),
                                    _header_direction(header)))]


@FRF_FORMATS.register("csv", "CSV with named columns: frequency and real, imag (or magnitude, phase_deg)")
class CsvReader:
    """CSV with a header: ``frequency`` (Hz) and either ``real`` and ``imag`` or ``magnitude``
    and ``phase`` (degrees) columns, matched by name; the unit from ``--units`` or a column
    name such as ``real_m_per_n`` / ``real (m/N)``."""

    suffixes = (".csv",)

    def read(self, path: Path, units: str | None = None) -> list[MeasuredFRF]:
        with path.open(newline="", errors="replace") as fh:
            head = next(csv.reader(fh), [])
        names = [h.strip().lower() for h in head]
        if not names or _NUMBER.match(",".join(head)):
            raise FrfInputError(f"{path}: line 1: a header naming the columns (frequency, real, imag or "
                                "frequency, magnitude, phase_deg)")
        _, rows, _ = _columns(path, r"\s*[,;]\s*")

        def col(*keys):  # a column whose name is a key, or starts with one and a separator
            for i, n in enumerate(names):
                word = re.split(r"[\s_(\[/]", n, maxsplit=1)[0]
                if word in keys:
                    return i
            return None
        fi = col("freq", "frequency", "f")
        ri, ii = col("real", "re"), col("imag", "imaginary", "im")
        mi, pi = col("mag", "magnitude", "abs"), col("phase", "phase_deg")
        if fi is None or not ((ri is not None and ii is not None) or (mi is not None and pi is not None)):
            raise FrfInputError(f"{path}: line 1: columns {head}: need frequency and real, imag (or magnitude, "
                                "phase in degrees)")
        if ri is not None and ii is not None:
            values = rows[:, ri] + 1j * rows[:, ii]
        else:
            values = rows[:, mi] * np.exp(1j * np.deg2rad(rows[:, pi]))
        form, factor = parse_units(units or _header_units([",".join(head)], path), str(path))
        return [checked(MeasuredFRF(rows[:, fi], values * factor, form, str(path)))]


def _header_units(header: list[str], path: Path) -> str:
    """The unit a header names (``m/N``, ``m/s^2/N``, ``g/N``, ``(m/N)``, ``m_per_n``)."""
    text = " ".join(header).replace("_per_", "/")
    for m in re.finditer(r"([a-zA-Zµ²^0-9/]+)\s*/\s*(N|kN|lbf)\b", text, flags=re.IGNORECASE):
        try:
            parse_units(f"{m.group(1)}/{m.group(2)}", str(path))
            return f"{m.group(1)}/{m.group(2)}"
        except FrfInputError:
            continue
    raise FrfInputError(f"{path}: the header names no unit (e.g. 'Real m/N'): give --units, e.g. m/N or m/s^2/N")


def _header_direction(header: list[str]) -> str:
    m = re.search(r"\bdirection\s*[:=]?\s*([xyz])\b|\b([xyz])[- ]direction\b", " ".join(header), re.IGNORECASE)
    return "" if m is None else (m.group(1) or m.group(2)).lower()


def read_frf(path: str | Path, units: str | None = None) -> list[MeasuredFRF]:
    """Every FRF in ``path``, the format chosen by its suffix."""
    p = Path(path)
    if not p.is_file():
        raise FrfInputError(f"{p}: no such file")
    for name in FRF_FORMATS.names():
        reader = FRF_FORMATS.get(name)
        if p.suffix.lower() in reader.suffixes:
            return reader().read(p, units)
    known = ", ".join(s for n in FRF_FORMATS.names() for s in FRF_FORMATS.get(n).suffixes)
    raise FrfInputError(f"{p}: suffix {p.suffix or '(none)'}: one of {known}")
