"""The exact solutions and the runs of the wet-bed and lateral verification cases (``debrisflow verify``).

The cases themselves, which judge these runs against these solutions, are :mod:`debrisflow.verification`'s
(``case_stoker``, ``case_bend_superelevation``, ``case_adverse_runup``, ``case_near_friction_front``; their
resolutions in ``verification.LADDERS``, their tolerances in ``verification.TOLERANCES``):

- ``stoker``: a dam break onto a standing layer (Stoker 1957), three depth ratios: shock position and plateau
  (``stoker_state``, ``stoker_height``, ``stoker_errors``). A known failure at the default artificial viscosity:
  in ``verification.KNOWN_FAILURES``, run when named (``debrisflow verify --cases stoker``);
- ``bend_superelevation``: a frictionless flow in rigid rotation round a circular channel: the cross-channel
  rise of the surface (forced vortex, ``Δη = v² B / (g R)``) and the reach up the outer bank (``bend_height``,
  ``bend_surface``, ``bend_run``);
- ``adverse_runup``: a Coulomb block sliding down a slope, through a circular arc onto an adverse slope: the
  highest point of its centre of mass against the point mass's energy line with the friction along the path
  (``runup_profile``, ``point_mass_runup``);
- ``near_friction_front``: a granular dam break on a slope two degrees steeper than the friction angle, late in
  its run: the farthest point with ``h >= 1 % h0`` (Mangeney et al. 2000; ``near_friction_run``, the exact
  solution :func:`debrisflow.verification.granular_dam_break_height`'s).

This module does not import :mod:`debrisflow.verification` (that module imports this one).
"""

from __future__ import annotations

import math

import numpy as np

from .config import Material, Numerics, Output, Stopping
from .nodes import NodeSet
from .rheology import Rheology
from .simulation import fit_volumes, simulate
from .terrain import Terrain

G = 9.81


