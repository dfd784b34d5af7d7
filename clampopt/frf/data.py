"""A measured FRF and its forms (docs/measured.md).

Receptance ``H_x = X / F`` (m/N), mobility ``H_v = j w H_x`` (m/s/N), accelerance
``H_a = -w^2 H_x`` (m/s^2/N), ``w = 2 pi f``. Every FRF is held as read and converted to
receptance for the fit; the conversions are exact inverses of each other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.model.case import STANDARD_GRAVITY_M_PER_S2

FORMS = ("receptance", "mobility", "accelerance")
#: standard gravity: an accelerance in g per newton
G_M_PER_S2 = STANDARD_GRAVITY_M_PER_S2
#: a driving-point receptance has Im H <= 0 at (at least) this share of its points; the noisy
#: example tap tests: 92 %
RECEPTANCE_SHARE = 0.7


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
    if np.count_nonzero(h) < 8:
        raise FrfInputError(f"{frf.source}: {np.count_nonzero(h)} non-zero values: no response measured")
    return frf


def form_issue(receptance) -> str | None:
    """Why ``receptance`` (over a band) is not a driving-point receptance, or None: a
    receptance has ``Im H <= 0`` (positive damping) at almost every frequency; an accelerance
    read as one (``-w^2 H``) has ``Im >= 0``, a mobility (``j w H``) ``Re >= 0``."""
    h = np.asarray(receptance, complex)
    h = h[np.isfinite(h) & (h != 0)]
    neg_im, pos_im, pos_re = np.mean(h.imag < 0), np.mean(h.imag > 0), np.mean(h.real > 0)
    if neg_im >= RECEPTANCE_SHARE:
        return None
    if pos_im >= RECEPTANCE_SHARE:
        return f"Im H > 0 at {100 * pos_im:.0f} % of the points: it looks like an accelerance"
    if pos_re >= RECEPTANCE_SHARE:
        return f"Im H < 0 at only {100 * neg_im:.0f} % of the points and Re H > 0 at {100 * pos_re:.0f} %: " \
               "it looks like a mobility"
    return f"Im H < 0 at only {100 * neg_im:.0f} % of the points: not a driving-point (tool-tip) receptance"
