"""Results of the nonlinear contact check (docs/model.md Section 7, check 4): one sampled tool
position (:class:`NonlinearResult`) and several (:class:`NonlinearPassResult`), with the
verdict rule — no separation after the entry transient, no drift and, with the regenerative
chip, no chatter in the time history (:class:`clampopt.checks.regeneration.Regeneration`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class NonlinearResult:
    """Nonlinear time-domain response at one sampled tool position (SI, local contact
    frames; arrays over contacts in the fixture's order, locators first)."""

    names: tuple
    position_index: int
    clamp_forces_n: np.ndarray  # (n_clamps,)
    clamp_model: str
    tangential_model: str
    damping_model: str
    dt_s: float
    steps_per_revolution: int
    revolutions: int
    ramp_revolutions: float
    transient_revolutions: int
    drift_window: int
    omega_max_rad_per_s: float  # highest mode of the linearised system
    time_s: np.ndarray  # (n_h,) history samples
    displacement: np.ndarray  # (n_h, 6) q = (u, theta) about the centre of mass
    normal_force_n: np.ndarray  # (n_h, n_c)
    tangential_force_n: np.ndarray  # (n_h, n_c, 2)
    static_normal_force_n: np.ndarray  # (n_c,)
    static_tangential_force_n: np.ndarray  # (n_c, 2)
    min_normal_force_per_rev_n: np.ndarray  # (n_rev, n_c)
    max_normal_force_per_rev_n: np.ndarray  # (n_rev, n_c)
    slip_per_revolution_history_m: np.ndarray  # (n_rev, n_c) slip path length in each revolution
    separation_events_per_rev: np.ndarray  # (n_rev, n_c) contact-loss events starting in each revolution
    mean_position: np.ndarray  # (n_rev, 6) mean q over each revolution
    min_normal_force_n: np.ndarray  # (n_c,) after the transient
    max_normal_force_n: np.ndarray  # (n_c,) after the transient
    slip_per_rev_m: np.ndarray  # (n_c,) mean slip path per revolution after the transient
    separation_events: np.ndarray  # (n_c,) contact-loss events after the transient
    separation_events_total: np.ndarray  # (n_c,) including the entry transient
    drift_per_rev_m: np.ndarray  # (3,) centre-of-mass translation drift per revolution
    drift_rotation_per_rev_rad: np.ndarray  # (3,)
    contact_drift_per_rev_m: np.ndarray  # (n_c,) |drift| of each contact point per revolution
    drift_tol_m: float
    initial_residual_n: np.ndarray  # (6,) weight + static contact wrench as evaluated here
    convergence: dict | None = field(default=None)
    regeneration: object | None = field(default=None)  # Regeneration (None: kinematic drive, no regenerative chip)
    #: the flexible workpiece (docs/model.md 7.5): modes integrated, of the reduced model's
    #: coordinates, and the cut-off above which they respond quasi-statically (0, 0, nan: rigid)
    retained_modes: int = 0
    reduced_size: int = 0
    cutoff_hz: float = float("nan")

    @property
    def chatters(self) -> bool:
        """The regenerative time history chatters (growing vibration, or teeth out of the cut)."""
        return self.regeneration is not None and bool(self.regeneration.chatters)

    @property
    def separated_contacts(self) -> np.ndarray:
        """(n_c,) bool: the contact carried no force at some instant after the entry
        transient (a separation event, or lifted off for the whole window)."""
        return (self.min_normal_force_n <= 0.0) | (self.separation_events > 0)

    @property
    def separated(self) -> bool:
        """Some contact lost its approach after the entry transient."""
        return bool(np.any(self.separated_contacts))

    @property
    def max_drift_per_rev_m(self) -> float:
        """Largest drift per revolution of the centre of mass and of the contact points."""
        return float(max(np.linalg.norm(self.drift_per_rev_m), np.max(self.contact_drift_per_rev_m, initial=0.0)))

    @property
    def drifting(self) -> bool:
        return self.max_drift_per_rev_m > self.drift_tol_m

    @property
    def stable(self) -> bool:
        """Check 4 holds: no separation after the transient, no drift, no chatter."""
        decides = self.regeneration is not None and self.regeneration.decides
        return not self.separated and not self.drifting and not (decides and self.chatters)

    def summary(self) -> str:
        reasons = []
        if self.separated:
            reasons.append("separation: " + ", ".join(n for n, s in zip(self.names, self.separated_contacts) if s))
        if self.drifting:
            reasons.append(f"drift {self.max_drift_per_rev_m:.3g} m/rev > {self.drift_tol_m:.3g}")
        rg = self.regeneration
        if self.chatters:
            reasons.append(f"chatter: growth {rg.growth_per_tooth:.4g} a tooth period, "
                           f"{rg.teeth_out_of_cut} teeth out of the cut, amplitude {rg.amplitude_m * 1e6:.3g} um")
        verdict = "holds" if self.stable else "FAILS (" + "; ".join(reasons) + ")"
        lines = [f"nonlinear check, position {self.position_index}, clamp forces "
                 f"{np.array2string(self.clamp_forces_n, precision=1)} N ({self.clamp_model} clamps), "
                 f"{self.revolutions} rev, dt {self.dt_s:.3g} s: {verdict}; "
                 f"drift {self.max_drift_per_rev_m:.3g} m/rev"
                 + ("" if rg is None else f"; regenerative chip: growth {rg.growth_per_tooth:.4g} a tooth period")]
        lines.append("contact  P_static (N)  min P (N)  max P (N)  slip/rev (um)  separations  separated")
        sep = self.separated_contacts
        for i, n in enumerate(self.names):
            lines.append(f"{n:>7} {self.static_normal_force_n[i]:13.1f} {self.min_normal_force_n[i]:10.1f} "
                         f"{self.max_normal_force_n[i]:10.1f} {1e6 * self.slip_per_rev_m[i]:14.4g} "
                         f"{int(self.separation_events[i]):12d}  {'yes' if sep[i] else 'no'}")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class NonlinearPassResult:
    """Nonlinear check at several sampled positions of a pass."""

    positions: np.ndarray  # (n_pos,) sampled-position indices
    min_normal_force_n: np.ndarray  # (n_pos, n_c)
    slip_per_rev_m: np.ndarray  # (n_pos, n_c)
    separation_events: np.ndarray  # (n_pos, n_c)
    drift_per_rev_m: np.ndarray  # (n_pos, 3)
    contact_drift_per_rev_m: np.ndarray  # (n_pos, n_c)
    stable_at: np.ndarray  # (n_pos,) bool
    results: tuple  # NonlinearResult per position

    @property
    def stable(self) -> bool:
        return bool(np.all(self.stable_at))

    @property
    def regenerative(self) -> bool:
        return any(r.regeneration is not None for r in self.results)

    @property
    def chatters_at(self) -> np.ndarray:
        """(n_pos,) bool: the regenerative time history chatters at the position."""
        return np.array([r.chatters for r in self.results], bool)

    @property
    def growth_per_tooth(self) -> np.ndarray:
        """(n_pos,) the defect's growth factor a tooth period (nan: decayed, or no regeneration)."""
        return np.array([np.nan if r.regeneration is None else r.regeneration.growth_per_tooth
                         for r in self.results])

    @property
    def chatter_amplitude_m(self) -> np.ndarray:
        """(n_pos,) the defect in the last revolution (the limit cycle where it chatters)."""
        return np.array([np.nan if r.regeneration is None else r.regeneration.amplitude_m for r in self.results])

    def worst(self) -> int:
        """Index (into ``positions``/``results``) of the position that fails hardest, the one
        every plot and table quotes: failing before holding, then the lowest normal force
        left at any contact relative to its static preload (0: separated), then the largest
        drift per revolution."""
        p_static = np.stack([r.static_normal_force_n for r in self.results])
        with np.errstate(divide="ignore", invalid="ignore"):
            margin = np.where(p_static > 0, self.min_normal_force_n / p_static, 0.0).min(axis=1)
        drift = np.array([r.max_drift_per_rev_m for r in self.results])
        return int(np.lexsort((-drift, margin, self.stable_at))[0])
