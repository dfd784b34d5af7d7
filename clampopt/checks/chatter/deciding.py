"""Chatter as a deciding check of every criterion (docs/model.md Section 7, check 5): the
spectral radius of each candidate at every sampled position that cuts.

A candidate's cut chatters when the monodromy matrix of the regenerative delay equation
(docs/model.md Section 6, :mod:`clampopt.checks.chatter`) has a spectral radius ``rho >= 1``
at some sampled position that cuts. The fixture modes enter with the contact stiffness of
the candidate's preloads, so the check is evaluated per candidate, on the candidate's
dynamics (:class:`clampopt.model.response.PassDynamics`).

Cost and proof. The spectral radius is bounded by any consistent matrix norm of a power,

    rho(Phi) <= ||Phi^(2^j)||_F^(1 / 2^j),   j = 0, 1, 2, ...                           (C1)

(Gelfand: the bound tends to ``rho`` as ``j`` grows), so ``MAX_SQUARINGS`` squarings of the
~100 x 100 monodromy matrix (a fraction of a millisecond each) prove most chatter-free cuts
stable without an eigenvalue problem (measured on the example, rho = 0.80: proved after 4
squarings). Only when (C1) stays above 1 are the eigenvalues computed (``exact``: always,
for the reported margins). A failing check is therefore always an eigenvalue, a passing one
either an eigenvalue or a proof.

Positions. The verdict covers every sampled position that cuts. The optimisers' inner loop
checks the *active* positions (start, middle and end of the pass, plus every position that
has failed for this pass), and the answer is checked at all of them; a position that fails
there joins the active set and the search runs again (:func:`clampopt.study.optimize.optimize`,
:class:`clampopt.study.certify.NonlinearOracle`), as the certified search does with the
nonlinear check's positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.checks.chatter.cases import RESOLVED_INTERVALS_PER_PERIOD, cutting_point_system, milling_cut
from clampopt.checks.chatter.discretisations import chatter_method
from clampopt.checks.chatter.lobes import _at_speed, _kind
from clampopt.checks.chatter.system import _structure
from clampopt.registry import CHATTER_METHODS

#: the first line of every result file, report and terminal output under ``analysis.chatter: report``
CHATTER_OFF_WARNING = ("analysis.chatter: report: chatter did not decide this result (computed and shown only); "
                       "nothing here is certified against regenerative chatter")

#: squarings of the monodromy matrix tried by the bound (C1) before the eigenvalues
MAX_SQUARINGS = 10


def radius_bound(phi: np.ndarray, squarings: int = MAX_SQUARINGS, stop_below: float = 1.0) -> float:
    """The smallest of the bounds (C1) over ``j = 0 .. squarings`` (it stops once below
    ``stop_below``: the proof of stability is all the check needs).
    The powers are kept normalised, ``Phi^(2^j) = e^L a`` with ``||a|| = 1``, so nothing
    overflows."""
    a = np.array(phi, float)
    peak = float(np.max(np.abs(a), initial=0.0))
    if peak == 0.0:
        return 0.0
    a /= peak
    log_scale, best = float(np.log(peak)), np.inf
    for j in range(squarings + 1):
        nrm = float(np.linalg.norm(a))
        if nrm == 0.0:  # nilpotent
            return 0.0
        log_norm = log_scale + np.log(nrm)  # ln ||Phi^(2^j)||_F
        best = min(best, float(np.exp(log_norm / 2**j)))
        if best < stop_below or j == squarings:
            break
        a = a / nrm
        a = a @ a
        log_scale = 2.0 * log_norm
    return best


@dataclass(frozen=True)
class ChatterVerdict:
    """The chatter check of one candidate at the positions checked."""

    positions: np.ndarray  # (n,) sampled positions checked
    spectral_radius: np.ndarray  # (n,) rho (exact), or the bound (C1) where it proved rho < 1
    exact: np.ndarray  # (n,) bool: spectral_radius is the eigenvalue (not the bound)
    kind: tuple  # 'hopf' | 'flip' | 'fold' | 'bound' | 'none' (air cut) per position

    @property
    def stable(self) -> bool:
        return bool(np.all(self.spectral_radius < 1.0))

    @property
    def max_spectral_radius(self) -> float:
        return float(np.max(self.spectral_radius, initial=0.0))

    @property
    def worst_position(self) -> int:
        return int(self.positions[int(np.argmax(self.spectral_radius))]) if len(self.positions) else 0

    @property
    def failing(self) -> np.ndarray:
        return self.positions[self.spectral_radius >= 1.0]


def resolving_intervals(case, configured: int) -> int:
    """The intervals a tooth period of the deciding check: the configured ones, raised where
    they would give fewer than :data:`~clampopt.checks.chatter.RESOLVED_INTERVALS_PER_PERIOD`
    a period of the fastest spindle–tool mode at the spindle speed (below that the
    discretisation loses the lobes: 51 % off near 1000 rpm on the example at 40 intervals),
    at most 400. The fixture modes are slower than the tool's in the examples; a faster one is
    covered by the lobe note of ``simulate --lobes``."""
    f_max = max((ax.natural_frequency_hz for ax in case.spindle), default=0.0)
    tooth_period_s = 60.0 / (case.cutting.flutes * case.cutting.spindle_speed_rpm)
    need = int(np.ceil(RESOLVED_INTERVALS_PER_PERIOD * f_max * tooth_period_s))
    return int(min(max(int(configured), need), 400))


class PassChatter:
    """Chatter of the candidates of one pass (module docstring): the positions that cut,
    their cut (immersion, depth), the active positions of the search."""

    def __init__(self, case, setup):
        self.case, self.setup = case, setup
        an = case.analysis
        self.method_name = CHATTER_METHODS.canonical(an.chatter_method)
        self.method = chatter_method(self.method_name)
        self.rpm = case.cutting.spindle_speed_rpm
        self.intervals = resolving_intervals(case, an.chatter_intervals)
        stripes = case.tool_path.source == "stripes"
        cut0 = milling_cut(case)
        self.cuts: dict[int, tuple] = {}
        for p in range(setup.n_positions):
            if stripes:
                self.cuts[p] = (cut0, setup.axial_depth_m)
            elif not setup.engagement[p].in_air:
                eng = setup.engagement[p]
                self.cuts[p] = (milling_cut(case, engagement=eng), eng.axial_depth_m)
        self.positions = np.array(sorted(self.cuts), int)
        n = len(self.positions)
        self.active: list[int] = ([] if n == 0 else
                                  sorted({int(self.positions[0]), int(self.positions[n // 2]),
                                          int(self.positions[-1])}))
        self.evaluations = 0

    def radius(self, dyn, p: int, depth_m: float | None = None, spindle_speed_rpm: float | None = None,
               exact: bool = False) -> tuple[float, bool, str]:
        """(spectral radius or the bound (C1) that proves it below 1, exact?, kind) at position
        ``p``, at its own depth and the configured speed unless given."""
        cut, depth = self.cuts[p]
        system = cutting_point_system(self.case, self.setup, dyn, p)
        rpm = self.rpm if spindle_speed_rpm is None else float(spindle_speed_rpm)
        speed = _at_speed(self.method, _structure(system), rpm, cut, self.intervals)
        phi = self.method.monodromy(depth if depth_m is None else float(depth_m), speed.speed_map)
        if not exact:
            b = radius_bound(phi)
            if b < 1.0:
                return b, False, "bound"
        ev = np.linalg.eigvals(phi)
        k = int(np.argmax(np.abs(ev)))
        return float(abs(ev[k])), True, _kind(complex(ev[k]))

    def check(self, dyn, positions=None, exact: bool = False, stop: bool = False) -> ChatterVerdict:
        """Spectral radius at ``positions`` (default: every position that cuts); ``exact``:
        eigenvalues everywhere (else the bound (C1) where it proves stability); ``stop``: at
        the first failing position. Failing positions join the active set."""
        self.evaluations += 1
        idx = self.positions if positions is None else np.asarray(positions, int)
        idx = np.array([p for p in idx if p in self.cuts], int)
        rho, ex, kinds, done = [], [], [], []
        for p in idx:
            r, e, k = self.radius(dyn, int(p), exact=exact)
            rho.append(r)
            ex.append(e)
            kinds.append(k)
            done.append(int(p))
            if r >= 1.0:
                if int(p) not in self.active:
                    self.active.append(int(p))
                if stop:
                    break
        return ChatterVerdict(np.array(done, int), np.array(rho, float), np.array(ex, bool), tuple(kinds))

    def check_active(self, dyn) -> ChatterVerdict:
        """The search's check: the active positions, most recently failed first, stopping at
        the first failure."""
        return self.check(dyn, positions=list(reversed(self.active)), stop=True)

    def system_at(self, dyn, p: int):
        """(ModalSystem, MillingCut, depth) of position ``p`` (the lobes and the advice)."""
        cut, depth = self.cuts[int(p)]
        return cutting_point_system(self.case, self.setup, dyn, int(p)), cut, depth
