"""``/optimize/robust`` (the uncertainty set an answer holds over) and ``/optimize/margins``
(how far from failing it is), docs/hdf5.md."""

from __future__ import annotations

import numpy as np

import math

import h5py

from clampopt.io.results import put
from clampopt.model.uncertainty import SEARCHED, Scenario


def write_robust(g, record) -> None:
    """The scenario set (one row a scenario: friction coefficient, cutting factor, the searched
    factors), the worst case found at the answer, and what the search did."""
    h = g.create_group("robust")
    cols = ["friction_coefficient", "cutting_factor", *(f"{n}_factor" for n in SEARCHED)]
    rows = np.array([[sc.record()[c] for c in cols] for sc in record.scenarios])
    put(h, "scenario_columns", cols, "", "columns of scenarios and worst_scenario")
    put(h, "scenarios", rows, "1", "the scenarios the answer was certified on (friction coefficient absolute, "
        "nan: the configuration's; the rest factors on the nominal input)")
    put(h, "worst_scenario", np.array([record.worst.record()[c] for c in cols]), "1",
        "the highest fast score found at the answer")
    put(h, "worst_scenario_text", record.worst.describe(), "")
    put(h, "worst_score", record.worst_score, "1", "largest deciding utilisation or chatter spectral radius there")
    put(h, "rounds", record.rounds, "", "scenario-set rounds")
    put(h, "scenarios_tried", record.tried, "", "scenarios the worst-case searches ranked")
    put(h, "deciding_checks", record.checked, "", "deciding checks the worst-case searches ran")
    put(h, "verified", bool(record.verified), "", "the last worst-case search found no failing scenario")
    put(h, "clamp_force_accuracy", record.clamp_accuracy, "1", "the certificate holds at F (1 - accuracy)")
    put(h, "message", record.message, "")


def write_margins(g, m) -> None:
    """The margins of the answer (:class:`clampopt.study.margins.AnswerMargins`)."""
    h = g.create_group("margins")
    put(h, "criterion", m.criterion, "", "the deciding criterion, nominal inputs")
    put(h, "cutting_force_factor", m.cutting_force_factor, "1", "the cutting force may grow by this")
    put(h, "cutting_force_capped", bool(m.cutting_force_capped), "", "held at the largest factor tried")
    put(h, "clamp_drop_factor", m.clamp_drop_factor, "1", "the clamp forces may drop to this fraction")
    names = list(m.sensitivity)
    if names:
        put(h, "sensitivity_inputs", names, "")
        put(h, "sensitivity", np.array([m.sensitivity[n] for n in names]), "1",
            "% change of |F| per % change of the input (a 10 % rise)")
    put(h, "checks", m.checks, "", "deciding checks run")
    put(h, "wall_time_s", m.wall_time_s, "s")


def read_scenarios(path) -> tuple[Scenario, ...]:
    """The scenario set of a pass result (``()``: none), as :func:`write_robust` wrote it; a
    continued pass starts from it whoever computed its predecessor."""
    with h5py.File(path, "r") as f:
        if "optimize/robust/scenarios" not in f:
            return ()
        rows = f["optimize/robust/scenarios"][()]
    out = []
    for r in rows:
        mu = None if math.isnan(r[0]) else float(r[0])
        out.append(Scenario(mu, float(r[1]), tuple(float(x) for x in r[2:])))
    return tuple(out)
