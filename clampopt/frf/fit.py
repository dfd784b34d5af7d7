"""Modal parameters from a measured receptance (docs/measured.md, *The fit*).

1. **Poles** by the least-squares complex-frequency method (LSCF, Guillaume et al. 2003;
   sdypy-EMA ``Model.get_poles('lscf')``) at every model order up to ``max_order``.
2. **Stabilisation chart**: a pole within the band with ``0 < zeta < 0.5`` is stable at an
   order when the order below has one within :data:`STABLE_DF` in frequency and
   :data:`STABLE_DZETA` in damping. Stable poles within :data:`CLUSTER_DF` of each other
   form a column of the chart; a column is a mode when it is stable at :data:`MIN_STABLE`
   of the orders (or the ``n_modes`` longest columns are).
3. **Real modes, refined**: the configuration's modes are real, proportionally damped
   oscillators, so the receptance is fitted by

   ``H(w) = sum_r 1 / (m_r (w_r^2 - w^2 + 2 j zeta_r w_r w)) - 1 / (M_L w^2) + 1 / K_U``

   (the residual mass ``M_L`` and stiffness ``K_U`` of the modes outside the band), the
   ``1/m_r`` and residuals by linear least squares for given poles (variable projection),
   the poles by nonlinear least squares (scipy ``least_squares``) from the chart's columns.
   The modal stiffness is ``k_r = m_r w_r^2``.

The error of the fit is the relative RMS of ``H_fit - H`` over the band, and over each
mode's half-power neighbourhood (``|f - f_r| <= 3 zeta_r f_r``) for the mode's own."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from clampopt.frf.data import FrfInputError, MeasuredFRF, form_issue

STABLE_DF = 0.01  # relative change of frequency between consecutive orders
STABLE_DZETA = 0.05  # relative change of damping ratio
CLUSTER_DF = 0.01  # stable poles this close (relative) belong to one column
MIN_STABLE = 0.3  # a column stable at this share of the orders is a mode
#: the grid's steps may differ by this much (relative): LSCF reads an evenly spaced spectrum
SPACING_RTOL = 1e-3


@dataclass(frozen=True)
class FittedMode:
    natural_frequency_hz: float
    damping_ratio: float
    stiffness_n_per_m: float
    mass_kg: float
    error: float  # relative RMS of the fit near the mode
    stable_orders: int  # orders at which the chart's column is stable


@dataclass(frozen=True)
class ModalFit:
    """The fit of one FRF (SI units)."""

    source: str
    direction: str
    form_read: str
    band_hz: tuple[float, float]
    frequency_hz: np.ndarray  # (n,) the band's points
    receptance_m_per_n: np.ndarray  # (n,) measured
    fitted_m_per_n: np.ndarray  # (n,) the fit
    modes: tuple[FittedMode, ...]
    residual_mass_kg: float  # M_L (inf: none)
    residual_stiffness_n_per_m: float  # K_U (inf: none)
    error: float  # relative RMS over the band
    orders: np.ndarray  # (n_p,) model order of every pole of the chart
    pole_frequency_hz: np.ndarray  # (n_p,)
    pole_damping_ratio: np.ndarray  # (n_p,)
    pole_stable: np.ndarray  # (n_p,) bool


def _basis(w, f_hz, zeta):
    wr = 2 * np.pi * np.asarray(f_hz, float)
    z = np.asarray(zeta, float)
    modes = 1.0 / (wr[None, :] ** 2 - w[:, None] ** 2 + 2j * z[None, :] * wr[None, :] * w[:, None])
    return np.column_stack([modes, -1.0 / w**2, np.ones_like(w)])


def _linear(w, h, f_hz, zeta):
    """Real coefficients (1/m_r, 1/M_L, 1/K_U) and the fitted H for given poles."""
    b = _basis(w, f_hz, zeta)
    a = np.vstack([b.real, b.imag])
    coef = np.linalg.lstsq(a, np.concatenate([h.real, h.imag]), rcond=None)[0]
    return coef, b @ coef


def _chart(f, h, band, max_order):
    """LSCF poles at every order (sdypy-EMA) and their stability."""
    from sdypy.EMA import Model

    keep = f <= band[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = Model(frf=h[keep][None, :], freq=f[keep], lower=band[0], upper=band[1],
                      pol_order_high=int(max_order), frf_form="receptance")
        model.get_poles("lscf", show_progress=False)
    orders, fs, zs = [], [], []
    for j, (pf, pz) in enumerate(zip(model.pole_freq, model.pole_xi)):
        pf, pz = np.asarray(pf, float), np.asarray(pz, float)
        ok = np.isfinite(pf) & np.isfinite(pz) & (pz > 0) & (pz < 0.5) & (pf >= band[0]) & (pf <= band[1])
        orders += [2 * (j + 1)] * int(ok.sum())
        fs += list(pf[ok])
        zs += list(pz[ok])
    orders, fs, zs = np.array(orders, int), np.array(fs, float), np.array(zs, float)
    stable = np.zeros(len(fs), bool)
    for i in range(len(fs)):
        below = orders == orders[i] - 2
        if below.any():
            df = np.abs(fs[below] - fs[i]) / fs[i]
            dz = np.abs(zs[below] - zs[i]) / zs[i]
            stable[i] = bool(np.any((df < STABLE_DF) & (dz < STABLE_DZETA)))
    return orders, fs, zs, stable


def _columns(orders, fs, zs, stable, n_orders, n_modes):
    """The chart's columns taken as modes: (f, zeta, stable orders) each."""
    idx = np.flatnonzero(stable)
    idx = idx[np.argsort(fs[idx])]
    groups, cur = [], []
    for i in idx:
        if cur and fs[i] > fs[cur[-1]] * (1 + CLUSTER_DF):
            groups.append(cur)
            cur = []
        cur.append(i)
    if cur:
        groups.append(cur)
    cols = []
    for g in groups:
        g = np.array(g)
        n = len(set(orders[g]))
        top = g[orders[g] >= np.quantile(orders[g], 0.5)]  # the higher orders' estimates
        cols.append((float(np.median(fs[top])), float(np.median(zs[top])), n))
    cols.sort(key=lambda c: -c[2])
    chosen = cols[:n_modes] if n_modes else [c for c in cols if c[2] >= max(3, MIN_STABLE * n_orders)]
    return sorted(chosen)


