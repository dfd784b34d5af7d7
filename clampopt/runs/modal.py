"""``modal``: natural frequencies, damping and mode shapes of the fixture-workpiece system
(docs/model.md Section 4; the rigid model of paper eq. (22), or the FE workpiece).

``pass_index='all'`` adds the rigid sweep over every pass (modes against pass); the modes of
the first pass are then the ones reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clampopt.io import plots, results
from clampopt.io.plausible import MAX_MODES
from clampopt.model.case import Case
from clampopt.model.modal import ModalResult, ModalSweep, fe_workpiece_stiffness, flexible_modal, rigid_modal, rigid_sweep
from clampopt.runs._common import (OptionError, clamp_forces, headline, plot_base, plot_path, resolve_pass,
                                  workpiece_model)

WORKPIECE_STIFFNESS = ("config", "fe", "none")


@dataclass(frozen=True)
class ModalRun:
    """Modes of one pass (and the rigid sweep over all passes when ``sweep`` is set)."""

    case: Case
    pass_index: int
    model: str  # registry name of the workpiece model
    clamp_forces_n: np.ndarray
    result: ModalResult
    sweep: ModalSweep | None = None

    @property
    def label(self) -> str:
        return "all passes (first shown)" if self.sweep is not None else f"pass {self.pass_index}"

    @property
    def workpiece_local_stiffness_n_per_m(self) -> np.ndarray | None:
        """``k_w`` from the FE mesh (``workpiece_stiffness='fe'`` or the flexible model)."""
        return self.result.extras.get("workpiece_local_stiffness_n_per_m")

    def default_path(self, results_dir: str | Path | None = None) -> Path:
        if self.sweep is not None:
            return results.study_dir(self.case, results_dir) / "modal_sweep.h5"
        return results.default_path(self.case, self.pass_index, "modal", results_dir)

    def write(self, path: str | Path) -> Path:
        """``/modal`` (+ ``/modal/sweep``; flexible: ``/mesh`` and the ``.xdmf`` sidecar)."""
        res, case, path = self.result, self.case, Path(path)
        with results.result_file(path, case, "modal", 0 if self.sweep is not None else self.pass_index) as f:
            results.write_workpiece(f, res.mass)
            results.write_static(f, res.static)
            results.write_modal(f, res, case.spindle)
            if self.model == "flexible":
                results.write_mesh(f, res.extras["workpiece"].mesh, res.modes)
            if self.sweep is not None:
                results.write_modal_sweep(f, self.sweep, case.cutting.tooth_frequency_hz)
        if self.model == "flexible":
            results.write_xdmf(path, res.extras["workpiece"].mesh, res.modes)
        return path

    def plot(self, path: str | Path) -> list[Path]:
        """``<stem>_participation.png``; with the sweep also ``<stem>.png`` (modes against pass)."""
        case = self.case
        base = plot_base(path, self.default_path().name)
        if self.sweep is not None:  # the sweep's figure; pass 1's participation is modal.h5's of pass 1
            sw = self.sweep
            return [plots.modal_sweep(base.with_suffix(".png"), sw.pass_index, sw.frequencies_hz,
                                      case.cutting.tooth_frequency_hz, case.workpiece.tool_path.n_stripes,
                                      headline(case, None, "rigid fixture modes against pass", self.clamp_forces_n))]
        modes = self.result.modes
        return [plots.participation(plot_path(base, "modal", "modal_participation.png"), case.fixture.names,
                                    modes.frequencies_hz, modes.contact_participation,
                                    headline(case, self.pass_index, f"contact participation per mode ({self.model} "
                                             "model)", self.clamp_forces_n), self.model)]


def run_modal(case: Case, pass_index: int | str = 1, clamp_forces_n=None, modes: int | None = None,
              model: str | None = None, workpiece_stiffness: str = "config", progress=None) -> ModalRun:
    """Modes of the fixture-workpiece system at the start of ``pass_index`` ('all': pass 1
    plus the rigid sweep over every pass).

    ``model``: 'rigid' or 'flexible' (default: the configuration's); ``modes``: how many
    (default: the configuration's for that model); ``workpiece_stiffness`` (rigid model):
    ``config`` (the file's ``k_w``), ``fe`` (``k_w`` from the FE mesh) or ``none``.
    ``progress``: called with each finished stage of the flexible model
    (:data:`clampopt.model.modal.FLEXIBLE_STAGES`).
    """
    forces = clamp_forces(case, clamp_forces_n)
    model = workpiece_model(case, model)
    if workpiece_stiffness not in WORKPIECE_STIFFNESS:
        raise OptionError(f"--workpiece-stiffness {workpiece_stiffness!r}: use config, fe or none")
    sweep = isinstance(pass_index, str) and pass_index.strip().lower() == "all"
    k = 1 if sweep else resolve_pass(case, pass_index)
    an = case.analysis
    n_modes = modes or (an.modes if model == "rigid" else an.flexible.modes)
    if n_modes > MAX_MODES:
        raise OptionError(f"--modes {n_modes}: at most {MAX_MODES} modes (MAX_MODES): the eigensolver's work "
                          "grows with the number of modes")
    if model == "flexible":
        res = flexible_modal(case, k, forces, n_modes, progress=progress)
    else:
        kw = None
        if workpiece_stiffness == "fe":
            kw, _ = fe_workpiece_stiffness(case, k)
        elif workpiece_stiffness == "none":
            kw = np.inf
        res = rigid_modal(case, k, forces, kw, n_modes)
        if workpiece_stiffness == "fe":
            res.extras["workpiece_local_stiffness_n_per_m"] = kw
    sw = rigid_sweep(case, forces, n_modes=n_modes) if sweep else None
    return ModalRun(case, k, model, forces, res, sw)