# ---------------------------------------------------------------------------------------------- exact solutions
def stoker_state(h0: float, h1: float, g: float = G) -> tuple[float, float, float]:
    """Stoker's wet-bed dam break (Stoker 1957, *Water Waves*, ch. 10.8): a reservoir of depth ``h0`` (m) at
    rest on ``x < 0`` against a layer of depth ``0 < h1 < h0`` at rest on ``x > 0``, frictionless and
    horizontal. Returns ``(h2, u2, s)``: the plateau's depth (m) and velocity (m/s) between the rarefaction and
    the shock, and the shock speed (m/s).

    The plateau is joined to the reservoir by the rarefaction's Riemann invariant, ``u2 = 2 (sqrt(g h0) -
    sqrt(g h2))``, and to the layer by the Rankine–Hugoniot conditions of mass and momentum across the shock,
    ``s (h2 - h1) = h2 u2`` and ``s (h2 u2) = h2 u2² + g (h2² - h1²) / 2``, which give ``s = sqrt(g h2 (h1 +
    h2) / (2 h1))`` and ``u2 = s (1 - h1/h2)``. The one equation left in ``h2`` is solved by bisection on
    ``(h1, h0)``, where its residual changes sign once."""
    if not 0.0 < h1 < h0:
        raise ValueError(f"need 0 < h1 < h0, got h0={h0!r}, h1={h1!r}")
    c0 = math.sqrt(g * h0)

    def residual(h2):
        s = math.sqrt(g * h2 * (h1 + h2) / (2.0 * h1))
        return s * (1.0 - h1 / h2) - 2.0 * (c0 - math.sqrt(g * h2))

    lo, hi = h1, h0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if residual(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    h2 = 0.5 * (lo + hi)
    s = math.sqrt(g * h2 * (h1 + h2) / (2.0 * h1))
    return h2, s * (1.0 - h1 / h2), s


def stoker_height(x, t: float, *, h0: float, h1: float, g: float = G):
    """Depth (m) of Stoker's solution (:func:`stoker_state`) at ``x`` (m, dam at 0) and ``t > 0`` (s): ``h0``
    up to ``-c0 t``, Ritter's fan ``(2 c0 - x/t)² / (9 g)`` down to the plateau's tail ``(u2 - c2) t``, the
    plateau ``h2`` up to the shock ``s t``, the layer ``h1`` beyond."""
    h2, u2, s = stoker_state(h0, h1, g)
    x = np.asarray(x, dtype=float)
    c0, c2 = math.sqrt(g * h0), math.sqrt(g * h2)
    fan = (2.0 * c0 - x / t) ** 2 / (9.0 * g)
    return np.where(x <= -c0 * t, h0, np.where(x < (u2 - c2) * t, fan, np.where(x < s * t, h2, h1)))


# ---------------------------------------------------------------------------------------------- cases
STOKER_RATIOS = (0.05, 0.1, 0.3)
"""Depth ratios ``h1 / h0`` of :func:`debrisflow.verification.case_stoker`."""


def stoker_errors(x, h, t: float, *, h0: float, h1: float) -> tuple[float, float]:
    """``(shock, plateau)``: the signed error of the shock, the farthest ``x`` where ``h`` reaches halfway from
    the layer to the plateau, as a fraction of the exact shock's travel ``s t``; and the relative error of the
    plateau's mean height over its middle half."""
    h2, u2, s = stoker_state(h0, h1)
    shock = float(x[h >= 0.5 * (h1 + h2)].max())
    tail, head = (u2 - math.sqrt(G * h2)) * t, s * t
    middle = (x > tail + 0.25 * (head - tail)) & (x < head - 0.25 * (head - tail))
    return (shock - head) / head, float(h[middle].mean() - h2) / h2


NEAR_FRICTION = dict(slope_deg=22.0, friction_deg=20.0, h0=1.0, t_end=8.0)
"""The granular dam break of :func:`debrisflow.verification.case_near_friction_front`."""


def granular_strip_run(params: dict, spacing: float, *, length: float, width: float, x0: float, y0: float,
                       half_width: float, numerics: Numerics | None = None):
    """A granular dam break on a frictional plane (Mangeney et al. 2000): ``params`` (``slope_deg``,
    ``friction_deg``, ``h0`` m bed-normal, ``t_end`` s), a 40 m reservoir behind ``x = 0``, ``2 half_width`` m
    wide, on a ``length`` × ``width`` m plane from ``(x0, y0)``, at node spacing ``spacing`` (m). Returns
    ``(result, reference)``, the reference a dict of the exact solution's pieces (``c0``, ``a``, ``shift`` =
    a t²/2, the along-slope unit ``cos θ``, the end time, ``h0``)."""
    th = math.radians(params["slope_deg"])
    ct = math.cos(th)
    h0, t_end = params["h0"], params["t_end"]
    terrain = Terrain.inclined_plane(slope_deg=params["slope_deg"], length=length, width=width, spacing=0.5,
                                     x0=x0, y0=y0)
    numerics = numerics or Numerics()
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.where((x <= 0.0) & (x > -40.0 * ct)
                                                                  & (np.abs(y) <= half_width), h0, 0.0),
                                   spacing=spacing)
    nodes = fit_volumes(terrain, nodes, numerics)
    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=params["friction_deg"]))
    res = simulate(terrain, nodes, material, end_time=t_end, numerics=numerics, output=Output(maps=False),
                   stopping=Stopping(at_rest=False))
    c0 = math.sqrt(G * h0 * ct)
    acc = G * (math.sin(th) - ct * math.tan(math.radians(params["friction_deg"])))
    return res, dict(c0=c0, a=acc, shift=0.5 * acc * t_end**2, cos=ct, t=t_end, h0=h0)


def near_friction_run(spacing: float, numerics: Numerics | None = None):
    """The run of :func:`debrisflow.verification.case_near_friction_front` at node spacing ``spacing`` (m): ``(result, reference)`` as
    :func:`granular_strip_run` gives them. A 40 m reservoir (its back's rarefaction does not reach the front's
    1 % point for some 200 s) in a 60 m wide strip (its sides' rarefactions reach ``c0 t ≈ 24 m`` inwards by
    8 s: the centre line sees the dam break alone)."""
    return granular_strip_run(NEAR_FRICTION, spacing, length=130.0, width=70.0, x0=-45.0, y0=-35.0,
                              half_width=30.0, numerics=numerics)


BEND = dict(radius=30.0, bank=100.0, omega=0.1, centre_height=0.5, width=10.0, t_end=15.0)
"""The circular channel of :func:`debrisflow.verification.case_bend_superelevation`: centre-line radius R (m), banks ``z = (r - R)² /
(2 a)`` with ``a = bank`` (m), rigid rotation at ``omega`` (rad/s: 3 m/s on the centre line), the bed-normal
height on the centre line (m), the width B (m) across which the surface's rise is measured, the run's end (s)."""


