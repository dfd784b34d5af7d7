"""The Python API: one call per CLI command, each returning a result object.

    from clampopt.api import load_config, run_stability
    case = load_config("configs/pocket.yaml")
    run = run_stability(case, 1, [6830, 4330])      # pass 1, clamp forces in N
    run.margins.liftoff_ratio, run.stable
    run.write("stability.h5"); run.plot("stability.h5")

=============  =================================================  ======================
command        call                                               result
=============  =================================================  ======================
static         ``run_static(case, pass_index, clamp_forces_n)``   :class:`StaticRun`
modal          ``run_modal(case, pass_index, clamp_forces_n,      :class:`ModalRun`
               modes, model, workpiece_stiffness)``
simulate       ``run_simulate(case, pass_index, clamp_forces_n,   :class:`SimulateRun`
               model, time_domain, lobes, nonlinear)``
stability      ``run_stability(case, pass_index, clamp_forces_n,  :class:`StabilityRun`
               criterion, quasi_static)``
optimize       ``run_optimize(case, pass_index,                   :class:`OptimizeRun`
               optimize_options(case, method, criterion, ...))``
               ``run_optimize_passes(case, passes, options)``     iterator of OptimizeRun
schedule       ``run_schedule(case, results_dir, passes,          :class:`ScheduleRun`
               accept_mixed)``
info           ``run_info(case)``                                 :class:`InfoRun`
=============  =================================================  ======================

``pass_index`` is 1-based or ``'first'``/``'last'`` (``run_modal`` also takes ``'all'``);
``clamp_forces_n=None`` means the configuration's nominal forces. Bad options raise
:class:`OptionError` (a ``ValueError`` naming the option); clamps that cannot hold the
workpiece statically raise :class:`StaticInfeasibleError`. Every result has
``default_path(results_dir)``, ``write(path)`` and ``plot(path)``. This module imports the
numerical stack; ``import clampopt`` alone does not.
"""

from clampopt.io.config import ConfigError, load_config
from clampopt.io.results import default_path, study_dir
from clampopt.model.case import Case
from clampopt.model.statics import StaticInfeasibleError
from clampopt.runs._common import OptionError
from clampopt.runs.modal import ModalRun, run_modal
from clampopt.runs.info import InfoRun, run_info
from clampopt.runs.optimize import (OptimizeOptions, OptimizeRun, optimize_options, parse_pass_range, reuse_reason,
                                    run_optimize, run_optimize_passes, with_margins)
from clampopt.runs.report import ReportRun, run_report
from clampopt.runs.schedule import MissingPassesError, MixedInputsError, ScheduleRun, run_schedule
from clampopt.runs.simulate import SimulateRun, plot_comparison, run_simulate
from clampopt.runs.stability import StabilityRun, run_stability
from clampopt.runs.static import StaticRun, run_static
from clampopt.runs.toolpath import ToolpathRun, export_gcode, run_toolpath

__all__ = [
    "Case", "ConfigError", "InfoRun", "MissingPassesError", "MixedInputsError", "ModalRun", "OptimizeOptions", "OptimizeRun", "OptionError",
    "ReportRun", "ScheduleRun", "SimulateRun", "StabilityRun", "StaticInfeasibleError", "StaticRun", "ToolpathRun",
    "default_path", "export_gcode",
    "load_config", "optimize_options", "parse_pass_range", "plot_comparison", "reuse_reason", "run_info",
    "run_modal", "run_optimize",
    "run_optimize_passes", "with_margins", "run_report", "run_schedule", "run_simulate", "run_stability", "run_static", "run_toolpath",
    "study_dir",
]
