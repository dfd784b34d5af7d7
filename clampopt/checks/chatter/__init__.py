"""Regenerative chatter stability of milling: full discretisation, semi-discretisation, lobes.

Model (SI units throughout). Pass plane ``(x, y)``: ``x`` the feed direction, ``y`` normal to
it, tooth angle ``phi_j(t) = Omega t + 2 pi (j-1)/N`` measured clockwise from ``+y``, tooth
``j`` engaged when ``phi_st <= phi_j mod 2 pi <= phi_ex`` (the conventions of
:mod:`clampopt.cutting`). With the regenerative relative displacement
``d = r(t) - r(t - T)`` of the tool minus the workpiece at the cutting point, the dynamic chip
is ``h_j = d_x sin(phi_j) + d_y cos(phi_j)``, ``F_t = K_t a h``, ``F_n = K_n a h`` and the
force on the TOOL is ``F_x = sum(-F_t cos phi - F_n sin phi)``,
``F_y = sum(F_t sin phi - F_n cos phi)``, i.e.

    F(t) = a_p H(t) [r(t) - r(t - T)],                                             (1)

    H = sum_j g_j [[-K_t s c - K_n s^2,  -K_t c^2 - K_n s c],
                   [ K_t s^2 - K_n s c,   K_t s c - K_n c^2]],  s, c = sin, cos phi_j.   (2)

(For a tool flexible in ``x`` only, ``m x'' + c x' + k x = -a_p h(t) [x(t) - x(t - T)]`` with
``h(t) = -H_xx = sum g_j sin phi_j (K_t cos phi_j + K_n sin phi_j)``, Insperger & Stépán's
benchmark.)

Structure (:class:`ModalSystem`): ``M q'' + C q' + K q = B F`` and ``r = B^T q`` (3), with
``F`` the force on the tool. A tool mode enters with ``+`` its displacement at the cutting
point, a workpiece mode (which receives ``-F``) with ``-`` its displacement, so ``B`` stays
collocated (``r = B^T q``) in both cases.

Semi-discretisation (Insperger & Stépán, Int. J. Numer. Meth. Engng 61 (2004) 117-141,
zeroth order): with ``y = (q, q')`` the DDE (1)-(3) reads ``y' = A(t) y + B_d(t) y(t - T)``.
The tooth period ``T = 60 / (N n)`` is cut into ``m`` intervals ``dt = T/m``; on interval
``i`` the periodic coefficients are replaced by their interval averages ``A_i``, ``B_i``
(``H`` averaged in closed form) and the delayed state by the average of the two samples
around ``t_i + dt/2 - T``:

    y' = A_i y(t) + B_i (y_(i-m) + y_(i-m+1)) / 2,                                   (4)

solved exactly: ``y_(i+1) = P_i y_i + R_i (y_(i-m) + y_(i-m+1)) / 2`` with
``P_i = exp(A_i dt)``, ``R_i = int_0^dt exp(A_i u) du B_i`` (both from one exponential of
the augmented matrix ``[[A_i, B_i], [0, 0]] dt``) (5). The discrete map of
``z_i = (y_i, s_(i-1), ..., s_(i-m))`` over one period is the monodromy matrix ``Phi``; the
cut is asymptotically stable iff its spectral radius is below 1. Only the part ``s`` of the
delayed state that the force sees (``s = U^T B^T q``, ``U`` a basis of the range of
``B^T``) is kept in ``z``: dimension ``2 n + m rank(B)``.

Full discretisation (Ding, Zhu, Zhang & Ding, Int. J. Mach. Tools Manuf. 50 (2010) 502-509;
the default, method 'fdm'). Written as ``y' = A0 y + a G(t) (s(t) - s(t - T))`` with the
constant structure ``A0`` and ``G = [0; M^-1 B H U]`` (``H`` again averaged over each
interval, ``G_i``), the variation of constants over interval ``i`` is exact,

    y_(i+1) = e^(A0 dt) y_i + a int_0^dt e^(A0 (dt - u)) G_i (s(t_i + u) - s(t_i + u - T)) du,   (6)

and only the chip is interpolated: the present one by the cubic Hermite polynomial through
``s_i, s'_i, s_(i+1), s'_(i+1)`` (``s' = c_rate y`` is part of the state), the delayed one by
the Lagrange polynomial through the six samples ``s_(i-m-2) .. s_(i-m+3)`` (quintic; the
last ones, ``i - m + 3 <= i``, already of this period). With ``u = dt sigma`` every basis
polynomial ``p(sigma)`` gives one weight

    W_p = int_0^dt e^(A0 (dt - u)) p(u / dt) du = dt sum_k c_k k! phi_(k+1)(A0 dt),          (7)

    phi_j(X) = int_0^1 e^(X (1 - sigma)) sigma^(j-1) / (j-1)! d sigma,                       (8)

computed once per speed (from the eigen-decomposition of ``A0``); the depth enters only as
the factor ``a``. The step is implicit in ``y_(i+1)`` through the present chip, a rank-2r
correction solved by the Woodbury identity:

    (I - a U_next,i v) y_(i+1) = e^(A0 dt) y_i + a U_now,i v y_i
                                 - a sum_j W_(l_j) G_i s_(i-m+j),   v y = (s, dt s'),         (9)

``U_now,i = [W_h00 G_i, W_h10 G_i]``, ``U_next,i = [W_h01 G_i, W_h11 G_i]``. The interpolation
errors are O(dt^4) (present chip) and O(dt^6) (delayed chip) in an interval: the error that
dominates the zeroth- and first-order methods where a vibration spans few intervals (the
delayed chip taken constant or linear) is gone, and what remains converges at second order
(the interval averages of ``H``; the chip's kinks at tooth entry and exit) with a small
constant (measured on the benchmark: 0.24 % from
40 to 80 intervals at 5000 rpm against 11.5 % for the zeroth order, ratio ~4 per halving at
15000 rpm). 'fdm1' is Ding's first-order scheme (both chips linear). Dimension of the
monodromy matrix ``2 n + (m + 2) r``.

Small-gain bound (the walk's cold start): with ``B = B U U^T`` the regenerative loop is
``s = U^T G U * a (U^T H U) (s - s(. - T))``, whose L2 gain is at most
``a sup_t ||U^T H(t) U|| 2 ||U^T G U||_inf``; the cut is stable at every speed for

    a < 1 / (2 sup_t ||U^T H U|| ||U^T G U||_inf).                                          (10)

The package, one concept a module: :mod:`.cut` (the force law and ``H``, eq. (2)),
:mod:`.system` (:class:`ModalSystem`, eq. (3), the state matrices and the phi-functions of
eq. (8)), :mod:`.discretisations` (eqs. (4)-(9), registered in ``CHATTER_METHODS``),
:mod:`.lobes` (spectral radius, critical depth, eq. (10), lobes and their continuation) and
:mod:`.cases` (the fixtured workpiece of a configuration: ``cutting_point_system``,
``milling_cut``, ``pass_chatter``, ``pass_lobes``, ``resolved_min_speed_rpm``).
"""

