"""The spectral radius of the monodromy matrix at one speed and depth, the critical depth
(bracket walk and regula falsi), the small-gain cold start (eq. (10) of
:mod:`clampopt.checks.chatter`), the lobe search with its continuation from speed to speed,
and the zero-order (Altintas–Budak) estimate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clampopt.checks.chatter.cut import TWO_PI, MillingCut, directional_average, directional_coefficients
from clampopt.checks.chatter.discretisations import chatter_method
from clampopt.checks.chatter.system import ModalSystem, _interval_averages, _structure, _Structure


@dataclass(frozen=True)
class _Speed:
    """One spindle speed discretised by one method: the spectral radius at any depth."""

    method: object
    speed_map: tuple
    rho0: float  # spectral radius at depth 0: exp(T max Re lambda(A0)), the same for every method

    def radius(self, depth_m: float):
        """(spectral radius, critical multiplier) of the monodromy matrix at ``depth_m``."""
        phi = self.method.monodromy(depth_m, self.speed_map)
        ev = np.linalg.eigvals(phi)
        k = int(np.argmax(np.abs(ev)))
        return float(abs(ev[k])), complex(ev[k])


def _at_speed(method, st: _Structure, spindle_speed_rpm: float, cut, intervals_per_period: int) -> _Speed:
    m = int(intervals_per_period)
    if m < method.min_intervals:
        raise ValueError(f"intervals_per_period {m}: this method needs at least {method.min_intervals}")
    h, dt, engaged = _interval_averages(spindle_speed_rpm, cut, m)
    return _Speed(method, method.speed_map(st, h, dt, engaged), float(np.exp(st.decay_rate_per_s * dt * m)))


_SECANT_SAFETY = 0.5
_MIN_STEP = 0.02
_NEAR = 0.1


def _kind(mu: complex) -> str:
    """'hopf' (complex critical multiplier), 'flip' (real negative) or 'fold' (real positive)."""
    if abs(mu.imag) > 1e-9 * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


def monodromy_spectral_radius(system: ModalSystem, spindle_speed_rpm: float, axial_depth_m: float, cut,
                              intervals_per_period: int = 40, return_eigenvalue: bool = False,
                              method: str | None = None):
    """Spectral radius of the monodromy matrix over one tooth period; below 1 means a stable
    cut. ``method``: a name in :data:`clampopt.registry.CHATTER_METHODS` (default 'fdm', the
    full discretisation, eqs. (6)-(9); 'sd0' the zeroth-order semi-discretisation, eqs. (4),
    (5)).

    ``cut``: a :class:`MillingCut` (``H`` averaged over each interval in closed form) or a pair
    ``(H_fn, n_teeth)`` with ``H_fn(phi_1_rad) -> (..., 2, 2)`` (averaged by a 16-point
    midpoint rule). With ``return_eigenvalue`` also returns the critical multiplier ``mu``
    (complex: Hopf / quasi-periodic chatter; real negative: period doubling)."""
    speed = _at_speed(chatter_method(method), _structure(system), spindle_speed_rpm, cut, intervals_per_period)
    rho, mu = speed.radius(axial_depth_m)
    return (rho, mu) if return_eigenvalue else rho


def small_gain_depth(system: ModalSystem, cut) -> float:
    """A depth (m) below which the cut is stable at every spindle speed, by the small-gain
    theorem (eq. (10)). With ``B = B U U^T`` the regenerative loop is
    ``s -> a (U^T H(t) U) (s(t) - s(t - T)) -> U^T G U``, ``G(iw) = B^T (K - w^2 M + i w C)^-1 B``
    the relative receptance at the cutting point; its gain is at most
    ``a sup_t ||U^T H U|| 2 ||U^T G U||_inf``, so the cut is stable for
    ``a < 1 / (2 sup_t ||U^T H U|| ||U^T G U||_inf)``. Both norms are sampled (``H`` at 4097
    angles a tooth pitch, ``G`` at 161 frequencies across each resonance and 400 between).
    0 for a structure that is not asymptotically stable, inf for a cut that never engages."""
    n_teeth = cut.n_teeth if isinstance(cut, MillingCut) else int(cut[1])
    phi = np.linspace(0.0, TWO_PI / n_teeth, 4097)
    if isinstance(cut, MillingCut):
        h = directional_coefficients(phi, cut.k_t_pa, cut.k_n_pa, cut.phi_st_rad, cut.phi_ex_rad, cut.n_teeth)
    else:
        h = np.asarray(cut[0](phi), float)
    st = _structure(system)
    h_sup = float(np.max(np.linalg.norm(st.u.T @ h @ st.u, ord=2, axis=(1, 2))))
    if h_sup == 0.0:
        return np.inf
    if st.decay_rate_per_s >= 0.0:  # the structure alone is not asymptotically stable: no bound
        return 0.0
    lam = np.linalg.eigvals(st.a0)
    lam = lam[lam.imag >= 0]
    w = [np.geomspace(max(np.abs(lam).min(), 1e-3) / 10, np.abs(lam).max() * 10, 400)]
    w += [abs(z.imag) + abs(z.real) * np.linspace(-8, 8, 161) for z in lam]
    w = np.concatenate(w)
    w = w[w >= 0]
    dyn = (system.stiffness_n_per_m[None] - w[:, None, None] ** 2 * system.mass_kg[None]
           + 1j * w[:, None, None] * system.damping_n_s_per_m[None])
    bu = system.B @ st.u  # (n, r)
    g = bu.T[None] @ np.linalg.solve(dyn, np.broadcast_to(bu, (len(w),) + bu.shape))  # U^T G U, (w, r, r)
    g_inf = float(np.max(np.linalg.norm(g, ord=2, axis=(1, 2))))
    return 1.0 / (2.0 * h_sup * g_inf)


def _refine(speed: _Speed, lo, r_lo, hi, r_hi, mu_hi, rtol):
    """The crossing of ``rho = 1`` inside ``[lo, hi]`` (``rho(lo) < 1 <= rho(hi)``) to a
    relative bracket width ``rtol``: regula falsi on ``rho - 1`` with the Illinois rule
    (the retained end's value halved when the same end moves twice), each trial kept
    ``0.45 rtol hi`` inside the bracket so that a trial next to the root closes the bracket
    from the other side. Returns (mid-bracket depth, multiplier at the unstable end, slope
    ``d rho / d a`` across the final bracket)."""
    f_lo, f_hi, side = r_lo - 1.0, r_hi - 1.0, 0
    while hi - lo > rtol * hi:
        margin = 0.45 * rtol * hi
        if hi - lo > 2.0 * margin:
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            x = min(max(x, lo + margin), hi - margin)
        else:
            x = 0.5 * (lo + hi)
        rho, mu = speed.radius(x)
        if rho < 1.0:
            lo, r_lo, f_lo = x, rho, rho - 1.0
            if side < 0:
                f_hi *= 0.5
            side = -1
        else:
            hi, r_hi, f_hi, mu_hi = x, rho, rho - 1.0, mu
            if side > 0:
                f_lo *= 0.5
            side = 1
    return 0.5 * (lo + hi), mu_hi, (r_hi - r_lo) / (hi - lo) if hi > lo else 0.0


def _first_look(speed: _Speed, depth_m, depth_max_m):
    """``(a, rho, mu)`` at ``a = min(depth_m, depth_max_m)``, after checking that the
    structure alone (depth 0) is asymptotically stable (else ValueError)."""
    if speed.rho0 >= 1.0 - 1e-9:
        raise ValueError(f"the structure alone is not asymptotically stable (rho = {speed.rho0:.6g} at depth 0)")
    a = min(depth_m, depth_max_m)
    rho, mu = speed.radius(a)
    return a, rho, mu


def _critical_depth(speed: _Speed, depth_max_m, rtol, depth_start_m, growth, depth_cold_m=None):
    """Lowest depth with spectral radius >= 1 (bracket walk up from ``depth_start_m``, then
    :func:`_refine`): ``(depth, kind, d rho / d a across the last bracket)``; ``(inf, 'none', 0)``
    when stable up to ``depth_max_m``.

    The walk is guided by the secant of ``rho(a)`` through the last two stable points: the
    next depth is the predicted crossing of ``rho = 1`` (times ``_SECANT_SAFETY``), at least
    ``_MIN_STEP`` and at most ``growth`` times the current depth, so the steps shrink where
    ``rho`` approaches 1 (e.g. below a narrow flip island); once the predicted crossing is
    within ``_NEAR`` of the depth, the step aims just beyond it. A start that is already unstable
    (warm start from a neighbouring speed) is kept as a cap and the walk restarts at
    ``depth_cold_m``."""
    a, rho, mu = _first_look(speed, depth_start_m, depth_max_m)
    rho0 = speed.rho0
    cap = None
    if rho >= 1.0 and depth_cold_m is not None and depth_cold_m < a:
        cap = (a, rho, mu)
        a = depth_cold_m
        rho, mu = speed.radius(a)
    if rho >= 1.0:
        lo, r_lo, hi = 0.0, rho0, a
    else:
        a_prev, r_prev, lo, r_lo = 0.0, rho0, a, rho
        while True:
            if lo >= depth_max_m:
                return np.inf, "none", 0.0
            slope = (r_lo - r_prev) / (lo - a_prev)
            step = lo * (growth - 1.0)
            if slope > 0:
                ahead = (1.0 - r_lo) / slope  # the secant's crossing of rho = 1
                if ahead < _NEAR * lo:  # close: aim just beyond it
                    step = min(step, ahead * 1.02 + 0.45 * rtol * lo)
                else:
                    step = min(step, max(_SECANT_SAFETY * ahead, lo * _MIN_STEP))
            hi = min(lo + step, depth_max_m)
            if cap is not None and hi >= cap[0]:
                hi, rho, mu = cap
                break
            rho, mu = speed.radius(hi)
            if rho >= 1.0:
                break
            a_prev, r_prev, lo, r_lo = lo, r_lo, hi, rho
    depth, mu, slope = _refine(speed, lo, r_lo, hi, rho, mu, rtol)
    return depth, _kind(mu), slope


def critical_depth(system: ModalSystem, spindle_speed_rpm: float, cut, intervals_per_period: int = 40,
                   depth_max_m: float = 0.05, rtol: float = 1e-4, depth_start_m: float | None = None,
                   growth: float = 1.5, return_kind: bool = False, method: str | None = None):
    """Critical axial depth (m) at one speed: the lowest depth where the spectral radius of
    the monodromy matrix reaches 1 (``method`` as in :func:`monodromy_spectral_radius`).

    Depth 0 must be stable (damped structure, else ValueError). From ``depth_start_m``
    (default :func:`small_gain_depth`, below which no speed is unstable) the depth is
    increased, by the secant prediction of ``rho = 1`` (half of it) and at most by the factor
    ``growth``, until unstable; the last stable/first unstable bracket is then closed to a
    relative width ``rtol`` by regula falsi (:func:`_refine`). Returns ``inf`` (kind 'none')
    when stable up to ``depth_max_m``. The stable set is assumed to start as
    ``[0, a_crit)``: an unstable band (flip island at low immersion) that the walk steps over
    is missed, which the secant steps make unlikely but do not exclude. With ``return_kind``
    also returns 'hopf' / 'flip' / 'fold' from the critical multiplier just above the
    boundary."""
    st = _structure(system)
    speed = _at_speed(chatter_method(method), st, spindle_speed_rpm, cut, intervals_per_period)
    cold = _cold_start(system, cut, depth_max_m)
    start = cold if depth_start_m is None else depth_start_m
    a, kind, _ = _critical_depth(speed, depth_max_m, rtol, start, growth, cold)
    return (a, kind) if return_kind else a


def _cold_start(system, cut, depth_max_m) -> float:
    """Where a walk without a better guess starts: :func:`small_gain_depth` (below it no
    speed is unstable), at least ``depth_max_m * 1e-6`` and at most ``depth_max_m``."""
    return min(max(small_gain_depth(system, cut), depth_max_m * 1e-6), depth_max_m)


def _continued_depth(speed: _Speed, guess_m, slope_per_m, depth_max_m, rtol, growth):
    """Critical depth by continuation from a neighbouring speed: ``rho`` at ``guess_m`` (the
    boundary extrapolated from the neighbours), then Newton steps on ``rho(a) = 1`` with the
    neighbour's slope ``d rho / d a`` (then the secant of the last two points), each aimed
    ``0.45 rtol`` beyond the predicted crossing so that it closes the bracket, at most a factor
    ``growth`` at a time (up from a stable guess, down from an unstable one, so the bracket's
    ends are always in order); then :func:`_refine`. Everything below the stable end of the
    bracket is taken to be stable, as it was at the neighbouring speed (an unstable band born
    between the two speeds is missed: :func:`stability_lobes` checks for that). Returns ``(depth, kind, slope)``; ``(inf, 'none', 0)`` when stable up to
    ``depth_max_m``."""
    a, rho, mu = _first_look(speed, guess_m, depth_max_m)
    slope = slope_per_m if slope_per_m > 0 else (rho - speed.rho0) / a
    lo = hi = None
    if rho < 1.0:
        lo, r_lo = a, rho
    else:
        hi, r_hi, mu_hi = a, rho, mu
    while lo is None or hi is None:
        if lo is not None and lo >= depth_max_m:
            return np.inf, "none", 0.0
        root = a - (rho - 1.0) / slope if slope > 0 else (a * growth if rho < 1.0 else a / growth)
        root = min(max(root, a / growth), a * growth)
        beyond = 0.45 * rtol * root
        x = min(root + beyond, depth_max_m) if rho < 1.0 else root - beyond
        r_x, mu_x = speed.radius(x)
        if abs(x - a) > 0 and r_x != rho:
            new_slope = (r_x - rho) / (x - a)
            if new_slope > 0:
                slope = new_slope
        a, rho, mu = x, r_x, mu_x
        if rho < 1.0:
            lo, r_lo = a, rho
        else:
            hi, r_hi, mu_hi = a, rho, mu
    depth, mu, slope = _refine(speed, lo, r_lo, hi, r_hi, mu_hi, rtol)
    return depth, _kind(mu), slope


def stability_lobes(system: ModalSystem, speeds_rpm, cut, intervals_per_period: int = 40,
                    depth_max_m: float = 0.05, rtol: float = 1e-3, growth: float = 1.5,
                    check_every: int = 10, progress=None, method: str | None = None):
    """Stability lobes: ``(critical depth (m) per speed, kind per speed)`` with kind in
    'hopf', 'flip', 'fold', 'none' (stable up to ``depth_max_m``, depth ``inf``).

    A speed next to a Hopf boundary is found by continuation from it
    (:func:`_continued_depth`, 2-6 evaluations of the spectral radius, 3.6 on average for the
    example); the first speed and those next to a flip boundary or to none are searched cold
    (:func:`critical_depth` from the small-gain depth, about 8 evaluations), since unstable
    flip bands (islands) can appear below a boundary from one speed to the next. Every ``check_every``-th speed and the last
    are also searched cold; if a check finds a lower boundary than the continuation, the
    diagram has islands the continuation cannot follow, and every speed is searched cold.
    ``check_every=1``: every speed cold. ``progress(text)``, when given, hears of every
    speed done."""
    speeds = np.atleast_1d(np.asarray(speeds_rpm, float))
    depth = np.empty(speeds.shape)
    kinds = np.empty(speeds.shape, dtype="<U4")
    meth = chatter_method(method)
    st = _structure(system)
    cold = _cold_start(system, cut, depth_max_m)
    check_every = max(int(check_every), 1)
    continued = np.zeros(speeds.shape, bool)
    slope, since_check, all_cold = 0.0, 0, check_every == 1
    for i in range(len(speeds)):
        speed = _at_speed(meth, st, speeds[i], cut, intervals_per_period)
        if all_cold or i == 0 or kinds[i - 1] != "hopf":
            depth[i], kinds[i], slope = _critical_depth(speed, depth_max_m, rtol, cold, growth, cold)
            since_check = 0
        else:
            guess = depth[i - 1]
            if continued[i - 1]:  # linear extrapolation of the boundary
                guess = min(max(2.0 * depth[i - 1] - depth[i - 2], depth[i - 1] / growth), depth[i - 1] * growth)
            depth[i], kinds[i], slope = _continued_depth(speed, guess, slope, depth_max_m, rtol, growth)
            continued[i] = True
            since_check += 1
            if since_check >= check_every or i == len(speeds) - 1:
                a, k, _ = _critical_depth(speed, depth_max_m, rtol, cold, growth, cold)
                since_check = 0
                if not np.isclose(a, depth[i], rtol=4 * rtol, atol=0.0):
                    all_cold = True
                    depth[i], kinds[i], continued[i] = a, k, False
                    for j in np.flatnonzero(continued):
                        depth[j], kinds[j], _ = _critical_depth(
                            _at_speed(meth, st, speeds[j], cut, intervals_per_period), depth_max_m, rtol, cold, growth,
                            cold)
                    continued[:] = False
        if progress is not None:
            progress(f"speed {i + 1} of {len(speeds)} ({speeds[i]:.0f} rpm)")
    return depth, kinds



def zero_order_min_depth(stiffness_n_per_m: float, zeta: float, k_t_pa: float, k_n_pa: float, n_teeth: int,
                         phi_st_rad: float = 0.0, phi_ex_rad: float = np.pi, axis: str = "x") -> float:
    """Absolute minimum critical depth (m) of the zero-order (Altintas–Budak) solution for a
    1-DOF structure along ``axis``: with the mean directional factor
    ``h_bar = -(1/T) int_0^T H_dd dt`` (``= N K_n / 4`` for slotting in x) and the extrema of
    the real part of the FRF ``Re G_min = -1/(4 k zeta (1 + zeta))``,
    ``Re G_max = 1/(4 k zeta (1 - zeta))`` (to first order in the frequency shift),
    ``a_min = -1 / (2 h_bar Re G)``: ``2 k zeta (1 + zeta) / h_bar`` for ``h_bar > 0``,
    ``2 k zeta (1 - zeta) / |h_bar|`` for ``h_bar < 0``, ``inf`` for ``h_bar = 0``."""
    cut = MillingCut(k_t_pa, k_n_pa, n_teeth, phi_st_rad, phi_ex_rad)
    d = {"x": 0, "y": 1}[axis]
    h_bar = -float(directional_average(0.0, TWO_PI / n_teeth, cut)[d, d])
    if h_bar > 0:
        return 2 * stiffness_n_per_m * zeta * (1 + zeta) / h_bar
    if h_bar < 0:
        return 2 * stiffness_n_per_m * zeta * (1 - zeta) / -h_bar
    return float("inf")

