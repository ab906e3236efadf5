"""Two-phase kernels: phase heights and pressures, drag, dewatering (docs/model.md §3, §4, §6, §8).

The solid and the pore fluid are two SPH node sets kept in one row array (``PHASE`` column), sharing the cell list.
Each node sums its own set for its own phase height and interpolates the other set (``sph.sum_other_phase``);
from the two vertical phase heights ``hs``, ``hw`` at a node follow (thesis eqs. 4.1–4.6, docs/model.md §6)

- the porosity ``n = hw / (hs + hw)``, held at ``n ≥ n_min``: a skeleton cannot pack tighter, so fluid missing
  below ``n_min`` is air in the upper layer. The saturated lower layer's relative height is
  ``a = (hw/(n h) - Sr) / (1 - Sr)`` (eq. 4.5, with ``n = n_min``) and the bulk height
  ``h = (hs + hw) / (1 - n (1 - Sr)(1 - a))`` (eq. 4.6); ``a = 1`` while saturated;
- the phase "pressures" per unit phase density (docs/model.md §3; slope factors as the one-phase ``P = ½ g h²`` with
  ``h`` bed-normal): ``Πs = ½ (1-n) g h² - n h Δp̄/ρs`` and ``Πw = ½ n g (a h)² + n h Δp̄/ρw`` — the fluid's
  hydrostatic part counts only the saturated layer, so ``ρs Πs + ρw Πw`` is the depth-integrated pressure of the
  layered column exactly;
- the basal effective stress of the solid ``σ'b = (1-n) g_n h (ρs - a ρw) - Δpb`` (total weight minus the
  pore-fluid pressure of the saturated layer; ``(1-n)(ρs - ρw) g h - Δpb`` when saturated, docs/model.md §1).

Drag (docs/model.md §4) ``R = Cd (vw - vs)`` per unit mixture volume, Darcy ``Cd = n² ρw g / k`` or Anderson–Jackson
``Cd = n (1-n)(ρs - ρw) g / (VT n^m)``. At a node it relaxes the relative velocity ``w = vs - vw`` at the rate
``β = h Cd (1/(ρs hs) + 1/(ρw hw))`` and leaves the local mixture velocity ``u = (ρs hs vs + ρw hw vw)/M``,
``M = ρs hs + ρw hw``, untouched. The step applies it exactly, ``w ← w e^(-β dt)`` — unconditionally stable and
monotone, so ``VT = 1e-5 m/s`` (``β dt ~ 10⁶``) locks the phases at the time step of ``VT = 1 m/s``:

    vs ← vs + (ρw hw / M) (e^(-β dt) - 1) w,        vw ← vw - (ρs hs / M) (e^(-β dt) - 1) w

(operator split from the other forces, first order in the drag–force coupling). ``w`` is the difference of the
two phases' trial velocities, both interpolated at the node with the same kernel weights: the kernel's smoothing
then cancels, so two sets moving as one feel no drag (comparing a node's own velocity with the other set's
smoothed one would drag every steep front back like a strong viscosity). ``tr = 1/β``-like relaxation time of docs/model.md §2 is
``ρs (1-n) / Cd``.

Dewatering: over a screen the solid columns drain (``porepressure``); the basal Darcy flux ``q`` they give,
interpolated at each fluid node, removes fluid volume ``q dt`` times the fluid node's plan area ``m / hw`` — and
the removed volume is booked per screen. Solid does not pass. Fluid nodes that run ahead of the solid (no column
under them) are not drained: the model has no skeleton there to give a flux.
"""

from __future__ import annotations

import math

from ._jit import kernel, parallel_kernel, prange
from .onephase import HV_FLOOR, accelerate, basal_step, law_of, resistance_drag
from .records import TwoPhaseParams
from .rheology import FRICTIONLESS
from .sph import (ALIVE, DPB, DPM, ELL, FLUID, H, HS, HV, HW, OVX, OVY, PHASE, POR, PRES, PRESSURE_FIELDS, QB, SAT,
                  SOLID, SPEED, VELOCITY_FIELDS, VOL, VX, VY, ZX, ZY, copy_fields, sum_other_phase)

