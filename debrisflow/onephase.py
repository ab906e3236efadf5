"""The one-phase physics of a node (docs/model.md §3, §4, §4.5): its height, pressure and smoothing length from
the summed heights, its velocity update under pressure, gravity on the bed, the basal law and the resistance
areas. The two-phase model (``twophase``) reuses the bed geometry and the basal update.

Motion on the bed. A node moves on the bed surface ``z = Z(x, y)``; its state is the plan position ``q`` and the
plan velocity ``q̇`` (the bed-tangent velocity's plan components). With ``G = I + ∇Z ∇Zᵀ`` the surface metric and
``κ(q̇) = q̇ᵀ ∇∇Z q̇`` the bed's curvature along the motion, the constrained equation of motion is

    q̈ = G⁻¹ [ F_p - ∇Z (g + κ) ] - (τb / (ρ h)) q̇ / |v|,    |v|² = |q̇|² + (∇Z·q̇)²

where ``F_p = -(1/hv) ∇P`` is the SPH pressure term (``sph.py``) and ``G⁻¹ = I - ∇Z ∇Zᵀ / (1 + |∇Z|²)``.
On a plane this gives the slope-aligned Savage–Hutter equations exactly: plan acceleration ``g sin θ cos θ``
downslope (``g sin θ`` along the bed) and pressure ``g cos θ ∂h/∂s`` along the bed. The basal normal stress uses
the normal acceleration ``g_n = cos θ (g + κ)`` (curved beds load the base more, or less; clamped at 0).
"""

from __future__ import annotations

import math

from ._jit import inline_kernel, kernel, parallel_kernel, prange
from .resistance import node_drag
from .rheology import implicit_speed
from .sph import (ALIVE, AX, AY, DPB, ELL, H, HV, PRES, PRESSURE_FIELDS, RH, SPEED, VOL, VX, VY, X, Y, ZX, ZXX, ZXY,
                  ZY, ZYY, copy_fields)

HV_FLOOR = 1e-9  # m: a node alone on the plan still has a finite height
ELL_GROWTH = 1.05  # largest growth of a smoothing length in one evaluation


@parallel_kernel
def node_state(nodes, n, hv_new, g, kappa, ell_min, ell_max, dim, pf):
    """Take the summed heights; set bed-normal height, pressure and the smoothing length that goes with the new
    height; copy each row's ``sph.PRESSURE_FIELDS`` into ``pf`` for the pressure pass (``sph.copy_fields``).

    ``ℓ = κ (m / hv)^(1/d)`` is set from the height just summed, so the forces of this evaluation use a
    smoothing length consistent with the node spacing now (one step of lag between ℓ and hv drives a slow
    grid-scale instability in expanding flows). It may grow by at most ``ELL_GROWTH`` per evaluation, which
    the cell list's margin covers."""
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            copy_fields(nodes, i, PRESSURE_FIELDS, pf)
            continue
        hv = max(hv_new[i], HV_FLOOR)
        spacing = nodes[i, VOL] / hv
        ell = kappa * (math.sqrt(spacing) if dim == 2 else spacing)
        ell = min(ell, ELL_GROWTH * nodes[i, ELL])
        nodes[i, ELL] = min(max(ell, ell_min), ell_max)
        zx = nodes[i, ZX]
        zy = nodes[i, ZY]
        cos2 = 1.0 / (1.0 + zx * zx + zy * zy)
        h = hv * math.sqrt(cos2)
        nodes[i, HV] = hv
        nodes[i, H] = h
        nodes[i, PRES] = 0.5 * g * cos2 * hv * hv
        copy_fields(nodes, i, PRESSURE_FIELDS, pf)


