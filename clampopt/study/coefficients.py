"""Cutting coefficients from measured mean forces (docs/measured.md, *Cutting coefficients*;
Altintas, *Manufacturing Automation*, ch. 2: the mechanistic identification).

The mean force on the tool over a tooth period is linear in the six coefficients of the
linear-edge model (docs/model.md 5.5): for feed per tooth ``c``, axial depth ``a``, ``N``
flutes and the immersion ``[phi_st, phi_ex]``,

    F_x = c (A_xt K_tc + A_xr K_rc) + (E_xt K_te + E_xr K_re),
    F_y = c (A_yt K_tc + A_yr K_rc) + (E_yt K_te + E_yr K_re),
    F_z = (N a / 2 pi) (c K_ac [-cos phi] + K_ae [phi]) between the limits,

the ``A``, ``E`` from :func:`clampopt.model.cutting.mean_force_closed_form` at unit
coefficients. Mean forces at three or more feeds per tooth give ``(K_tc, K_rc, K_te, K_re)``
from ``F_x`` and ``F_y`` together and ``(K_ac, K_ae)`` from ``F_z`` by ordinary least
squares; each coefficient with its 95 % confidence interval (Student's t on the residual
variance), each direction with its R^2."""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from clampopt.model.cutting import engagement_angles, mean_force_closed_form

MM = 1e-3
NAMES = ("k_tc", "k_rc", "k_te", "k_re", "k_ac", "k_ae")
#: the configuration's field of each coefficient and its factor from SI (Pa -> N/mm^2, N/m -> N/mm)
CONFIG_FIELDS = {"k_tc": ("tangential_cutting_n_per_mm2", 1e-6), "k_rc": ("radial_cutting_n_per_mm2", 1e-6),
                 "k_ac": ("axial_cutting_n_per_mm2", 1e-6), "k_te": ("tangential_edge_n_per_mm", 1e-3),
                 "k_re": ("radial_edge_n_per_mm", 1e-3), "k_ae": ("axial_edge_n_per_mm", 1e-3)}


class CoefficientInputError(ValueError):
    """A force table or cut that gives no regression: the message names the file and line."""


@dataclass(frozen=True)
class ForceTable:
    source: str
    feed_per_tooth_m: np.ndarray  # (n,)
    force_n: np.ndarray  # (n, 3) mean force on the tool, pass frame (x feed, y normal, z axial); nan: not measured


@dataclass(frozen=True)
class CoefficientFit:
    source: str
    values: dict[str, float]  # SI: Pa (cutting), N/m (edge); nan where not identified
    half_width_95: dict[str, float]  # the 95 % confidence interval's half-width, SI
    r_squared: dict[str, float]  # per direction x, y, z
    table: ForceTable
    predicted_n: np.ndarray  # (n, 3)

    def relative_scatter(self) -> float:
        """The largest relative 95 % half-width of the cutting (chip) coefficients identified."""
        rel = [self.half_width_95[k] / abs(self.values[k]) for k in ("k_tc", "k_rc", "k_ac")
               if np.isfinite(self.values[k]) and self.values[k] != 0]
        return float(max(rel)) if rel else float("nan")


def read_forces(path: str | Path) -> ForceTable:
    """CSV with a header: ``feed_per_tooth_mm``, ``fx_n``, ``fy_n`` and optionally ``fz_n``."""
    p = Path(path)
    if not p.is_file():
        raise CoefficientInputError(f"{p}: no such file")
    with p.open(newline="", errors="replace") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise CoefficientInputError(f"{p}: empty")
    head = [h.strip().lower() for h in rows[0]]
    need = ("feed_per_tooth_mm", "fx_n", "fy_n")
    missing = [n for n in need if n not in head]
    if missing:
        raise CoefficientInputError(f"{p}: line 1: columns {rows[0]}: need {', '.join(need)} (and fz_n for the "
                                    "axial coefficients)")
    cols = [head.index(n) for n in (*need, "fz_n") if n in head]
    data = []
    for n, r in enumerate(rows[1:], 2):
        if not any(x.strip() for x in r):
            continue
        try:
            data.append([float(r[i]) for i in cols])
        except (ValueError, IndexError):
            raise CoefficientInputError(f"{p}: line {n}: {','.join(r)[:60]!r}: a number in every column") from None
        if not np.all(np.isfinite(data[-1])):
            raise CoefficientInputError(f"{p}: line {n}: not a finite number")
        if data[-1][0] <= 0:
            raise CoefficientInputError(f"{p}: line {n}: feed per tooth {data[-1][0]:g} mm: positive")
    a = np.array(data, float).reshape(-1, len(cols))
    feeds = np.unique(a[:, 0])
    if len(feeds) < 3:
        raise CoefficientInputError(f"{p}: {len(feeds)} distinct feed(s) per tooth: at least 3 for a regression "
                                    "with a confidence interval (slope, intercept and a residual)")
    force = np.full((len(a), 3), np.nan)
    force[:, : a.shape[1] - 1] = a[:, 1:]
    return ForceTable(str(p), a[:, 0] * MM, force)


def trial_cut(flutes: int, diameter_mm: float, axial_depth_mm: float, radial_depth_mm: float | None = None,
             down_milling: bool = True):
    """The :class:`~clampopt.model.case.Cutting` of a coefficient test: its cutter and
    immersion (default a slot); no coefficients, speed or feed (the regression's unknowns and
    inputs)."""
    from clampopt.model.case import Cutting

    return Cutting(spindle_speed_rpm=1000.0, feed_rate_m_per_s=0.0, axial_depth_m=axial_depth_mm * MM,
                   radial_depth_m=(radial_depth_mm or diameter_mm) * MM, down_milling=down_milling,
                   diameter_m=diameter_mm * MM, flutes=int(flutes), helix_angle_rad=0.0, helix_model=False,
                   helix_slices=1, runout_m=np.zeros(int(flutes)), k_tc_pa=0.0, k_rc_pa=0.0, k_ac_pa=0.0,
                   k_te_n_per_m=0.0, k_re_n_per_m=0.0, k_ae_n_per_m=0.0)