# The kernels take the two-phase parameters as one record, ``tp`` (``records.TwoPhaseParams``).
DARCY, ANDERSON_JACKSON = 0, 1
PHASE_FLOOR = 1e-9  # m: below this a phase is absent at a node (no drag, no column)


def pack_params(*, two_phase: bool, solid_density: float, fluid_density: float, min_porosity: float,
                residual_saturation: float, drag_law: str | None, hydraulic_conductivity: float | None,
                terminal_velocity: float | None, exponent: float | None, bulk_modulus: float,
                porosity_gradient: bool, porosity_rate: bool = True) -> TwoPhaseParams:
    """The ``tp`` record of the kernels (``records.TwoPhaseParams``; SI units, see the module docstring for each
    quantity); every field has one type whether the run is two-phase or not, so the kernels compile once."""
    return TwoPhaseParams(bool(two_phase), float(solid_density), float(fluid_density), float(min_porosity),
                          float(residual_saturation), ANDERSON_JACKSON if drag_law == "anderson_jackson" else DARCY,
                          float(hydraulic_conductivity or 0.0), float(terminal_velocity or 0.0),
                          float(exponent or 0.0), float(bulk_modulus), bool(porosity_gradient), bool(porosity_rate))


@kernel
def drag_coefficient(n, tp, g):
    """``Cd`` (kg m⁻³ s⁻¹) at porosity ``n`` (docs/model.md §4); 0 where a phase is missing (n = 0 or 1)."""
    if n <= 0.0 or n >= 1.0:
        return 0.0
    if tp.drag == ANDERSON_JACKSON:
        return n * (1.0 - n) * (tp.rho_s - tp.rho_w) * g / (tp.vt * n ** tp.m)
    return n * n * tp.rho_w * g / tp.k


@kernel
def column_coefficients(n, tp, g):
    """``(cv, k)`` of a solid column at porosity ``n``: ``cv = Kv n² / Cd`` (m²/s), ``k = n² ρw g / Cd`` (m/s)."""
    cd = drag_coefficient(n, tp, g)
    if cd <= 0.0:
        return 0.0, 0.0
    return tp.kv * n * n / cd, n * n * tp.rho_w * g / cd


@parallel_kernel
def phase_state(nodes, n, hv_own, other, g, kappa, ell_min, ell_max, dim, growth, floor, tp, pf):
    """Take the summed own-phase heights ``hv_own`` and the other set's fields ``other`` (``sph.sum_other_phase``
    mode 0); set ``HS, HW, POR, SAT`` (vertical phase heights, porosity, saturated fraction), ``H`` (bed-normal
    bulk height), ``HV`` (own vertical phase height), ``PRES`` (``Πs`` or ``Πw``), ``ELL`` and, on fluid nodes, the
    solid columns' ``DPM, DPB, QB`` seen there (module docstring); each row's ``sph.PRESSURE_FIELDS`` into ``pf``
    (``sph.copy_fields``, for the pressure pass)."""
    rho_s = tp.rho_s
    rho_w = tp.rho_w
    n_min = tp.n_min
    sr = tp.sr
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            copy_fields(nodes, i, PRESSURE_FIELDS, pf)
            continue
        own = max(hv_own[i], floor)
        solid = nodes[i, PHASE] == SOLID
        hs = own if solid else other[i, 0]
        hw = other[i, 0] if solid else own
        spacing = nodes[i, VOL] / own
        ell = kappa * (math.sqrt(spacing) if dim == 2 else spacing)
        ell = min(ell, growth * nodes[i, ELL])
        nodes[i, ELL] = min(max(ell, ell_min), ell_max)
        if not solid:
            nodes[i, DPM] = other[i, 1]
            nodes[i, DPB] = other[i, 2]
            nodes[i, QB] = other[i, 3]
        a = 1.0
        if hs > PHASE_FLOOR:
            por = hw / (hs + hw)
            if por < n_min:
                por = n_min
                hb = hs / (1.0 - n_min)
                a = (hw / (n_min * hb) - sr) / (1.0 - sr)
                a = min(max(a, 0.0), 1.0)
                hb = (hs + hw) / (1.0 - por * (1.0 - sr) * (1.0 - a))
            else:
                hb = hs + hw
        else:
            por = 1.0
            hb = hw
        zx = nodes[i, ZX]
        zy = nodes[i, ZY]
        c = 1.0 / math.sqrt(1.0 + zx * zx + zy * zy)
        h = hb * c
        nodes[i, HS] = hs
        nodes[i, HW] = hw
        nodes[i, POR] = por
        nodes[i, SAT] = a
        nodes[i, H] = h
        nodes[i, HV] = own
        dpm = nodes[i, DPM]
        if solid:
            nodes[i, PRES] = 0.5 * (1.0 - por) * g * h * h - por * h * dpm / rho_s
        else:
            nodes[i, PRES] = 0.5 * por * g * (a * h) * (a * h) + por * h * dpm / rho_w
        copy_fields(nodes, i, PRESSURE_FIELDS, pf)