@inline_kernel
def basal_step(nodes, i, vx, vy, dt, g, curv, gg, law, rh, density, loading_density, height, drag):
    """Apply the basal law implicitly to the trial plan velocity ``(vx, vy)`` of node ``i``: effective normal
    stress ``σ'b = ρ_load g_n h - Δpb`` (≥ 0), ``g_n = (g + κ)/sqrt(1 + |∇Z|²)``; the deceleration
    ``τb / (density · height)`` and the resistance areas' ``drag · s²`` (1/m; ``resistance.node_drag``), in one
    implicit update (``rheology.implicit_speed``). ``law`` is ``(code, row)``, the law's code and its row of the
    rheology table ``rh`` (:func:`law_of`). Writes ``VX, VY, SPEED``."""
    code, row = law
    zx = nodes[i, ZX]
    zy = nodes[i, ZY]
    vz = zx * vx + zy * vy
    trial = math.sqrt(vx * vx + vy * vy + vz * vz)
    gn = (g + curv) / math.sqrt(gg)
    if gn < 0.0:
        gn = 0.0
    sigma = loading_density * gn * nodes[i, H] - nodes[i, DPB]
    if sigma < 0.0:
        sigma = 0.0
    s = implicit_speed(code, rh, row, trial, dt, height, density, sigma, g, drag)
    if trial > 0.0:
        f = s / trial
        vx *= f
        vy *= f
    else:
        vx = 0.0
        vy = 0.0
    nodes[i, VX] = vx
    nodes[i, VY] = vy
    nodes[i, SPEED] = s


@inline_kernel
def law_of(nodes, i, rh):
    """Node ``i``'s basal law as ``(code, row)``: its row of the rheology table ``rh`` (``RH`` picks it) and the
    law's code in that row's column 0 (``rheology.Rheology.kernel_args``)."""
    r = int(nodes[i, RH])
    return int(rh[r, 0]), r


@kernel
def accelerate(nodes, i, dt, g, turned):
    """Trial plan velocity of node ``i`` after ``dt`` of every force but the basal one and drag: the pressure
    acceleration (``AX, AY``) and gravity on the bed, projected by ``G⁻¹`` (module docstring), with the
    centripetal term ``-∇Z κ`` unless the drift applies it as the turn of the bed (``turned``,
    ``stepper.follow_bed``). Returns ``(vx, vy, κ, 1 + |∇Z|²)``."""
    zx = nodes[i, ZX]
    zy = nodes[i, ZY]
    gg = 1.0 + zx * zx + zy * zy
    vx = nodes[i, VX]
    vy = nodes[i, VY]
    curv = nodes[i, ZXX] * vx * vx + 2.0 * nodes[i, ZXY] * vx * vy + nodes[i, ZYY] * vy * vy
    # ``turned``: the bed's curvature turns the velocity in the drift (stepper.follow_bed), not here
    k = 0.0 if turned else curv
    fx = nodes[i, AX] - zx * (g + k)
    fy = nodes[i, AY] - zy * (g + k)
    dot = (zx * fx + zy * fy) / gg
    vx += dt * (fx - zx * dot)
    vy += dt * (fy - zy * dot)
    return vx, vy, curv, gg


@kernel
def resistance_drag(nodes, i, basal, bed):
    """Node ``i``'s drag factor (1/m) from the resistance areas of ``basal`` (``records.Basal``:
    ``resistance_on``, ``resistance_height``, ``resistance_coefficient``; ``resistance.node_drag``) on the terrain
    grid ``bed`` (``records.Bed``); 0 when they are off, so a run without them takes no grid look-up."""
    if not basal.resistance_on:
        return 0.0
    return node_drag(nodes[i, X], nodes[i, Y], nodes[i, H], basal.resistance_coefficient, basal.resistance_height,
                     bed.x0, bed.y0, bed.dx, bed.dy, bed.periodic_x, bed.periodic_y)


@parallel_kernel
def kick(nodes, n, dt, g, basal, bed):
    """One-phase velocity update over ``dt`` (a half step) with the pressure acceleration in ``AX, AY``, gravity
    on the bed and, implicitly, the basal law and the resistance areas' drag (module docstring). ``basal`` the
    rheology table, densities and resistance areas (``records.Basal``; a node's ``RH`` column picks its law's
    row), ``bed`` the terrain (``records.Bed``). Sets ``SPEED``."""
    rh = basal.rh
    density = basal.density
    loading_density = basal.loading_density
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            continue
        vx, vy, curv, gg = accelerate(nodes, i, dt, g, bed.cubic)
        drag = resistance_drag(nodes, i, basal, bed)
        basal_step(nodes, i, vx, vy, dt, g, curv, gg, law_of(nodes, i, rh), rh, density, loading_density,
                   nodes[i, H], drag)
