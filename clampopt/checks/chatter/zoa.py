"""The zero-order (Altintas–Budak) chatter limit on a frequency response function: the
frequency-domain cross-check of the time-domain discretisation (docs/measured.md, *The
chatter cross-check*; Altintas & Budak, CIRP Annals 44 (1995) 357).

With the directional matrix averaged over a tooth period, ``H0`` (eq. (2) of
:mod:`clampopt.checks.chatter`, :func:`~clampopt.checks.chatter.cut.directional_average`),
the regenerative system ``M q'' + C q' + K q = a B H0 B^T (q(t) - q(t - T))`` has a solution
``Q e^(i w t)`` when ``det(I - a (1 - e^(-i w T)) Phi(w) H0) = 0``, ``Phi(w)`` the 2 x 2
receptance of the tool relative to the workpiece at the cutting point (pass frame). For each
eigenvalue ``mu(w)`` of ``Phi H0`` the depth is ``a = 1 / (mu (1 - e^(-i w T)))``; the limit at
the tooth period ``T`` is the least real positive one over the chatter frequencies ``w``
where it is real (its imaginary part changes sign on the grid, interpolated linearly)."""

from __future__ import annotations

import numpy as np

from clampopt.checks.chatter.cut import TWO_PI, MillingCut, directional_average


def zoa_critical_depth(frequency_hz, receptance, cut: MillingCut, spindle_speed_rpm: float) -> tuple[float, float]:
    """(critical depth m, chatter frequency Hz) of the zero-order solution at one speed:
    ``receptance`` (n, 2, 2) m/N on the increasing grid ``frequency_hz`` (module docstring);
    (inf, nan) when no depth on the grid is critical."""
    f = np.asarray(frequency_hz, float)
    phi = np.asarray(receptance, complex)
    h0 = directional_average(0.0, TWO_PI / cut.n_teeth, cut)
    period = cut.tooth_period_s(spindle_speed_rpm)
    w = TWO_PI * f
    mu = np.linalg.eigvals(phi @ h0)  # (n, 2)
    mu = _track(mu)
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = 1.0 / (mu * (1.0 - np.exp(-1j * w * period))[:, None])
    best, at = np.inf, np.nan
    for j in range(depth.shape[1]):
        d = depth[:, j]
        im = d.imag
        for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
            t = im[i] / (im[i] - im[i + 1])
            a = d.real[i] + t * (d.real[i + 1] - d.real[i])
            # a sign change through a pole of d (mu (1 - e^-iwT) -> 0) is not a root
            if a > 0 and np.isfinite(a) and abs(d[i + 1] - d[i]) < 0.5 * (abs(d[i]) + abs(d[i + 1])) and a < best:
                best, at = float(a), float(f[i] + t * (f[i + 1] - f[i]))
    return best, at


def _track(mu: np.ndarray) -> np.ndarray:
    """The eigenvalue branches ordered continuously over the grid (each step the pairing that
    moves them least)."""
    out = mu.copy()
    for i in range(1, len(out)):
        a, b = out[i]
        if abs(a - out[i - 1, 0]) + abs(b - out[i - 1, 1]) > abs(b - out[i - 1, 0]) + abs(a - out[i - 1, 1]):
            out[i] = (b, a)
    return out


def modal_receptance(system, frequency_hz) -> np.ndarray:
    """(n, 2, 2) ``B^T (K - w^2 M + i w C)^-1 B`` of a diagonal
    :class:`~clampopt.checks.chatter.system.ModalSystem` (m/N)."""
    w = TWO_PI * np.asarray(frequency_hz, float)
    m, c, k = np.diag(system.mass_kg), np.diag(system.damping_n_s_per_m), np.diag(system.stiffness_n_per_m)
    den = k[None, :] - w[:, None] ** 2 * m[None, :] + 1j * w[:, None] * c[None, :]  # (n, n_dof)
    b = system.B
    return np.einsum("ri,rj,wr->wij", b, b, 1.0 / den)
