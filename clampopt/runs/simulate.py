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
from clampopt.runs._common import OptionError, clamp_forces, forces_text, plot_base, resolve_pass, workpiece_model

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
        """Sampled position with the largest normal contact motion |d_z|."""
        d = self.response.contact_displacement_m[..., 2]
        return int(np.argmax(np.abs(d).max(axis=(1, 2))))

    def time_domain_peaks_m(self) -> tuple[float, float]:
        """Peak |d_z| over the whole time domain and after ``SETTLED_REVOLUTIONS`` revolutions."""
        td, c = self.time_domain, self.case.cutting
        dz = np.abs(td.contact_displacement_m[..., 2])
        settled = td.time_s > SETTLED_REVOLUTIONS * c.tooth_period_s * c.flutes
        return float(dz.max()), float(dz[settled].max())

    def lobes_summary_m(self) -> tuple[float, float]:
        """Minimum finite critical depth of this pass's lobes, and the depth at the speed
        nearest the operating one (m)."""
        d = self.lobes.curves["pass"][0]
        i_op = int(np.argmin(np.abs(self.lobes.speeds_rpm - self.case.cutting.spindle_speed_rpm)))
        return float(np.nanmin(np.where(np.isfinite(d), d, np.nan))), float(d[i_op])

    def nonlinear_worst_position(self) -> int:
        """Index (into ``nonlinear.results``) of the position with the lowest normal force."""
        return int(np.argmin(self.nonlinear.min_normal_force_n.min(axis=1)))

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
                results.write_lobes(f["simulate"], self.lobes.speeds_rpm, self.lobes.curves)
        return Path(path)

    def plot(self, path: str | Path, cutting_force: bool = True) -> list[Path]:
        """Next to ``path``: ``lobes.png``, ``nonlinear.png`` (when run), ``cutting_force.png``
        (unless ``cutting_force`` is false) and ``contact_motion.png``."""
        case, s, k = self.case, self.setup, self.pass_index
        base, names, out = plot_base(path, "simulate.h5"), case.fixture.names, []
        if self.lobes is not None:
            labels = {"pass": f"pass {k}", "first": "first pass", "last": "last pass"}
            out.append(plots.lobes(base.with_name("lobes.png"), self.lobes.speeds_rpm,
                                   {labels[key]: v for key, v in self.lobes.curves.items()},
                                   case.cutting.spindle_speed_rpm, s.axial_depth_m,
                                   resonance_speeds_rpm(case, k, self.clamp_forces_n),
                                   title=f"{case.stem}: stability lobes, clamps "
                                         f"{forces_text(self.clamp_forces_n)} N"))
        if self.nonlinear is not None:
            w = self.nonlinear_worst_position()
            out.append(plots.nonlinear(base.with_name("nonlinear.png"), names, self.nonlinear.results[w],
                                       title=f"{case.stem}: nonlinear contacts, pass {k}, tool at "
                                             f"{s.fronts_m[self.nonlinear.positions[w]] * 1e3:.0f} mm"))
        if cutting_force:
            out.append(plots.cutting_force(base.with_name("cutting_force.png"), s.time_s, s.force_n,
                                           title=f"{case.stem}: force on the workpiece, pass {k} "
                                                 f"(two revolutions)"))
        w = self.worst_position
        out.append(plots.contact_motion(base.with_name("contact_motion.png"), names,
                                        [(f"pass {k}", s.time_s, self.response.contact_displacement_m[w])],
                                        title=f"{case.stem}: dynamic motion at the contacts, pass {k}, "
                                              f"front {s.fronts_m[w] * 1e3:.0f} mm"))
        return out


def plot_comparison(runs: list[SimulateRun], results_dir: str | Path | None = None) -> Path:
    """``results/<stem>/contact_motion_<k1>_<k2>....png``: the contact motion of several
    passes overlaid, each at its worst position."""
    case = runs[0].case
    label = "_".join(str(r.pass_index) for r in runs)
    return plots.contact_motion(
        results.study_dir(case, results_dir) / f"contact_motion_{label}.png", case.fixture.names,
        [(f"pass {r.pass_index}", r.setup.time_s, r.response.contact_displacement_m[r.worst_position]) for r in runs],
        title=f"{case.stem}: dynamic motion at the contacts, passes "
              f"{', '.join(str(r.pass_index) for r in runs)} (worst position of each)")


def resonance_speeds_rpm(case: Case, pass_index: int, clamp_forces_n) -> list[float]:
    """Spindle speeds whose tooth frequency (or its second harmonic) meets a rigid fixture
    mode: ``60 f / (flutes h)``, h = 1, 2."""
    from clampopt.model.modal import rigid_modal

    fm = rigid_modal(case, pass_index, clamp_forces_n).modes.frequencies_hz
    return [60 * f / case.cutting.flutes / h for f in fm for h in (1, 2)]


def pass_lobes_all(case: Case, pass_index: int, setup, dyn, clamp_forces_n, progress=None) -> Lobes:
    """Lobes of this pass, and of the first and last pass when they differ from it, over the
    configuration's speed range (``analysis.lobes_min_rpm .. lobes_max_rpm``). ``progress``:
    see :func:`run_simulate`."""
    from clampopt.checks.chatter import pass_lobes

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
    return Lobes(speeds, curves)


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

        p.note("nonlinear contact check")
        nl = simulate_pass_nonlinear(case, setup, forces)
        p.step("nonlinear contact check")
    return SimulateRun(case, k, model, forces, setup, dyn, springs, resp, chat, fmodel, td, lobe_run, nl)
