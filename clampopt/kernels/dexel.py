"""The in-process workpiece of a G-code program: a Z-map (one dexel per column) cut by the
swept volume of a flat end mill, and the material it leaves around the cutter
(docs/model.md Section 9.5).

A segment is a row of :data:`SEGMENT_FIELDS` (SI, workpiece frame): a straight move from
``p0`` to ``p1`` (kind 0) or an XY arc (kind 1) about ``(cx, cy)`` of radius ``ra`` from the
angle ``a0`` through the signed ``sweep`` with Z linear in the angle (a helix when
``z0 != z1``); the tool tip (the flat end's centre) follows it. A 3-axis flat end mill leaves
no undercut, so the material over a point ``(x, y)`` is one interval from the block's base
up to the height ``h(x, y)``, and a segment lowers it to the lowest tip height of the
positions whose end disc (radius ``R``) covers the point:

* line, tip ``p(t) = p0 + t (p1 - p0)``: covered where ``|p_xy(t) - q|^2 <= R^2``, a
  quadratic in ``t``: ``t`` in ``[t1, t2]`` clipped to ``[0, 1]``;
* arc, angle ``theta``: ``|c + r_a u(theta) - q|^2 = r_a^2 + d^2 - 2 r_a d cos(theta - theta_q)
  <= R^2``, i.e. ``cos(theta - theta_q) >= (r_a^2 + d^2 - R^2) / (2 r_a d)``: a window of
  half-width ``arccos(.)`` about ``theta_q`` intersected with the swept angles;

and Z is linear in the parameter, so the lowest tip over a covering interval is at one of its
ends: the cover height is exact, in closed form. The Z-map samples it at the cell centres;
the mass moments of the removed columns (boxes) are summed exactly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: columns of a segment row
SEGMENT_FIELDS = ("kind", "x0", "y0", "z0", "x1", "y1", "z1", "cx", "cy", "ra", "a0", "sweep")
KIND_LINE, KIND_ARC = 0.0, 1.0
#: a point counts as covered when its distance from the tip's axis is below R (1 - COVER_REL)
COVER_REL = 1e-9


@njit(cache=True)
def cover_height(seg, qx, qy, radius):
    """Lowest tip height (m) of the positions of segment ``seg`` whose end disc of ``radius``
    covers ``(qx, qy)``; ``inf`` where none does (module docstring)."""
    z0, z1 = seg[3], seg[6]
    r2 = radius * radius
    if seg[0] == 0.0:
        dx, dy = seg[4] - seg[1], seg[5] - seg[2]
        wx, wy = seg[1] - qx, seg[2] - qy
        a = dx * dx + dy * dy
        c = wx * wx + wy * wy - r2
        if a < 1e-24:
            return min(z0, z1) if c <= 0.0 else np.inf
        b = wx * dx + wy * dy
        disc = b * b - a * c
        if disc < 0.0:
            return np.inf
        s = math.sqrt(disc)
        t1 = max((-b - s) / a, 0.0)
        t2 = min((-b + s) / a, 1.0)
        if t1 > t2:
            return np.inf
        return min(z0 + t1 * (z1 - z0), z0 + t2 * (z1 - z0))
    ra, a0, sweep = seg[9], seg[10], seg[11]
    ex, ey = qx - seg[7], qy - seg[8]
    d = math.sqrt(ex * ex + ey * ey)
    if d < 1e-15:
        return min(z0, z1) if ra * ra <= r2 else np.inf
    kappa = (ra * ra + d * d - r2) / (2.0 * ra * d)
    if kappa > 1.0:
        return np.inf
    span = abs(sweep)
    if kappa <= -1.0:
        return min(z0, z1)
    alpha = math.acos(kappa)
    delta = math.atan2(ey, ex) - a0
    if sweep < 0.0:
        delta = -delta
    two_pi = 2.0 * math.pi
    delta = delta - two_pi * math.floor(delta / two_pi)  # in [0, 2 pi)
    best = np.inf
    for k in range(-1, 3):
        lo = max(delta - alpha + two_pi * k, 0.0)
        hi = min(delta + alpha + two_pi * k, span)
        if lo <= hi:
            best = min(best, z0 + (lo / span) * (z1 - z0), z0 + (hi / span) * (z1 - z0))
    return best


def cover_height_reference(seg, qx, qy, radius):
    """Numpy twin of :func:`cover_height`, vectorised over the query points: the covering
    parameters found by sampling the segment densely and refining the interval ends by
    bisection on the distance (an independent route to the same closed form)."""
    qx, qy = np.atleast_1d(np.asarray(qx, float)), np.atleast_1d(np.asarray(qy, float))
    u = np.linspace(0.0, 1.0, 4001)
    if seg[0] == 0.0:
        px = seg[1] + u * (seg[4] - seg[1])
        py = seg[2] + u * (seg[5] - seg[2])
    else:
        th = seg[10] + u * seg[11]
        px, py = seg[7] + seg[9] * np.cos(th), seg[8] + seg[9] * np.sin(th)
    pz = seg[3] + u * (seg[6] - seg[3])
    d2 = (px[None] - qx[:, None]) ** 2 + (py[None] - qy[:, None]) ** 2
    inside = d2 <= radius * radius
    z = np.where(inside, pz[None], np.inf)
    return z.min(axis=1)


@njit(cache=True)
def _column_moments(xl, xh, yl, yh, zl, zh, mom):
    """Add the volume moments of the box to ``mom`` = (V, S1 (3), S2 (3x3) row-major)."""
    lx, ly, lz = xh - xl, yh - yl, zh - zl
    m1x, m1y, m1z = (xh * xh - xl * xl) / 2.0, (yh * yh - yl * yl) / 2.0, (zh * zh - zl * zl) / 2.0
    m2x, m2y, m2z = (xh ** 3 - xl ** 3) / 3.0, (yh ** 3 - yl ** 3) / 3.0, (zh ** 3 - zl ** 3) / 3.0
    mom[0] += lx * ly * lz
    mom[1] += m1x * ly * lz
    mom[2] += lx * m1y * lz
    mom[3] += lx * ly * m1z
    sxx, syy, szz = m2x * ly * lz, lx * m2y * lz, lx * ly * m2z
    sxy, sxz, syz = m1x * m1y * lz, m1x * ly * m1z, lx * m1y * m1z
    mom[4] += sxx
    mom[5] += sxy
    mom[6] += sxz
    mom[7] += sxy
    mom[8] += syy
    mom[9] += syz
    mom[10] += sxz
    mom[11] += syz
    mom[12] += szz


@njit(cache=True)
def remove_segment(height, grid, seg, radius, mom):
    """Cut segment ``seg`` from the Z-map ``height`` (nx, ny) (m). ``grid`` = (x_lo, y_lo,
    cell_x, cell_y, z_base): cell ``(i, j)`` spans ``[x_lo + i cell_x, x_lo + (i+1) cell_x]``
    and likewise in y, its material ``[z_base, height[i, j]]``. The removed columns' volume moments are added
    to ``mom`` (13,); returns the number of cells lowered."""
    x_lo, y_lo, cell_x, cell_y, z_base = grid[0], grid[1], grid[2], grid[3], grid[4]
    nx, ny = height.shape
    if seg[0] == 0.0:
        bx0, bx1 = min(seg[1], seg[4]), max(seg[1], seg[4])
        by0, by1 = min(seg[2], seg[5]), max(seg[2], seg[5])
    else:
        bx0, bx1 = seg[7] - seg[9], seg[7] + seg[9]
        by0, by1 = seg[8] - seg[9], seg[8] + seg[9]
    i0 = max(int(math.floor((bx0 - radius - x_lo) / cell_x)), 0)
    i1 = min(int(math.ceil((bx1 + radius - x_lo) / cell_x)), nx - 1)
    j0 = max(int(math.floor((by0 - radius - y_lo) / cell_y)), 0)
    j1 = min(int(math.ceil((by1 + radius - y_lo) / cell_y)), ny - 1)
    lowered = 0
    for i in range(i0, i1 + 1):
        xc = x_lo + (i + 0.5) * cell_x
        for j in range(j0, j1 + 1):
            h = height[i, j]
            if h <= z_base:
                continue
            yc = y_lo + (j + 0.5) * cell_y
            z = cover_height(seg, xc, yc, radius)
            if z < h:
                z = max(z, z_base)
                _column_moments(xc - 0.5 * cell_x, xc + 0.5 * cell_x, yc - 0.5 * cell_y, yc + 0.5 * cell_y, z, h,
                                mom)
                height[i, j] = z
                lowered += 1
    return lowered


def remove_segment_reference(height, grid, seg, radius):
    """Numpy twin of :func:`remove_segment` on every cell (no bounding box): returns the new
    height map and the removed moments (13,)."""
    x_lo, y_lo, cx, cy, z_base = grid
    nx, ny = height.shape
    xc = x_lo + (np.arange(nx) + 0.5) * cx
    yc = y_lo + (np.arange(ny) + 0.5) * cy
    gx, gy = np.meshgrid(xc, yc, indexing="ij")
    z = cover_height_reference(seg, gx.ravel(), gy.ravel(), radius).reshape(nx, ny)
    new = np.where(z < height, np.maximum(z, z_base), height)
    lo, hi = new, height
    dz = hi - lo
    m1z = (hi ** 2 - lo ** 2) / 2
    m2z = (hi ** 3 - lo ** 3) / 3
    xl, xh = gx - cx / 2, gx + cx / 2
    yl, yh = gy - cy / 2, gy + cy / 2
    m1x, m1y = (xh ** 2 - xl ** 2) / 2, (yh ** 2 - yl ** 2) / 2
    m2x, m2y = (xh ** 3 - xl ** 3) / 3, (yh ** 3 - yl ** 3) / 3
    c2 = cx * cy
    s2 = np.array([[np.sum(m2x * cy * dz), np.sum(m1x * m1y * dz), np.sum(m1x * cy * m1z)],
                   [0.0, np.sum(cx * m2y * dz), np.sum(cx * m1y * m1z)],
                   [0.0, 0.0, np.sum(c2 * m2z)]])
    s2[1, 0], s2[2, 0], s2[2, 1] = s2[0, 1], s2[0, 2], s2[1, 2]
    mom = np.concatenate([[np.sum(c2 * dz)], [np.sum(m1x * cy * dz), np.sum(cx * m1y * dz), np.sum(c2 * m1z)],
                          s2.ravel()])
    return new, mom


@njit(cache=True)
def material_top(segs, limit, extra, bucket_start, bucket_items, index, qx, qy, radius, z_top):
    """Height of the material over ``(qx, qy)`` (m) after the segments ``0..limit-1`` and the
    segment ``extra`` (a partial one; kind < 0: none): ``z_top`` lowered by every covering
    segment, found through the bucket index ``index`` = (x_lo, y_lo, size, nbx, nby) whose
    bucket ``b`` lists the segments ``bucket_items[bucket_start[b]:bucket_start[b + 1]]``
    (ascending). The point is covered when strictly inside the disc (``COVER_REL``)."""
    r = radius * (1.0 - COVER_REL)
    h = z_top
    if extra[0] >= 0.0:
        h = min(h, cover_height(extra, qx, qy, r))
    bi = int(math.floor((qx - index[0]) / index[2]))
    bj = int(math.floor((qy - index[1]) / index[2]))
    nbx, nby = int(index[3]), int(index[4])
    if bi < 0 or bj < 0 or bi >= nbx or bj >= nby:
        return h
    b = bi * nby + bj
    for k in range(bucket_start[b], bucket_start[b + 1]):
        s = bucket_items[k]
        if s >= limit:
            break
        if min(segs[s, 3], segs[s, 6]) >= h:
            continue  # no tip of this segment is below the height found: it cannot lower it
        h = min(h, cover_height(segs[s], qx, qy, r))
    return h


@njit(cache=True)
def _material_at(angle, cx, cy, z_tip, xp, yp, segs, limit, extra, bs, bi, index, radius, z_top, block):
    """Depth of material (m, >= 0) along the flutes at tooth angle ``angle`` on the cutter's
    rim: the point ``c + R (sin(angle) x_p + cos(angle) y_p)``, its column of material
    ``[z_base, h]`` above the tip (a tip below the block's base cuts from the base up); 0
    outside the block."""
    s, c = math.sin(angle), math.cos(angle)
    qx = cx + radius * (s * xp[0] + c * yp[0])
    qy = cy + radius * (s * xp[1] + c * yp[1])
    if qx < block[0] or qx > block[2] or qy < block[1] or qy > block[3]:
        return 0.0
    h = material_top(segs, limit, extra, bs, bi, index, qx, qy, radius, z_top)
    return max(h - max(z_tip, block[4]), 0.0)


@njit(cache=True)
def _bisect_edge(lo, hi, lo_in, cx, cy, z_tip, xp, yp, segs, limit, extra, bs, bi, index, radius, z_top, block,
                 min_depth):
    """The angle in ``[lo, hi]`` where the rim changes from ``lo_in`` to not ``lo_in`` (1e-10 rad)."""
    for _ in range(36):
        mid = 0.5 * (lo + hi)
        dm = _material_at(mid, cx, cy, z_tip, xp, yp, segs, limit, extra, bs, bi, index, radius, z_top, block)
        if (dm > min_depth) == lo_in:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def engagement(tip, xp, yp, segs, limit, extra, bs, bi, index, radius, z_top, block, n_angles, min_depth, arcs):
    """Immersion of the cutter at tip ``tip`` (3,) with pass frame rows ``xp``, ``yp``
    (workpiece XY components): the tooth angles ``phi`` in ``[0, pi]`` (measured from ``+y_p``
    towards the feed ``+x_p``: the half of the rim that advances into the material) where the
    rim has material deeper than ``min_depth`` above the tip, sampled at ``n_angles`` angles,
    as arcs written into ``arcs`` (n_max, 2) with their ends refined by bisection to 1e-10
    rad. A run of one sample at ``phi = 0`` or ``pi`` is a wall the cutter only touches
    (a finished wall at exactly one radius from the path) and is not an arc. ``block`` =
    (x_lo, y_lo, x_hi, y_hi, z_lo). Returns (number of arcs, axial depth: the deepest material
    over the arcs' samples inside ``(0, pi)``: at the ends of the half turn the rim is tangent
    to the path's offset, where a finished wall above the level stands)."""
    n_arcs = 0
    depth = 0.0
    step = math.pi / (n_angles - 1)
    run_start = -1
    run_depth = 0.0
    for k in range(n_angles + 1):
        now_in = False
        d = 0.0
        if k < n_angles:
            d = _material_at(k * step, tip[0], tip[1], tip[2], xp, yp, segs, limit, extra, bs, bi, index, radius,
                             z_top, block)
            now_in = d > min_depth
        if now_in:
            if run_start < 0:
                run_start = k
                run_depth = 0.0
            if 0 < k < n_angles - 1:  # phi = 0 or pi: a wall the rim may only touch (a finished wall)
                run_depth = max(run_depth, d)
            continue
        if run_start < 0:
            continue
        last = k - 1
        single_at_end = last == run_start and (run_start == 0 or last == n_angles - 1)
        if not single_at_end and n_arcs < arcs.shape[0]:
            if run_start == 0:
                arcs[n_arcs, 0] = 0.0
            else:
                arcs[n_arcs, 0] = _bisect_edge((run_start - 1) * step, run_start * step, False, tip[0], tip[1],
                                               tip[2], xp, yp, segs, limit, extra, bs, bi, index, radius, z_top,
                                               block, min_depth)
            if last == n_angles - 1:
                arcs[n_arcs, 1] = math.pi
            else:
                arcs[n_arcs, 1] = _bisect_edge(last * step, k * step, True, tip[0], tip[1], tip[2], xp, yp, segs,
                                               limit, extra, bs, bi, index, radius, z_top, block, min_depth)
            n_arcs += 1
            depth = max(depth, run_depth)
        run_start = -1
    return n_arcs, depth


def engagement_reference(tip, xp, yp, segs, limit, extra, radius, z_top, block, n_angles=7201, min_depth=1e-9):
    """Numpy twin of :func:`engagement`: every segment tested (no index, brute force, the
    sampled cover of :func:`cover_height_reference`), the rim sampled at ``n_angles`` angles
    without refinement; (arcs (n, 2), axial depth)."""
    phi = np.linspace(0.0, np.pi, n_angles)
    qx = tip[0] + radius * (np.sin(phi) * xp[0] + np.cos(phi) * yp[0])
    qy = tip[1] + radius * (np.sin(phi) * xp[1] + np.cos(phi) * yp[1])
    r = radius * (1.0 - COVER_REL)
    h = np.full(n_angles, z_top)
    rows = list(segs[:limit]) + ([extra] if extra[0] >= 0 else [])
    for seg in rows:
        h = np.minimum(h, cover_height_reference(seg, qx, qy, r))
    inside = (qx >= block[0]) & (qx <= block[2]) & (qy >= block[1]) & (qy <= block[3])
    d = np.where(inside, np.maximum(h - max(tip[2], block[4]), 0.0), 0.0)
    engaged = d > min_depth
    arcs = []
    depth = 0.0
    k = 0
    while k < n_angles:
        if engaged[k]:
            j = k
            while j + 1 < n_angles and engaged[j + 1]:
                j += 1
            if not (j == k and (k == 0 or k == n_angles - 1)):
                arcs.append((phi[k], phi[j]))
                inner = d[max(k, 1):min(j + 1, n_angles - 1)]
                depth = max(depth, float(inner.max()) if inner.size else 0.0)
            k = j + 1
        else:
            k += 1
    return np.array(arcs).reshape(-1, 2), depth