def fit_modes(frf: MeasuredFRF, band_hz: tuple[float, float] | None = None, n_modes: int | None = None,
              max_order: int = 30) -> ModalFit:
    """The modal fit of ``frf`` over ``band_hz`` (default: its frequency range above 0 Hz)
    with ``n_modes`` modes (default: the chart's stable columns); module docstring."""
    f_all = np.asarray(frf.frequency_hz, float)
    h_all = frf.receptance_m_per_n()
    lo = float(f_all[f_all > 0][0]) if band_hz is None else float(band_hz[0])
    hi = float(f_all[-1]) if band_hz is None else float(band_hz[1])
    if not 0 <= lo < hi:
        raise FrfInputError(f"{frf.source}: band {lo:g}-{hi:g} Hz: the lower end below the upper")
    if hi > f_all[-1] * (1 + 1e-9) or lo < f_all[0] * (1 - 1e-9):
        raise FrfInputError(f"{frf.source}: band {lo:g}-{hi:g} Hz outside the measured {f_all[0]:g}-{f_all[-1]:g} Hz")
    steps = np.diff(f_all)
    if not np.allclose(steps, steps[0], rtol=SPACING_RTOL, atol=0):
        i = int(np.argmax(np.abs(steps - steps[0])))
        raise FrfInputError(f"{frf.source}: frequencies not evenly spaced ({steps[0]:g} Hz, then {steps[i]:g} Hz at "
                            f"point {i + 2}): the LSCF fit reads a uniform grid; resample the FRF")
    sel = (f_all >= lo) & (f_all <= hi) & (f_all > 0)
    if sel.sum() < 16:
        raise FrfInputError(f"{frf.source}: {int(sel.sum())} points in {lo:g}-{hi:g} Hz (at least 16)")
    f, h = f_all[sel], h_all[sel]
    issue = form_issue(h)
    if issue is not None:
        raise FrfInputError(f"{frf.source}: read as {frf.form}, over {lo:g}-{hi:g} Hz {issue}: give --units "
                            "(or the configuration's units) with the response unit it has, e.g. m/s^2/N, m/s/N, g/N")
    below = f_all <= hi  # LSCF reads the spectrum from 0 Hz (no value at 0 Hz: zero)
    orders, fs, zs, stable = _chart(f_all[below], np.nan_to_num(h_all[below]), (lo, hi), max_order)
    cols = _columns(orders, fs, zs, stable, max_order, n_modes)
    if not cols:
        raise FrfInputError(f"{frf.source}: no mode in {lo:g}-{hi:g} Hz (no column of the stabilisation chart is "
                            f"stable at {100 * MIN_STABLE:g} % of the orders up to {2 * max_order}); widen the band or "
                            "give the number of modes")
    w = 2 * np.pi * f
    scale = np.linalg.norm(h)

    def residual(x):
        fr, zr = x[: len(cols)], np.exp(x[len(cols):])
        _, fit = _linear(w, h, fr, zr)
        r = (fit - h) / scale
        return np.concatenate([r.real, r.imag])

    x0 = np.concatenate([[c[0] for c in cols], np.log([c[1] for c in cols])])
    bounds = (np.concatenate([np.full(len(cols), lo), np.full(len(cols), np.log(1e-4))]),
              np.concatenate([np.full(len(cols), hi), np.full(len(cols), np.log(0.5))]))
    x0 = np.clip(x0, bounds[0] + 1e-9 * np.abs(bounds[0]), bounds[1] - 1e-9 * np.abs(bounds[1]))
    sol = least_squares(residual, x0, bounds=bounds,
                        x_scale=np.concatenate([x0[: len(cols)] * 1e-3, np.full(len(cols), 0.1)]))
    fr, zr = sol.x[: len(cols)], np.exp(sol.x[len(cols):])
    coef, fit = _linear(w, h, fr, zr)
    modes = []
    for r, (fn, zn) in enumerate(zip(fr, zr)):
        if not coef[r] > 0:
            raise FrfInputError(f"{frf.source}: the mode at {fn:.1f} Hz has a negative modal constant: not a "
                                "driving-point (tool-tip) FRF, or its sign is reversed")
        near = np.abs(f - fn) <= 3 * zn * fn
        near = near if near.sum() >= 3 else np.argsort(np.abs(f - fn))[:3]
        err = float(np.linalg.norm((fit - h)[near]) / np.linalg.norm(h[near]))
        m = 1.0 / coef[r]
        modes.append(FittedMode(float(fn), float(zn), float(m * (2 * np.pi * fn) ** 2), float(m), err, cols[r][2]))
    inv = lambda c: float(1.0 / c) if c > 0 else float("inf")  # noqa: E731
    return ModalFit(frf.source, frf.direction, frf.form, (lo, hi), f, h, fit, tuple(modes), inv(coef[-2]),
                    inv(coef[-1]), float(np.linalg.norm(fit - h) / scale), orders, fs, zs, stable)


