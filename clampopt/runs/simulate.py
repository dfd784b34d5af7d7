"""``simulate``: milling force and the steady vibration of the fixtured workpiece along a pass
(docs/model.md Sections 5 and 6), with the chatter verdict at the operating point and, on
request, the time-domain transient, stability lobes and the nonlinear contact check.

The rigid workpiece responds through its 6-DOF dynamics at every sampled tool position; the
flexible one through the lowest modes of its FE mesh. Chatter, lobes and the time domain's
fixture modes always use the rigid dynamics (docs/model.md Section 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.io import plots, results
from clampopt.model import response as sim
from clampopt.model.case import Case
from clampopt.io.plausible import time_domain_limit
from clampopt.runs._common import (OptionError, clamp_forces, headline, plot_base, plot_path, resolve_pass,
                                  workpiece_model)

SETTLED_REVOLUTIONS = 10  # the time domain's peak is also reported after this many revolutions


@dataclass(frozen=True)
class ContactSprings:
    """Static preloads along the pass and the contact springs a response was computed on."""

    static: sim.PassStatics
    contact_stiffness_n_per_m: np.ndarray


@dataclass(frozen=True)
class Lobes:
    """Stability lobes: critical depth (m) and boundary kind per speed, for each labelled pass
    ('pass' this one; 'first', 'last' the first and last pass when they differ from it)."""

    speeds_rpm: np.ndarray
    curves: dict  # label -> (critical_depth_m, kind)
    resolved_min_rpm: float  # below it the intervals give < 6 a period of the fastest mode (this pass)
    convergence: object | None = None  # LobeConvergence of this pass: the doubled intervals, measured


@dataclass(frozen=True)
class SimulateRun:
    """The simulation of one pass."""

    case: Case
    pass_index: int
    model: str
    clamp_forces_n: np.ndarray
    setup: sim.PassSetup
    dynamics: sim.PassDynamics  # rigid dynamics (chatter, lobes, time domain)
    springs: ContactSprings  # what the steady response used (flexible: k_w = inf statics)
    response: object  # SteadyResponse or FlexibleSteadyResponse
    chatter: object  # ChatterResult
    flexible: object | None = None  # FlexiblePassModel
    time_domain: sim.TimeDomainResult | None = None
    lobes: Lobes | None = None
    nonlinear: object | None = None  # NonlinearPassResult

    @property
    def peak_cutting_force_n(self) -> np.ndarray:
        """max |F_x|, |F_y|, |F_z| of the force on the workpiece (N)."""
        return np.abs(self.setup.force_n).max(axis=0)

    @property
    def worst_position(self) -> int:
        """Sampled position of the worst lift-off (:func:`worst_liftoff`)."""
        return worst_liftoff(self.response.contact_displacement_m, self.springs.static.normal_approach_m)[0]

    def time_domain_peaks_m(self) -> tuple[float, float]:
        """Peak |d_z| over the whole time domain and after ``SETTLED_REVOLUTIONS`` revolutions."""
        td, c = self.time_domain, self.case.cutting
        dz = np.abs(td.contact_displacement_m[..., 2])
        settled = td.time_s > SETTLED_REVOLUTIONS * c.tooth_period_s * c.flutes
        return float(dz.max()), float(dz[settled].max())

    def lobes_summary_m(self) -> tuple[float, float, float]:
        """This pass's lobes: the minimum finite critical depth (m), the speed where it lies
        (rpm), and the depth at the speed nearest the operating one (m)."""
        d = self.lobes.curves["pass"][0]
        speeds = self.lobes.speeds_rpm
        i_op = int(np.argmin(np.abs(speeds - self.case.cutting.spindle_speed_rpm)))
        finite = np.where(np.isfinite(d), d, np.nan)
        if not np.any(np.isfinite(finite)):
            return float("inf"), float("nan"), float(d[i_op])
        i_min = int(np.nanargmin(finite))
        return float(d[i_min]), float(speeds[i_min]), float(d[i_op])

    def nonlinear_worst_position(self) -> int:
        """Index (into ``nonlinear.results``) of the position that fails hardest
        (:meth:`~clampopt.checks.nonlinear_result.NonlinearPassResult.worst`): the one the
        plot shows and the table quotes."""
        return self.nonlinear.worst()

    def motion_run(self) -> plots.MotionRun:
        """The contact motion at the worst lift-off position of the pass (:func:`worst_liftoff`: the
        position where the contact closest to lift-off comes closest), for
        :func:`clampopt.io.plots.contact_motion`; the label names that contact and its ratio."""
        s = self.setup
        w, c, ratio = worst_liftoff(self.response.contact_displacement_m, self.springs.static.normal_approach_m)
        return plots.MotionRun(f"pass {self.pass_index}, tool at {s.fronts_m[w] * 1e3:.0f} mm "
                               f"(worst lift-off: {self.case.fixture.names[c]}, d_z/δ_z {ratio:.2f})", s.time_s,
                               self.response.contact_displacement_m[w], self.springs.static.normal_approach_m[w])

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        return results.default_path(self.case, self.pass_index, "simulate", results_dir)

    def write(self, path: str | Path) -> Path:
        """``/simulate`` with ``chatter``, and ``time_domain``, ``nonlinear``, ``lobes`` when run."""
        s = self.setup
        with results.result_file(path, self.case, "simulate", self.pass_index) as f:
            results.write_workpiece(f, s.masses[0])
            results.write_static(f, self.springs.static.first)
            results.write_simulate(f, s, self.springs, self.response, self.case.cutting.tooth_frequency_hz,
                                   self.clamp_forces_n)
            if self.time_domain is not None:
                results.write_time_domain(f, self.time_domain)
            if self.nonlinear is not None:
                results.write_nonlinear(f["simulate"], self.nonlinear, s)
            results.write_chatter(f["simulate"], self.chatter, s)
            if self.lobes is not None:
                results.write_lobes(f["simulate"], self.lobes, self.case.analysis.chatter_method,
                                    self.case.analysis.chatter_intervals)
        return Path(path)

    def plot(self, path: str | Path, cutting_force: bool = True) -> list[Path]:
        """Next to ``path``: ``lobes.png``, ``nonlinear.png``, ``time_domain.png`` (when run),
        ``cutting_force.png`` (unless ``cutting_force`` is false) and ``contact_motion.png``, each
        prefixed with the result file's stem when that is not ``simulate`` (:func:`plot_path`)."""
        case, s, k, forces = self.case, self.setup, self.pass_index, self.clamp_forces_n
        base, names, out = plot_base(path, "simulate.h5"), case.fixture.names, []
        if self.lobes is not None:
            n = case.workpiece.tool_path.n_passes
            labels = {"pass": f"pass {k}", "first": "pass 1 (first)", "last": f"pass {n} (last)"}
            order = sorted(self.lobes.curves, key=lambda key: {"first": 1, "pass": k, "last": n}[key])
            out.append(plots.lobes(plot_path(base, "simulate", "lobes.png"), self.lobes.speeds_rpm,
                                   {labels[key]: self.lobes.curves[key] for key in order},
                                   case.cutting.spindle_speed_rpm, s.axial_depth_m,
                                   resonance_speeds_rpm(case, k, forces),
                                   headline=headline(case, None, f"stability lobes (chatter), modes of pass {k}",
                                                     forces)))
        if self.nonlinear is not None:
            w = self.nonlinear_worst_position()
            r, nl = self.nonlinear.results[w], self.nonlinear
            out.append(plots.nonlinear(
                plot_path(base, "simulate", "nonlinear.png"), names, r.min_normal_force_per_rev_n, r.max_normal_force_per_rev_n,
                r.static_normal_force_n, r.mean_position, r.transient_revolutions,
                headline(case, k, f"nonlinear contacts at the worst of {len(nl.positions)} positions, tool at "
                                  f"{s.fronts_m[nl.positions[w]] * 1e3:.0f} mm", forces),
                nonlinear_verdict_text(nl, s), nl.stable))
        if self.time_domain is not None:
            td = self.time_domain
            out.append(plots.time_domain(plot_path(base, "simulate", "time_domain.png"), names, td.front_m * 1e3,
                                         td.contact_displacement_m, self.springs.static.normal_approach_m[0],
                                         td.cutting_force_n,
                                         headline(case, k, "time domain over the whole pass (regenerative chip)",
                                                  forces)))
        if cutting_force:
            out.append(plots.cutting_force(plot_path(base, "simulate", "cutting_force.png"), s.time_s, s.force_n,
                                           headline=headline(case, k, "milling force on the workpiece "
                                                                      "(two revolutions)")))
        out.append(plots.contact_motion(plot_path(base, "simulate", "contact_motion.png"), names, [self.motion_run()],
                                        headline=headline(case, k, "dynamic motion at the contacts, worst lift-off position "
                                                                   "(largest d_z/δ_z)", forces)))
        return out