def bend_height(r, *, radius, bank, omega, centre_height, g=G, **_):
    """Bed-normal height (m) of the steady rigid rotation ``v = ω r`` round the circular channel ``z = (r -
    R)² / (2 a)`` (m), frictionless, at radii ``r`` (m); 0 where dry. The core's equations (docs/model.md §1:
    motion on the bed with the curvature term, the bed-normal hydrostatic pressure ``½ g cos²θ hv²``) in the
    radial direction reduce, for a motion along the level circles of an axisymmetric bed, to ``-ω² r = -g cos θ
    dh/dr - g z'``: the metric and curvature terms cancel (``κ = ω² r z'``, ``G⁻¹`` divides by ``1 + z'²``),
    so ``dh/dr = sqrt(1 + z'²) (ω² r / g - z')``. With ``s = (r - R)/a = z'``,
    ``h = h_R + a [(ω² R/g) (s sqrt(1+s²) + asinh s)/2 + (ω² a/g - 1) ((1 + s²)^{3/2} - 1)/3]``."""
    s = (np.asarray(r, dtype=float) - radius) / bank
    root = np.sqrt(1.0 + s * s)
    w2 = omega * omega / g
    h = centre_height + bank * (w2 * radius * 0.5 * (s * root + np.arcsinh(s))
                                + (w2 * bank - 1.0) * (root**3 - 1.0) / 3.0)
    return np.maximum(h, 0.0)


def bend_surface(r, **p):
    """The free surface's elevation (m) of :func:`bend_height`: the bed ``(r - R)² / (2 a)`` plus the vertical
    thickness ``h sqrt(1 + z'²)``. Its rise across the channel, ``η(R + B/2) - η(R - B/2)``, is the forced
    vortex's ``ω² R B / g = v² B / (g R)`` (``v`` the centre line's speed; the usual superelevation formula)
    where the banks are flat (``z' → 0``); on these banks (``|z'| <= 0.15``) it is 0.17 % above that."""
    r = np.asarray(r, dtype=float)
    zr = (r - p["radius"]) / p["bank"]
    return 0.5 * (r - p["radius"]) ** 2 / p["bank"] + bend_height(r, **p) * np.sqrt(1.0 + zr * zr)


def bend_run(spacing: float, numerics: Numerics | None = None):
    """The run of :func:`debrisflow.verification.case_bend_superelevation` at node spacing ``spacing`` (m): the channel on a 0.5 m
    grid, the nodes seeded with the exact heights and velocities. Returns ``(result, terrain)``."""
    p = BEND
    n = 201
    xs = -50.0 + 0.5 * np.arange(n)
    X_, Y_ = np.meshgrid(xs, xs)
    z = 0.5 * (np.hypot(X_, Y_) - p["radius"]) ** 2 / p["bank"]
    terrain = Terrain(z, x0=-50.0, y0=-50.0, dx=0.5, dy=0.5)
    numerics = numerics or Numerics()
    nodes = NodeSet.from_thickness(terrain, lambda x, y: bend_height(np.hypot(x, y), **p), spacing=spacing)
    nodes = fit_volumes(terrain, nodes, numerics)
    nodes = NodeSet(x=nodes.x, y=nodes.y, volume=nodes.volume, height=nodes.height,
                    vx=-p["omega"] * nodes.y, vy=p["omega"] * nodes.x)
    material = Material(density=1000.0, rheology=Rheology(law="frictionless"))
    res = simulate(terrain, nodes, material, end_time=p["t_end"], numerics=numerics, output=Output(maps=False),
                   stopping=Stopping(at_rest=False))
    return res, terrain


def bend_profile(res, r):
    """The final state's bed-normal height averaged round the channel (72 directions) at radii ``r`` (m)."""
    angles = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    R_, A_ = np.meshgrid(np.asarray(r, dtype=float), angles)
    h = res.field_at((R_ * np.cos(A_)).ravel(), (R_ * np.sin(A_)).ravel())["height"]
    return h.reshape(R_.shape).mean(axis=0)


RUNUP = dict(down_deg=30.0, up_deg=20.0, friction_deg=15.0, arc_radius=10.0, start=40.0, length=4.0, h0=0.05,
             t_end=11.0)
