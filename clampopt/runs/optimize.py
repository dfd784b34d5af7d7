"""``optimize``: minimum clamping forces of a pass (docs/model.md Section 8, paper eqs. (26)-(27)),
optionally verified or refined by the nonlinear contact check (docs/model.md Section 7, check 4).

:func:`optimize_options` checks and bundles the options once; :func:`run_optimize` runs one
pass, :func:`run_optimize_passes` a list of them (:func:`parse_pass_range` reads
'first', 'last', 'N', 'A-B' or 'all').
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from clampopt.checks.criteria import with_yield
from clampopt.checks.stability import PassEvaluator
from clampopt.io import chatter_results, plots, results, robust_results
from clampopt.model.case import Case
from clampopt.model.response import PassSetup
from clampopt.registry import CRITERIA, OPTIMIZERS
from clampopt.runs._common import OptionError, choice, headline, plot_base, plot_path, resolve_pass
from clampopt.runs.stability import criterion_name, plot_checks
from clampopt.study.certify import CertifiedResult, certify
from clampopt.study.optimize import OptimizeResult, Settings, optimize, with_chatter_rounds

REFINEMENTS = ("nonlinear",)
GRID_MAX_CLAMPS = 3


def parse_pass_range(case: Case, text: str) -> list[int]:
    """'first', 'last', 'N', 'A-B' or 'all' -> pass indices (:class:`OptionError` naming --pass)."""
    t = text.strip().lower()
    n = case.workpiece.tool_path.n_passes
    if t == "all":
        return list(range(1, n + 1))
    if "-" in t and not t.startswith("-"):
        a, b = (resolve_pass(case, p) for p in t.split("-", 1))
        if a > b:
            raise OptionError(f"--pass {text!r}: empty range")
        return list(range(a, b + 1))
    return [resolve_pass(case, t)]


@dataclass(frozen=True)
class OptimizeOptions:
    """Checked options of an optimisation: method, criterion, settings, nonlinear post-steps."""

    method: str
    criterion: str
    settings: Settings
    verify: bool = False
    refine: str | None = None

    def record(self) -> dict:
        """The options as plain data (what the result's input digest covers)."""
        return {"method": self.method, "criterion": self.criterion, "settings": self.settings.model_dump(mode="json"),
                "verify": bool(self.verify), "refine": self.refine}


def optimize_options(case: Case, method: str | None = None, criterion: str | None = None, verify: bool = False,
                     refine: str | None = None, **settings_overrides) -> OptimizeOptions:
    """Check the options against the registries and the case (:class:`OptionError` naming the
    option). ``settings_overrides``: fields of :class:`~clampopt.study.optimize.Settings`
    (``seed``, ``particles``, ``upper_bound_n``, ...; ``None`` keeps the configuration's)."""
    crit = criterion_name(case, criterion)
    meth = choice(OPTIMIZERS, method or case.optimizer.method, "--method")
    try:
        settings = Settings.from_spec(case.optimizer, **settings_overrides)
    except ValueError as exc:
        raise OptionError(f"optimizer bounds: {exc}") from None
    if refine is not None and refine not in REFINEMENTS:
        raise OptionError(f"--refine {refine!r}: the only refinement is 'nonlinear'")
    if refine is not None and getattr(CRITERIA.get(crit), "certified", False):
        raise OptionError(f"--refine {refine}: the {crit} criterion's answer is certified already; "
                          "refine the answer of a fast criterion (--criterion liftoff-restraint or paper)")
    if meth == "grid" and case.fixture.n_clamps > GRID_MAX_CLAMPS:
        raise OptionError(f"--method grid handles up to three clamps; this fixture has {case.fixture.n_clamps}")
    return OptimizeOptions(meth, crit, settings, verify, refine)


@dataclass(frozen=True)
class OptimizeRun:
    """The answer of one pass under the criterion in force, with what produced it.

    ``result`` is the answer (``/optimize``): under a certified criterion the certified
    forces, after ``--refine nonlinear`` the refined ones. ``linear``: the fast-criterion
    optimum when the answer is not it (``/optimize/linear``). ``check``: the nonlinear check
    at every sampled position of the answer (certified criterion, ``--verify``, ``--refine``)."""

    case: Case
    pass_index: int
    options: OptimizeOptions
    setup: PassSetup
    result: OptimizeResult
    linear: OptimizeResult | None = None
    check: object | None = None  # NonlinearPassResult at the answer, every sampled position
    certified: CertifiedResult | None = None
    refined: object | None = None  # RefineResult
    continuation: "Continuation | None" = None
    chatter_limit: object | None = None  # ChatterAdvice: chatter-free depth (and speeds when it chatters)
    robust: object | None = None  # RobustRecord: the uncertainty set the answer holds over
    answer_margins: object | None = None  # AnswerMargins: how far from failure the answer is

    @property
    def stable(self) -> bool:
        """The answer holds under the criterion in force (and, with ``--verify``, in the
        nonlinear check)."""
        return bool(self.result.stable) and (self.check is None or bool(self.check.stable))

    @property
    def rejected_by_nonlinear_check(self) -> bool:
        """``--verify`` ran and the nonlinear check fails at the reported answer."""
        return self.options.verify and self.check is not None and not self.check.stable

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.default_path(self.case, self.pass_index, "optimize", results_dir)

    def write(self, path: str | Path) -> Path:
        """``/optimize`` (+ ``linear``, ``nonlinear``, ``verify``, ``refine``) and ``/stability``
        at the answer."""
        inputs = results.input_digest(self.case, self.options.record())
        with results.result_file(path, self.case, "optimize", self.pass_index, inputs) as f:
            results.write_workpiece(f, self.setup.masses[0], self.setup.workpiece)
            g = results.write_optimize(f, self.result, self.options.settings)
            self._write_actuators(g)
            st = results.write_stability(f, self.result.margins, self.setup)
            chatter_results.write_chatter_check(st, self.result.margins, self.setup)
            if self.chatter_limit is not None:
                chatter_results.write_chatter_limit(g, self.chatter_limit)
            if self.check is not None and self.check.regenerative:
                chatter_results.write_regeneration(st, self.check)
            if self.linear is not None:
                results.write_linear(g, self.linear)
            if self.certified is not None:
                results.write_certified(g, self.certified, self.check, self.setup)
            elif self.check is not None and self.refined is None:
                results.write_nonlinear(g, self.check, self.setup, "verify")
            if self.refined is not None:
                results.write_refine(g, self.refined, self.setup)
            if self.continuation is not None:
                self.continuation.write(g)
            if self.robust is not None:
                robust_results.write_robust(g, self.robust)
            if self.answer_margins is not None:
                robust_results.write_margins(g, self.answer_margins)
        return Path(path)

    def _write_actuators(self, g) -> None:
        """Per-clamp force range in force, supply pressure (bar, clamps with a piston area) and
        ``P / P_y`` per contact at the answer."""
        fx, s = self.case.fixture, self.options.settings
        lo, hi = fx.clamp_bounds(s.lower_bound_n, s.upper_bound_ceiling_n)
        results.put(g, "clamp_lower_bound_n", lo, "N", "per-clamp lower bound (min_force_n or lower_bound_n)")
        results.put(g, "clamp_upper_bound_n", hi, "N", "per-clamp upper bound (max_force_n or the ceiling)")
        if fx.has_piston_area:
            results.put(g, "clamp_pressure_bar", fx.supply_pressure_bar(self.result.clamp_forces_n), "bar",
                        "hydraulic supply pressure F / piston_area_mm2 per clamp (nan: no piston area)")
        results.put(g, "yield_utilization", self.result.margins.yield_utilization, "1",
                    "P / P_y per contact, static preload, max over the pass (eq. (21))")
        results.put(g, "contact_yield_enforced", bool(fx.enforce_yield), "",
                    "contact_yield: enforce (P / P_y <= 1 is a constraint of the optimiser)")

    def plot(self, path: str | Path) -> list[Path]:
        """``optimize.png`` (convergence; the certified search's directions),
        ``optimize_stability.png`` and ``optimize_checks_along_pass.png`` (the checks at the
        answer) next to ``path``."""
        base, o, k, res = plot_base(path, "optimize.h5"), self.options, self.pass_index, self.result
        case = self.case
        search = None
        if self.certified is not None and len(self.certified.directions):
            search = plots.DirectionSearch(self.certified.directions, self.certified.holding_norm_n,
                                           case.fixture.clamp_names)
        conv = plots.convergence(base.with_suffix(".png"), res.history_gbest_norm_n, res.history_gbest_stable,
                                 case.fixture.clamp_names, res.clamp_forces_n, res.method, res.stable,
                                 res.upper_bound_n, headline(case, k, f"search for the minimum clamp forces "
                                                                      f"({res.method})", criterion=o.criterion),
                                 search)
        return [conv] + plot_checks(case, k, res.margins, self.setup.fronts_m, self.check, self.setup,
                                    plot_path(base, "optimize", "optimize_stability.png"),
                                    plot_path(base, "optimize", "optimize_checks_along_pass.png"), "checks at the answer")


@dataclass(frozen=True)
class Continuation:
    """How a pass of a continued study was started (docs/model.md Section 8.5).

    ``mode``: 'global' (an anchor pass, or continuation off), 'local' (a local search from
    the previous pass's answer ``start_n``), 'fallback' (the local answer was not trusted,
    ``reason`` says why, and the global search gave the answer)."""

    mode: str
    from_pass: int = -1
    start_n: np.ndarray | None = None
    reason: str = ""

    def write(self, g) -> None:
        c = g.create_group("continuation")
        c.attrs["description"] = "how this pass was started: global search, or local from the previous answer"
        results.put(c, "mode", self.mode, "", "global (anchor pass) | local | fallback (local not trusted)")
        results.put(c, "from_pass", int(self.from_pass), "", "pass whose answer started the local search (-1: none)")
        start = np.full(g["clamp_forces_n"].shape, np.nan) if self.start_n is None else self.start_n
        results.put(c, "start_clamp_forces_n", np.asarray(start, float), "N", "the previous pass's answer")
        results.put(c, "reason", self.reason, "", "why the local answer needed the global search")


def continues(options: OptimizeOptions, pass_index: int) -> bool:
    """Whether ``pass_index`` starts from its predecessor's answer: method ``rays`` and not an
    anchor pass (1, 1 + N, 1 + 2N, ... with N = ``global_search_every``)."""
    every = options.settings.global_search_every
    return options.method == "rays" and every > 1 and (pass_index - 1) % every != 0


def run_optimize(case: Case, pass_index: int | str = 1, options: OptimizeOptions | None = None,
                 progress: Callable[[str], None] | None = None, start: PassAnswer | None = None) -> OptimizeRun:
    """The answer of ``pass_index`` under the criterion in force (``options``:
    :func:`optimize_options`, default the configuration's); ``progress`` receives one line
    per iteration. A certified criterion (``nonlinear``) runs the fast-criterion optimiser
    first and starts the certified search (:func:`clampopt.study.certify.certify`) from it.
    ``start``: the previous pass's answer (continuation, :func:`run_optimize_passes`): a
    local search from it, the global search only when the local answer is not trusted."""
    k = resolve_pass(case, pass_index)
    o = options or optimize_options(case)
    crit = CRITERIA.get(o.criterion)
    if start is not None and o.method != "rays":
        raise OptionError(f"continuation needs --method rays (given {o.method})")
    if case.uncertainty is not None:
        from clampopt.runs.robust import run_robust

        solve = _run_certified if getattr(crit, "certified", False) else _run_fast
        return with_chatter_limit(run_robust(case, k, o, crit, progress, start, solve))
    if getattr(crit, "certified", False):
        return with_chatter_limit(_run_certified(case, k, o, crit, progress, start))
    return with_chatter_limit(_run_fast(case, k, o, crit, progress, start))


def with_margins(run: OptimizeRun, sensitivity: bool = True) -> OptimizeRun:
    """The run with its margins (:func:`clampopt.study.margins.answer_margins`) under the
    deciding criterion on the nominal inputs."""
    from clampopt.study.margins import answer_margins

    crit = CRITERIA.get(run.options.criterion)
    active = None if run.certified is None else run.certified.active_positions
    # the certified answer's certificate is the margins' full check on the nominal inputs
    certificate = run.certified is not None and run.robust is None and bool(run.result.stable)
    return replace(run, answer_margins=answer_margins(run.case, run.pass_index, run.result.clamp_forces_n,
                                                      run.options.criterion, bool(getattr(crit, "certified", False)),
                                                      sensitivity, active, certificate))


def with_chatter_limit(run: OptimizeRun) -> OptimizeRun:
    """The run with its chatter figures (:func:`clampopt.checks.chatter.advice.chatter_limit`):
    the chatter-free depth at the answer (the depth ratio, the chatter margin in depth); when
    the answer chatters, the advice at the upper bounds (the stiffest fixture the bounds
    allow) with the nearest chatter-free speeds, also in the message."""
    from clampopt.checks.chatter.advice import chatter_limit

    m, s = run.result.margins, run.options.settings
    upper = run.case.fixture.clamp_bounds(s.lower_bound_n, s.upper_bound_ceiling_n)[1]
    lim = chatter_limit(run.case, run.setup, m, run.result.clamp_forces_n, upper)
    if lim is None:
        return run
    robust = run.robust
    if not run.result.stable and m.limiting_check == "chatter" and (robust is None or robust.infeasible):
        over_set = robust is not None  # no force within the bounds holds over the set
        message = ("the cut chatters for every clamp force within the bounds (spectral radius "
                   f"{m.chatter_spectral_radius:.3f} at the least-violating candidate"
                   + (", over the set's scenarios); at the nominal inputs: " if over_set else "): ")
                   + "; ".join(lim.lines()))
        if over_set:  # the set's own words first: which input makes it infeasible
            message = f"{run.robust.message}; {message}"
        return replace(run, chatter_limit=lim, result=replace(run.result, message=message))
    return replace(run, chatter_limit=lim)


def _run_fast(case: Case, k: int, o: OptimizeOptions, crit, progress, start, scenarios=None) -> OptimizeRun:
    """A fast criterion's answer (and its ``--verify`` / ``--refine``); ``scenarios``: holding
    in every one of them (:mod:`clampopt.study.robust`)."""
    if scenarios is None:
        ev = PassEvaluator(case, k, o.criterion)
    else:
        from clampopt.study.robust import ScenarioEvaluator, evaluator_member

        ev = ScenarioEvaluator(case.uncertainty, [evaluator_member(case, k, o.criterion, sc) for sc in scenarios])
    if start is not None:
        from clampopt.study.certify import rays

        res = with_chatter_rounds(ev, lambda: rays(ev, o.settings, progress, start_n=start.clamp_forces_n), progress)
        why = res.extras.get("fallback", "")
        cont = Continuation("fallback" if why else "local", k - 1, start.clamp_forces_n, why)
    else:
        res = optimize(ev, o.settings, o.method, progress)
        cont = Continuation("global")
    return _post_steps(case, k, o, crit, ev, res, cont)


def _post_steps(case, k, o, crit, ev, res, cont) -> OptimizeRun:
    """``--verify`` or ``--refine nonlinear`` on a fast-criterion optimum."""
    if not (o.verify or o.refine) or not res.margins.statically_feasible:
        return OptimizeRun(case, k, o, ev.setup, res, continuation=cont)
    from clampopt.checks.nonlinear import simulate_pass_nonlinear
    from clampopt.checks.refine import refine_nonlinear

    if o.refine:
        ceiling = case.fixture.clamp_bounds(o.settings.lower_bound_n, o.settings.upper_bound_ceiling_n)[1]
        ref = refine_nonlinear(case, ev.setup, res.clamp_forces_n, ceiling)
        margins = with_yield(crit_nonlinear().verdict(ev(ref.clamp_forces_n, all_checks=True), ref.check))
        answer = replace(res, clamp_forces_n=ref.clamp_forces_n, norm_n=float(np.linalg.norm(ref.clamp_forces_n)),
                         stable=bool(margins.stable and res.stable), margins=margins,
                         message=res.message or ("" if ref.stable else "the nonlinear check does not hold up to "
                                                 "the bound ceiling along the optimum's direction"))
        return OptimizeRun(case, k, o, ev.setup, answer, linear=res, check=ref.check, refined=ref, continuation=cont)
    check = simulate_pass_nonlinear(case, ev.setup, res.clamp_forces_n)
    return OptimizeRun(case, k, o, ev.setup, res, check=check, continuation=cont)


def crit_nonlinear():
    """The certified criterion object (its ``verdict`` turns a nonlinear check into margins)."""
    return CRITERIA.get("nonlinear")


def _run_certified(case: Case, k: int, o: OptimizeOptions, crit, progress, start=None,
                   scenarios=None) -> OptimizeRun:
    from clampopt.study.certify import NonlinearOracle

    if scenarios is None:
        ev = PassEvaluator(case, k, crit.screen, screen=True)  # the certified search decides chatter
        oracle = NonlinearOracle(case, ev.setup)
    else:
        from clampopt.study.robust import ScenarioEvaluator, ScenarioOracle, evaluator_member, oracle_member

        ev = ScenarioEvaluator(case.uncertainty, [evaluator_member(case, k, crit.screen, sc, screen=True)
                                                  for sc in scenarios])
        oracle = ScenarioOracle(case.uncertainty, [oracle_member(case, k, sc) for sc in scenarios])
    s = o.settings
    lower, upper = case.fixture.clamp_bounds(s.lower_bound_n, s.upper_bound_ceiling_n)
    lin, cont = None, Continuation("global")
    if start is not None:  # continuation: no fast start, a local certified search from the neighbour
        if start.active_positions is not None:
            oracle.seed_active(start.active_positions)
        cert = certify(case, ev.setup, lower, upper, start_n=start.clamp_forces_n, progress=progress,
                       oracle=oracle, local=True)
        why = cert.extras.get("fallback", "")
        cont = Continuation("fallback" if why else "local", k - 1, start.clamp_forces_n, why)
        if why and progress:
            progress(f"continuation: {why}; global search")
    if start is None or cont.reason:
        lin = optimize(ev, o.settings, o.method, progress)
        cert = certify(case, ev.setup, lower, upper, start_n=lin.clamp_forces_n if lin.stable else None,
                       progress=progress, oracle=oracle)
    margins = with_yield(crit.verdict(ev(cert.clamp_forces_n, all_checks=True), cert.certificate))
    hist = cert.history_clamp_forces_n
    if len(hist) == 0:
        hist = cert.clamp_forces_n[None, :]
    res = OptimizeResult(
        pass_index=k, method="rays", criterion=o.criterion, clamp_forces_n=cert.clamp_forces_n,
        norm_n=cert.norm_n, stable=cert.stable, evaluations=cert.simulations, upper_bound_n=s.upper_bound_ceiling_n,
        history_gbest_norm_n=np.linalg.norm(hist, axis=1), history_gbest_clamp_forces_n=hist,
        history_gbest_stable=np.full(len(hist), cert.stable), margins=margins,
        wall_time_s=(lin.wall_time_s if lin is not None else 0.0) + cert.wall_time_s, seed=s.seed,
        message=cert.message)
    return OptimizeRun(case, k, o, ev.setup, res, linear=lin, check=cert.certificate, certified=cert,
                       continuation=cont)


def reuse_reason(case: Case, options: OptimizeOptions, path: str | Path) -> str | None:
    """Why the result at ``path`` cannot be reused for ``case`` under ``options`` (``None``: it
    can): 'no result', 'unreadable result', 'result schema changed', 'configuration changed',
    'options changed'. The rule of ``--skip-existing``, ``make all-passes`` and the Snakemake
    workflow: a pass is reused only when its input digest matches."""
    if not Path(path).exists():
        return "no result"
    old = results.read_inputs(path)
    if old is None:
        return "unreadable result"
    new = results.input_digest(case, options.record())
    if old["input_digest"] == new["input_digest"]:
        return None
    if old["schema_version"] != new["schema_version"] or not old["input_digest"]:
        return "result schema changed"
    if old["input_config_sha256"] != new["input_config_sha256"]:
        return "configuration changed"
    return "options changed"


@dataclass(frozen=True)
class PassAnswer:
    """What a continued pass takes from its predecessor: the answer and, under a certified
    criterion, the positions that failed during its search (the next search starts with them)."""

    clamp_forces_n: np.ndarray
    active_positions: np.ndarray | None = None
    scenarios: tuple = ()  # with an uncertainty set: the scenarios the answer was certified on

    @classmethod
    def of(cls, run: "OptimizeRun") -> "PassAnswer | None":
        if not run.result.stable:
            return None
        active = None if run.certified is None else np.asarray(run.certified.active_positions, int)
        scenarios = () if run.robust is None else tuple(run.robust.scenarios)
        return cls(np.asarray(run.result.clamp_forces_n, float), active, scenarios)


NOT_STORED = object()
"""``stored(k)``'s answer when pass ``k`` has no reusable result."""


def stored_answers(case: Case, options: OptimizeOptions, results_dir: str | Path | None = None):
    """``stored(k)`` for :func:`run_optimize_passes`: the answer of pass ``k`` from its result
    file at the default path when that file is reusable (:func:`reuse_reason`): the forces if
    stable, ``None`` if not; :data:`NOT_STORED` otherwise."""
    def stored(k: int):
        path = results.default_path(case, k, "optimize", results_dir)
        if reuse_reason(case, options, path) is not None:
            return NOT_STORED
        row = results.read_pass_summary(path)
        if not row["stable"]:
            return None
        return PassAnswer(np.asarray(row["clamp_forces_n"], float), results.read_active_positions(path),
                          robust_results.read_scenarios(path))
    return stored


def run_optimize_passes(case: Case, passes: list[int], options: OptimizeOptions | None = None,
                        progress: Callable[[str], None] | None = None,
                        skip: Callable[[int], bool] | None = None,
                        stored: Callable[[int], object] | None = None) -> Iterator[OptimizeRun]:
    """:func:`run_optimize` for each of ``passes`` in turn, yielding each result as it is
    done; passes for which ``skip(k)`` is true are left out (resuming a study).

    Continuation (:func:`continues`): a pass starts from its predecessor's answer, which
    comes from this run, from ``stored(k - 1)`` (the :class:`PassAnswer` of a reusable result
    file, ``None`` for a reusable unstable one, :data:`NOT_STORED` for none), or is computed
    here from the pass's anchor on (not yielded). The answer of a pass is therefore the same
    whichever range, chunking or ``-j`` produced it: anchors are global, each other pass
    continues from the same predecessor."""
    o = options or optimize_options(case)
    answers: dict[int, PassAnswer | None] = {}

    def answer_of(j: int):
        if j in answers:
            return answers[j]
        got = stored(j) if stored is not None else NOT_STORED
        if got is NOT_STORED:
            if progress:
                progress(f"continuation: pass {j} (not stored) computed first")
            got = PassAnswer.of(run_optimize(case, j, o, None, start_of(j)))
        answers[j] = got
        return got

    def start_of(j: int):
        return answer_of(j - 1) if continues(o, j) else None

    for k in passes:
        if skip is not None and skip(k):
            continue
        run = run_optimize(case, k, o, progress, start_of(k))
        answers[k] = PassAnswer.of(run)
        yield run


def max_yield_utilization(run: OptimizeRun) -> float:
    """Largest ``P / P_y`` of the static preload at the optimum."""
    return float(np.nanmax(run.result.margins.yield_utilization))