@kernel
def relaxation_rate(nodes, i, tp, g):
    """``β = h Cd (1/(ρs hs) + 1/(ρw hw))`` (1/s) at node ``i``, the rate at which drag relaxes the relative
    velocity (module docstring); both phase heights must be present."""
    hs = nodes[i, HS]
    hw = nodes[i, HW]
    cd = drag_coefficient(nodes[i, POR], tp, g)
    return (hs + hw) * cd * (1.0 / (tp.rho_s * hs) + 1.0 / (tp.rho_w * hw))


@kernel
def relax_drag(nodes, i, vx, vy, dt, tp, g):
    """Node ``i``'s plan velocity ``(vx, vy)`` after the drag has acted exactly over ``dt`` on the relative
    velocity ``w = vs - vw`` interpolated at the node (``OVX, OVY``; module docstring). Returns the new
    ``(vx, vy)``."""
    hs = nodes[i, HS]
    hw = nodes[i, HW]
    if hs <= PHASE_FLOOR or hw <= PHASE_FLOOR:
        return vx, vy
    ms = tp.rho_s * hs
    mw = tp.rho_w * hw
    m = ms + mw
    change = math.expm1(-relaxation_rate(nodes, i, tp, g) * dt)  # e^(-β dt) - 1, in (-1, 0]
    wx = nodes[i, OVX]
    wy = nodes[i, OVY]
    if nodes[i, PHASE] == SOLID:
        return vx + (mw / m) * change * wx, vy + (mw / m) * change * wy
    return vx - (ms / m) * change * wx, vy - (ms / m) * change * wy


@kernel
def basal_inertia(nodes, i, dt, tp, g, cos_theta):
    """How a node shares the basal stress with the other phase over ``dt``: ``(c, ms, mw)`` with
    ``c = 1 - e^(-β dt)`` the drag coupling of the step (0: free phases, 1: locked) and ``ms = ρs hs``,
    ``mw = ρw hw`` the bed-normal phase masses per bed area at the node (kg/m²).

    The basal shear stress ``τ`` acts on the solid, but the part of the fluid locked to it by drag decelerates
    with it. Within one step the coupled fraction ``c`` of the impulse ``τ dt`` goes to the local mixture
    (``τ c / (ms + mw)`` on both phases) and the rest to the solid (``τ (1-c) / ms``), so the impulse is
    ``τ dt`` exactly and a locked mixture stops as the one-phase mixture does — instead of the solid stopping on
    its own inertia and the fluid creeping after it."""
    hs = nodes[i, HS]
    hw = nodes[i, HW]
    ms = tp.rho_s * hs * cos_theta
    mw = tp.rho_w * hw * cos_theta
    if hs <= PHASE_FLOOR or hw <= PHASE_FLOOR:
        return 0.0, ms, mw
    return -math.expm1(-relaxation_rate(nodes, i, tp, g) * dt), ms, mw


