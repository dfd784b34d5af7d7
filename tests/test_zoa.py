"""The zero-order chatter limit on an FRF (clampopt.checks.chatter.zoa) and the fit's chatter
cross-check (clampopt.frf.crosscheck; docs/measured.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clampopt.checks.chatter import MillingCut, ModalSystem, critical_depth
from clampopt.checks.chatter.zoa import modal_receptance, zoa_critical_depth
from clampopt.frf.crosscheck import FIT_TOLERANCE, chatter_cross_check, fit_warnings, measured_warnings
from clampopt.frf.fit import fit_modes
from clampopt.frf.formats import read_frf

from .conftest import ROOT

MEASURED = ROOT / "configs" / "measured"


def test_zero_order_is_exact_where_the_directional_matrix_is_constant():
    """A slot cut by four teeth has a time-invariant directional matrix: the zero-order
    solution is then the exact stability limit and must equal the full discretisation's
    (symmetric 2-DOF tool, 1200 Hz, zeta 0.05; measured: equal to 5 digits at every speed)."""
    m, fn, z = 0.88, 1200.0, 0.05
    w = 2 * np.pi * fn
    osc = (m, 2 * z * m * w, m * w * w)
    system = ModalSystem.from_components(tool_x=osc, tool_y=osc)
    cut = MillingCut(767e6, 168.8e6, 4, 0.0, np.pi)
    f = np.arange(10.0, 5000.0, 0.25)
    g = modal_receptance(system, f)
    for rpm in (6000, 12000, 18000, 24000):
        a_zoa, f_c = zoa_critical_depth(f, g, cut, rpm)
        assert a_zoa == pytest.approx(critical_depth(system, rpm, cut, 120, rtol=1e-7), rel=1e-4), rpm
        assert 0.8 * fn < f_c < 1.25 * fn


@pytest.fixture(scope="module")
def fits():
    return {a: fit_modes(read_frf(MEASURED / n)[0], (200.0, 5000.0)) for a, n in (("x", "tool-x.uff"),
                                                                                 ("y", "tool-y.frf"))}


def test_the_example_fit_passes_its_chatter_cross_check(pocket, fits):
    """The example tap tests: the zero-order limit on the measured FRFs within 3 % of the same
    on the fitted modes at five speeds (measured at most 2.2 %, the FRFs' 3 % noise); a fit
    whose first x mode is 30 % too stiff is caught (beyond 3 % at some speed)."""
    speeds = (2500, 5000, 8000, 11500, 15000)
    rows = chatter_cross_check(pocket, fits, speeds)
    assert max(abs(r.fit_difference) for r in rows) <= FIT_TOLERANCE
    assert all(np.isfinite(r.discretisation_fitted_m) for r in rows)
    wrong = dict(fits)
    m0 = fits["x"].modes[0]
    wrong["x"] = replace(fits["x"], modes=(replace(m0, stiffness_n_per_m=1.3 * m0.stiffness_n_per_m),
                                           *fits["x"].modes[1:]))
    bad = chatter_cross_check(pocket, wrong, speeds)
    assert max(abs(r.fit_difference) for r in bad) > FIT_TOLERANCE
    assert not fit_warnings(rows) and any("the fit is poor at" in w and "Hz" in w for w in fit_warnings(bad))
    one = chatter_cross_check(pocket, {"x": fits["x"]}, speeds)  # only x measured: y keeps its typed mode
    assert max(abs(r.fit_difference) for r in one) <= FIT_TOLERANCE


def test_a_configuration_naming_measured_files_is_cross_checked_when_loaded():
    """configs/pocket-measured.yaml names the example files: the cross-check at its own speed
    runs when a command loads it, and passes (no warning)."""
    from clampopt.io.config import load_config

    assert measured_warnings(load_config(ROOT / "configs" / "pocket-measured.yaml")) == []
