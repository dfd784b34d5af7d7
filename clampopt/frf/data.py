"""A measured FRF and its forms (docs/measured.md).

Receptance ``H_x = X / F`` (m/N), mobility ``H_v = j w H_x`` (m/s/N), accelerance
``H_a = -w^2 H_x`` (m/s^2/N), ``w = 2 pi f``. Every FRF is held as read and converted to
receptance for the fit; the conversions are exact inverses of each other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORMS = ("receptance", "mobility", "accelerance")
#: standard gravity: an accelerance in g per newton
G_M_PER_S2 = 9.80665


class FrfInputError(ValueError):
    """A file or option that gives no usable FRF: the message names the file (and line or
    dataset) and what is wrong."""


@dataclass(frozen=True)
class MeasuredFRF:
    """One measured FRF in SI units of its form (m/N, m/s/N or m/s^2/N)."""

    frequency_hz: np.ndarray  # (n,) strictly increasing, >= 0
    values: np.ndarray  # (n,) complex, in the SI unit of ``form``
    form: str  # receptance | mobility | accelerance
    source: str  # file (and dataset)
    direction: str = ""  # x | y | z when the file or the user says so
    label: str = ""

    def receptance_m_per_n(self) -> np.ndarray:
        """``H_x`` (m/N) at every frequency (nan at 0 Hz for mobility and accelerance)."""
        return to_receptance(self.frequency_hz, self.values, self.form)


def to_receptance(frequency_hz, values, form: str) -> np.ndarray:
    """``H_x`` from ``form`` (module docstring)."""
    w = 2 * np.pi * np.asarray(frequency_hz, float)
    h = np.asarray(values, complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        if form == "receptance":
            return h.copy()
        if form == "mobility":
            return np.where(w > 0, h / (1j * w), np.nan)
        if form == "accelerance":
            return np.where(w > 0, -h / w**2, np.nan)
    raise ValueError(f"form {form!r}: one of {', '.join(FORMS)}")


def from_receptance(frequency_hz, receptance, form: str) -> np.ndarray:
    """The inverse of :func:`to_receptance`."""
    w = 2 * np.pi * np.asarray(frequency_hz, float)
    h = np.asarray(receptance, complex)
    if form == "receptance":
        return h.copy()
    if form == "mobility":
        return 1j * w * h
    if form == "accelerance":
        return -(w**2) * h
    raise ValueError(f"form {form!r}: one of {', '.join(FORMS)}")


def checked(frf: MeasuredFRF) -> MeasuredFRF:
    """``frf`` if its frequencies are finite, non-negative and strictly increasing and its
    values finite; else :class:`FrfInputError` naming the first bad point."""
    f, h = np.asarray(frf.frequency_hz, float), np.asarray(frf.values, complex)
    if f.ndim != 1 or f.shape != h.shape or len(f) < 8:
        raise FrfInputError(f"{frf.source}: {len(f)} frequency points (at least 8, one value each)")
    bad = np.flatnonzero(~np.isfinite(f) | (f < 0))
    if len(bad):
        raise FrfInputError(f"{frf.source}: frequency {f[bad[0]]} Hz at point {bad[0] + 1}: finite and >= 0")
    step = np.flatnonzero(np.diff(f) <= 0)
    if len(step):
        i = int(step[0]) + 1
        raise FrfInputError(f"{frf.source}: frequencies not increasing at point {i + 1} "
                            f"({f[i - 1]:g} Hz, then {f[i]:g} Hz)")
    bad = np.flatnonzero(~np.isfinite(h))
    if len(bad):
        raise FrfInputError(f"{frf.source}: value {h[bad[0]]} at point {bad[0] + 1} ({f[bad[0]]:g} Hz): not finite")
    return frf


def loglog_slope(frequency_hz, receptance) -> float:
    """Least-squares slope of ``log |H|`` over ``log f`` (points above 0 Hz): a receptance
    falls or stays flat across a band (between 0 below its modes and -2 above), an
    accelerance read as one rises (the same plus 2), a mobility in between."""
    f, h = np.asarray(frequency_hz, float), np.abs(np.asarray(receptance, complex))
    keep = (f > 0) & (h > 0) & np.isfinite(h)
    return float(np.polyfit(np.log10(f[keep]), np.log10(h[keep]), 1)[0])