MEASURED_CACHE: dict[tuple, ModalFit] = {}
_SHA_CACHE: dict[tuple, str] = {}  # (path, mtime_ns, size) -> the file's SHA-256


def measured_axis_modes(path, spec) -> tuple[list[tuple[float, float, float]], str]:
    """((natural frequency Hz, stiffness N/m, damping ratio) of every fitted mode, the file's
    SHA-256) of a configuration's measured axis (``spindle.<axis>.frf_file``, ``band_hz``,
    ``units``, ``modes``, ``dataset``); cached by the file's content and the options (a
    configuration is rebuilt for every scenario and speed)."""
    import hashlib
    from pathlib import Path

    p = Path(path)
    try:  # hashed once a version of the file (a configuration is rebuilt for every scenario)
        st = p.stat()
        stamp = (str(p.resolve()), st.st_mtime_ns, st.st_size)
        if stamp not in _SHA_CACHE:
            _SHA_CACHE[stamp] = hashlib.sha256(p.read_bytes()).hexdigest()
        sha = _SHA_CACHE[stamp]
    except OSError as exc:
        raise FrfInputError(f"{p}: cannot read it ({exc.strerror or exc})") from None
    fit = measured_fit(p, sha, spec)
    return [(m.natural_frequency_hz, m.stiffness_n_per_m, m.damping_ratio) for m in fit.modes], sha


def measured_fit(p, sha: str, spec) -> ModalFit:
    from clampopt.frf.formats import read_frf

    key = (sha, p.suffix.lower(), spec.band_hz, spec.units, spec.modes, spec.dataset)
    if key not in MEASURED_CACHE:
        frfs = read_frf(p, spec.units)
        if spec.dataset > len(frfs):
            raise FrfInputError(f"{p}: dataset {spec.dataset}: the file holds {len(frfs)} FRF(s)")
        MEASURED_CACHE[key] = fit_modes(frfs[spec.dataset - 1], None if spec.band_hz is None else
                                         tuple(spec.band_hz), spec.modes)
    return MEASURED_CACHE[key]