from __future__ import annotations

__all__ = [
    "MillingCut",
    "ModalSystem",
    "directional_coefficients",
    "directional_average",
    "CHATTER_METHODS",
    "DEFAULT_METHOD",
    "FullDiscretisation",
    "ZerothOrderSemiDiscretisation",
    "chatter_method",
    "monodromy_spectral_radius",
    "small_gain_depth",
    "critical_depth",
    "stability_lobes",
    "zero_order_min_depth",
    "ChatterResult",
    "cutting_point_system",
    "milling_cut",
    "pass_chatter",
    "pass_lobes",
    "resolved_min_speed_rpm",
    "LobeConvergence",
    "lobe_convergence",
    "LOBE_CONVERGENCE_RTOL",
    "RESOLVED_INTERVALS_PER_PERIOD",
    "TWO_PI",
    "phi_functions",
]

from clampopt.checks.chatter.cases import (LOBE_CONVERGENCE_RTOL, RESOLVED_INTERVALS_PER_PERIOD, ChatterResult,
                                           LobeConvergence, cutting_point_system, lobe_convergence, milling_cut,
                                           pass_chatter, pass_lobes, resolved_min_speed_rpm)
from clampopt.checks.chatter.cut import TWO_PI, MillingCut, directional_average, directional_coefficients
from clampopt.checks.chatter.discretisations import (DEFAULT_METHOD, FullDiscretisation,
                                                     ZerothOrderSemiDiscretisation, chatter_method)
from clampopt.checks.chatter.lobes import _at_speed, _kind, _Speed  # noqa: F401 (checks.chatter_check, tests, bench.py)
from clampopt.checks.chatter.lobes import (critical_depth, monodromy_spectral_radius, small_gain_depth,
                                           stability_lobes, zero_order_min_depth)
from clampopt.checks.chatter.system import _structure  # noqa: F401 (tests reach it)
from clampopt.checks.chatter.system import ModalSystem, phi_functions
from clampopt.registry import CHATTER_METHODS