def worst_liftoff(contact_displacement_m, static_approach_m) -> tuple[int, int, float]:
    """``(position, contact, ratio)`` of the largest lift-off ratio ``max_t d_z / δ_z`` over the
    sampled positions and contacts (eq. (23a): the contact opens where the dynamic normal
    displacement ``d_z`` reaches the static approach ``δ_z``). ``contact_displacement_m``
    ``(n_pos, n_t, n_c, 3)``, ``static_approach_m`` ``(n_pos, n_c)``. A contact without preload
    (``δ_z <= 0``) opens at any ``d_z > 0`` (ratio inf). The position with the largest ``|d_z|``
    is not this one in general: a large ``d_z`` at a stiff, heavily preloaded contact (or towards
    the surface, ``d_z < 0``) says nothing about lift-off."""
    dz = np.asarray(contact_displacement_m, float)[..., 2].max(axis=1)  # (n_pos, n_c)
    delta = np.asarray(static_approach_m, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(delta > 0, dz / np.where(delta > 0, delta, 1.0), np.where(dz > 0, np.inf, 0.0))
    p, c = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    return int(p), int(c), float(ratio[p, c])


def nonlinear_verdict_text(nl, setup) -> str:
    """'UNSTABLE: fails at 21 of 21 positions; worst at tool 30 mm: L1 separates, drift 178 µm/rev'."""
    w = nl.worst()
    r = nl.results[w]
    n_fail = int((~nl.stable_at).sum())
    head = (f"STABLE: holds at all {len(nl.positions)} positions" if nl.stable else
            f"UNSTABLE: fails at {n_fail} of {len(nl.positions)} positions")
    sep = [n for n, b in zip(r.names, r.separated_contacts) if b]
    detail = (f"; worst at tool {setup.fronts_m[nl.positions[w]] * 1e3:.0f} mm: "
              + (f"{', '.join(sep)} separate{'s' if len(sep) == 1 else ''}, " if sep else "no separation, ")
              + f"drift {r.max_drift_per_rev_m * 1e6:.3g} µm/rev (limit {r.drift_tol_m * 1e6:.3g})")
    return head + detail


def plot_comparison(runs: list[SimulateRun], results_dir: str | Path | None = None) -> Path:
    """``results/<stem>/contact_motion_<k1>_<k2>....png``: the contact motion of several
    passes overlaid, each at its own worst lift-off position (:func:`worst_liftoff`), as the single-pass plots."""
    case = runs[0].case
    label = "_".join(str(r.pass_index) for r in runs)
    return plots.contact_motion(
        results.study_dir(case, results_dir) / f"contact_motion_{label}.png", case.fixture.names,
        [r.motion_run() for r in runs],
        headline=headline(case, None, f"dynamic motion at the contacts, passes "
                                      f"{', '.join(str(r.pass_index) for r in runs)}, each at its worst lift-off "
                                      "position (largest d_z/δ_z)", runs[0].clamp_forces_n))


def resonance_speeds_rpm(case: Case, pass_index: int, clamp_forces_n) -> list[tuple[float, str]]:
    """Spindle speeds whose tooth frequency (or its second harmonic) meets a rigid fixture
    mode: ``60 f / (flutes h)``, h = 1, 2, each with its label ('m1', 'm1/2')."""
    from clampopt.model.modal import rigid_modal

    fm = rigid_modal(case, pass_index, clamp_forces_n).modes.frequencies_hz
    return [(60 * f / case.cutting.flutes / h, f"m{m + 1}" + ("" if h == 1 else f"/{h}"))
            for m, f in enumerate(fm) for h in (1, 2)]


def pass_lobes_all(case: Case, pass_index: int, setup, dyn, clamp_forces_n, progress=None) -> Lobes:
    """Lobes of this pass, and of the first and last pass when they differ from it, over the
    configuration's speed range (``analysis.lobes_min_rpm .. lobes_max_rpm``). ``progress``:
    see :func:`run_simulate`."""
    from clampopt.checks.chatter import cutting_point_system, lobe_convergence, pass_lobes, resolved_min_speed_rpm

    p = progress or _Silent()
    an = case.analysis
    speeds = np.linspace(an.lobes_min_rpm, an.lobes_max_rpm, an.lobes_speeds)
    curves = {"pass": pass_lobes(case, setup, dyn, speeds, progress=lambda t: p.note(f"lobes of pass {pass_index}: {t}"))}
    p.step(f"lobes of pass {pass_index}")
    for label, other in (("first", 1), ("last", case.workpiece.tool_path.n_passes)):
        if other != pass_index:
            o_setup = sim.pass_setup(case, other)
            curves[label] = pass_lobes(case, o_setup, sim.pass_dynamics(case, o_setup, clamp_forces_n), speeds,
                                       progress=lambda t, o=other: p.note(f"lobes of pass {o}: {t}"))
            p.step(f"lobes of pass {other}")
    resolved = resolved_min_speed_rpm(cutting_point_system(case, setup, dyn, 0), case.cutting.flutes,
                                      an.chatter_intervals)
    p.note(f"lobes of pass {pass_index}: convergence in the intervals")
    convergence = lobe_convergence(case, setup, dyn, speeds, curves["pass"][0])
    return Lobes(speeds, curves, resolved, convergence)


class _Silent:
    """No progress (the default of the library calls)."""

    def step(self, label: str = "") -> None:
        pass

    def note(self, text: str) -> None:
        pass


def simulate_stages(case: Case, pass_index: int, model: str, time_domain: bool, lobes: bool, nonlinear: bool) -> int:
    """How many ``progress.step`` calls :func:`run_simulate` makes with these options."""
    n_lobes = 1 + sum(other != pass_index for other in (1, case.workpiece.tool_path.n_passes))
    return 3 + (model == "flexible") + time_domain + (n_lobes if lobes else 0) + nonlinear


def run_simulate(case: Case, pass_index: int | str = 1, clamp_forces_n=None, model: str | None = None,
                 time_domain: bool = False, lobes: bool = False, nonlinear: bool = False,
                 progress=None) -> SimulateRun:
    """Simulate ``pass_index`` at ``clamp_forces_n`` (N; default: the configuration's).

    ``model``: 'rigid' or 'flexible' workpiece (default: the configuration's); ``time_domain``:
    also the transient of the whole pass with the regenerative chip; ``lobes``: stability
    lobes of this, the first and the last pass; ``nonlinear``: the nonlinear contact check at
    every sampled position. Raises ``StaticInfeasibleError`` when the clamps cannot hold.
    ``progress``: an object with ``step(label)`` (a stage done; :func:`simulate_stages` of them)
    and ``note(text)`` (within a stage: lobe speeds), e.g. :class:`clampopt.cli._progress.Progress`.
    """
    from clampopt.checks.chatter import pass_chatter

    p = progress or _Silent()
    k = resolve_pass(case, pass_index)
    forces = clamp_forces(case, clamp_forces_n)
    model = workpiece_model(case, model)
    if time_domain and case.tool_path.source != "stripes":
        raise OptionError("--time-domain follows the stripe generator's straight pass at one feed and engagement; "
                          f"this configuration's tool path is a {case.tool_path.source} program: use the steady state "
                          "(without --time-domain) or --nonlinear")
    if time_domain and (why := time_domain_limit(case.spec)):
        raise OptionError(why)
    setup = sim.pass_setup(case, k)
    dyn = sim.pass_dynamics(case, setup, forces)
    p.step("statics and rigid dynamics")
    fmodel = None
    if model == "flexible":
        from clampopt.fe.response import flexible_pass_model, flexible_steady_response

        p.note("flexible workpiece: mesh, stiffness, modes")
        fmodel = flexible_pass_model(case, setup, forces)
        p.step("flexible workpiece: mesh and modes")
        resp = flexible_steady_response(setup, fmodel)
        springs = ContactSprings(fmodel.static, fmodel.contact_stiffness_n_per_m)
    else:
        resp = sim.steady_response(setup, dyn)
        springs = ContactSprings(dyn.static, dyn.contact_stiffness_n_per_m)
    p.step("steady response")
    td = None
    if time_domain:
        td = sim.time_domain(case, setup, dyn, flexible=fmodel)
        p.step("time domain")
    chat = pass_chatter(case, setup, dyn)
    p.step("chatter")
    lobe_run = pass_lobes_all(case, k, setup, dyn, forces, p) if lobes else None
    nl = None
    if nonlinear:
        from clampopt.checks.nonlinear import simulate_pass_nonlinear
        from clampopt.registry import WORKPIECE_MODELS

        p.note("nonlinear contact check")
        # on the model that decides: the flexible workpiece's reduced set-up (mode acceleration)
        nl_setup = WORKPIECE_MODELS.get(model).pass_setup(case, k) if model == "flexible" else setup
        nl = simulate_pass_nonlinear(case, nl_setup, forces)
        p.step("nonlinear contact check")
    return SimulateRun(case, k, model, forces, setup, dyn, springs, resp, chat, fmodel, td, lobe_run, nl)
