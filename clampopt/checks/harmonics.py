"""Do the kept harmonics carry the response? (docs/model.md 6.1, "The harmonics kept").

The fast checks' steady response (:func:`clampopt.model.response.steady_response`) keeps the
cutting force's first ``analysis.harmonics`` tooth harmonics; the force itself, sampled at
``analysis.steps_per_tooth``, has content up to the time grid's Nyquist frequency. Where a
mode of the fixtured part lies above the kept band (a thin wall's, or a contact mode of a
light part) the harmonics left out can drive it, and the fast checks then miss part of the
dynamic contact force. :func:`harmonics_coverage` measures it at given clamp forces: the same
linear steady response (same statics, springs, damping and reduced model) with every tooth
harmonic the time grid holds, up to its Nyquist frequency, against the kept ones, compared by
the peak dynamic contact force (the largest ``|F(t) - F_static|`` over positions, instants
and contacts). The certified criterion integrates the whole force and is not affected.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from clampopt.model.response import pass_dynamics, static_along_pass, steady_response

#: the note is printed when the harmonics left out raise the peak dynamic contact force by more
MISSED_NOTE = 0.05


@dataclass(frozen=True)
class HarmonicsCoverage:
    """The peak dynamic contact force of the kept harmonics against every one up to Nyquist."""

    kept: int  # tooth harmonics kept (analysis.harmonics, or fewer when the grid holds fewer)
    available: int  # tooth harmonics up to the time grid's Nyquist frequency
    kept_top_hz: float  # the highest kept harmonic's frequency
    available_top_hz: float
    peak_kept_n: float  # the peak dynamic contact force, kept harmonics
    peak_all_n: float  # the same with every available harmonic
    contact: str  # where the peak with every harmonic is
    position: int

    @property
    def missed(self) -> float:
        """The peak with every harmonic over the kept ones' peak, minus 1."""
        return self.peak_all_n / self.peak_kept_n - 1.0 if self.peak_kept_n > 0 else 0.0

    def note(self) -> str | None:
        """A line for the terminal when the kept harmonics miss more than :data:`MISSED_NOTE`."""
        if self.missed <= MISSED_NOTE:
            return None
        return (f"note: the cutting force's harmonics above the {self.kept} kept (analysis.harmonics, up to "
                f"{self.kept_top_hz:.0f} Hz) raise the peak dynamic contact force by {100 * self.missed:.0f} % "
                f"({self.peak_kept_n:.1f} -> {self.peak_all_n:.1f} N at {self.contact}, position {self.position}; "
                f"all {self.available} harmonics to {self.available_top_hz:.0f} Hz): the fast checks miss that "
                "response; raise analysis.harmonics (a flexible part's reduction must then keep modes above it) "
                "or decide with criterion: nonlinear, which integrates the whole force")


def _peak(setup, dyn) -> tuple[float, int, int]:
    """Largest dynamic contact force magnitude, its position and contact."""
    resp = steady_response(setup, dyn)
    dynamic = np.linalg.norm(resp.contact_force_n - dyn.static.forces[:, None], axis=-1)  # (n_pos, n_t, n_c)
    p, _, c = np.unravel_index(int(np.argmax(dynamic)), dynamic.shape)
    return float(dynamic.max()), int(p), int(c)


def every_harmonic(setup):
    """``setup`` with every harmonic of its force's time grid up to Nyquist, in the kept
    harmonics' steps (every tooth harmonic; every spindle harmonic with runout)."""
    n_t = setup.generalized_force.shape[1]
    idx = setup.harmonic_index
    step = int(idx[1] - idx[0]) if len(idx) > 1 else 1
    every = np.arange(0, n_t // 2 + 1, step)
    spectrum = np.fft.rfft(setup.generalized_force, axis=1) / n_t
    return dataclasses.replace(setup, harmonic_index=every, force_harmonics=spectrum[:, every, :])


def harmonics_coverage(case, setup, clamp_forces_n) -> HarmonicsCoverage:
    """:class:`HarmonicsCoverage` of ``setup`` at ``clamp_forces_n`` (module docstring)."""
    statics = static_along_pass(setup, clamp_forces_n)
    dyn = pass_dynamics(case, setup, clamp_forces_n, statics)
    full = every_harmonic(setup)
    kept_peak, p, c = _peak(setup, dyn)
    all_peak = kept_peak
    if not np.array_equal(full.harmonic_index, setup.harmonic_index):  # else nothing is left out
        all_peak, p, c = _peak(full, dyn)
    hz = setup.spindle_omega_rad_per_s / (2 * np.pi)
    teeth = case.cutting.flutes
    return HarmonicsCoverage(
        kept=int(setup.harmonic_index.max() // teeth), available=int(full.harmonic_index.max() // teeth),
        kept_top_hz=float(hz * setup.harmonic_index.max()), available_top_hz=float(hz * full.harmonic_index.max()),
        peak_kept_n=kept_peak, peak_all_n=all_peak, contact=case.fixture.names[c], position=p)