def _design(cut, feed_m: float) -> np.ndarray:
    """(2, 4): d(F_x, F_y)/d(K_tc, K_rc, K_te, K_re) at ``feed_m``, the closed form's columns."""
    zero = dict(k_tc_pa=0.0, k_rc_pa=0.0, k_te_n_per_m=0.0, k_re_n_per_m=0.0)
    cols = []
    for name in ("k_tc_pa", "k_rc_pa", "k_te_n_per_m", "k_re_n_per_m"):
        cols.append(mean_force_closed_form(replace(cut, **{**zero, name: 1.0}), feed_per_tooth_m=feed_m))
    return np.column_stack(cols)


def _ols(a: np.ndarray, b: np.ndarray):
    """Coefficients, their 95 % half-widths and the prediction of ``a x = b``."""
    from scipy.stats import t as student

    x, *_ = np.linalg.lstsq(a, b, rcond=None)
    dof = len(b) - a.shape[1]
    rss = float(np.sum((a @ x - b) ** 2))
    cov = (rss / dof) * np.linalg.inv(a.T @ a)
    return x, student.ppf(0.975, dof) * np.sqrt(np.diag(cov)), a @ x


def fit_coefficients(table: ForceTable, cut) -> CoefficientFit:
    """The six coefficients of ``table`` for the cut ``cut`` (a
    :class:`~clampopt.model.case.Cutting` with the test's axial depth, flutes, diameter,
    radial depth and milling sense); module docstring."""
    c, f = table.feed_per_tooth_m, table.force_n
    a_xy = np.vstack([_design(cut, ci) for ci in c])  # rows x0, y0, x1, y1, ...
    b_xy = f[:, :2].ravel()
    x, hw, pred = _ols(a_xy, b_xy)
    values = dict(zip(NAMES[:4], x))
    half = dict(zip(NAMES[:4], hw))
    predicted = np.full_like(f, np.nan)
    predicted[:, :2] = pred.reshape(-1, 2)
    if np.all(np.isfinite(f[:, 2])):
        p0, p1 = engagement_angles(cut.radial_depth_m, cut.diameter_m, cut.down_milling)
        k = cut.flutes * cut.axial_depth_m / (2 * np.pi)
        a_z = np.column_stack([k * c * (np.cos(p0) - np.cos(p1)), np.full_like(c, k * (p1 - p0))])
        xz, hz, pz = _ols(a_z, f[:, 2])
        values.update(k_ac=xz[0], k_ae=xz[1])
        half.update(k_ac=hz[0], k_ae=hz[1])
        predicted[:, 2] = pz
    else:
        values.update(k_ac=np.nan, k_ae=np.nan)
        half.update(k_ac=np.nan, k_ae=np.nan)
    for k in ("k_tc", "k_rc", "k_ac"):  # a chip coefficient below zero is a sign convention, not a cutter
        if np.isfinite(values[k]) and values[k] + half[k] < 0:
            raise CoefficientInputError(f"{table.source}: {CONFIG_FIELDS[k][0]} comes out {values[k] * 1e-6:.4g} "
                                        f"+- {half[k] * 1e-6:.3g} N/mm^2, below zero: are the forces those on the "
                                        "tool in the pass frame (x along the feed, y normal, down milling: uncut "
                                        "material on -y)? A dynamometer under the workpiece reads minus them")
    r2 = {}
    for j, axis in enumerate("xyz"):
        if np.all(np.isfinite(f[:, j])):
            tss = float(np.sum((f[:, j] - f[:, j].mean()) ** 2))
            r2[axis] = 1.0 - float(np.sum((predicted[:, j] - f[:, j]) ** 2)) / tss if tss > 0 else float("nan")
    return CoefficientFit(table.source, {k: float(v) for k, v in values.items()},
                          {k: float(v) for k, v in half.items()}, r2, table, predicted)


def snippet(fit: CoefficientFit, with_scatter: bool = True) -> str:
    """``cutting_coefficients:`` in the configuration's units, each with its 95 % interval as
    a comment; ``with_scatter``: the ``uncertainty.cutting_coefficients`` scatter it implies."""
    lines = [f"# clampopt fit-coefficients: from {fit.source} (docs/measured.md)", "cutting_coefficients:",
             f"  source: mean forces of {fit.source}, {len(fit.table.feed_per_tooth_m)} cuts, linear regression"]
    for k in ("k_tc", "k_rc", "k_ac", "k_te", "k_re", "k_ae"):
        field, factor = CONFIG_FIELDS[k]
        v, hw = fit.values[k], fit.half_width_95[k]
        if not np.isfinite(v):
            lines.append(f"  # {field}: not identified (no fz_n column)")
            continue
        if v < 0:  # an edge coefficient whose interval reaches zero (a chip one below zero is refused)
            lines.append(f"  {field}: 0   # fitted {v * factor:.3g} +- {hw * factor:.3g} (95 %): zero within it")
            continue
        lines.append(f"  {field}: {v * factor:.4g}   # +- {hw * factor:.3g} (95 %)")
    if with_scatter and np.isfinite(fit.relative_scatter()):
        lines += ["uncertainty:   # the largest relative 95 % interval of the chip coefficients",
                  f"  cutting_coefficients: {fit.relative_scatter():.3f}"]
    return "\n".join(lines) + "\n"
