"""The boolean oracles of the ray search (:mod:`clampopt.study.certify`): ``F -> holds?`` for
one pass under the certified criterion (:class:`NonlinearOracle`: the nonlinear contact check
at the sampled positions, with early exit, an active set of positions and a cache, and the
chatter check) or under a fast criterion (:class:`EvaluatorOracle`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from clampopt.checks.nonlinear import NonlinearPassResult, simulate_nonlinear, simulate_pass_nonlinear
from clampopt.model.case import Case
from clampopt.model.response import PassSetup
from clampopt.model.statics import StaticInfeasibleError


class _Chatters(Exception):
    """The chatter check failed at ``position`` (a candidate of the certified search)."""

    def __init__(self, position: int):
        super().__init__(position)
        self.position = position


class NonlinearOracle:
    """``F -> holds?`` for one pass, with early exit, an active set of positions and a cache.

    ``check(F, full=False)`` integrates the active positions (most recent failure first) and
    stops at the first failure; ``full=True`` integrates every position in the same order,
    also stopping at the first failure. Chatter decides as well (``analysis.chatter:
    decide``, :mod:`clampopt.checks.chatter.deciding`), as a lazy constraint: ``full`` checks and
    ``confirm`` always evaluate it (every position that cuts); the search's checks only once a
    confirmation has found chatter (``chatter_in_search``), at the chatter check's active
    positions, before the integrations once chatter has failed more often than they have in
    this pass, after them otherwise.

    ``steady_exit`` (default): the search's integrations stop at the periodic steady state
    (``simulate_nonlinear(stop_at_steady_state=True)``); ``confirm``, the certificate, always
    runs every revolution, so a steady-state exit can cost the search a step, never the
    certificate its verdict."""

    def __init__(self, case: Case, setup: PassSetup, steady_exit: bool = True, **nonlinear_kwargs):
        self.case, self.setup = case, setup
        self.steady_exit = steady_exit
        self.kwargs = nonlinear_kwargs
        self.order: list[int] = []  # active positions, most recent failure first
        self.simulations = 0
        self._cache: dict[tuple, tuple[bool, int | None]] = {}
        self._chatter = None
        self.chatter_in_search = False
        self.chatter_checks = 0
        self._fails = {"chatter": 0, "nonlinear": 0}

    @property
    def chatter(self):
        """The pass's :class:`~clampopt.checks.chatter.deciding.PassChatter` (active positions)."""
        if self._chatter is None:
            from clampopt.checks.chatter.deciding import PassChatter

            self._chatter = PassChatter(self.case, self.setup)
        return self._chatter

    def chatter_holds(self, clamp_forces_n, full: bool = False):
        """The chatter check at ``F`` (None when ``analysis.chatter: report``): the active
        positions (``full``: every position that cuts), norm bound or eigenvalues."""
        from clampopt.checks.chatter.advice import dynamics_at

        if not self.case.analysis.chatter_decides:
            return None
        self.chatter_checks += 1
        dyn = dynamics_at(self.case, self.setup, clamp_forces_n)
        return self.chatter.check(dyn) if full else self.chatter.check_active(dyn)

    def _one(self, f: np.ndarray, p: int) -> bool:
        self.simulations += 1
        try:
            res = simulate_nonlinear(self.case, self.setup, p, f, stop_at_failure=True,
                                     stop_at_steady_state=self.steady_exit, **self.kwargs)
        except StaticInfeasibleError:
            return False
        return bool(res.stable) and self.within_yield(res.static_normal_force_n)

    def within_yield(self, static_normal_force_n) -> bool:
        """``contact_yield: enforce`` is a constraint of the search: ``P / P_y <= 1`` at every
        contact (static preload; always true under ``report``)."""
        fx = self.case.fixture
        return not (fx.enforce_yield and np.any(np.asarray(static_normal_force_n) > fx.laws.yield_force_n))

    def seed_active(self, positions) -> None:
        """Start with ``positions`` active (continuation: the positions that failed during the
        previous pass's search; with the same positions the same search, whoever ran it)."""
        self.order = [int(p) for p in sorted(positions) if 0 <= int(p) < self.setup.n_positions]
        self._cache.clear()

    def _fail(self, p: int) -> None:
        if p in self.order:
            self.order.remove(p)
        else:  # a new active position: a cached "holds" on the old active set no longer says so
            self._cache = {k: v for k, v in self._cache.items() if k[1] or not v[0]}
        self.order.insert(0, p)

    def check(self, clamp_forces_n, full: bool = False) -> tuple[bool, int | None]:
        """(holds, first failing position or None) on the active set (``full``: on all)."""
        f = np.asarray(clamp_forces_n, float)
        key = (tuple(np.round(f, 6)), full)
        if key in self._cache:
            return self._cache[key]
        rest = [p for p in range(self.setup.n_positions) if p not in self.order]
        positions = self.order + rest if (full or not self.order) else list(self.order)
        out: tuple[bool, int | None] = (True, None)
        with_chatter = full or self.chatter_in_search
        chatter_first = with_chatter and self._fails["chatter"] > self._fails["nonlinear"]
        try:
            if chatter_first:
                self._chatter_or_raise(f, full)
            for p in positions:
                if not self._one(f, p):
                    self._fail(p)
                    self._fails["nonlinear"] += 1
                    out = (False, p)
                    break
            if out[0] and with_chatter and not chatter_first:
                self._chatter_or_raise(f, full)
        except _Chatters as exc:
            out = (False, exc.position)
        self._cache[key] = out
        if out[0] and full:
            self._cache[(key[0], False)] = out
        return out

    def _chatter_or_raise(self, f, full: bool) -> None:
        try:
            v = self.chatter_holds(f, full)
        except StaticInfeasibleError:
            raise _Chatters(-1) from None
        if v is not None and not v.stable:
            self._fails["chatter"] += 1
            raise _Chatters(int(v.failing[0]))

    def confirm(self, clamp_forces_n) -> NonlinearPassResult:
        """The full nonlinear check at every sampled position (the certificate); under
        ``contact_yield: enforce`` a position whose static preload exceeds a yield limit fails,
        and so does one that chatters (spectral radius, every position that cuts). The
        chatter check runs first: where it fails the verdict is decided, and only the
        positions that chatter are integrated (their regenerative histories are the record)."""
        try:
            ch = self.chatter_holds(clamp_forces_n, full=True)
        except StaticInfeasibleError:
            ch = None
        chatters = ch is not None and not ch.stable
        res = simulate_pass_nonlinear(self.case, self.setup, clamp_forces_n,
                                      positions=ch.failing if chatters else None, **self.kwargs)
        self.simulations += len(res.positions)
        yield_ok = np.array([self.within_yield(r.static_normal_force_n) for r in res.results])
        if not yield_ok.all():
            res = replace(res, stable_at=res.stable_at & yield_ok)
        if chatters:
            res = replace(res, stable_at=res.stable_at & ~np.isin(res.positions, ch.failing))
            if not self.chatter_in_search:  # the lazy constraint is needed: the search's checks include it now
                self.chatter_in_search = True
                self._cache.clear()
        for i in np.flatnonzero(~res.stable_at)[::-1]:
            self._fail(int(res.positions[i]))
        return res


class EvaluatorOracle:
    """The oracle of a fast criterion: ``F -> evaluator(F).stable`` (one evaluation a check)."""

    def __init__(self, evaluator):
        self.evaluator = evaluator
        self.order: list[int] = []

    def check(self, clamp_forces_n, full: bool = False) -> tuple[bool, int | None]:
        m = self.evaluator.batch(np.asarray(clamp_forces_n, float)[None, :])[0]
        return bool(m.stable), None if m.stable else 0

    def confirm(self, clamp_forces_n):
        return self.evaluator.batch(np.asarray(clamp_forces_n, float)[None, :])[0]
