"""Stability criteria (docs/model.md Section 7): which checks decide whether clamp forces hold.

A criterion is one class registered in :data:`clampopt.registry.CRITERIA`. It names the
checks that decide its verdict (``deciding_checks``; the evaluator computes only those in
the optimiser's inner loop), turns the computed checks into its :class:`Verdict` and ranks
candidates for the optimiser (docs/model.md Section 8) with a lexicographic :class:`Rank`:
stable before unstable; among stable ones the smaller norm; among unstable ones, in turn,
statically feasible before infeasible, no static lift-off before lift-off, no chatter before
chatter, fewer unbounded utilisations, the smaller total violation, the smaller norm.

Chatter (docs/model.md Section 7, check 5, :mod:`clampopt.checks.chatter.deciding`) decides under
every criterion (``analysis.chatter: decide``, the default): a candidate whose monodromy
spectral radius reaches 1 at a sampled position that cuts is unstable, limiting check
'chatter', and a candidate is stable only when chatter was evaluated and found absent. With
``analysis.chatter: report`` it is computed and shown but decides nothing.

Utilisations (1 = on the limit): lift-off ``max_t d_z / delta_z`` (eq. (23a)), local slip
``max_t |Q(t)| / (mu P(t))`` (eq. (23b)), restraint ``1 / lambda`` (``lambda`` the largest
factor on the machining load the fixture can still balance). The violation is the sum of
the excess utilisations ``max(u - 1, 0)`` of the deciding checks (a contact counts once, with
its largest local utilisation), plus the excess spectral radius when chatter was checked.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from clampopt.registry import CRITERIA

LOCAL_CHECKS = ("lift-off", "slip")  # per contact
CHECKS = LOCAL_CHECKS + ("restraint",)


@dataclass(frozen=True)
class Checks:
    """The checks computed for one candidate (a check not computed is NaN)."""

    names: tuple[str, ...]  # contact names
    liftoff_m: np.ndarray  # (n_c,) max_t d_z - delta_z; <= 0 holds
    liftoff_ratio: np.ndarray  # (n_c,) max_t d_z / delta_z
    liftoff_ratio_along_pass: np.ndarray  # (n_pos, n_c)
    slip_ratio: np.ndarray  # (n_c,) max_t |Q(t)| / (mu P(t))
    slip_ratio_along_pass: np.ndarray  # (n_pos, n_c)
    restraint_load_factor: float  # min_t lambda
    static_lifted: np.ndarray  # (n_c,) bool: no preload under clamping alone
    chatter_spectral_radius: float = float("nan")
    chatter_stable: bool | None = None  # None: not checked
    yield_utilization: np.ndarray | None = None  # (n_c,) P / P_y of the static preload, max over the pass
    yield_enforced: bool = False  # contact_yield: enforce (P / P_y <= 1 is a constraint)
    chatter_decides: bool = True  # analysis.chatter: decide (stable needs chatter evaluated and absent)


@dataclass(frozen=True)
class Verdict:
    stable: bool
    limiting_check: str  # a deciding check, 'static lift-off' or 'chatter'
    limiting_contact: str  # contact name, 'restraint' or 'cutter-workpiece'
    utilization: float  # largest deciding utilisation (inf under static lift-off)
    violation: float  # sum of excess utilisations (inf if one is unbounded)
    worst_position_index: np.ndarray  # (n_c,) position of each contact's largest local utilisation


class Rank(NamedTuple):
    """Lexicographic ordering key of a candidate (smaller is better)."""

    unstable: bool
    static_infeasible: bool
    static_lifted: bool
    chatter: bool
    unbounded: int  # deciding utilisations without bound (a contact that carries nothing)
    violation: float  # sum of the finite excess utilisations
    norm_n: float  # ||F_c||_2, the objective


def improved(old: Rank, new: Rank, tolerance: float) -> bool:
    """Whether ``new`` improves on ``old`` by more than the relative ``tolerance``: a better
    class always; within a class, the norm (stable) or the violation (unstable)."""
    if old[:5] != new[:5]:
        return True
    a, b = (old.violation, new.violation) if new.unstable else (old.norm_n, new.norm_n)
    return (a - b) > tolerance * max(abs(a), 1e-12)


def yield_excess(m) -> np.ndarray:
    """``max(P / P_y - 1, 0)`` per contact under ``contact_yield: enforce`` (else none);
    ``m`` a :class:`Checks` or :class:`~clampopt.checks.stability.Margins`."""
    u = getattr(m, "yield_utilization", None)
    if not getattr(m, "yield_enforced", False) or u is None:
        return np.zeros(0)
    return np.maximum(np.nan_to_num(np.asarray(u, float), nan=0.0) - 1.0, 0.0)


def with_yield(m):
    """Margins ``m`` (e.g. the certified criterion's) with ``contact_yield: enforce`` applied:
    unstable, limiting 'contact yield' and the excess added to the violation when a contact
    exceeds ``P_y``."""
    ex = yield_excess(m)
    if not np.any(ex > 0):
        return m
    i = int(np.argmax(ex))
    return replace(m, stable=False, limiting_check="contact yield", limiting_contact=m.names[i],
                   utilization=max(float(m.utilization), 1.0 + float(ex[i])), violation=float(m.violation + ex.sum()))


def restraint_utilization(load_factor: float) -> float:
    """``1 / lambda`` (unbounded when the fixture cannot balance any machining load)."""
    return 1.0 / load_factor if load_factor > 0 else np.inf


class Criterion:
    """Base class: ``name``, ``description`` (from the registry) and the checks that decide."""

    name: str = ""
    description: str = ""
    deciding_checks: tuple[str, ...] = ()
    certified: bool = False  # decided by the nonlinear contact check; the fast checks only screen

    @property
    def local_checks(self) -> tuple[str, ...]:
        return tuple(c for c in self.deciding_checks if c in LOCAL_CHECKS)

    def needs(self, check: str) -> bool:
        return check in self.deciding_checks

    def _local_ratios(self, m) -> np.ndarray:
        """(n_local, n_c): the deciding local utilisations of ``m`` (Checks or Margins)."""
        by_name = {"lift-off": m.liftoff_ratio, "slip": m.slip_ratio}
        return np.stack([np.asarray(by_name[c], float) for c in self.local_checks])

    def excesses(self, m) -> np.ndarray:
        """Excess utilisations ``max(u - 1, 0)``: one a contact (its largest deciding local
        utilisation), restraint when deciding, chatter when checked and failed."""
        terms = [np.maximum(self._local_ratios(m).max(axis=0) - 1.0, 0.0)]
        if self.needs("restraint"):
            terms.append([max(restraint_utilization(m.restraint_load_factor) - 1.0, 0.0)])
        if m.chatter_stable is False and getattr(m, "chatter_decides", True):
            terms.append([max(m.chatter_spectral_radius - 1.0, 0.0)])
        terms.append(yield_excess(m))
        return np.concatenate([np.asarray(t, float) for t in terms])

    def violation(self, m) -> float:
        e = self.excesses(m)
        return float(e.sum()) if np.all(np.isfinite(e)) else np.inf

    def verdict(self, c: Checks) -> Verdict:
        """The criterion's verdict on the computed checks (docs/model.md Section 7)."""
        ratios = self._local_ratios(c)
        local_u = ratios.max(axis=0)
        along = {"lift-off": c.liftoff_ratio_along_pass, "slip": c.slip_ratio_along_pass}
        worst_pos = np.argmax(np.max([along[k] for k in self.local_checks], axis=0), axis=0)
        i = int(np.argmax(local_u))
        check, contact, utilization = self.local_checks[int(np.argmax(ratios[:, i]))], c.names[i], float(local_u[i])
        if self.needs("restraint"):
            r_u = restraint_utilization(c.restraint_load_factor)
            if r_u >= utilization:
                utilization, check, contact = r_u, "restraint", "restraint"
        lifted = bool(np.any(c.static_lifted))
        if lifted:
            i = int(np.argmax(c.static_lifted))
            check, contact, utilization = "static lift-off", c.names[i], np.inf
        y_ex = yield_excess(c)
        if np.any(y_ex > 0) and not lifted:  # contact_yield: enforce, a contact above P_y
            i = int(np.argmax(y_ex))
            check, contact, utilization = "contact yield", c.names[i], max(utilization, 1.0 + float(y_ex[i]))
        chatter = c.chatter_decides and c.chatter_stable is False
        if chatter:  # the forced-vibration analysis does not hold: its own reason
            check, contact = "chatter", "cutter-workpiece"
            utilization = max(utilization, c.chatter_spectral_radius)
        violation = self.violation(c)
        stable = (not lifted and not chatter and violation == 0.0 and utilization <= 1.0
                  and bool(np.all(c.liftoff_m <= 0)) and (not c.chatter_decides or c.chatter_stable is True))
        return Verdict(stable=stable, limiting_check=check, limiting_contact=contact, utilization=utilization,
                       violation=violation, worst_position_index=worst_pos)

    def rank_key(self, margins) -> Rank:
        """The candidate's place in the optimiser's ordering (see the module docstring)."""
        norm = float(np.linalg.norm(margins.clamp_forces_n))
        if margins.stable:
            return Rank(False, False, False, False, 0, 0.0, norm)
        if not margins.statically_feasible:
            return Rank(True, True, False, False, 0, 0.0, norm)
        e = self.excesses(margins)
        finite = np.isfinite(e)
        return Rank(True, False, bool(np.any(margins.static_lifted)),
                    margins.chatter_stable is False and getattr(margins, "chatter_decides", True),
                    int(np.sum(~finite)), float(e[finite].sum()), norm)

    def __repr__(self) -> str:
        return f"<criterion {self.name}: {', '.join(self.deciding_checks)}>"


def _register(name: str, description: str, aliases: tuple[str, ...] = ()):
    """Register a criterion class under ``name``; its ``name`` and ``description`` are set."""

    def deco(cls):
        unknown = set(cls.deciding_checks) - set(CHECKS)
        if unknown or not any(c in LOCAL_CHECKS for c in cls.deciding_checks):
            raise ValueError(f"criterion {name!r}: deciding checks {cls.deciding_checks} must be among {CHECKS} "
                             f"and include a local check {LOCAL_CHECKS}")
        cls.name, cls.description = name, description
        return CRITERIA.register(name, description, aliases)(cls)

    return deco


@_register("liftoff-restraint", "no lift-off (23a) at any contact and the restraint condition "
           "(lambda >= 1) at every instant", aliases=("default",))
class LiftoffRestraint(Criterion):
    deciding_checks = ("lift-off", "restraint")


@_register("paper", "the paper's printed test: no lift-off (23a) and no local slip (23b) at any contact")
class Paper(Criterion):
    deciding_checks = ("lift-off", "slip")


NONLINEAR_DESCRIPTION = ("certified: the nonlinear contact simulation (check 4) holds at every sampled tool "
                         "position (no separation after the entry transient, no drift)")


@CRITERIA.register("nonlinear", NONLINEAR_DESCRIPTION)
class Nonlinear(Criterion):
    """Decided by the nonlinear contact check at every sampled position (docs/model.md
    Section 7, check 4). The fast checks are not its final word (``docs/validation.md``: every
    fast check has false-safe cases); ``screen`` names the fast criterion whose optimum
    starts the certified search (:mod:`clampopt.study.certify`)."""

    name = "nonlinear"
    description = NONLINEAR_DESCRIPTION
    deciding_checks = ("nonlinear contact check",)
    certified = True
    screen = "liftoff-restraint"

    @staticmethod
    def verdict(fast, check):
        """Margins of the fast checks ``fast`` with the verdict of the nonlinear pass check
        ``check`` (a :class:`~clampopt.checks.nonlinear.NonlinearPassResult` over every
        sampled position). Utilisation: ``max (1 - min P(t) / P_static)`` over contacts and
        positions (1: a contact reaches zero force); violation: the share of positions that
        fail. Chatter decides here too (``analysis.chatter: decide``): the fast margins'
        spectral radius at every position that cuts (``fast.chatter_stable`` True needed; an
        unevaluated chatter check certifies nothing) and the regenerative arbiter's time
        history (limiting 'nonlinear chatter' where the vibration grows or teeth leave the cut)."""
        p_static = np.stack([r.static_normal_force_n for r in check.results])  # (n_pos, n_c)
        with np.errstate(divide="ignore", invalid="ignore"):
            use = np.where(p_static > 0, 1.0 - check.min_normal_force_n / p_static, np.inf)
        i_pos, i_c = np.unravel_index(int(np.argmax(use)), use.shape)
        failing = ~check.stable_at
        if check.stable:
            limiting, contact = "nonlinear separation margin", fast.names[i_c]
        else:
            worst = check.results[int(np.flatnonzero(failing)[0])]
            sep = worst.separated_contacts
            if np.any(sep):
                limiting, contact = "nonlinear separation", fast.names[int(np.argmax(sep))]
            else:
                limiting, contact = "nonlinear drift", "workpiece"
            if np.any(check.chatters_at[failing]) and not np.any(sep):
                limiting, contact = "nonlinear chatter", "cutter-workpiece"
        stable, utilization, violation = bool(check.stable), float(use.max()), float(failing.mean())
        if getattr(fast, "chatter_decides", True) and fast.chatter_stable is not True:
            stable = False
            limiting, contact = ("chatter" if fast.chatter_stable is False else "chatter not evaluated"), \
                "cutter-workpiece"
            utilization = max(utilization, fast.chatter_spectral_radius if fast.chatter_stable is False else np.inf)
            violation = max(violation, fast.chatter_spectral_radius - 1.0 if fast.chatter_stable is False else np.inf)
        return replace(fast, criterion="nonlinear", stable=stable, limiting_check=limiting,
                       limiting_contact=contact, utilization=utilization, violation=violation)


def get_criterion(criterion: "str | Criterion") -> Criterion:
    """A criterion object from a registered name, an alias or a criterion object."""
    if isinstance(criterion, Criterion):
        return criterion
    return CRITERIA.get(criterion)()
