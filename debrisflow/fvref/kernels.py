"""Numba kernels of the finite-volume reference solver (:mod:`debrisflow.fvref`).

The state lives on the cells of a regular plan grid, ``U[0] = hv`` (vertical thickness: volume per unit plan
area, m), ``U[1] = hv u``, ``U[2] = hv v`` (plan momentum per unit plan area, m²/s; ``(u, v)`` the plan
velocity, the plan components of the velocity along the bed), indexed ``[row j (y), column i (x)]``, y
increasing with j. These are the SPH core's variables (docs/model.md §1, §3.3), so the equations are the core's:

    ∂t hv + ∇·(hv u) = 0
    ∂t (hv u) + ∇·(hv u ⊗ u) = hv G⁻¹ [ -(1/hv) ∇P - ∇Z (g + κ) ] - hv (τb / (ρ h)) u / s

with ``P = ½ g cos²θ hv²`` (= ``½ g h²``, earth-pressure coefficient 1, ``h = hv cos θ`` bed-normal),
``G⁻¹ = I - ∇Z ∇Zᵀ cos²θ``, ``κ = uᵀ ∇∇Z u`` and ``s² = |u|² + (∇Z·u)²`` (``debrisflow.onephase``). Because
``G⁻¹ ∇Z = cos²θ ∇Z`` the right-hand side splits into a part that vanishes for still water,

    -g cos²θ hv ∇(hv + Z)                                          (A: fluxes + hydrostatic reconstruction)

and the slope terms ``-½ g hv² ∇cos²θ + cos²θ ∇Z (∇Z·∇P)`` (B: cell sources, central differences) and the
curvature force ``-cos²θ hv κ ∇Z`` (C). Part A is discretised by HLL fluxes with the hydrostatic reconstruction of Audusse et al. (2004):
second order by minmod-limited MUSCL on ``hv``, ``hv + Z``, ``u``, ``v`` (first order in a cell beside a dry one),
the face states lowered to the higher of the two face beds, and the centred bed source, with ``g cos²θ`` frozen
per cell in the well-balancing terms. It keeps ``hv ≥ 0`` at a Courant number ≤ 0.5 per stage and a lake at rest
(B = 0: the gentle-slope form, ``slope = 0``) to round-off, its shore too. Its known weakness: a layer thinner
than the bed's step between two cells (``hv < Δx tan θ``) is driven by ``½ g hv²`` instead of ``g hv ΔZ`` at that
face, so thin fronts on steep beds lag at coarse spacings and converge with them. ``slope = 1`` is the core's
slope-aligned form (A + B + C).

Part C is not a cell source: as a source ``∝ hv |u|²`` it acts on a cell's contents for as long as they stay,
and a finite-volume cell keeps a remnant of what passes through it far longer than the flow takes to cross it,
so on steep, sharply curved cells ``∂t u ∝ |u|²`` blows up in finite time (devnotes/measurements.md). The force
is what keeps a parcel on the bed as the slope under it changes, so it is applied where the slope changes for
the parcel, at the faces: the momentum a face brings into
a cell is turned onto that cell's slope with its along-bed speed kept (:func:`turn`), which sums to ``-cos²θ κ
∇Z`` per unit time along a path (to first order in the cell-to-cell slope change) and can create no along-bed
kinetic energy. The curvature still loads the base through ``κ`` in ``σ'b`` below.

The basal law acts implicitly at the end of each stage on the along-bed speed (``rheology.implicit_speed``,
docs/model.md §4.2) with ``σ'b = ρb g cos θ (1 + κ/g) h``. A cell that starts the stage at rest and is not
moved by it (the step's driving force below the yield) keeps zero momentum, and no mass crosses a face between
two such cells or a dry one: the HLL flux's numerical diffusion would otherwise creep a deposit downhill.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._jit import kernel, parallel_kernel, prange
from ..rheology import implicit_speed

#: ``geo`` planes: bed elevation, its plan gradient, cos²θ, its second derivatives, the sink flag.
GZ, GZX, GZY, GC2, GZXX, GZXY, GZYY, GSINK = range(8)
NGEO = 8
#: ``rec`` planes: max bed-normal height (m), max along-bed speed (m/s), arrival time (s, NaN until it comes).
RHMAX, RSMAX, RARR = range(3)
#: ``fx``/``fy`` planes of a face: mass flux, normal momentum flux seen by the lower and the upper cell,
#: tangential momentum flux.
FM, FNL, FNU, FT = range(4)


class FVParams(NamedTuple):
    """The run's constants for the kernels.

    g : gravity (m/s²). dx, dy : cell sizes (m). slope : 1 for the slope-aligned form, 0 for the gentle-slope
    form (cos θ = 1, G = I, no curvature). law : the basal law's code; rh : its row of the rheology table, shape
    ``(1, rheology.ROW_WIDTH)`` (``Rheology.kernel_args``). density, loading_density : ρ and ρb (kg/m³).
    h_dry : vertical thickness below which a cell carries no momentum (m). cfl : Courant number of a stage. arrival : bed-normal height that sets
    the arrival time (m). speed_height : bed-normal height above which a cell's speed counts in the max-speed
    record (m). second_order : 1 for MUSCL, 0 for first order."""

    g: float
    dx: float
    dy: float
    slope: float
    law: int
    rh: np.ndarray
    density: float
    loading_density: float
    h_dry: float
    cfl: float
    arrival: float
    speed_height: float
    second_order: int


@kernel
def minmod(a, b):
    """The minmod limiter: the smaller slope of the same sign, 0 at an extremum."""
    if a * b <= 0.0:
        return 0.0
    return a if abs(a) < abs(b) else b


@kernel
def hll_face(hl, unl, utl, zl, gl, hr, unr, utr, zr, gr, h_dry):
    """HLL flux across a face with the hydrostatic reconstruction (Audusse et al. 2004): the face states are
    lowered to ``Z* = max(Zl, Zr)``; returns ``(mass, normal momentum for the lower cell, for the upper cell,
    tangential momentum)``, the normal momentum including each side's well-balancing term
    ``½ g_side h_side² - ½ g_f h*²`` (``g_f`` the face's mean of ``g cos²θ``)."""
    zs = max(zl, zr)
    hls = max(0.0, hl + zl - zs)
    hrs = max(0.0, hr + zr - zs)
    gf = 0.5 * (gl + gr)
    cl = 0.5 * gl * hl * hl - 0.5 * gf * hls * hls
    cr = 0.5 * gr * hr * hr - 0.5 * gf * hrs * hrs
    if hls <= h_dry and hrs <= h_dry:
        return 0.0, cl, cr, 0.0
    al = math.sqrt(gf * hls)
    ar = math.sqrt(gf * hrs)
    if hls <= h_dry:
        sl = unr - 2.0 * ar
        sr = unr + ar
    elif hrs <= h_dry:
        sl = unl - al
        sr = unl + 2.0 * al
    else:
        sl = min(unl - al, unr - ar)
        sr = max(unl + al, unr + ar)
    f0l = hls * unl
    f1l = hls * unl * unl + 0.5 * gf * hls * hls
    f2l = hls * unl * utl
    f0r = hrs * unr
    f1r = hrs * unr * unr + 0.5 * gf * hrs * hrs
    f2r = hrs * unr * utr
    if sl >= 0.0:
        f0, f1, f2 = f0l, f1l, f2l
    elif sr <= 0.0:
        f0, f1, f2 = f0r, f1r, f2r
    else:
        w = 1.0 / (sr - sl)
        f0 = (sr * f0l - sl * f0r + sl * sr * (hrs - hls)) * w
        f1 = (sr * f1l - sl * f1r + sl * sr * (hrs * unr - hls * unl)) * w
        f2 = (sr * f2l - sl * f2r + sl * sr * (hrs * utr - hls * utl)) * w
    return f0, f1 + cl, f1 + cr, f2


@kernel
def _cell_g(geo, j, i, p):
    """``g cos²θ`` of a cell (``g`` in the gentle-slope form)."""
    return p.g * geo[GC2, j, i] if p.slope > 0.0 else p.g


#: Vertical thickness (m) below which a cell's velocity is desingularised, ``u = 2 hv q / (hv² + H_VEL²)``
#: (Kurganov & Petrova 2007): a film's ``q / hv`` is not a speed the flow has, and the basal load grows with its
#: square through the curvature.
H_VEL = 1e-3


@kernel
def _prim(U, j, i, h_dry):
    """``(hv, u, v)`` of a cell; a cell below ``h_dry`` has no velocity, one below :data:`H_VEL` a damped one."""
    h = U[0, j, i]
    if h <= h_dry:
        return h, 0.0, 0.0
    if h < H_VEL:
        f = 2.0 * h / (h * h + H_VEL * H_VEL)
        return h, U[1, j, i] * f, U[2, j, i] * f
    return h, U[1, j, i] / h, U[2, j, i] / h


@kernel
def _reconstruct(hm, h, hp, zm, z, zp, um, u, up, vm, v, vp, hd, second_order):
    """Minmod slopes of ``hv``, the surface ``η = hv + Z``, ``u`` and ``v`` of a cell from its two neighbours
    along one direction; zero (first order) in a cell beside a dry one, where the surface's slope says nothing
    about the flow's."""
    if not second_order or h <= hd or hm <= hd or hp <= hd:
        return 0.0, 0.0, 0.0, 0.0
    eta = h + z
    return (minmod(h - hm, hp - h), minmod(eta - hm - zm, hp + zp - eta), minmod(u - um, up - u),
            minmod(v - vm, vp - v))


@parallel_kernel
def fluxes(U, geo, box, p, fx, fy, src):
    """Face fluxes of part A inside the box ``box = (j0, j1, i0, i1)`` (half-open): ``fx[:, j, i]`` across the
    face between cells ``i`` and ``i+1``, ``fy[:, j, i]`` between rows ``j`` and ``j+1``, HLL with the
    hydrostatic reconstruction (:func:`hll_face`); ``src[0:2, j, i]`` the cell's centred bed source of the
    second-order reconstruction, ``-g cos²θ ½ (h⁺ + h⁻) (Z⁻ - Z⁺) / Δ`` per direction (0 at first order,
    Audusse et al. 2004), ``src[2:4]`` the limited surface slope ``∇η`` (for part B). The grid's edges are
    walls (HLL against the mirrored state)."""
    j0, j1, i0, i1 = box[0], box[1], box[2], box[3]
    ny, nx = U.shape[1], U.shape[2]
    hd = p.h_dry
    so = p.second_order
    for j in prange(j0, j1):
        ph = 0.0
        pz = 0.0
        pu = 0.0
        pv = 0.0
        pg = 0.0
        for i in range(i0, i1):
            h, u, v = _prim(U, j, i, hd)
            z = geo[GZ, j, i]
            sh = 0.0
            se = 0.0
            su = 0.0
            sv = 0.0
            if 0 < i < nx - 1:
                hm, um, vm = _prim(U, j, i - 1, hd)
                hp, up, vp = _prim(U, j, i + 1, hd)
                sh, se, su, sv = _reconstruct(hm, h, hp, geo[GZ, j, i - 1], z, geo[GZ, j, i + 1], um, u, up,
                                              vm, v, vp, hd, so)
            eta = h + z
            gi = _cell_g(geo, j, i, p)
            hw = h - 0.5 * sh
            zw = eta - 0.5 * se - hw
            he = h + 0.5 * sh
            ze = eta + 0.5 * se - he
            src[0, j, i] = -gi * 0.5 * (hw + he) * (ze - zw) / p.dx
            src[2, j, i] = se / p.dx
            if i == 0:
                uw = u - 0.5 * su
                src[0, j, i] += hll_face(hw, -uw, v, zw, gi, hw, uw, v, zw, gi, hd)[2] / p.dx
            if i == nx - 1:
                ue = u + 0.5 * su
                src[0, j, i] -= hll_face(he, ue, v, ze, gi, he, -ue, v, ze, gi, hd)[1] / p.dx
            if i > i0:
                f0, fl, fu, ft = hll_face(ph, pu, pv, pz, pg, hw, u - 0.5 * su, v - 0.5 * sv, zw, gi, hd)
                fx[FM, j, i - 1] = f0
                fx[FNL, j, i - 1] = fl
                fx[FNU, j, i - 1] = fu
                fx[FT, j, i - 1] = ft
            ph = he
            pz = ze
            pu = u + 0.5 * su
            pv = v + 0.5 * sv
            pg = gi
    for i in prange(i0, i1):
        ph = 0.0
        pz = 0.0
        pu = 0.0
        pv = 0.0
        pg = 0.0
        for j in range(j0, j1):
            h, u, v = _prim(U, j, i, hd)
            z = geo[GZ, j, i]
            sh = 0.0
            se = 0.0
            su = 0.0
            sv = 0.0
            if 0 < j < ny - 1:
                hm, um, vm = _prim(U, j - 1, i, hd)
                hp, up, vp = _prim(U, j + 1, i, hd)
                sh, se, su, sv = _reconstruct(hm, h, hp, geo[GZ, j - 1, i], z, geo[GZ, j + 1, i], um, u, up,
                                              vm, v, vp, hd, so)
            eta = h + z
            gi = _cell_g(geo, j, i, p)
            hs = h - 0.5 * sh
            zs = eta - 0.5 * se - hs
            hn = h + 0.5 * sh
            zn = eta + 0.5 * se - hn
            src[1, j, i] = -gi * 0.5 * (hs + hn) * (zn - zs) / p.dy
            src[3, j, i] = se / p.dy
            if j == 0:
                vs_ = v - 0.5 * sv
                src[1, j, i] += hll_face(hs, -vs_, u, zs, gi, hs, vs_, u, zs, gi, hd)[2] / p.dy
            if j == ny - 1:
                vn_ = v + 0.5 * sv
                src[1, j, i] -= hll_face(hn, vn_, u, zn, gi, hn, -vn_, u, zn, gi, hd)[1] / p.dy
            if j > j0:
                # normal = v, tangential = u
                f0, fl, fu, ft = hll_face(ph, pv, pu, pz, pg, hs, v - 0.5 * sv, u - 0.5 * su, zs, gi, hd)
                fy[FM, j - 1, i] = f0
                fy[FNL, j - 1, i] = fl
                fy[FNU, j - 1, i] = fu
                fy[FT, j - 1, i] = ft
            ph = hn
            pz = zn
            pu = u + 0.5 * su
            pv = v + 0.5 * sv
            pg = gi


@kernel
def _slope_terms(geo, src, j, i, p, h, u, v):
    """Part B per unit plan area (m²/s²) and the curvature ``κ`` (m/s², for the basal load) of a cell:
    ``-½ g hv² ∇cos²θ + cos²θ ∇Z (∇Z·∇P)`` with ``∇P = g cos²θ hv (∇w - ∇Z) + ½ g hv² ∇cos²θ``, ``∇w`` the limited
    surface slope of the reconstruction (``src[2:4]``), ``∇cos²θ`` by central differences. Written with ``∇w``
    rather than differences of ``P`` so that it stays proportional to the cell's own ``hv``: a thin cell beside a
    deep one is not flung by its neighbour's pressure."""
    ny, nx = geo.shape[1], geo.shape[2]
    zx = geo[GZX, j, i]
    zy = geo[GZY, j, i]
    c2 = geo[GC2, j, i]
    kap = geo[GZXX, j, i] * u * u + 2.0 * geo[GZXY, j, i] * u * v + geo[GZYY, j, i] * v * v
    im = max(i - 1, 0)
    ip = min(i + 1, nx - 1)
    jm = max(j - 1, 0)
    jp = min(j + 1, ny - 1)
    dcx = (geo[GC2, j, ip] - geo[GC2, j, im]) / ((ip - im) * p.dx) if ip > im else 0.0
    dcy = (geo[GC2, jp, i] - geo[GC2, jm, i]) / ((jp - jm) * p.dy) if jp > jm else 0.0
    g2 = 0.5 * p.g * h * h
    dpx = p.g * c2 * h * (src[2, j, i] - zx) + g2 * dcx
    dpy = p.g * c2 * h * (src[3, j, i] - zy) + g2 * dcy
    proj = c2 * (zx * dpx + zy * dpy)
    return -g2 * dcx + zx * proj, -g2 * dcy + zy * proj, kap


@kernel
def turn(u, v, zxk, zyk, zxi, zyi):
    """The change ``λ e`` (m/s) of a plan velocity ``(u, v)`` carried from a cell of bed gradient ``∇Zk`` into
    one of ``∇Zi`` (``e = ∇Zi / |∇Zi|``) that keeps its along-bed speed, ``|u'|² + (∇Zi·u')² = |u|² + (∇Zk·u)²``:
    ``∇Zi·u' = |∇Zi| b`` with ``b = sign(a) sqrt((a² + (∇Zk·u)²) / (1 + |∇Zi|²))``, ``a = e·u``, ``λ = b - a``
    (the smaller change). Summed over the faces a flow crosses it is the curvature force ``-cos²θ κ ∇Z`` of
    docs/model.md §3.3 (to first order in the slope change ``∇∇Z u dt``), but tied to the mass that crosses a face
    rather than to the time a cell's contents spend in it, so it can neither create along-bed kinetic energy nor
    accelerate a cell's contents for longer than they take to cross it."""
    if zxk == zxi and zyk == zyi:
        return 0.0, 0.0
    gi = math.sqrt(zxi * zxi + zyi * zyi)
    if gi == 0.0:
        return 0.0, 0.0
    ex = zxi / gi
    ey = zyi / gi
    a = ex * u + ey * v
    wk = zxk * u + zyk * v
    b = math.sqrt((a * a + wk * wk) / (1.0 + gi * gi))
    lam = (b if a >= 0.0 else -b) - a
    return lam * ex, lam * ey


@parallel_kernel
def explicit_stage(U, geo, box, p, fx, fy, src, dt, out, still):
    """Forward-Euler stage ``out = U + dt L(U)`` inside the box, then the basal law implicitly over ``dt``
    (module docstring). ``still[j, i] = 1`` marks a cell that is dry, or was at rest and stays at rest; then
    :func:`hold_still` takes the mass flux off the faces between two such cells."""
    j0, j1, i0, i1 = box[0], box[1], box[2], box[3]
    hd = p.h_dry
    for j in prange(j0, j1):
        for i in range(i0, i1):
            h, u, v = _prim(U, j, i, hd)
            west = i > i0
            east = i < i1 - 1
            south = j > j0
            north = j < j1 - 1
            dh = 0.0
            dqx = src[0, j, i]
            dqy = src[1, j, i]
            if east:
                dh -= fx[FM, j, i] / p.dx
                dqx -= fx[FNL, j, i] / p.dx
                dqy -= fx[FT, j, i] / p.dx
            if west:
                dh += fx[FM, j, i - 1] / p.dx
                dqx += fx[FNU, j, i - 1] / p.dx
                dqy += fx[FT, j, i - 1] / p.dx
            if north:
                dh -= fy[FM, j, i] / p.dy
                dqy -= fy[FNL, j, i] / p.dy
                dqx -= fy[FT, j, i] / p.dy
            if south:
                dh += fy[FM, j - 1, i] / p.dy
                dqy += fy[FNU, j - 1, i] / p.dy
                dqx += fy[FT, j - 1, i] / p.dy
            if p.slope > 0.0:
                # the bed's curvature on the momentum: each inflow turned onto this cell's slope (:func:`turn`)
                zxi = geo[GZX, j, i]
                zyi = geo[GZY, j, i]
                if east and fx[FM, j, i] < 0.0:
                    _, uk, vk = _prim(U, j, i + 1, hd)
                    tx, ty = turn(uk, vk, geo[GZX, j, i + 1], geo[GZY, j, i + 1], zxi, zyi)
                    dqx -= fx[FM, j, i] / p.dx * tx
                    dqy -= fx[FM, j, i] / p.dx * ty
                if west and fx[FM, j, i - 1] > 0.0:
                    _, uk, vk = _prim(U, j, i - 1, hd)
                    tx, ty = turn(uk, vk, geo[GZX, j, i - 1], geo[GZY, j, i - 1], zxi, zyi)
                    dqx += fx[FM, j, i - 1] / p.dx * tx
                    dqy += fx[FM, j, i - 1] / p.dx * ty
                if north and fy[FM, j, i] < 0.0:
                    _, uk, vk = _prim(U, j + 1, i, hd)
                    tx, ty = turn(uk, vk, geo[GZX, j + 1, i], geo[GZY, j + 1, i], zxi, zyi)
                    dqx -= fy[FM, j, i] / p.dy * tx
                    dqy -= fy[FM, j, i] / p.dy * ty
                if south and fy[FM, j - 1, i] > 0.0:
                    _, uk, vk = _prim(U, j - 1, i, hd)
                    tx, ty = turn(uk, vk, geo[GZX, j - 1, i], geo[GZY, j - 1, i], zxi, zyi)
                    dqx += fy[FM, j - 1, i] / p.dy * tx
                    dqy += fy[FM, j - 1, i] / p.dy * ty
            kap = 0.0
            if p.slope > 0.0 and h > hd:
                # the curvature's load on the base only where the layer is thick enough to carry a speed
                cu = u if h * math.sqrt(geo[GC2, j, i]) >= p.speed_height else 0.0
                cv = v if h * math.sqrt(geo[GC2, j, i]) >= p.speed_height else 0.0
                bx, by, kap = _slope_terms(geo, src, j, i, p, h, cu, cv)
                dqx += bx
                dqy += by
            hn = h + dt * dh
            hn = max(hn, 0.0)
            qx = U[1, j, i] + dt * dqx
            qy = U[2, j, i] + dt * dqy
            at_rest = U[1, j, i] == 0.0 and U[2, j, i] == 0.0
            if hn <= hd:
                out[0, j, i] = hn
                out[1, j, i] = 0.0
                out[2, j, i] = 0.0
                still[j, i] = 1 if (h <= hd or at_rest) else 0
                continue
            un = qx / hn
            vn = qy / hn
            if p.slope > 0.0:
                zx = geo[GZX, j, i]
                zy = geo[GZY, j, i]
                c = math.sqrt(geo[GC2, j, i])
            else:
                zx = 0.0
                zy = 0.0
                c = 1.0
            wz = zx * un + zy * vn
            trial = math.sqrt(un * un + vn * vn + wz * wz)
            hb = hn * c
            gn = (p.g + kap) * c
            gn = max(gn, 0.0)
            sigma = p.loading_density * gn * hb
            s = implicit_speed(p.law, p.rh, 0, trial, dt, hb, p.density, sigma, p.g, 0.0)
            f = s / trial if trial > 0.0 else 0.0
            out[0, j, i] = hn
            out[1, j, i] = qx * f
            out[2, j, i] = qy * f
            still[j, i] = 1 if (h <= hd or (at_rest and s == 0.0)) else 0


@parallel_kernel
def hold_still(U, box, p, fx, fy, dt, out, still):
    """Recompute the thickness of the ``still`` cells without the mass flux across faces to other ``still``
    cells, and zero their momentum (the Coulomb stop: a deposit neither creeps nor diffuses)."""
    j0, j1, i0, i1 = box[0], box[1], box[2], box[3]
    for j in prange(j0, j1):
        for i in range(i0, i1):
            if still[j, i] == 0:
                continue
            dh = 0.0
            if i < i1 - 1 and still[j, i + 1] == 0:
                dh -= fx[FM, j, i] / p.dx
            if i > i0 and still[j, i - 1] == 0:
                dh += fx[FM, j, i - 1] / p.dx
            if j < j1 - 1 and still[j + 1, i] == 0:
                dh -= fy[FM, j, i] / p.dy
            if j > j0 and still[j - 1, i] == 0:
                dh += fy[FM, j - 1, i] / p.dy
            hn = U[0, j, i] + dt * dh
            out[0, j, i] = max(0.0, hn)
            if U[0, j, i] > p.h_dry:
                out[1, j, i] = 0.0
                out[2, j, i] = 0.0


@kernel
def stage(U, geo, box, p, fx, fy, src, dt, out, still):
    """One stage ``out = E_dt(U)``: fluxes, the explicit update with the basal law, the Coulomb stop."""
    fluxes(U, geo, box, p, fx, fy, src)
    explicit_stage(U, geo, box, p, fx, fy, src, dt, out, still)
    hold_still(U, box, p, fx, fy, dt, out, still)


@parallel_kernel
def finish_step(U, U2, geo, box, p, t, rec, lost):
    """Heun's average ``U = ½ (U + U2)`` inside the box; the sink cells' volume goes to ``lost[0]`` (m³); the
    records at time ``t``; returns ``(next dt, wet box j0, j1, i0, i1, max speed, moving cells)``."""
    j0, j1, i0, i1 = box[0], box[1], box[2], box[3]
    n = j1 - j0
    rate = np.zeros(n)
    smax_row = np.zeros(n)
    moving_row = np.zeros(n, dtype=np.int64)
    lost_row = np.zeros(n)
    wi0 = np.full(n, 1 << 40, dtype=np.int64)
    wi1 = np.full(n, -1, dtype=np.int64)
    wet_row = np.zeros(n, dtype=np.int64)
    cell = p.dx * p.dy
    for k in prange(n):
        j = j0 + k
        for i in range(i0, i1):
            h = 0.5 * (U[0, j, i] + U2[0, j, i])
            qx = 0.5 * (U[1, j, i] + U2[1, j, i])
            qy = 0.5 * (U[2, j, i] + U2[2, j, i])
            if geo[GSINK, j, i] > 0.0:
                lost_row[k] += h * cell
                h = 0.0
            if h <= p.h_dry:
                qx = 0.0
                qy = 0.0
            elif h < H_VEL:
                f = 2.0 * h * h / (h * h + H_VEL * H_VEL)
                qx *= f
                qy *= f
            U[0, j, i] = h
            U[1, j, i] = qx
            U[2, j, i] = qy
            if h <= 0.0:
                continue
            wet_row[k] = 1
            wi0[k] = min(wi0[k], i)
            wi1[k] = max(wi1[k], i)
            c2 = geo[GC2, j, i] if p.slope > 0.0 else 1.0
            hb = h * math.sqrt(c2)
            if h > p.h_dry:
                u = qx / h
                v = qy / h
                if p.slope > 0.0:
                    wz = geo[GZX, j, i] * u + geo[GZY, j, i] * v
                else:
                    wz = 0.0
                s = math.sqrt(u * u + v * v + wz * wz)
                a = math.sqrt(p.g * c2 * h)
                r = (abs(u) + a) / p.dx + (abs(v) + a) / p.dy
                rate[k] = max(rate[k], r)
                if s > 0.0:
                    moving_row[k] += 1
                if hb >= p.speed_height:
                    smax_row[k] = max(smax_row[k], s)
                    rec[RSMAX, j, i] = max(rec[RSMAX, j, i], s)
            rec[RHMAX, j, i] = max(rec[RHMAX, j, i], hb)
            if hb >= p.arrival and math.isnan(rec[RARR, j, i]):
                rec[RARR, j, i] = t
    r = 0.0
    smax = 0.0
    moving = 0
    bj0 = 1 << 40
    bj1 = -1
    bi0 = 1 << 40
    bi1 = -1
    for k in range(n):
        r = max(r, rate[k])
        smax = max(smax, smax_row[k])
        moving += moving_row[k]
        lost[0] += lost_row[k]
        if wet_row[k]:
            bj0 = min(bj0, j0 + k)
            bj1 = max(bj1, j0 + k)
            bi0 = min(bi0, wi0[k])
            bi1 = max(bi1, wi1[k])
    dt = p.cfl / r if r > 0.0 else 1e30
    return dt, bj0, bj1 + 1, bi0, bi1 + 1, smax, moving


@kernel
def advance(U, U1, U2, geo, box, p, work, rec, lost, t, t_stop, max_steps, margin, v_rest):
    """Advance by SSP-RK2 (Heun) steps from time ``t`` until ``t_stop``, ``max_steps`` steps, or rest (no cell
    moving faster than ``v_rest``, m/s). ``box`` (int64[4]) is the active box, the wet cells' bounding box grown
    by ``margin`` cells (≥ 3: the reconstruction's stencil and one stage's spread), updated in place;
    ``work = (fx, fy, src, still)`` the face and cell buffers. Returns ``(t, steps, dt, max speed, moving
    cells)``."""
    fx, fy, src, still = work
    ny, nx = U.shape[1], U.shape[2]
    steps = 0
    dt, bj0, bj1, bi0, bi1, smax, moving = finish_step(U, U, geo, box, p, t, rec, lost)
    while steps < max_steps and t < t_stop:
        if bj1 <= bj0 or (steps > 0 and smax <= v_rest):
            break
        box[0] = max(bj0 - margin, 0)
        box[1] = min(bj1 + margin, ny)
        box[2] = max(bi0 - margin, 0)
        box[3] = min(bi1 + margin, nx)
        dt = min(dt, t_stop - t)
        stage(U, geo, box, p, fx, fy, src, dt, U1, still)
        stage(U1, geo, box, p, fx, fy, src, dt, U2, still)
        t += dt
        steps += 1
        dt, bj0, bj1, bi0, bi1, smax, moving = finish_step(U, U2, geo, box, p, t, rec, lost)
    return t, steps, dt, smax, moving