"""The valley of :func:`debrisflow.verification.case_adverse_runup`: a slope falling at ``down_deg`` into a circular arc of
``arc_radius`` (m) that rises into an adverse slope at ``up_deg``; the block (``length`` m along the slope,
``h0`` m bed-normal) starts at rest with its centre ``start`` m along the slope above the arc; Coulomb friction
``friction_deg``."""


def runup_profile(x, *, down_deg, up_deg, arc_radius, **_):
    """Elevation (m) of the valley at plan ``x`` (m): the arc's lowest point at ``x = 0``, ``z = 0``; the
    slopes tangent to the arc at its ends ``x = -R sin θ1`` and ``x = R sin θ2``."""
    x = np.asarray(x, dtype=float)
    t1, t2, R = math.radians(down_deg), math.radians(up_deg), arc_radius
    a, b = -R * math.sin(t1), R * math.sin(t2)
    arc = R - np.sqrt(np.maximum(R * R - x * x, 0.0))
    left = R * (1.0 - math.cos(t1)) + (a - x) * math.tan(t1)
    right = R * (1.0 - math.cos(t2)) + (x - b) * math.tan(t2)
    return np.where(x < a, left, np.where(x > b, right, arc))


def point_mass_runup(*, down_deg, up_deg, friction_deg, arc_radius, start, g=G, curvature=True, **_):
    """The highest elevation (m, above the arc's lowest point) a point mass reaches on the adverse side of
    :func:`runup_profile`, released at rest ``start`` m along the falling slope above the arc, with Coulomb
    friction ``μ = tan δ`` on the normal force (``curvature``: with the centripetal part ``v²/R`` on the arc, as
    the core's normal stress has it, docs/model.md §4; else gravity's alone).

    On a plane ``d(v²)/ds = -2 g (sin φ + μ cos φ)`` (φ the inclination along the motion), so ``v² = 2 g L
    (sin θ1 - μ cos θ1)`` at the arc and the climb of the adverse plane is ``v²/(2 g (sin θ2 + μ cos θ2))``
    long. On the arc, ``s = R φ``: ``dw/dφ + 2 μ w = -2 g R (sin φ + μ cos φ)`` for ``w = v²`` (linear;
    without the curvature term the ``2 μ w`` goes), whose solution from ``w0`` at ``φ0 = -θ1`` is
    ``w = w_p(φ) + (w0 - w_p(φ0)) e^{-2μ(φ - φ0)}`` with ``w_p = P sin φ + Q cos φ``, ``P = -6 μ g R / (1 + 4μ²)``,
    ``Q = 2 g R (1 - 2μ²) / (1 + 4μ²)`` (without: ``w = w0 + 2 g R [cos φ - cos φ0 - μ (sin φ - sin φ0)]``).
    If ``w`` reaches 0 on the arc (found by bisection) the mass stops there."""
    t1, t2, R = math.radians(down_deg), math.radians(up_deg), arc_radius
    mu = math.tan(math.radians(friction_deg))
    w0 = 2.0 * g * start * (math.sin(t1) - mu * math.cos(t1))
    if w0 <= 0.0:
        raise ValueError("the block does not start to slide: the slope is not steeper than the friction angle")
    phi0 = -t1
    if curvature:
        P = -6.0 * mu * g * R / (1.0 + 4.0 * mu * mu)
        Q = 2.0 * g * R * (1.0 - 2.0 * mu * mu) / (1.0 + 4.0 * mu * mu)

        def w(phi):
            return (P * math.sin(phi) + Q * math.cos(phi)
                    + (w0 - P * math.sin(phi0) - Q * math.cos(phi0)) * math.exp(-2.0 * mu * (phi - phi0)))
    else:
        def w(phi):
            return w0 + 2.0 * g * R * (math.cos(phi) - math.cos(phi0) - mu * (math.sin(phi) - math.sin(phi0)))
    if w(t2) > 0.0:
        climb = w(t2) / (2.0 * g * (math.sin(t2) + mu * math.cos(t2)))
        return R * (1.0 - math.cos(t2)) + climb * math.sin(t2)
    lo, hi = 0.0, t2  # w > 0 at the bottom (it has only gained there), <= 0 at the arc's end
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if w(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return R * (1.0 - math.cos(0.5 * (lo + hi)))