@parallel_kernel
def update_columns(nodes, n, dt, tp, g, por_old, col, dndt_term, h_now, hsat):
    """Per solid node: the column's coefficients at the current porosity (``col`` rows cv, k, ρ'), the porosity
    term ``(Kv/α) (1/(1-n)) dn/dt`` of docs/model.md §5, the column height and its saturated height ``a h``. Fluid rows
    get an empty column (``h = 0``)."""
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0 or nodes[i, PHASE] != SOLID or nodes[i, HS] <= PHASE_FLOOR:
            h_now[i] = 0.0
            hsat[i] = 0.0
            dndt_term[i] = 0.0
            continue
        por = nodes[i, POR]
        cv, k = column_coefficients(por, tp, g)
        col[0, i] = cv
        col[1, i] = k
        col[2, i] = (1.0 - por) * (tp.rho_s - tp.rho_w)
        h_now[i] = nodes[i, H]
        hsat[i] = nodes[i, SAT] * nodes[i, H]
        dndt_term[i] = (1.0 if tp.dndt else 0.0) * tp.kv / (1.0 - por) * (por - por_old[i]) / dt if dt > 0.0 else 0.0


@kernel
def drain_fluid(nodes, n, dt, labels, screen_volume, min_volume):
    """Remove the fluid that left through screens over ``dt`` (docs/model.md §6): each fluid node over screen
    ``labels[i] > 0`` loses ``QB dt`` times its plan area ``m / hw`` (capped at what it holds; a node left with less
    than ``min_volume`` m³ is removed whole). The volume goes to ``screen_volume[label]``; returns the total (m³)."""
    total = 0.0
    for i in range(n):
        lab = labels[i]
        if lab <= 0 or nodes[i, ALIVE] == 0.0 or nodes[i, PHASE] != FLUID:
            continue
        q = nodes[i, QB]
        if q <= 0.0:
            continue
        dv = q * dt * nodes[i, VOL] / nodes[i, HV]
        if dv >= nodes[i, VOL] - min_volume:
            dv = nodes[i, VOL]
            nodes[i, ALIVE] = 0.0
            nodes[i, SPEED] = 0.0
        nodes[i, VOL] -= dv
        screen_volume[lab] += dv
        total += dv
    return total


@parallel_kernel
def trial_all(nodes, n, dt, g, turned, bend, pf):
    """Every node's trial velocity (``accelerate``) into ``VX, VY``; its ``(κ, 1 + |∇Z|²)`` into ``bend``; each
    row's ``sph.VELOCITY_FIELDS`` into ``pf`` (``sph.copy_fields``, for the velocity pass)."""
    for i in prange(n):
        if nodes[i, ALIVE] != 0.0:
            vx, vy, curv, gg = accelerate(nodes, i, dt, g, turned)
            nodes[i, VX] = vx
            nodes[i, VY] = vy
            bend[i, 0] = curv
            bend[i, 1] = gg
        copy_fields(nodes, i, VELOCITY_FIELDS, pf)


@parallel_kernel
def drag_and_basal(nodes, n, dt, g, basal, tp, bend, bed):
    """Drag (``twophase.relax_drag``), then the basal law, with the basal stress shared between the phases as
    far as the drag couples them (``twophase.basal_inertia``; see :func:`kick_two_phase`), and the resistance
    areas' drag, a deceleration that takes both phases alike (:func:`resistance_drag`, with the bulk height)."""
    rho_s = tp.rho_s
    rho_w = tp.rho_w
    rh = basal.rh
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            continue
        vx, vy = relax_drag(nodes, i, nodes[i, VX], nodes[i, VY], dt, tp, g)
        curv = bend[i, 0]
        gg = bend[i, 1]
        c, ms, mw = basal_inertia(nodes, i, dt, tp, g, 1.0 / math.sqrt(gg))
        h = max(nodes[i, H], HV_FLOOR)
        drag = resistance_drag(nodes, i, basal, bed)
        if nodes[i, PHASE] == SOLID:
            inertia = 1.0 / ((1.0 - c) / max(ms, 1e-300) + c / (ms + mw))
        elif c > 0.0:
            inertia = (ms + mw) / c
        else:
            basal_step(nodes, i, vx, vy, dt, g, curv, gg, (FRICTIONLESS, 0), rh, rho_w, 0.0, h, drag)
            continue
        loading = (1.0 - nodes[i, POR]) * (rho_s - nodes[i, SAT] * rho_w)
        # implicit_speed takes the inertia per bed area as density x height
        basal_step(nodes, i, vx, vy, dt, g, curv, gg, law_of(nodes, i, rh), rh, inertia / h, loading, h, drag)


@kernel
def kick_two_phase(nodes, n, dt, g, basal, tp, lists, dom, bed, work):
    """Two-phase velocity update over ``dt`` (docs/model.md §3): every node's trial velocity from its pressure and
    gravity; the other set's trial velocity interpolated at each node; the drag applied exactly
    (``twophase.relax_drag``); then the basal law, implicitly, from the solid's effective stress
    ``σ'b = (1-n) g_n h (ρs - a ρw) - Δpb``, acting on the solid and on the fluid the drag locks to it
    (``twophase.basal_inertia``). The fluid has no basal stress of its own (inviscid). ``work.bend`` is scratch.
    The neighbour list is the last evaluation's: positions have not moved since."""
    trial_all(nodes, n, dt, g, bed.cubic, work.bend, work.pf)
    sum_other_phase(nodes, work.pf, n, lists.nbr, lists.nown, lists.noth, dom, 1, True, work.nu, work.bend, work.nu)
    drag_and_basal(nodes, n, dt, g, basal, tp, work.bend, bed)


def no_two_phase() -> TwoPhaseParams:
    """The two-phase parameters of a one-phase run (``on`` False, every other field 0; Python side)."""
    return pack_params(two_phase=False, solid_density=0.0, fluid_density=0.0, min_porosity=0.0,
                       residual_saturation=0.0, drag_law=None, hydraulic_conductivity=None, terminal_velocity=None,
                       exponent=None, bulk_modulus=0.0, porosity_gradient=False, porosity_rate=False)


def two_phase_params(material, pore_pressure, two_phase, g: float) -> TwoPhaseParams:
    """The two-phase parameters (:func:`pack_params`) of the material, the drag law and the skeleton stiffness
    (docs/model.md §3, §5; Python side); raises ``InputError`` for a missing drag law or an ``n_min`` not below the
    porosity."""
    from .config import TwoPhase
    from .errors import InputError

    n0 = material.porosity
    rho_s = material.solid_density
    rho_w = material.fluid_density
    if pore_pressure.drag_law is None:
        raise InputError("the two-phase model needs a drag law: PorePressure(hydraulic_conductivity=...) or "
                         "PorePressure(terminal_velocity=..., exponent=...)")
    tpc = two_phase or TwoPhase()
    if tpc.min_porosity >= n0:
        raise InputError(f"TwoPhase.min_porosity {tpc.min_porosity} must be below the porosity {n0}")
    cd0 = float(pore_pressure.drag_coefficient(n0, rho_s, rho_w, g))
    kv = pore_pressure.modulus
    if kv is None or pore_pressure.consolidation_coefficient is not None:
        # cv given: the modulus that gives it with this drag law (cv = Kv n² / Cd)
        kv = float(pore_pressure.cv(n0, rho_s, rho_w, g)) * cd0 / (n0 * n0)
    return pack_params(two_phase=True, solid_density=rho_s, fluid_density=rho_w,
                       min_porosity=tpc.min_porosity, residual_saturation=tpc.residual_saturation,
                       drag_law=pore_pressure.drag_law, hydraulic_conductivity=pore_pressure.hydraulic_conductivity,
                       terminal_velocity=pore_pressure.terminal_velocity, exponent=pore_pressure.exponent,
                       bulk_modulus=kv, porosity_gradient=tpc.porosity_gradient, porosity_rate=tpc.porosity_rate)
