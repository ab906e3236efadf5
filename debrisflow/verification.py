"""Verification of the solver against analytical and published references: ``debrisflow verify``.

Each case runs at two or more resolutions (``LADDERS``) and reports, per resolution, its error next to its cost
(nodes, steps, wall time). Every row is judged at its own resolution against the tolerance its error model gives
there (``ErrorModel``, one per metric in ``TOLERANCES``)::

    tol(r) = max(floor, tol_finest * (r / r_finest) ** order)

``r`` the case's resolution (a node spacing, a time step, one over the column's intervals), ``order`` the order of
convergence expected of the metric, ``floor`` its noise floor (round-off, or the sampling a metric cannot see
below). A metric with ``order > 0`` must also fall: its error at a level is not above the next coarser level's
unless both sit at the floor. Tolerances are set within a small factor (at most 5x) of the errors measured at each
level, so that a result a few per cent off fails the row; a row at round-off states its floor instead. Where a
claim has no closed form, the reference is the converged value: the Richardson estimate from the levels of this
table (``value_∞ = v_f + (v_f - v_c) / (ρ^p - 1)``, ``ρ`` the ratio of the two finest resolutions), a regression
pin of the solver's own converged answer and labelled so. Timing never decides a row (speed is ``debrisflow bench``).

The references are pure functions in :mod:`debrisflow.references`. ``python -m debrisflow.verification --markdown
docs/verification.md`` runs the whole table and writes it into that file between its markers.
"""

from __future__ import annotations

import csv
import functools
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import references as ref
from . import verification_lateral as lat
from . import verification_screens as scr
from .config import Material, Numerics, Output, Physics, Stopping, TwoPhase
from .porepressure import PorePressure
from .nodes import NodeSet
from .rheology import Rheology
from .simulation import fit_volumes, interpolate, simulate
from .sph import DPB, FLUID, H, PHASE, POR, SAT, SOLID, SPEED, VOL, VX, VY, X, X0, Y, Y0
from .terrain import Terrain

G = 9.81
COLUMNS = ("case", "model", "resolution", "nodes", "steps", "wall_s", "metric", "error", "tolerance", "passed")


@dataclass
class Row:
    case: str
    model: str
    resolution: str
    nodes: int
    steps: int
    wall_s: float
    metric: str
    error: float
    tolerance: str
    passed: bool


@dataclass(frozen=True)
class ErrorModel:
    """The tolerance of one metric at every level of its case: ``max(floor, finest (r / r_finest)^order)``, or, with
    ``exact``, the rule ``error == 0`` (a result that has no round-off: a count, a speed set to zero, a level chosen).

    ``kind`` says what a wrong result does to the metric (the mutation test injects it): ``"relative"``, a
    deviation from a reference as a fraction of it (a result a few per cent off adds a few per cent);
    ``"bound"``, a quantity physics keeps small (a speed at rest, an energy gain: a wrong result multiplies it);
    ``"exact"``, a round-off or exact row (any real error is far above its floor)."""

    finest: float = 0.0
    order: float = 0.0
    floor: float = 0.0
    kind: str = "relative"
    exact: bool = False
    note: str = ""
    monotone: bool | None = None  # None: falls whenever order > 0

    def tolerance(self, r: float, r_finest: float) -> float:
        if self.exact:
            return 0.0
        return max(self.floor, self.finest * (r / r_finest) ** self.order)

    @property
    def falls(self) -> bool:
        if self.monotone is not None:
            return self.monotone
        return self.order > 0 and not self.exact

    def text(self, r_name: str, r_finest: float) -> str:
        if self.exact:
            return "== 0 (exact)"
        parts = []
        if self.order > 0:
            parts.append(f"{self.finest:.3g} ({r_name}/{r_finest:g})^{self.order:g}" + (", falls" if self.falls else ""))
        else:
            parts.append(f"bound {self.finest:.3g}" if self.finest > self.floor else "")
        if self.floor:
            parts.append(f"floor {self.floor:.3g}")
        if self.note:
            parts.append(self.note)
        return "; ".join(p for p in parts if p)


def EXACT(note: str = "") -> ErrorModel:
    return ErrorModel(exact=True, kind="exact", note=note)


def ROUND_OFF(floor: float = 1e-12, note: str = "round-off") -> ErrorModel:
    return ErrorModel(finest=floor, floor=floor, kind="exact", note=note)


@dataclass
class Measure:
    """One metric of one run: its error, and (once judged) the tolerance its error model gives at the run's level.

    ``key`` names its error model in ``TOLERANCES[case]``; ``error`` is a non-negative deviation (NaN fails)."""

    metric: str
    error: float
    key: str = ""
    tol: float = math.nan
    rule: str = "<="
    basis: str = ""
    model: ErrorModel | None = None

    def holds(self, tol: float | None = None) -> bool:
        tol = self.tol if tol is None else tol
        if not math.isfinite(self.error):
            return False
        if self.rule == "==":
            return bool(self.error == tol)
        return bool(self.error <= tol)

    @property
    def tolerance_text(self) -> str:
        return f"{self.rule} {self.tol:.3g}: {self.basis}"


LADDERS = {
    "ritter": ("dx", (0.2, 0.1, 0.05, 0.025)),
    "lake_at_rest": ("spacing", (1.0, 0.5, 0.25)),
    "bingham_arrest": ("spacing", (0.5, 0.25, 0.125)),
    "bingham_slump": ("dx", (0.04, 0.02, 0.01)),
    "frictional_stop": ("spacing", (1.0, 0.7, 0.5)),
    "savage_hutter": ("spacing", (4.0, 2.83, 2.0)),
    "granular_dam_break": ("spacing", (1.0, 0.7, 0.5)),
    "seed_chapter3": ("dx", (0.5, 0.25, 0.125)),
    "consolidation": ("points", (11, 20, 40)),
    "screen_consolidation": ("points", (11, 21, 41)),
    "mixture_ritter": ("dx", (0.1, 0.05, 0.025)),
    "locked_phases": ("dx", (0.5, 0.25, 0.125)),
    "saturated_rest": ("spacing", (1.0, 0.5)),
    "stiff_drag": ("dx", (0.5, 0.25, 0.125)),
    "seed_chapter4": ("dx", (0.5, 0.25)),
    "model_levels": ("dx", (0.5, 0.25, 0.125)),
    "resistance_decay": ("max_dt", (0.1, 0.05, 0.025)),
    "hydrograph_volume": ("spacing", (4.0, 2.0, 1.0)),
    "dam_retention": ("spacing", (3.0, 2.0, 1.5)),
    "dam_overtopping": ("spacing", (3.0, 2.0, 1.5)),
    "dam_deflection": ("spacing", (3.0, 2.0, 1.5)),
    "herschel_bulkley_uniform": ("spacing", (0.5, 0.25, 0.125)),
    "bend_superelevation": ("spacing", (1.0, 0.7, 0.5)),
    "adverse_runup": ("dx", (0.1, 0.05, 0.025)),
    "near_friction_front": ("spacing", (1.0, 0.7, 0.5)),
    "stoker": ("dx", (0.2, 0.1, 0.05)),
}
"""Each case's resolutions, coarsest first: the name of the resolution and its values. The error models scale with
``r`` = the value (a spacing, a step), or ``1 / (points - 1)`` for a column's points."""


def resolution_scale(case: str, level: int) -> float:
    """``r`` of ``case`` at ``level`` (the error models' argument)."""
    name, values = LADDERS[case]
    v = float(values[level])
    return 1.0 / (v - 1.0) if name == "points" else v


def richardson(coarse: float, fine: float, ratio: float = 2.0, order: float = 1.0) -> float:
    """The Richardson estimate of the converged value from two levels whose resolutions differ by ``ratio``
    (coarse / fine), for an error of ``order``: ``fine + (fine - coarse) / (ratio^order - 1)``."""
    return fine + (fine - coarse) / (ratio**order - 1.0)


def _flume(length: float, x0: float, dx: float, slope_deg: float = 0.0) -> Terrain:
    """A 1-D flume: three identical rows (the nodes run along the middle one, y = dx)."""
    nx = int(round(length / dx)) + 1
    x = x0 + dx * np.arange(nx)
    z = -(x - x0) * math.tan(math.radians(slope_deg))
    return Terrain(np.tile(z, (3, 1)), x0=x0, y0=0.0, dx=dx, dy=dx)


def _line_nodes(x_lo: float, x_hi: float, dx: float, height, y: float, smoothing: float | None = None) -> NodeSet:
    """Nodes every ``dx`` along a flume. Volumes are divided by the kernel's lattice sum ``Σ_k W(k dx)`` dx
    (at the default κ of ``Numerics``, which the 1-D cases use as every other case does), so that summation
    gives the prescribed height in the interior."""
    from .sph import w_cubic

    smoothing = Numerics().smoothing if smoothing is None else smoothing
    xs = np.arange(x_lo + 0.5 * dx, x_hi, dx)
    h = np.broadcast_to(np.asarray(height(xs) if callable(height) else height, dtype=float), xs.shape).copy()
    lattice = sum(w_cubic(abs(k) * dx, smoothing * dx, 1) for k in range(-4, 5)) * dx
    return NodeSet(x=xs, y=np.full(xs.size, y), volume=h * dx / lattice, height=h)


# ---------------------------------------------------------------------------------------------- cases
def case_ritter(level: int):
    """Ritter's dry-bed dam break, frictionless, h0 = 1 m, t = 3 s (1-D flume, 1-D kernel)."""
    dx = LADDERS["ritter"][1][level]
    return _ritter_case(dx, Material(density=1000.0, rheology=Rheology(law="frictionless")))


def _ritter_case(dx: float, material: Material, physics: Physics | None = None):
    """Ritter's dam break at node spacing ``dx`` with ``material`` (and the run's ``physics``):
    the result and its two measures."""
    h0, t_end = 1.0, 3.0
    c0 = math.sqrt(G * h0)
    # The reservoir is long enough (40 m) that its far end's rarefaction stays behind x = -2 c0 t.
    terrain = _flume(140.0, -90.0, 0.1)
    numerics = Numerics(dimension=1)
    nodes = _line_nodes(-40.0, 0.0, dx, h0, terrain.dy)
    res = simulate(terrain, nodes, material, end_time=t_end, physics=physics, numerics=numerics,
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    x = np.linspace(-2 * c0 * t_end, 3 * c0 * t_end, 8001)
    h = res.field_at(x, np.full_like(x, terrain.dy))["height"]
    exact = ref.ritter_height(x, t_end, h0=h0)
    l1 = float(np.trapezoid(np.abs(h - exact), x) / (h0 * 3 * c0 * t_end))
    front = float(x[h >= 0.01 * h0].max())
    front_err = abs(front - ref.ritter_threshold_front(t_end, h0=h0)) / (2 * c0 * t_end)
    return res, f"dx={dx} m", [
        Measure("L1 height error / (h0 3 c0 t)", l1, "l1"),
        Measure("front (h >= 0.01 h0) error / (2 c0 t)", front_err, "front"),
    ]


GDB = dict(slope_deg=30.0, friction_deg=20.0, h0=1.0, t_end=3.0)
"""The granular dam break on a frictional slope (``case_granular_dam_break``)."""


def granular_dam_break_run(spacing: float):
    """The run of :func:`case_granular_dam_break` at node spacing ``spacing`` (m): ``(result, reference)``, the
    reference a dict of the exact solution's pieces (``c0``, ``a``, ``shift`` = a t²/2, the along-slope unit
    ``cos θ``, the end time)."""
    return lat.granular_strip_run(GDB, spacing, length=110.0, width=40.0, x0=-50.0, y0=-20.0, half_width=12.0)


def granular_dam_break_height(xi, ref: dict):
    """The exact bed-normal height (m) at along-slope distances ``xi`` (m) from the dam (Mangeney et al. 2000)."""
    c = np.clip((2.0 * ref["c0"] - (np.asarray(xi) - ref["shift"]) / ref["t"]) / 3.0, 0.0, ref["c0"])
    return c * c / (G * ref["cos"])


def case_granular_dam_break(level: int):
    """A dam break of a granular layer on a 30° plane with Coulomb friction δ = 20°, on the plan (2-D kernel,
    hexagonal lattice): h0 = 1 m bed-normal, a 40 m reservoir, a 24 m wide strip, t = 3 s. Mangeney et al. (2000):
    on a plane the solution is Ritter's in a frame sliding down the slope with ``a = g (sin θ - cos θ tan δ)``,
    ``c0 = sqrt(g h0 cos θ)``; along the slope ``ξ`` from the dam, ``h = (2 c0 - (ξ - a t²/2)/t)² / (9 g cos θ)``
    up to the tip ``a t²/2 + 2 c0 t``. The strip's sides are free edges whose rarefactions reach ``c0 t ≈ 9 m``
    inwards: the centre line (measured) sees the dam break alone.

    The front is where the flow's height along the centre line last reaches 1 % of ``h0``, against the exact
    ``a t²/2 + 1.7 c0 t``, as a fraction of that travel. The tip of the exact solution holds little volume (beyond
    ``h = 1 % h0``, a fortieth of one lattice row at 0.5 m): the front nodes split as the front stretches
    (``debrisflow.refine``, docs/model.md §8.11), so that nodes small enough stand there. Without splitting this
    front was 7-10 % short at these spacings and did not improve with them."""
    spacing = LADDERS["granular_dam_break"][1][level]
    res, ref = granular_dam_break_run(spacing)
    c0, t_end, ct = ref["c0"], ref["t"], ref["cos"]
    xi = np.linspace(ref["shift"] - 2.0 * c0 * t_end, ref["shift"] + 3.0 * c0 * t_end, 4001)
    h = res.field_at(xi * ct, np.zeros_like(xi))["height"]
    exact = granular_dam_break_height(xi, ref)
    l1 = float(np.trapezoid(np.abs(h - exact), xi) / (ref["h0"] * 3 * c0 * t_end))
    return res, f"spacing={spacing} m", [
        Measure("centre line: L1 height error / (h0 3 c0 t)", l1, "l1"),
        Measure("front (h >= 0.01 h0) error / its travel from the dam", abs(_threshold_front(xi, h, ref)), "front"),
    ]


def _threshold_front(xi, h, ref: dict) -> float:
    """The signed error of the front at ``h >= 1 % h0`` along the profile ``h(xi)``, as a fraction of the exact
    front's travel from the dam."""
    front = float(xi[h >= 0.01 * ref["h0"]].max())
    exact = ref["shift"] + (2.0 - 3.0 * math.sqrt(0.01)) * ref["c0"] * ref["t"]
    return (front - exact) / exact


def case_lake_at_rest(level: int):
    """Still water (surface 1 m) over a doubly periodic bumpy bed, no friction, 20 s."""
    spacing = LADDERS["lake_at_rest"][1][level]
    L, amp, eta, t_end = 20.0, 0.3, 1.0, 20.0
    n = 80
    d = L / n
    xs = d * np.arange(n)
    X_, Y_ = np.meshgrid(xs, xs)
    z = amp * np.cos(2 * np.pi * X_ / L) * np.cos(2 * np.pi * Y_ / L)
    terrain = Terrain(z, x0=0.0, y0=0.0, dx=d, dy=d, periodic=(True, True))
    nodes = NodeSet.from_thickness(terrain, lambda x, y: eta - amp * np.cos(2 * np.pi * x / L)
                                   * np.cos(2 * np.pi * y / L), spacing=spacing)
    numerics = Numerics()
    nodes = fit_volumes(terrain, nodes, numerics)
    material = Material(density=1000.0, rheology=Rheology(law="frictionless"))
    times = tuple(np.arange(0.5, t_end + 1e-9, 0.5))
    res = simulate(terrain, nodes, material, end_time=t_end, numerics=numerics,
                   output=Output(maps=False, snapshot_times=times), stopping=Stopping(at_rest=False))
    snaps = res.snapshots
    froude = (snaps["speed"] / np.sqrt(G * snaps["flow_height"])).max("node").values
    half = froude.size // 2
    growth = float(froude[half:].max() / max(froude[:half].max(), 1e-300))
    return res, f"spacing={spacing} m", [
        Measure("max speed / sqrt(g h) over 20 s", float(froude.max()), "froude"),
        Measure("growth: max Froude in 10-20 s / in 0-10 s", growth, "growth"),
    ]


def case_bingham_arrest(level: int):
    """Uniform Bingham layers on a 10° plane (periodic both ways): 0.10 m stays, 0.30 m flows."""
    spacing = LADDERS["bingham_arrest"][1][level]
    theta, rho, tau_y, mu = 10.0, 2000.0, 500.0, 50.0
    L = 6.0
    n = 24
    terrain = Terrain(np.zeros((n, n)), x0=0.0, y0=0.0, dx=L / n, dy=L / n, periodic=(True, True),
                      background_slope=(-math.tan(math.radians(theta)), 0.0))
    material = Material(density=rho, rheology=Rheology(law="bingham", yield_stress=tau_y, viscosity=mu))
    measures = []
    total_steps = 0
    total_nodes = 0
    res = None
    for h in (0.10, 0.30):
        nodes = NodeSet.from_thickness(terrain, lambda x, y, h=h: np.full_like(x, h), spacing=spacing)
        res = simulate(terrain, nodes, material, end_time=10.0, output=Output(maps=False),
                       stopping=Stopping(at_rest=False))
        total_steps += res.steps
        total_nodes += res.node_count
        speed = res.final[:, SPEED]
        if h < 0.2:
            measures.append(Measure("h=0.10 m (< hc=0.1468 m): max speed after 10 s, m/s", float(speed.max()),
                                    "rest"))
        else:
            steady = ref.bingham_steady_speed(h, yield_stress=tau_y, viscosity=mu, density=rho, slope_deg=theta)
            measures.append(Measure(f"h=0.30 m (> hc): max |speed after 10 s - steady {steady:.4f} m/s| / steady",
                                    float(np.max(np.abs(speed - steady)) / steady), "steady"))
    res.steps = total_steps
    return res, f"spacing={spacing} m", measures, total_nodes


HB = dict(slope_deg=10.0, density=2000.0, yield_stress=200.0, consistency=200.0, flow_index=0.5, flowing=0.30,
          arrested=0.05, end_time=20.0)


def case_herschel_bulkley_uniform(level: int):
    """Uniform Herschel–Bulkley layers (ρ = 2000, τy = 200 Pa, K = 200 Pa s^0.5, n = 0.5) on a 10° plane, periodic
    both ways, from rest for 20 s (about 12 relaxation times of the flowing layer): 0.30 m reaches the closed-form
    steady uniform speed ``rheology.herschel_bulkley_velocity`` (docs/model.md §4.1.1), 1.0857 m/s; 0.05 m, below
    the plug thickness ``τy / (ρ g sin θ)`` = 0.0587 m, never moves. Against the nominal height the error is the
    one of the summed SPH height of a uniform lattice (the same at every spacing, the smoothing length being a
    fixed multiple of it), amplified by the law's steepness ``d ln U / d ln h``; against each node's own summed
    height it is what is left of the approach to the steady state."""
    from .rheology import herschel_bulkley_velocity

    spacing = LADDERS["herschel_bulkley_uniform"][1][level]
    c = HB
    theta = math.radians(c["slope_deg"])
    L, n = 6.0, 24
    terrain = Terrain(np.zeros((n, n)), x0=0.0, y0=0.0, dx=L / n, dy=L / n, periodic=(True, True),
                      background_slope=(-math.tan(theta), 0.0))
    material = Material(density=c["density"], rheology=Rheology(
        law="herschel_bulkley", yield_stress=c["yield_stress"], consistency=c["consistency"],
        flow_index=c["flow_index"]))
    plug = c["yield_stress"] / (c["density"] * G * math.sin(theta))
    measures, steps, nodes_total, res = [], 0, 0, None
    for h in (c["flowing"], c["arrested"]):
        nodes = NodeSet.from_thickness(terrain, lambda x, y, h=h: np.full_like(x, h), spacing=spacing)
        res = simulate(terrain, nodes, material, end_time=c["end_time"], output=Output(maps=False),
                       stopping=Stopping(at_rest=False))
        steps += res.steps
        nodes_total += res.node_count
        speed = res.final[:, SPEED]
        if h > plug:
            def steady(height):
                return herschel_bulkley_velocity(c["density"] * G * math.sin(theta) * height, height,
                                                 c["yield_stress"], c["consistency"], c["flow_index"])
            exact = steady(h)
            own = np.array([steady(height) for height in res.final[:, H]])
            measures.append(Measure(f"h={h:.2f} m: max |speed - U(h)| / U after {c['end_time']:g} s (U = "
                                    f"{exact:.4f} m/s)", float(np.abs(speed - exact).max() / exact), "steady"))
            measures.append(Measure("same, U at each node's summed height", float(np.abs(speed - own).max() / exact),
                                    "steady_own"))
        else:
            measures.append(Measure(f"h={h:.2f} m (< plug {plug:.4f} m): max speed after {c['end_time']:g} s, m/s",
                                    float(speed.max()), "rest"))
    res.steps = steps
    return res, f"spacing={spacing} m", measures, nodes_total


def lock_deposit_height(x, *, lock_height, volume_per_side, yield_stress, density, g=G):
    """Static deposit of a symmetric Bingham lock whose middle never yields (m): a plateau at the lock height,
    and the yield profile ``h² = 2 k (x_f - |x|)``, ``k = τy/(ρ g)``, where that is lower. With
    ``a = H0²/(2k)`` the plateau ends at ``x_f - a`` and the volume per side is ``H0 x_f - H0 a / 3``, so
    ``x_f = V/H0 + a/3`` (valid while ``x_f >= a``). Returns ``(h, x_f)``."""
    k = yield_stress / (density * g)
    a = lock_height**2 / (2 * k)
    xf = volume_per_side / lock_height + a / 3
    if xf < a:
        raise ValueError("the whole lock yields; use references.bingham_deposit_height")
    h = ref.bingham_deposit_height(np.abs(np.asarray(x, dtype=float)), front=xf, yield_stress=yield_stress,
                                   density=density, g=g)
    return np.minimum(h, lock_height), xf


def case_bingham_slump(level: int):
    """A Bingham lock (ρ = 2000, τy = 500 Pa, μ = 50 Pa s), 0.3 m high and 4 m long, slumping on a horizontal
    flume, against the static yield profile h² = 2 (τy/ρg)(x_f - |x|) over the part that yielded (the middle of
    this lock never yields: 0.3 m is below its yield height). A taller lock flows fast enough for inertia to carry
    it past the static profile (0.5 m high: 9 % thinner), which the static reference does not describe."""
    dx = LADDERS["bingham_slump"][1][level]
    rho, tau_y, mu = 2000.0, 500.0, 50.0
    L0, H0 = 2.0, 0.3
    terrain = _flume(12.0, -6.0, 0.02)
    numerics = Numerics(dimension=1)
    nodes = _line_nodes(-L0, L0, dx, H0, terrain.dy)
    material = Material(density=rho, rheology=Rheology(law="bingham", yield_stress=tau_y, viscosity=mu))
    res = simulate(terrain, nodes, material, end_time=60.0, numerics=numerics, output=Output(maps=False),
                   stopping=Stopping(at_rest=True))
    x = np.linspace(-4.0, 4.0, 1601)
    exact, xf = lock_deposit_height(x, lock_height=H0, volume_per_side=res.volume["final"] / 2,
                                    yield_stress=tau_y, density=rho)
    h = res.field_at(x, np.full_like(x, terrain.dy))["height"]
    part = (np.abs(x) < 0.9 * xf) & (exact < 0.999 * H0)
    err = float(np.trapezoid(np.abs(h - exact) * part, x) / np.trapezoid(exact * part, x))
    return res, f"dx={dx} m", [
        Measure("deposit height L1 error / L1 of exact, yielded part, |x| < 0.9 x_f", err, "deposit"),
        Measure("max speed at the end, m/s", float(res.final[:, SPEED].max()), "rest"),
    ]


def _chute_terrain(spacing: float, slope_deg: float, ramp_length: float, flat_length: float, width: float,
                   radius: float = 10.0) -> Terrain:
    """A plane at ``slope_deg`` running into a flat plane through a circular arc of ``radius`` (m)."""
    tan = math.tan(math.radians(slope_deg))
    nx = int(round((ramp_length + flat_length) / spacing)) + 1
    ny = int(round(width / spacing)) + 1
    x = spacing * np.arange(nx)
    # Elevation as the integral of a slope that goes from tan to 0 over the arc's plan length.
    arc = radius * math.sin(math.radians(slope_deg))
    s = np.where(x < ramp_length - arc, tan,
                 np.where(x > ramp_length, 0.0, tan * (ramp_length - x) / arc))
    z = -np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * spacing)])
    z -= z[-1]
    return Terrain(np.tile(z, (ny, 1)), x0=0.0, y0=-width / 2, dx=spacing, dy=spacing)


def case_frictional_stop(level: int):
    """A 1 m x 20 m x 20 m block on a 30° plane (φ = 20°) running out onto a flat plane: once it stops it stays
    put (displacement over the next 100 s, speeds exactly zero)."""
    spacing = LADDERS["frictional_stop"][1][level]
    terrain = _chute_terrain(0.5, 30.0, 120.0, 200.0, 80.0)
    cos30 = math.cos(math.radians(30.0))
    x_lo, x_hi = 20.0, 20.0 + 20.0 * cos30
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.where(np.abs(y) < 10.0, 1.0, 0.0), spacing=spacing,
                                   bounds=(x_lo, x_hi, -10.0, 10.0))
    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=20.0))
    first = simulate(terrain, nodes, material, end_time=300.0, output=Output(maps=False),
                     stopping=Stopping(at_rest=True))
    f = first.final
    rest = NodeSet(x=f[:, X], y=f[:, Y], volume=f[:, VOL], height=np.maximum(f[:, H], 1e-6),
                   vx=f[:, VX], vy=f[:, VY])
    second = simulate(terrain, rest, material, end_time=100.0, output=Output(maps=False),
                      stopping=Stopping(at_rest=False))
    g = second.final
    disp = float(np.max(np.hypot(g[:, X] - g[:, X0], g[:, Y] - g[:, Y0])))
    speed = float(g[:, SPEED].max())
    stopped = 0.0 if first.status == "all nodes at rest" else 1.0
    first.steps += second.steps
    runout = float(f[:, X].max())
    return first, f"spacing={spacing} m", [
        Measure(f"not at rest by 300 s (at rest at t={first.time:.1f} s, front at x={runout:.1f} m)", stopped,
                "stopped"),
        Measure("max displacement over the next 100 s, m", disp, "displacement"),
        Measure("max speed over the next 100 s, m/s", speed, "speed"),
    ]


SH = dict(zeta_deg=35.0, delta_deg=25.0, Lx=80.0, Ly=80.0, H=4.0)


def case_savage_hutter(level: int):
    """Hutter et al. (1993) similarity solution: a parabolic cap released on a 35° plane, δ = 25°."""
    spacing = LADDERS["savage_hutter"][1][level]
    zeta = math.radians(SH["zeta_deg"])
    cz = math.cos(zeta)
    grid = 2.0
    # Plan x = ξ cos ζ (ξ slope-aligned, from the cap's initial centre).
    terrain = Terrain.inclined_plane(slope_deg=SH["zeta_deg"], length=420.0 * cz, width=320.0, spacing=grid,
                                     x0=-130.0 * cz, y0=-160.0)
    xi = np.arange(-80.0 + spacing / 2, 80.0, spacing)
    XI, YY = np.meshgrid(xi, xi)
    h = SH["H"] * (1 - (XI / SH["Lx"]) ** 2 - (YY / SH["Ly"]) ** 2)
    keep = h > 0
    # Volume = bed-normal height times the node's share of the bed (slope-aligned lattice cell).
    nodes = NodeSet(x=XI[keep] * cz, y=YY[keep], volume=h[keep] * spacing**2, height=h[keep])
    numerics = Numerics()
    nodes = fit_volumes(terrain, nodes, numerics)
    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=SH["delta_deg"]))
    res = simulate(terrain, nodes, material, end_time=10.0, numerics=numerics,
                   output=Output(maps=False, snapshot_times=(5.0, 10.0)), stopping=Stopping(at_rest=False))
    measures = []
    for t in (5.0, 10.0):
        snap = res.snapshots.sel(time=t)
        rows = _rows_from_snapshot(snap)
        gx, fy = ref.savage_hutter_shape(t, **SH)
        xc = ref.savage_hutter_centre(t, **SH)
        xs = np.linspace(xc - 1.1 * SH["Lx"] * gx, xc + 1.1 * SH["Lx"] * gx, 221)
        ys = np.linspace(-1.1 * SH["Ly"] * fy, 1.1 * SH["Ly"] * fy, 221)
        XS, YS = np.meshgrid(xs, ys)
        num = interpolate(rows, XS.ravel() * cz, YS.ravel(), terrain)["height"]
        exact = ref.savage_hutter_height(XS.ravel(), YS.ravel(), t, **SH)
        err = float(np.sqrt(np.sum((num - exact) ** 2) / np.sum(exact**2)))
        measures.append(Measure(f"relative L2 error of h at t={t:g} s", err, f"l2_{t:g}s"))
    return res, f"spacing={spacing} m", measures


def _rows_from_snapshot(snap):
    from .sph import ALIVE, ELL, NCOL, VOL

    ok = np.isfinite(snap["x"].values)
    rows = np.zeros((int(ok.sum()), NCOL))
    rows[:, X] = snap["x"].values[ok]
    rows[:, Y] = snap["y"].values[ok]
    rows[:, VOL] = snap["volume"].values[ok]
    rows[:, SPEED] = snap["speed"].values[ok]
    rows[:, ELL] = snap["smoothing_length"].values[ok]
    rows[:, ALIVE] = 1.0
    return rows


SEED = {
    "newtonian": ("viscosity", (10.0, 50.0, 100.0, 250.0), "Pa s"),
    "bingham": ("yield_stress", (100.0, 500.0, 1000.0, 2000.0), "Pa"),
    "frictional": ("friction_angle", (5.0, 10.0, 15.0, 20.0), "deg"),
}


def seed_chapter3_run(law: str, value: float, dx: float, end_time: float = 60.0):
    """The seed's chapter-3 dam break: 10 m high, 10 m long (a symmetric 20 m lock stands for the back wall),
    ρ = 1000 kg/m³, horizontal flume. Returns the result and the runout past the dam (m)."""
    terrain = _flume(2400.0, -1200.0, 1.0)
    numerics = Numerics(dimension=1)
    nodes = _line_nodes(-10.0, 10.0, dx, 10.0, terrain.dy)
    if law == "newtonian":
        rh = Rheology(law="newtonian", viscosity=value)
    elif law == "bingham":
        rh = Rheology(law="bingham", yield_stress=value, viscosity=100.0)
    else:
        rh = Rheology(law="frictional", friction_angle=value)
    res = simulate(terrain, nodes, Material(density=1000.0, rheology=rh), end_time=end_time,
                   numerics=numerics, output=Output(maps=False), stopping=Stopping(at_rest=True))
    return res, float(res.final[:, X].max() - 10.0)


CH4_SOLID, CH4_FLUID, CH4_POROSITY, CH4_MIN_POROSITY = 2400.0, 1000.0, 0.42, 0.4
CH4_FRICTION = 30.0  # deg; the seed does not state the friction angle of its chapter-4 runs
CH4_POINTS = 161
"""Points per pore-pressure column in the chapter-4 runs. Over a screen a low-permeability column (VT = 1e-5 m/s,
cv ≈ 8e-5 m²/s) drains only a basal layer ``sqrt(cv t)`` a few millimetres to centimetres thick; the base point
stands for a slab ``h/(points-1)`` thick and, once the node has left the screen, recovers on the time scale
``(h/(points-1))²/cv``. With 11 points that is ~10³ s — the base stays drained and a 5 m screen stops the flow
like a 40 m one; with 161 points runout falls with screen length as the seed's fig. 4.10. The ``seed_chapter4``
case reports the remaining column error (161 against 641 points). These runs use the backward-Euler column scheme
(``CH4_SCHEME``): its cost is linear in the points, and at these steps (``cv dt/Δζ²h² ≲ 1e-4`` at VT = 1e-5) its
first-order time error is negligible."""
CH4_SCHEME = "backward_euler"


def seed_chapter4_run(*, terminal_velocity: float = 1.0, pore_pressure: bool = True, stiffness: float = 1e6,
                      screen_length: float = 0.0, screen_start: float = 10.0, dx: float = 0.5,
                      end_time: float = 10.0, model: str | None = None, points: int = CH4_POINTS,
                      snapshot_times=(), friction_angle: float = CH4_FRICTION, porosity_gradient: bool = False,
                      scheme: str = CH4_SCHEME,
                      porosity_rate: bool = False, observer=None, observe_interval: float | None = None,
                      screen_drainage=None):
    """The seed's chapter-4 two-phase dam break (docs/model.md §10): 10 m high, 10 m long (a symmetric 20 m lock stands
    for the back wall, as in chapter 3), ρs = 2400, ρw = 1000 kg/m³, n0 = 0.42, n_min = 0.4, liquefied at release
    (Ru = 1), Anderson–Jackson drag with ``terminal_velocity`` (m/s, exponent 2), Young's modulus ``stiffness``
    (Pa, ν = 0.3), frictional base. A screen of ``screen_length`` m starts ``screen_start`` m past the dam; it drains
    as ``screen_drainage`` says (a :class:`~debrisflow.ScreenDrainage`; ``None`` an ideal screen). ``observer``, ``observe_interval`` go to ``simulate``'s :class:`Output`. Returns ``(result, runout past the dam
    in m)``; the runout is the farthest solid node past the dam."""
    terrain = _flume(700.0, -300.0, 0.25)
    numerics = Numerics(dimension=1)
    nodes = _line_nodes(-10.0, 10.0, dx, 10.0, terrain.dy)
    n0 = CH4_POROSITY
    material = Material(density=(1 - n0) * CH4_SOLID + n0 * CH4_FLUID, porosity=n0, fluid_density=CH4_FLUID,
                        rheology=Rheology(law="frictional", friction_angle=friction_angle))
    pp = PorePressure(points=points, initial_ratio=1.0 if pore_pressure else 0.0, scheme=scheme,
                      terminal_velocity=terminal_velocity, exponent=2.0, stiffness=stiffness, poisson_ratio=0.3)
    screens = None
    if screen_length > 0:
        x = terrain.x
        screens = np.zeros(terrain.shape)
        screens[:, (x >= 10.0 + screen_start) & (x < 10.0 + screen_start + screen_length)] = 1
    level = model or ("2P+pwp" if pore_pressure else "2P")
    if not level.endswith("+pwp") and screens is not None:
        raise ValueError("screens need a pore-pressure level")
    physics = Physics(model=level, pore_pressure=pp, screens=screens,
                      screen_drainage=screen_drainage if screens is not None else None,
                      two_phase=TwoPhase(min_porosity=CH4_MIN_POROSITY, porosity_gradient=porosity_gradient,
                                         porosity_rate=porosity_rate))
    res = simulate(terrain, nodes, material, end_time=end_time, physics=physics, numerics=numerics,
                   output=Output(maps=False, snapshot_times=tuple(snapshot_times), observer=observer,
                                 observe_interval=observe_interval),
                   stopping=Stopping(at_rest=False))
    return res, front_past_dam(res)


def front_past_dam(res) -> float:
    """Runout past the dam (m): the farthest solid (or mixture) node."""
    fin = res.final
    solid = fin[fin[:, PHASE] == SOLID]
    return float(solid[:, X].max() - 10.0) if solid.size else 0.0


def profile(res, x):
    """Bed-normal mixture height (m) of a flume result at ``x`` (both node sets summed)."""
    return res.field_at(x, np.full_like(x, res.terrain.dy))["height"]


def relative_l1(a, b, x):
    """``∫|a - b| dx / ∫|b| dx``."""
    return float(np.trapezoid(np.abs(a - b), x) / np.trapezoid(np.abs(b), x))


SEED3_CONVERGED = {
    "newtonian": (248.27, 149.58, 120.18, 90.03),
    "bingham": (110.20, 88.35, 75.12, 58.61),
    "frictional": (222.23, 116.29, 77.24, 56.83),
}
"""Regression pins (m): the converged runout past the dam of each chapter-3 run (``SEED``'s parameter values in
order), the Richardson estimate from dx = 0.25 and 0.125 m at the order the three levels show (a Coulomb front
thinning on the flat converges slowly, so its estimate lies well beyond the finest level). The seed prints its
runouts only as figures, so the converged value of this solver is the reference; filled from
``python -m debrisflow.verification --cases seed_chapter3`` (the runouts are in the rows' metric text)."""

SEED3_SLOWEST_NEWTONIAN_SPEED = 0.1683
"""Regression pin (m/s): the converged max speed at 60 s of the most viscous Newtonian run (250 Pa s), which
never stops (seed fig. 3.7), Richardson from dx = 0.25 and 0.125 m at their order (0.63)."""


def case_seed_chapter3(level: int):
    """Runout against time for Newtonian, Bingham (μ = 100 Pa s) and frictional flows (seed figs. 3.6–3.14): each
    law's runouts against their converged values (``SEED3_CONVERGED``; they fall as μ, τy, φ rise, as the seed's
    figures do), the slowest Newtonian flow's speed at 60 s against its converged value (it never stops), the
    Bingham flows at rest to 1 cm/s by 300 s (a yield-stress deposit creeps towards its static profile), the
    frictional ones exactly."""
    dx = LADDERS["seed_chapter3"][1][level]
    measures = []
    steps = 0
    nodes = 0
    last = None
    for law, (param, values, unit) in SEED.items():
        runouts = []
        speeds = []
        for v in values:
            end = 60.0 if law == "newtonian" else 300.0
            res, runout = seed_chapter3_run(law, v, dx, end)
            steps += res.steps
            nodes = res.node_count
            runouts.append(runout)
            speeds.append(float(res.final[:, SPEED].max()))
            last = res
        conv = np.array(SEED3_CONVERGED[law], dtype=float)
        desc = ", ".join(f"{v:g} {unit}: {r:.1f} m" for v, r in zip(values, runouts, strict=True))
        measures.append(Measure(f"{law}: max |runout - converged| / converged over {param} [{desc}]",
                                float(np.max(np.abs(np.array(runouts) - conv) / conv)), f"{law}_runout"))
        if law == "newtonian":
            pin = SEED3_SLOWEST_NEWTONIAN_SPEED
            measures.append(Measure(f"newtonian: slowest flow's max speed at 60 s ({speeds[-1]:.4f} m/s) against its "
                                    f"converged {pin} m/s, relative", abs(speeds[-1] - pin) / pin if pin else math.nan,
                                    "newtonian_speed"))
        elif law == "bingham":
            measures.append(Measure("bingham: fastest flow's max speed at 300 s, m/s", max(speeds), "bingham_rest"))
        else:
            measures.append(Measure("frictional: fastest flow's max speed at the end (exact stop), m/s",
                                    max(speeds), "frictional_rest"))
    last.steps = steps
    return last, f"dx={dx} m", measures, nodes


def _column_run(points, mult, targets, *, drained=False, h=2.0, cv=1e-3, scheme=None):
    """A static pore-pressure column (docs/model.md §5): errors of the basal excess against Terzaghi at ``targets``
    (Tv), with steps of ``mult`` times the explicit limit. Returns (errors, steps, column state)."""
    from . import porepressure as pp

    g, rho_w, rho_sub = G, 1000.0, 0.6 * 1650.0
    scheme = pp.EXPONENTIAL if scheme is None else scheme
    dp = np.zeros((1, points))
    hh = np.full(1, h)
    pp.initial_columns(dp, hh, rho_sub, g, np.ones(1))
    arrays = dict(dhdt=np.zeros(1), cv=np.full(1, cv), rho_sub=np.full(1, rho_sub),
                  drained=np.full(1, drained), hsat=hh.copy(), k=np.full(1, 1e-6), dndt=np.zeros(1))
    base, mean, flux = np.zeros(1), np.zeros(1), np.zeros(1)
    work = pp.column_work(1, points)
    basis, eig = pp.column_operators(points)
    dt = mult * float(pp.explicit_limit(h, cv, points))
    t, steps, errors = 0.0, 0, []
    dpb0 = rho_sub * g * h
    for tv in targets:
        t_end = tv * h * h / cv
        while t < t_end * (1 - 1e-12):
            step = min(dt, t_end - t)
            load = pp.ColumnLoad(hh, arrays["dhdt"], arrays["cv"], arrays["rho_sub"], arrays["hsat"], arrays["k"],
                                 arrays["dndt"], arrays["drained"], np.full(1, math.inf))
            pp.step_columns(dp, 1, step, g, rho_w, load, (base, mean, flux), work, (basis, eig, scheme))
            t += step
            steps += 1
        if drained:
            zeta = np.linspace(0.0, 1.0, points)
            errors.append(float(np.max(np.abs(dp[0] + rho_w * g * h * (1 - zeta))) / (rho_w * g * h)))
        else:
            errors.append(abs(base[0] / dpb0 - ref.terzaghi_basal_ratio(tv)))
    return np.array(errors), steps, dp


class _Cost:
    def __init__(self, steps, nodes=1):
        self.steps, self.node_count = steps, nodes


def case_consolidation(level: int):
    """Pore-pressure columns (docs/model.md §5): Terzaghi's static column at the explicit step and at 100x and 1000x
    it (Tv >= 0.2), and a column over a screen (drained base) whose total pressure must vanish."""
    points = LADDERS["consolidation"][1][level]
    e1, s1, _ = _column_run(points, 1.0, [0.05, 0.1, 0.2, 0.5, 1.0])
    e100, s100, dp100 = _column_run(points, 100.0, [0.2, 0.5, 1.0])
    e1000, s1000, dp1000 = _column_run(points, 1000.0, [0.2, 0.5, 1.0])
    ed, sd, _ = _column_run(points, 10.0, [1.0], drained=True)
    wiggle = float(max(np.max(np.diff(dp100[0]), initial=-np.inf), np.max(np.diff(dp1000[0]), initial=-np.inf)))
    return _Cost(s1 + s100 + s1000 + sd), f"points={points}", [
        Measure("static column, dt = explicit limit: max |Δpb/Δpb0 - Terzaghi| over Tv 0.05-1", float(e1.max()),
                "explicit"),
        Measure("dt = 100x explicit: max error at Tv 0.2, 0.5, 1", float(e100.max()), "x100"),
        Measure("dt = 1000x explicit: max error at Tv 0.2, 0.5, 1", float(e1000.max()), "x1000"),
        Measure("oscillation: largest rise of Δp along ζ at 100x/1000x (Pa; profile must fall)", max(wiggle, 0.0),
                "oscillation"),
        Measure("drained base: max |Δp + ρw g h (1-ζ)| / (ρw g h) at Tv = 1", float(ed.max()), "drained"),
    ]


def case_screen_consolidation(level: int):
    """A column over a semi-permeable screen (docs/model.md §6; ``verification_screens``): the profile and the volume
    drained against the series solution (``Bi = 2``, from the liquefied release profile), and the two limits, a
    screen of huge conductance the ideal (drained) one and a screen of tiny conductance no screen, on the column and
    through a short chapter-4 run over a 5 m screen (its final nodes)."""
    points = LADDERS["screen_consolidation"][1][level]
    e_profile, e_volume, s1 = scr.series_errors(points)
    e_open, e_closed, s2 = scr.limit_errors(points)
    run = functools.partial(seed_chapter4_run, dx=1.0, end_time=4.0, points=points)
    r_open, r_closed, s3, nodes = scr.run_limit_errors(points, run)
    tv = ", ".join(f"{t:g}" for t in scr.TIMES)
    return _Cost(s1 + s2 + s3, nodes), f"points={points}", [
        Measure(f"screen Bi = {scr.BIOT:g}: max |Δp - series| / P0 at Tv {tv}", e_profile, "profile"),
        Measure(f"screen Bi = {scr.BIOT:g}: volume drained by Tv = 1, |V - series| / series", e_volume, "volume"),
        Measure("Bi = 1e14 column: max |Δp - drained screen's| / P0", e_open, "ideal"),
        Measure("Bi = 1e-14 column: max |Δp - impermeable base's| / P0", e_closed, "closed"),
        Measure("run over a screen of conductance 1e16/s: max |x, h, v - ideal screen's| / max", r_open,
                "ideal_run"),
        Measure("run over a screen of conductance 1e-16/s: max |x, h, v - no screen's| / max", r_closed,
                "closed_run"),
    ]


# ------------------------------------------------------------------------------------- two-phase cases
def case_mixture_ritter(level: int):
    """Ritter's dam break run by the two-phase model: no excess pressure, locked phases (VT = 1e-7 m/s), no
    friction — the mixture must follow Ritter as the one-phase model does (same tolerances)."""
    dx = LADDERS["mixture_ritter"][1][level]
    n0 = CH4_POROSITY
    material = Material(density=(1 - n0) * CH4_SOLID + n0 * CH4_FLUID, porosity=n0,
                        rheology=Rheology(law="frictionless"))
    pp = PorePressure(terminal_velocity=1e-7, exponent=2.0, stiffness=1e6, poisson_ratio=0.3)
    return _ritter_case(dx, material, Physics(model="2P", pore_pressure=pp, two_phase=TwoPhase()))


def case_locked_phases(level: int):
    """Locked phases: the chapter-4 dam break with VT = 1e-7 m/s run by 2P against 1P (no excess pressure) and by
    2P+pwp against 1P+pwp (Ru = 1) — the two-phase model must give the one-phase mixture's answer."""
    dx = LADDERS["locked_phases"][1][level]
    x = np.linspace(-60.0, 300.0, 7201)
    out = []
    steps = 0
    for pwp in (False, True):
        full, r_full = seed_chapter4_run(terminal_velocity=1e-7, pore_pressure=pwp, dx=dx,
                                         model="2P+pwp" if pwp else "2P")
        one, r_one = seed_chapter4_run(terminal_velocity=1e-7, pore_pressure=pwp, dx=dx,
                                       model="1P+pwp" if pwp else "1P")
        steps += full.steps + one.steps
        tag = "2P+pwp vs 1P+pwp" if pwp else "2P vs 1P"
        key = "pwp" if pwp else "dry"
        out += [Measure(f"{tag}: |runout difference| / runout at t = 10 s", abs(r_full - r_one) / r_one,
                        f"{key}_runout"),
                Measure(f"{tag}: L1 height difference / L1 height", relative_l1(profile(full, x), profile(one, x), x),
                        f"{key}_l1")]
    return _Cost(steps, full.node_count), f"dx={dx} m", out


def case_saturated_rest(level: int):
    """A saturated layer at rest (1 m, n = 0.42, VT = 1 m/s: the weakest drag) on a flat, doubly periodic bed with
    basal friction, no excess pressure, 20 s: nothing may move and the phases may not separate."""
    spacing = LADDERS["saturated_rest"][1][level]
    # periods that hold whole hexagonal cells (an even number of rows √3/2 apart): a uniform lattice
    nx, ny = int(round(16.0 / spacing)), 2 * int(round(9.0 / spacing))
    dy = spacing * math.sqrt(3.0) / 2.0
    terrain = Terrain(np.zeros((ny, nx)), x0=0.0, y0=0.0, dx=spacing, dy=dy, periodic=(True, True))
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=spacing,
                                   bounds=(0.0, nx * spacing, 0.0, ny * dy))
    n0 = CH4_POROSITY
    material = Material(density=(1 - n0) * CH4_SOLID + n0 * CH4_FLUID, porosity=n0,
                        rheology=Rheology(law="frictional", friction_angle=CH4_FRICTION))
    pp = PorePressure(terminal_velocity=1.0, exponent=2.0, stiffness=1e6, poisson_ratio=0.3)
    res = simulate(terrain, nodes, material, end_time=20.0,
                   physics=Physics(model="2P", pore_pressure=pp, two_phase=TwoPhase(min_porosity=0.4)),
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    f = res.final
    return res, f"spacing={spacing} m", [
        Measure("max speed of either phase after 20 s, m/s", float(np.abs(f[:, SPEED]).max()), "speed"),
        Measure("phase separation: max |n - n0| after 20 s", float(np.abs(f[:, POR] - n0).max()), "porosity"),
    ]


def _energy_observer(store):
    """An observer that appends the mechanical energy per unit density scale (J/(kg/m3)-like) of the flume:
    kinetic ``½ m s²`` plus potential ``½ g m h`` of every node (flat bed), densities weighting the phases."""
    def observe(t, state):
        rho = np.where(state["phase"] == 0, CH4_SOLID, CH4_FLUID)
        e = rho * state["volume"] * (0.5 * state["speed"] ** 2 + 0.5 * G * state["height"])
        store.append((t, float(e.sum())))
    return observe


def case_stiff_drag(level: int):
    """Stiff drag: the chapter-4 dam break with VT = 1e-5 m/s (drag relaxation ~1e-9 s, a million times below the
    step) runs at the CFL step of VT = 1 m/s, stays finite, never gains energy, and gives the locked answer."""
    dx = LADDERS["stiff_drag"][1][level]
    x = np.linspace(-60.0, 300.0, 7201)
    energies: list = []
    stiff, r_stiff = seed_chapter4_run(terminal_velocity=1e-5, pore_pressure=False, dx=dx,
                                       observer=_energy_observer(energies), observe_interval=0.1)
    # observed alike: an observation time ends a step early, so a run observed every 0.1 s takes more steps
    # (at dx = 0.5 m 244 against 179) and the ratio would measure the observer, not the drag
    loose, _ = seed_chapter4_run(terminal_velocity=1.0, pore_pressure=False, dx=dx, observer=_energy_observer([]),
                                 observe_interval=0.1)
    locked, r_locked = seed_chapter4_run(terminal_velocity=1e-7, pore_pressure=False, dx=dx)
    e = np.array([v for _, v in energies])
    rise = float(np.max(np.diff(e)) / e[0]) if e.size > 1 else 0.0
    return _Cost(stiff.steps + loose.steps + locked.steps, stiff.node_count), f"dx={dx} m", [
        Measure(f"steps VT = 1e-5 / VT = 1 m/s - 1 (no drag limit on dt; {stiff.steps} / {loose.steps})",
                max(stiff.steps / loose.steps - 1.0, 0.0), "steps"),
        Measure("largest energy rise between 0.1 s observations / initial energy", max(rise, 0.0), "energy"),
        Measure("|runout - locked runout| / locked runout", abs(r_stiff - r_locked) / r_locked, "runout"),
        Measure("L1 height difference to the locked case / L1 height",
                relative_l1(profile(stiff, x), profile(locked, x), x), "l1"),
    ]


CH4_SCREENS = (0.0, 5.0, 10.0, 20.0, 40.0)


def seed_chapter4_study(dx: float) -> dict:
    """The runs behind the seed's chapter-4 findings (docs/model.md §10): runout at t = 10 s with and without pore
    pressure for VT = 1 and 1e-5 m/s, against screen length, and against stiffness. Returns a dict of results."""
    out = {"runout": {}, "screen": {}, "stiffness": {}, "results": {}}
    for vt in (1.0, 1e-5):
        for pwp in (False, True):
            res, r = seed_chapter4_run(terminal_velocity=vt, pore_pressure=pwp, dx=dx)
            out["runout"][(vt, pwp)] = r
            out["results"][(vt, pwp, 0.0)] = res
        for length in CH4_SCREENS[1:]:
            res, r = seed_chapter4_run(terminal_velocity=vt, screen_length=length, dx=dx)
            out["results"][(vt, True, length)] = res
            out["screen"][(vt, length)] = r
        out["screen"][(vt, 0.0)] = out["runout"][(vt, True)]
    for e in (1e6, 1e7, 1e8):
        out["stiffness"][e] = seed_chapter4_run(terminal_velocity=1.0, stiffness=e, dx=dx)[1]
    return out


SEED4_CONVERGED = {
    "pwp_low": 114.493,  # m: runout with pore pressure - without, VT = 1e-5 m/s
    "pwp_high": 6.766,  # m: the same at VT = 1 m/s
    "permeability": 107.159,  # m: runout VT = 1e-5 - VT = 1 (both with pore pressure)
    "screens_high": (66.96, 57.99, 50.09, 32.44, 32.32),  # m: runout at VT = 1 against screen length CH4_SCREENS
    "screens_low": (174.12, 154.57, 136.34, 97.30, 37.04),  # m: the same at VT = 1e-5
    "fluid_ahead": 1.548,  # m: fluid front - solid front, VT = 1, no screen
    "stiffness": 6.229,  # m: runout E = 1 MPa - E = 100 MPa
}
"""Regression pins: the converged values of the seed's chapter-4 findings (figs. 4.4–4.10), the Richardson estimate
(order 1) from dx = 0.5 and 0.25 m. The seed shows these as figures without values, so the reference is this
solver's converged answer; filled from ``python -m debrisflow.verification --cases seed_chapter4``."""


def case_seed_chapter4(level: int):
    """The seed's chapter-4 two-phase dam break (figs. 4.4–4.12), against the converged values of its findings
    (``SEED4_CONVERGED``): pore pressure lengthens the runout (most at low permeability, fig. 4.4, 4.6), a softer
    skeleton runs further (fig. 4.5), runout against screen length (figs. 4.9–4.10), the fluid running ahead of the
    solid where the mixture drains (fig. 4.11); and exactly: zero total basal pore pressure over a screen (the
    seed's eq. for a permeable boundary), the porosity never below n_min, and the column error at 161 points. The
    seed's "a 20 m screen cuts the runout more at low permeability" is read off the screen rows: the difference of
    the two drops is 0.20 at 0.5 m and 0.06 at 0.25 m, so its converged value is not resolved by these levels."""
    dx = LADDERS["seed_chapter4"][1][level]
    st = seed_chapter4_study(dx)
    ro, sc = st["runout"], st["screen"]
    conv = SEED4_CONVERGED
    # over the screen (10 m long, VT = 1): total basal pore pressure of the solid nodes on it
    res = st["results"][(1.0, True, 10.0)]
    f = res.final
    on = (f[:, PHASE] == SOLID) & (f[:, X] >= 20.0) & (f[:, X] < 30.0) & (f[:, H] > 1e-3)
    total = CH4_FLUID * G * f[on, SAT] * f[on, H] + f[on, DPB]
    scale = CH4_FLUID * G * max(float(f[on, H].max()), 1e-9) if on.any() else 1.0
    hp = st["results"][(1.0, True, 0.0)].final
    fluid_ahead = float(hp[hp[:, PHASE] == FLUID, X].max() - hp[hp[:, PHASE] == SOLID, X].max())
    nmin = min(float(r.final[:, POR].min()) for r in st["results"].values())
    # column resolution, at the coarsest node spacing (it is the column's error, not the flow's)
    r161 = seed_chapter4_run(terminal_velocity=1e-5, screen_length=5.0, dx=0.5)[1]
    r641 = seed_chapter4_run(terminal_velocity=1e-5, screen_length=5.0, dx=0.5, points=4 * (CH4_POINTS - 1) + 1)[1]
    steps = sum(r.steps for r in st["results"].values())

    def rel(value, pin):
        return abs(value - pin) / abs(pin) if pin else math.nan

    def screens(vt, pins):
        got = np.array([sc[(vt, length)] for length in CH4_SCREENS])
        return float(np.max(np.abs(got - np.asarray(pins)) / pins[0])) if pins else math.nan, got

    e_high, got_high = screens(1.0, conv["screens_high"])
    e_low, got_low = screens(1e-5, conv["screens_low"])
    lengths = "/".join(f"{x:g}" for x in CH4_SCREENS)
    return _Cost(steps, res.node_count), f"dx={dx} m", [
        Measure(f"VT = 1e-5: runout with pore pressure - without ({ro[(1e-5, True)] - ro[(1e-5, False)]:.1f} m), "
                "against converged, relative", rel(ro[(1e-5, True)] - ro[(1e-5, False)], conv["pwp_low"]), "pwp_low"),
        Measure(f"VT = 1: runout with pore pressure - without ({ro[(1.0, True)] - ro[(1.0, False)]:.2f} m), against "
                "converged, relative", rel(ro[(1.0, True)] - ro[(1.0, False)], conv["pwp_high"]), "pwp_high"),
        Measure(f"runout VT = 1e-5 - VT = 1 ({ro[(1e-5, True)] - ro[(1.0, True)]:.1f} m), against converged, relative",
                rel(ro[(1e-5, True)] - ro[(1.0, True)], conv["permeability"]), "permeability"),
        Measure(f"VT = 1: runout against screen length {lengths} m "
                f"[{', '.join(f'{x:.1f}' for x in got_high)} m], max |r - converged| / r(no screen)", e_high,
                "screens_high"),
        Measure(f"VT = 1e-5: runout against screen length [{', '.join(f'{x:.1f}' for x in got_low)} m], "
                "max |r - converged| / r(no screen)", e_low, "screens_low"),
        Measure("over the screen: max |total basal pore pressure| / (ρw g h)",
                float(np.abs(total).max() / scale) if on.any() else math.nan, "screen_pressure"),
        Measure("n_min - smallest porosity anywhere (porosity must stay >= n_min), if positive",
                max(CH4_MIN_POROSITY - nmin, 0.0), "porosity"),
        Measure(f"VT = 1: fluid front - solid front ({fluid_ahead:.2f} m; fluid runs ahead, n = 1 there), against "
                "converged, relative", rel(fluid_ahead, conv["fluid_ahead"]), "fluid_ahead"),
        Measure(f"runout E = 1 MPa - E = 100 MPa ({st['stiffness'][1e6] - st['stiffness'][1e8]:.2f} m), against "
                "converged, relative", rel(st["stiffness"][1e6] - st["stiffness"][1e8], conv["stiffness"]), "stiffness"),
        Measure(f"column error (dx = 0.5 m): VT = 1e-5, 5 m screen, |runout {CH4_POINTS} - "
                f"{4 * (CH4_POINTS - 1) + 1} points| / runout", abs(r161 - r641) / r641, "column"),
    ]


def case_resistance_decay(level: int):
    """A uniform 1 m layer sliding at 10 m/s on a flat, frictionless, doubly periodic bed through a resistance area
    covering it (c_res = 0.05 1/m; h_eff = 0.5 m in the second run): its speed against ``v0 / (1 + k v0 t)``
    (docs/model.md §4.5) at 1, 2, 5 and 10 s. The levels halve the step; the layer is uniform, so the node spacing
    does not enter, and the implicit update's error falls in proportion to the step."""
    from .resistance import Resistance

    max_dt = LADDERS["resistance_decay"][1][level]
    times = (1.0, 2.0, 5.0, 10.0)
    terrain = Terrain(np.zeros((10, 10)), x0=0.0, y0=0.0, dx=2.0, dy=2.0, periodic=(True, True))
    base = fit_volumes(terrain, NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=1.0))
    nodes = NodeSet(x=base.x, y=base.y, volume=base.volume, height=base.height, vx=np.full(base.count, 10.0))
    material = Material(density=1000.0, rheology=Rheology(law="frictionless"))
    measures = []
    steps = 0
    for h_eff in (math.inf, 0.5):
        res = simulate(terrain, nodes, material, end_time=times[-1],
                       physics=Physics(resistance=Resistance(np.full(terrain.shape, 0.05), effective_height=h_eff)),
                       numerics=Numerics(max_dt=max_dt), output=Output(maps=False, snapshot_times=times),
                       stopping=Stopping(at_rest=False))
        steps += res.steps
        speed = np.nanmean(res.snapshots["speed"].values, axis=1)
        exact = ref.resistance_decay_speed(np.asarray(times), v0=10.0, coefficient=0.05, height=1.0,
                                           effective_height=h_eff)
        err = float(np.max(np.abs(speed - exact) / exact))
        cap = "whole column" if math.isinf(h_eff) else f"h_eff = {h_eff:g} m"
        measures.append(Measure(f"{cap}: max |v - v0/(1 + k v0 t)| / v over t = 1, 2, 5, 10 s", err, cap))
    res.steps = steps
    return res, f"max_dt={max_dt} s", measures


HYDROGRAPH_SERIES = ((0.0, 0.0), (10.0, 30.0), (25.0, 12.0), (40.0, 12.0), (70.0, 0.0))  # s, m³/s


def case_hydrograph_volume(level: int):
    """Inflow hydrographs (docs/model.md §4.6) on a 30° chute into a flat, through a 20 m entry line at the top: a
    triangular design event (V = 800 m³, Qp = 40 m³/s) and a piecewise-linear series (``HYDROGRAPH_SERIES``, its
    integral 1,185 m³), each run to its end and 5 s beyond. The volume that entered against ``∫ Q dt`` (round-off:
    each row is the exact integral over its interval, the intervals tile the series), the rows entered outside the
    series' span, and the volume the flow holds at the end, with what ran off the DTM's edge, against ``∫ Q dt``
    (what entered is carried or booked, not lost or made: round-off). The entry state is critical flow by construction (``Inflow.from_hydrograph``), so it is
    not a row. The levels halve the node spacing (rows and nodes a row double)."""
    from .inflow import Hydrograph, Inflow

    spacing = LADDERS["hydrograph_volume"][1][level]
    terrain = _chute_terrain(2.0, 30.0, 200.0, 100.0, 40.0)
    material = Material(density=2000.0, rheology=Rheology(law="voellmy", friction_angle=12.0, turbulence=800.0))
    t, q = np.array(HYDROGRAPH_SERIES).T
    measures, steps, nodes = [], 0, 0
    for label, h in (("triangular V = 800 m3, Qp = 40 m3/s", Hydrograph.design_event(800.0, 40.0)),
                     ("series of 5 points", Hydrograph(t, q))):
        inflow = Inflow.from_hydrograph(terrain, h, (20.0, -10.0), (20.0, 10.0), spacing)
        res = simulate(terrain, None, material, end_time=float(h.time[-1]) + 5.0, physics=Physics(inflow=inflow),
                       output=Output(maps=False), stopping=Stopping(at_rest=False))
        steps += res.steps
        nodes += inflow.count
        exact = float(np.sum(0.5 * (h.discharge[1:] + h.discharge[:-1]) * np.diff(h.time)))
        outside = int(np.sum((inflow.time < h.time[0]) | (inflow.time > h.time[-1])))
        measures += [
            Measure(f"{label}: |volume entered - integral Q dt| / integral", abs(res.volume["inflow"] - exact) / exact,
                    "entered"),
            Measure(f"{label}: nodes entered outside the series' span, or never", outside
                    + res.volume["inflow_waiting"], "outside"),
            Measure(f"{label}: |volume in the flow at the end + left the DTM - integral Q dt| / integral",
                    abs(res.volume["final"] + res.volume["left_terrain"] - exact) / exact, "carried"),
        ]
    res.steps = steps
    return res, f"spacing={spacing} m", measures, nodes


# ------------------------------------------------------------------------------------ dams and walls
DAM_CHUTE = dict(cell=5.0, length=400.0, width=150.0, slope_deg=25.0, break_x=200.0, wall_x=160.0)
"""The chute of the dam cases (the synthetic plane of ``tests/hazard_scenes.py`` and ``tests/hazard/test_dams.py``, in
coordinates from its south-west corner, m): a 25° plane falling in +x onto a flat at x = 200 m, on a 5 m grid; a
2 m block at x 20–60 m, y 60–90 m; Voellmy φ = 18°, ξ = 500 m/s². The walls are raised as ``[dams]`` lines are
(``Terrain.with_wall``, the formula of ``debrisflow.dam_raise``, flanks 60°, crest the cell diagonal wide)."""

DAM_MATERIAL = Material(density=2000.0, rheology=Rheology(law="voellmy", friction_angle=18.0, turbulence=500.0))


def _dam_chute() -> Terrain:
    c = DAM_CHUTE
    x = c["cell"] * (np.arange(int(c["length"] / c["cell"])) + 0.5)
    y = c["cell"] * (np.arange(int(c["width"] / c["cell"])) + 0.5)
    z = 1500.0 - math.tan(math.radians(c["slope_deg"])) * np.minimum(x, c["break_x"])
    return Terrain(np.tile(z, (y.size, 1)), x0=x[0], y0=y[0], dx=c["cell"], dy=c["cell"])


def _dam_block(terrain: Terrain, spacing: float) -> NodeSet:
    return NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, 2.0), spacing=spacing,
                                  bounds=(20.0, 60.0, 60.0, 90.0))


def _across(terrain: Terrain, height: float) -> Terrain:
    """The chute with a wall of ``height`` (m) across it at ``wall_x``, 5 m short of either side."""
    x = DAM_CHUTE["wall_x"]
    return terrain.with_wall((x, 5.0), (x, DAM_CHUTE["width"] - 5.0), height)


def _beyond(res, x: float) -> float:
    """Fraction of the final volume whose nodes lie downstream of ``x`` (m)."""
    f = res.final
    return float(f[f[:, X] > x, VOL].sum() / f[:, VOL].sum())


def _run_chute(terrain, spacing, end_time=60.0, *, stopping: Stopping, observer=None,
               observe_interval: float | None = None):
    return simulate(terrain, _dam_block(terrain, spacing), DAM_MATERIAL, end_time=end_time,
                    output=Output(maps=False, observer=observer, observe_interval=observe_interval),
                    stopping=stopping)


def case_dam_retention(level: int):
    """A wall across the chute higher than the flow retains all of it (docs/model.md §9, dams): 8 m, 40 m above the
    flat, against a flow that arrives there 0.7–0.9 m deep at up to 8 m/s (an energy height of about 3 m,
    ``case_dam_overtopping``). The reference is the storage behind the wall: a level pond at the crest on the 25°
    bed, behind a 60° flank, holds ``H² (cot θ - cot β) / 2`` = 50 m³ per metre, 7,000 m³ over the wall's 140 m,
    nearly three times the 2,460–2,600 m³ released, so the flow must end at rest behind it with nothing beyond the
    line: the volume beyond exactly 0, the speeds exactly 0 (the run stops at rest), the volume booked to round-off;
    without the wall 96–97 % of the same flow ends beyond the line. The levels refine the node spacing on the same
    5 m grid (a DTM's)."""
    spacing = LADDERS["dam_retention"][1][level]
    height = 8.0
    chute = _dam_chute()
    terrain = _across(chute, height)
    free = _run_chute(chute, spacing, stopping=Stopping(at_rest=True))
    res = _run_chute(terrain, spacing, end_time=120.0, stopping=Stopping(at_rest=True))
    f = res.final
    v = res.volume
    res.steps += free.steps
    return res, f"spacing={spacing} m", [
        Measure("no wall: volume short of the wall's line / final volume (the same flow passes it; 3-4 % stays)",
                1.0 - _beyond(free, DAM_CHUTE["wall_x"]), "free"),
        Measure("8 m wall: volume beyond the wall's line / final volume", _beyond(res, DAM_CHUTE["wall_x"]), "beyond"),
        Measure("8 m wall: max speed at the end, m/s (all at rest behind it)", float(f[:, SPEED].max()), "speed"),
        Measure("8 m wall: |final - released| / released", abs(v["final"] - v["released"]) / v["released"], "books"),
    ]


def _near_wall(terrain, spacing):
    """The free flow's largest node height (m, bed-normal) and largest energy height ``h + v²/(2g)`` (m) within
    one node spacing upstream of the wall's line of ``case_dam_overtopping``, over its run (observed every 0.25 s)."""
    x = DAM_CHUTE["wall_x"]
    seen = [0.0, 0.0]

    def observe(t, state):
        near = (state["x"] > x - spacing) & (state["x"] <= x)
        if near.any():
            seen[0] = max(seen[0], float(state["height"][near].max()))
            seen[1] = max(seen[1], float(np.max(state["height"][near] + state["speed"][near] ** 2 / (2.0 * G))))

    res = _run_chute(terrain, spacing, stopping=Stopping(at_rest=True), observer=observe, observe_interval=0.25)
    return res, seen[0], seen[1]


ONSET_RESOLUTION = 0.25
"""m: the bisection of ``case_dam_overtopping`` narrows the onset wall height to this."""
ONSET_BRACKET = 8.0
"""m: the bisection's upper bracket, a wall that must hold the whole flow (``case_dam_retention``)."""
ONSET_CONVERGED = 6.40
"""Regression pin (m): the onset wall height of case ``dam_overtopping`` at its finest spacing, 1.5 m. The coarser
spacings lie within one step of the bisection, which resolves no finer, so there is no Richardson estimate."""


def case_dam_overtopping(level: int):
    """Overtopping onset of a wall across the chute (docs/model.md §9, dams). The closed form is that a wall is
    overtopped once the flow's height at it exceeds the crest; the height that counts is the one the flow reaches
    at the wall, not its free height. Without a wall the flow crosses the line (x = 160 m, 40 m above the flat) at
    most ``h_w`` deep (its largest node height within a node spacing upstream of the line), and its energy height
    there is ``E_w = h + v²/(2g)`` (m, the largest over those nodes). Asserted:
    a wall ``h_w`` high is overtopped (the volume it holds back, as a fraction); the bisection's upper bracket, an
    8 m wall, holds everything (if it does not, the onset is infinite and its rows fail plainly); the onset — the
    lowest wall that holds everything, by bisection between ``h_w`` and 8 m to 0.25 m — against its converged value
    (``ONSET_CONVERGED``), and not below the closed-form bounds: ``E_w``, the height the front runs up to on a
    smooth wall, and the level pond at the crest that stores the volume released, ``H_s = sqrt(2 V / (W (cot θ -
    cot β)))`` (m; V the volume released, m³, W = 140 m the chute's width, θ = 25° the chute's slope, β = 60° the
    wall's flank): the flow runs up past the pond it fills, so the onset lies above both. README's table of the
    volume passed by wall height is the same sweep on the hazard layer.
    The levels refine the node spacing on the same 5 m grid."""
    spacing = LADDERS["dam_overtopping"][1][level]
    chute = _dam_chute()
    free, h_w, e_w = _near_wall(chute, spacing)
    steps = free.steps

    def passed(height):
        nonlocal steps
        r = _run_chute(_across(chute, height), spacing, end_time=120.0, stopping=Stopping(at_rest=True))
        steps += r.steps
        return _beyond(r, DAM_CHUTE["wall_x"]), r

    at_flow, res = passed(h_w)
    top, _ = passed(ONSET_BRACKET)
    lo, hi = h_w, ONSET_BRACKET
    onset = math.inf  # overtopped at the upper bracket: the onset rows fail plainly
    if top == 0.0:
        while hi - lo > ONSET_RESOLUTION:
            mid = 0.5 * (lo + hi)
            if passed(mid)[0] > 0.0:
                lo = mid
            else:
                hi = mid
        onset = hi
    c = DAM_CHUTE
    width = c["width"] - 10.0
    cots = 1.0 / math.tan(math.radians(c["slope_deg"])) - 1.0 / math.tan(math.radians(60.0))
    pond = math.sqrt(2.0 * res.volume["released"] / (width * cots))
    res.steps = steps
    return res, f"spacing={spacing} m", [
        Measure(f"wall as high as the free flow at the wall (h_w = {h_w:.3f} m): volume held back / final volume "
                "(it is overtopped)", 1.0 - at_flow, "held"),
        Measure(f"{ONSET_BRACKET:g} m wall (the bisection's upper bracket): volume beyond / final volume (must hold)",
                top, "bracket"),
        Measure(f"onset {onset:.3f} m (lowest wall holding all, bisection to {ONSET_RESOLUTION:g} m) against the "
                f"converged {ONSET_CONVERGED} m, relative", abs(onset - ONSET_CONVERGED) / ONSET_CONVERGED
                if ONSET_CONVERGED else math.nan, "onset"),
        Measure(f"level pond at the crest H_s = {pond:.2f} m (no lower wall can store the release; E_w = {e_w:.2f} m) "
                "- onset, if positive, m", max(pond - onset, e_w - onset, 0.0) if math.isfinite(onset) else math.inf,
                "pond"),
    ]


DEFLECTION_Y = 18.67
"""Regression pin (m): the sideways shift of the centre of mass at 20 s in ``case_dam_deflection``, the mean over its
three spacings (it does not converge monotonically, so there is no Richardson estimate)."""

DEFLECTOR = ((60.0, 20.0), (150.0, 110.0))
"""The 45° wall of ``case_dam_deflection`` (m): across the chute's path from its south side downslope."""


def _wall_momenta(terrain, spacing, end_time, interval=1.0):
    """Run the chute's block on ``terrain`` to ``end_time`` (s) and return, every ``interval`` s, the times (s), the
    flow's momentum per unit density (m³ m/s) along the deflector (downslope) and across it (towards its far side),
    the centre of mass's y (m), and the volume fraction past the deflector's crest, on its far side within its
    span."""
    (ax, ay), (bx, by) = DEFLECTOR
    length = math.hypot(bx - ax, by - ay)
    t_hat = np.array([bx - ax, by - ay]) / length
    n_hat = np.array([t_hat[1], -t_hat[0]])
    beyond_crest = 0.5 * math.hypot(terrain.dx, terrain.dy)  # past the crest (the cell diagonal wide)
    rows = []

    def observe(t, state):
        vol = state["volume"]
        p = np.array([np.sum(vol * state["vx"]), np.sum(vol * state["vy"])])
        rx, ry = state["x"] - ax, state["y"] - ay
        far = (rx * n_hat[0] + ry * n_hat[1] > beyond_crest) & (rx * t_hat[0] + ry * t_hat[1] < length)
        rows.append((t, p @ t_hat, p @ n_hat, np.sum(vol * state["y"]) / vol.sum(), vol[far].sum() / vol.sum()))

    res = _run_chute(terrain, spacing, end_time=end_time, stopping=Stopping(at_rest=False), observer=observe,
                     observe_interval=interval)
    return res, np.array(rows).T


def case_dam_deflection(level: int):
    """A 6 m wall at 45° to the chute (from (60, 20) to (150, 110) m) deflects the flow (docs/model.md §9, dams).
    A smooth straight wall pushes only across itself, so the flow's momentum along the wall is what it would be
    without the wall but for the basal friction of a turned, thickened flow against a free, spreading one; its
    momentum across the wall is destroyed and nothing passes the crest. Compared with the same flow without the
    wall, every second from first contact (the first second the two runs differ) to 20 s, and asserted: the
    momentum along the wall kept (it is never below the free flow's; the pile against the wall pushes it along,
    less as the spacing falls), the momentum across it under 30 % of the free flow's at 20 s, at most 0.5 % of the
    volume past the crest on the wall's far side, the centre of mass turned sideways along the wall against
    ``DEFLECTION_Y``. The levels refine the node spacing on the same 5 m grid."""
    spacing = LADDERS["dam_deflection"][1][level]
    end = 20.0
    chute = _dam_chute()
    free, (t0, pt0, pn0, y0, _) = _wall_momenta(chute, spacing, end)
    res, (t, pt, pn, y, far) = _wall_momenta(chute.with_wall(*DEFLECTOR, 6.0), spacing, end)
    n = min(t.size, t0.size)
    touched = np.flatnonzero((np.abs(pt[:n] - pt0[:n]) + np.abs(pn[:n] - pn0[:n])) > 1e-9 * np.abs(pt0[:n]))
    contact = slice(int(touched[0]) if touched.size else n, n)
    kept = pt[contact] / pt0[contact]
    res.steps += free.steps
    return res, f"spacing={spacing} m", [
        Measure("momentum along the wall against the free flow's, from first contact to 20 s: "
                "max |p_along / p_along,free - 1| (never below 1: the pile pushes it along)", float(np.max(np.abs(kept - 1.0))),
                "along"),
        Measure("momentum across the wall at 20 s / the free flow's", float(pn[n - 1] / pn0[n - 1]), "across"),
        Measure("largest volume fraction past the crest, on the wall's far side (overtopped)", float(far.max()),
                "past"),
        Measure(f"centre of mass at 20 s: y with the wall - without ({y[n - 1] - y0[n - 1]:.2f} m, turned along "
                f"it) against {DEFLECTION_Y} m, relative", abs(float(y[n - 1] - y0[n - 1]) - DEFLECTION_Y)
                / DEFLECTION_Y, "turned"),
    ]


LEVEL_CASES = (
    ("locked (VT = 1e-7 m/s, Ru = 1)", dict(terminal_velocity=1e-7), "1P+pwp", "locked"),
    ("drained (VT = 1 m/s, E = 1 GPa)", dict(terminal_velocity=1.0, stiffness=1e9), "2P", "drained"),
    ("debris flow (VT = 1 m/s, E = 1 MPa)", dict(terminal_velocity=1.0, stiffness=1e6), "2P+pwp", "debris"),
)
"""The regimes of ``case_model_levels``: label, ``seed_chapter4_run`` keywords, the level ``auto`` must choose
(docs/model.md §2), and the key of its rows."""


def case_model_levels(level: int):
    """``model="auto"`` against the full ``2P+pwp`` on the chapter-4 dam break in three regimes (docs/model.md §2):
    the level chosen, asserted, and where it is a reduced one its runout and peak-height difference to the full
    model. Where ``auto`` keeps the full model (the debris flow regime) the comparison would be of a run with
    itself, so only the choice is a row. Speed-ups are the bench's (``debrisflow bench``), not rows here."""
    dx = LADDERS["model_levels"][1][level]
    out = []
    steps = 0
    full = None
    for label, kw, expected, key in LEVEL_CASES:
        auto, r_auto = seed_chapter4_run(dx=dx, model="auto", **kw)
        steps += auto.steps
        chosen = auto.attrs["model"]
        out.append(Measure(f"{label}: auto chose {chosen} (must be {expected}): 1 if not", float(chosen != expected),
                           f"{key}_level"))
        if expected == "2P+pwp":
            continue
        full, r_full = seed_chapter4_run(dx=dx, model="2P+pwp", **kw)
        steps += full.steps
        h_full = float(full.final[:, H].max())
        h_auto = float(auto.final[:, H].max())
        out += [Measure(f"{label}: |runout of {chosen} - full 2P+pwp| / runout", abs(r_auto - r_full) / r_full,
                        f"{key}_runout"),
                Measure(f"{label}: |max height of {chosen} - full| / max height", abs(h_auto - h_full) / h_full,
                        f"{key}_height")]
    return _Cost(steps, full.node_count), f"dx={dx} m", out


# ------------------------------------- the wet bed and the lateral behaviour (exact solutions: verification_lateral)
def stoker_run(dx: float, ratio: float, *, h0: float = 1.0, t_end: float = 3.0, numerics: Numerics | None = None):
    """The wet-bed dam break of :func:`case_stoker` at node spacing ``dx`` (m) and depth ratio ``h1/h0``: a 40 m
    reservoir on a 1-D frictionless flume, the layer 45 m long (its far end's rarefaction does not reach the
    shock by ``t_end``). Returns ``(result, x, h)``, the final height sampled on ``x`` (m)."""
    terrain = _flume(140.0, -90.0, 0.1)
    h1 = ratio * h0
    nodes = _line_nodes(-40.0, 45.0, dx, lambda x: np.where(x < 0.0, h0, h1), terrain.dy)
    material = Material(density=1000.0, rheology=Rheology(law="frictionless"))
    res = simulate(terrain, nodes, material, end_time=t_end, numerics=numerics or Numerics(dimension=1),
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    x = np.linspace(-15.0, 35.0, 25001)
    return res, x, res.field_at(x, np.full_like(x, terrain.dy))["height"]


def case_stoker(level: int):
    """Stoker's wet-bed dam break, frictionless, h0 = 1 m, t = 3 s, at h1/h0 = 0.05, 0.1 and 0.3 (1-D flume,
    1-D kernel; the exact solution ``verification_lateral.stoker_state``). The shock is where the height last
    reaches halfway between the layer and the plateau, its error a fraction of its travel ``s t``; the plateau's
    height is the mean over its middle half. A known failure at the default artificial viscosity (``KNOWN_FAILURES``,
    docs/model.md §8.3)."""
    dx = LADDERS["stoker"][1][level]
    out, steps, nodes = [], 0, 0
    for ratio in lat.STOKER_RATIOS:
        res, x, h = stoker_run(dx, ratio)
        shock, plateau = lat.stoker_errors(x, h, res.time, h0=1.0, h1=ratio)
        steps += res.steps
        nodes += res.node_count
        out += [Measure(f"h1/h0={ratio:g}: |shock - s t| / (s t)", abs(shock), f"shock {ratio:g}"),
                Measure(f"h1/h0={ratio:g}: |plateau - h2| / h2", abs(plateau), f"plateau {ratio:g}")]
    return _Cost(steps, nodes), f"dx={dx} m", out, nodes


def case_near_friction_front(level: int):
    """A granular dam break on a 22° plane with Coulomb friction δ = 20°, late in its run (t = 8 s; h0 = 1 m
    bed-normal, on the plan, 2-D kernel): Mangeney et al. (2000), Ritter's solution in a frame sliding down the
    slope at ``a = g (sin θ - cos θ tan δ)`` (here 0.36 m/s², a tenth of the 30° case's). The front is where
    the height along the centre line last reaches 1 % of ``h0``, against the exact ``a t²/2 + 1.7 c0 t``, as a
    fraction of that travel (``debrisflow.verification._threshold_front``)."""
    spacing = LADDERS["near_friction_front"][1][level]
    res, ref = lat.near_friction_run(spacing)
    c0, t_end, ct = ref["c0"], ref["t"], ref["cos"]
    # from half the fan's tail on: behind it the reservoir's back has been drawn down since t ≈ 6.6 s
    xi = np.linspace(ref["shift"] - 0.5 * c0 * t_end, ref["shift"] + 3.0 * c0 * t_end, 6001)
    h = res.field_at(xi * ct, np.zeros_like(xi))["height"]
    exact = granular_dam_break_height(xi, ref)
    l1 = float(np.trapezoid(np.abs(h - exact), xi) / (ref["h0"] * 3.5 * c0 * t_end))
    return res, f"spacing={spacing} m", [
        Measure("centre line ahead of a t²/2 - c0 t/2: L1 height error / (h0 3.5 c0 t)", l1, "l1"),
        Measure("front (h >= 0.01 h0) error / its travel from the dam", abs(_threshold_front(xi, h, ref)),
                "front"),
    ]


def case_bend_superelevation(level: int):
    """A frictionless flow in rigid rotation round a circular channel (centre line R = 30 m, 3 m/s; banks of
    radius a = 100 m; 0.5 m deep on the centre line), started in its exact steady state
    (``verification_lateral.bend_height``) and run for 15 s (a quarter turn on the centre line). Against the exact
    steady state, averaged round the channel: the rise of the free surface across B = 10 m about the centre line
    (forced vortex, ``Δη ≈ v² B / (g R) = 0.306 m``; ``verification_lateral.bend_surface``), and the outer bank's
    wetted edge (``h >= 1 %`` of the centre line's height), its error a fraction of the edge's exact distance from
    the centre line."""
    p = lat.BEND
    spacing = LADDERS["bend_superelevation"][1][level]
    res, _ = lat.bend_run(spacing)
    R, B = p["radius"], p["width"]
    ends = np.array([R - 0.5 * B, R + 0.5 * B])
    h_ends = lat.bend_profile(res, ends)
    zr = (ends - R) / p["bank"]
    eta = 0.5 * (ends - R) ** 2 / p["bank"] + h_ends * np.sqrt(1.0 + zr * zr)
    exact = lat.bend_surface(ends, **p)
    rise_err = abs((eta[1] - eta[0]) - (exact[1] - exact[0])) / (exact[1] - exact[0])
    r = np.linspace(R, R + 25.0, 1001)
    wet = r[lat.bend_profile(res, r) >= 0.01 * p["centre_height"]]
    exact_r = r[lat.bend_height(r, **p) >= 0.01 * p["centre_height"]]
    edge_err = abs(float(wet.max()) - float(exact_r.max())) / (float(exact_r.max()) - R)
    return res, f"spacing={spacing} m", [
        Measure("|rise of the surface across B - exact| / exact", rise_err, "rise"),
        Measure("outer bank's edge (h >= 1 % h_R): |error| / its distance from the centre line", edge_err,
                "edge"),
    ]


def runup_run(dx: float, numerics: Numerics | None = None):
    """The run of :func:`case_adverse_runup` at node spacing ``dx`` (m) on a 1-D flume (0.05 m grid), the
    centre of mass's elevation observed every 0.05 s. Returns ``(result, highest)``: the highest elevation
    (m) the centre of mass reached once past the valley's lowest point."""
    p = lat.RUNUP
    t1 = math.radians(p["down_deg"])
    cell = 0.05
    a = -p["arc_radius"] * math.sin(t1)
    x0 = a - (p["start"] + p["length"]) * math.cos(t1) - 2.0
    nx = int(round((70.0 - x0) / cell)) + 1
    xs = x0 + cell * np.arange(nx)
    terrain = Terrain(np.tile(lat.runup_profile(xs, **p), (3, 1)), x0=x0, y0=0.0, dx=cell, dy=cell)
    centre = a - p["start"] * math.cos(t1)
    half = 0.5 * p["length"] * math.cos(t1)
    # _line_nodes takes the vertical thickness: h0 / cos θ1 bed-normal
    nodes = _line_nodes(centre - half, centre + half, dx, p["h0"] / math.cos(t1), terrain.dy)
    heights = []

    def observe(t, state):
        m = state["volume"] / np.sum(state["volume"])
        if np.sum(m * state["x"]) > 0.0:  # past the valley's lowest point
            heights.append(float(np.sum(m * lat.runup_profile(state["x"], **p))))

    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=p["friction_deg"]))
    res = simulate(terrain, nodes, material, end_time=p["t_end"], numerics=numerics or Numerics(dimension=1),
                   output=Output(maps=False, observer=observe, observe_interval=0.05),
                   stopping=Stopping(at_rest=False))
    return res, max(heights)


def case_adverse_runup(level: int):
    """A thin Coulomb block (δ = 15°, 0.05 m deep, 4 m long) released 40 m up a 30° slope, through a circular arc of
    10 m radius onto a 20° adverse slope (1-D flume, 1-D kernel): the highest elevation of its centre of mass
    against the point mass's on the energy line with the friction along the path, the arc's centripetal part
    of the normal stress included as the core has it (``verification_lateral.point_mass_runup``: 3.64 m above the
    valley's lowest point; 5.90 m without the curvature term, which on the arc is up to 1.7 g). On the planes the
    centre of mass of a block whose nodes all slide one way follows the point mass exactly (the pressure's forces are internal); on the arc the
    block, several metres long on a 10 m radius, does not quite, and its pressure (``½ g h²``, a potential of
    ``g h0 / 2`` per unit mass) is not a point mass's: its centre of mass stops a little short, the more so the
    longer and the deeper the block. The error is a fraction of the exact rise."""
    dx = LADDERS["adverse_runup"][1][level]
    res, highest = runup_run(dx)
    exact = lat.point_mass_runup(**lat.RUNUP)
    return res, f"dx={dx} m", [
        Measure("|highest centre of mass - point mass's| / point mass's rise", abs(highest - exact) / exact,
                "rise"),
    ]


CASES = {
    "ritter": ("1P", case_ritter, 4),
    "lake_at_rest": ("1P", case_lake_at_rest, 3),
    "bingham_arrest": ("1P", case_bingham_arrest, 3),
    "bingham_slump": ("1P", case_bingham_slump, 3),
    "herschel_bulkley_uniform": ("1P", case_herschel_bulkley_uniform, 3),
    "frictional_stop": ("1P", case_frictional_stop, 3),
    "savage_hutter": ("1P", case_savage_hutter, 3),
    "granular_dam_break": ("1P", case_granular_dam_break, 3),
    "seed_chapter3": ("1P", case_seed_chapter3, 3),
    "consolidation": ("pwp", case_consolidation, 3),
    "screen_consolidation": ("pwp", case_screen_consolidation, 3),
    "mixture_ritter": ("2P", case_mixture_ritter, 3),
    "locked_phases": ("2P", case_locked_phases, 3),
    "saturated_rest": ("2P", case_saturated_rest, 2),
    "stiff_drag": ("2P", case_stiff_drag, 3),
    "seed_chapter4": ("2P+pwp", case_seed_chapter4, 2),
    "model_levels": ("auto", case_model_levels, 3),
    "resistance_decay": ("1P", case_resistance_decay, 3),
    "hydrograph_volume": ("1P", case_hydrograph_volume, 3),
    "dam_retention": ("1P", case_dam_retention, 3),
    "dam_overtopping": ("1P", case_dam_overtopping, 3),
    "dam_deflection": ("1P", case_dam_deflection, 3),
    "bend_superelevation": ("1P", case_bend_superelevation, 3),
    "adverse_runup": ("1P", case_adverse_runup, 3),
    "near_friction_front": ("1P", case_near_friction_front, 3),
}
"""The default run of ``debrisflow verify``: name -> (model level, case function, number of levels)."""

KNOWN_FAILURES = {
    "stoker": ("1P", case_stoker, 3),  # the wet-bed dam break: its shock ~14 % ahead at the default viscosity
}
"""Cases that fail their target at the ``Numerics()`` defaults, as ``CASES`` lists them: not in the default run (nor
in docs/verification.md's table), run when named (``debrisflow verify --cases stoker``) and reported FAIL against
their targets."""


def case_entry(name: str):
    """``(model level, case function, number of levels)`` of a case of ``CASES`` or ``KNOWN_FAILURES``."""
    if name in CASES:
        return CASES[name]
    if name in KNOWN_FAILURES:
        return KNOWN_FAILURES[name]
    raise KeyError(f"unknown verification case {name!r}; choose from {sorted({**CASES, **KNOWN_FAILURES})}")


RICHARDSON = "vs Richardson"
"""A note on rows whose reference is a converged value estimated from this table's own levels."""

TOLERANCES: dict[str, dict[str, ErrorModel]] = {
    # Ritter: the L1 error converges slowly to the kernel's smoothing of the corners (0.0062 / 0.0043 / 0.0033 /
    # 0.0030); the front to the sampling of a node's edge (0.014 / 0.0016 / 0.0016 / 0.0006).
    "ritter": {"l1": ErrorModel(0.006, 0.5), "front": ErrorModel(0.0019, 1.0)},
    "mixture_ritter": {"l1": ErrorModel(0.006, 0.5), "front": ErrorModel(0.0019, 1.0)},
    # still water: a bound on spurious speed (0.0082 / 0.0070 / 0.0075) and its growth (0.89 / 0.94 / 1.06)
    "lake_at_rest": {"froude": ErrorModel(0.015, kind="bound"), "growth": ErrorModel(1.5, kind="bound")},
    # below hc exactly at rest; above it the closed-form steady speed (references.bingham_steady_speed)
    "bingham_arrest": {"rest": EXACT(), "steady": ErrorModel(0.01)},
    # Herschel-Bulkley: the steady uniform speed against the nominal height and against each node's own height
    "herschel_bulkley_uniform": {"rest": EXACT(), "steady": ErrorModel(0.005), "steady_own": ErrorModel(2.5e-5)},
    # the deposit against the static yield profile (0.0060 / 0.0049 / 0.0046); the creep left at rest (6.4-7.0e-5)
    "bingham_slump": {"deposit": ErrorModel(0.009, 0.25), "rest": ErrorModel(2e-4, kind="bound")},
    # Coulomb friction stops exactly: displacement and speed exactly zero
    "frictional_stop": {"stopped": EXACT(), "displacement": EXACT(), "speed": EXACT()},
    # Savage-Hutter: 0.0105 / 0.0078 / 0.0066 at 5 s; 0.0173 / 0.0166 / 0.0164 at 10 s (the cap's thin rim)
    "savage_hutter": {"l2_5s": ErrorModel(0.013, 0.65), "l2_10s": ErrorModel(0.03)},
    # Mangeney: centre-line L1 0.029 / 0.019 / 0.011, front 0.018 / 0.0066 / 0.0038
    "granular_dam_break": {"l1": ErrorModel(0.025, 1.3), "front": ErrorModel(0.008, 2.0)},
    # against SEED3_CONVERGED at each law's observed order: 0.055 / 0.032 / 0.019 (Newtonian), 0.076 / 0.049 / 0.032
    # (Bingham), 0.45 / 0.37 / 0.30 (frictional: a Coulomb front thins on the flat, order 0.3)
    "seed_chapter3": {"newtonian_runout": ErrorModel(0.0222, 0.78, note=RICHARDSON),
                      "newtonian_speed": ErrorModel(0.032, 0.63, note=RICHARDSON),
                      "bingham_runout": ErrorModel(0.0385, 0.62, note=RICHARDSON),
                      "bingham_rest": ErrorModel(0.006, kind="bound"),
                      "frictional_runout": ErrorModel(0.356, 0.3, note=RICHARDSON),
                      "frictional_rest": EXACT()},
    # Terzaghi: second order in the column's interval (explicit 0.0032 / 0.00088 / 0.00021; 100x and 1000x the
    # explicit step 0.0016 / 0.00045 / 0.00011); the drained base's error is the time scheme's (6.6-7.0e-5)
    "consolidation": {"explicit": ErrorModel(5e-4, 2.0), "x100": ErrorModel(2.5e-4, 2.0),
                      "x1000": ErrorModel(2.5e-4, 2.0), "oscillation": EXACT(),
                      "drained": ErrorModel(1.5e-4, kind="bound")},
    # a screen of Bi = 2: the profile second order in the column's interval (0.0046 / 0.0012 / 0.00029), the volume
    # drained (the blended basal flux) 4.3e-4 / 2.6e-4 / 8.7e-5; the limits at round-off (column 1e-14 - 4e-14, runs
    # 1e-16 - 2e-15)
    "screen_consolidation": {"profile": ErrorModel(6e-4, 2.0), "volume": ErrorModel(2e-4, 1.5),
                             "ideal": ROUND_OFF(1e-12), "closed": ROUND_OFF(1e-12),
                             "ideal_run": ROUND_OFF(1e-12), "closed_run": ROUND_OFF(1e-12)},
    # 2P against 1P with locked phases: the same arithmetic but for round-off (1e-16 - 2e-14); with pore pressure
    # the runout differs by 0.28-0.30 %, the profile by 0.42 / 0.35 / 0.28 %
    "locked_phases": {"dry_runout": ROUND_OFF(1e-13), "dry_l1": ROUND_OFF(1e-12),
                      "pwp_runout": ErrorModel(0.006), "pwp_l1": ErrorModel(0.0055, 0.3)},
    "saturated_rest": {"speed": ROUND_OFF(1e-12), "porosity": ROUND_OFF(1e-12)},
    # the stiff run's steps equal the loose run's within a few steps (1.00 / 0.998 / 0.996); its energy never rises
    # above round-off (1e-10 - 8e-10); runout 3.3e-4 / 3.9e-4 / 6.4e-5 and profile 0.0089 / 0.0020 / 0.00018 off
    # the locked case (the runout's difference does not fall with dx at the coarser two: order 0.5 bounds all three)
    "stiff_drag": {"steps": ErrorModel(0.01, floor=0.01, kind="bound", note="a few steps in hundreds"),
                   "energy": ROUND_OFF(4e-9), "runout": ErrorModel(3e-4, 0.5, monotone=False),
                   "l1": ErrorModel(8e-4, 2.5)},
    # the seed's findings against SEED4_CONVERGED (order 1 assumed: two levels), errors 1.2x the Richardson
    # estimate's at each level
    "seed_chapter4": {"pwp_low": ErrorModel(0.0312, 1.0, note=RICHARDSON),
                      "pwp_high": ErrorModel(0.110, 1.0, note=RICHARDSON),
                      "permeability": ErrorModel(0.024, 1.0, note=RICHARDSON),
                      "screens_high": ErrorModel(0.1233, 1.0, note=RICHARDSON),
                      "screens_low": ErrorModel(0.1662, 1.0, note=RICHARDSON),
                      "screen_pressure": ROUND_OFF(1e-13), "porosity": ROUND_OFF(1e-12),
                      "fluid_ahead": ErrorModel(0.338, 1.0, note=RICHARDSON),
                      "stiffness": ErrorModel(0.045, 1.0, note=RICHARDSON),
                      "column": ErrorModel(0.08)},
    # auto's choice exactly; the reduced levels' runout 0.29 / 0.28 / 0.30 % (locked), 0.29 / 0.04 / 0.66 %
    # (drained) and peak height 0.09 / 0.01 / 0.17 % and 0.08 / 0.07 / 0.05 % off the full model's
    "model_levels": {"locked_level": EXACT(), "drained_level": EXACT(), "debris_level": EXACT(),
                     "locked_runout": ErrorModel(0.006), "locked_height": ErrorModel(0.0035, floor=7e-4),
                     "drained_runout": ErrorModel(0.01, floor=0.0021, note="a node spacing over the runout"), "drained_height": ErrorModel(0.0015)},
    # first order in the step: 0.0045 / 0.0022 / 0.0011 (whole column), 0.0023 / 0.0011 / 0.00058 (h_eff)
    "resistance_decay": {"whole column": ErrorModel(0.0022, 1.0), "h_eff = 0.5 m": ErrorModel(0.00115, 1.0)},
    "hydrograph_volume": {"entered": ROUND_OFF(1e-13), "outside": EXACT(), "carried": ROUND_OFF(1e-12)},
    # without the wall 2.8 / 3.8 / 4.0 % stays short of its line; with it nothing passes, all at rest, books closed
    "dam_retention": {"free": ErrorModel(0.08, kind="bound"), "beyond": EXACT(), "speed": EXACT(),
                      "books": ROUND_OFF(1e-12)},
    # a wall h_w high holds back 0 / 0.9 / 2.3 % (floor: a node's share); the onset 6.63 / 6.40 / 6.40 m against
    # ONSET_CONVERGED, to the bisection's resolution
    "dam_overtopping": {"held": ErrorModel(0.05, floor=0.01, kind="bound"), "bracket": EXACT(),
                        "onset": ErrorModel(0.039, floor=0.039, note="the bisection's 0.25 m"), "pond": EXACT()},
    # the deflector: momentum along the wall at most 11 / 8.6 / 7.4 % off the free flow's (never below it: it gains
    # from the pile's pressure along the wall), across it 21 % of the free flow's, past the crest 0 / 0.29 / 0.42 %
    # (floor: a node's share), the centre of mass turned 18.6-18.9 m (DEFLECTION_Y)
    "dam_deflection": {"along": ErrorModel(0.09, 0.6, kind="bound"),
                       "across": ErrorModel(0.3, kind="bound"), "past": ErrorModel(0.005, floor=0.001, kind="bound"),
                       "turned": ErrorModel(0.04, floor=0.01)},
    # the bend: the surface's rise across the channel 3.8 / 3.6 / 3.7 % off the exact steady state (it does not
    # converge: order 0), the outer bank's wetted edge 4.0 / 2.6 / 1.9 % (first order)
    "bend_superelevation": {"rise": ErrorModel(0.05), "edge": ErrorModel(0.03, 1.0)},
    # the run-up: the centre of mass stops 1.16 / 0.99 / 0.99 % short of the point mass (the block's finite size)
    "adverse_runup": {"rise": ErrorModel(0.02)},
    # the front near the friction angle 1.2 / 0.90 / 1.35 % off (the issue's target 5 %; 4 % keeps it within 5x of
    # the 0.90 %), the centre line's L1 0.82 / 0.47 / 0.47 %
    "near_friction_front": {"front": ErrorModel(0.04), "l1": ErrorModel(0.015)},
    # KNOWN_FAILURES: Stoker's targets, shock 3 % and plateau 2 %, which the default artificial viscosity misses at
    # h1/h0 = 0.1 (shock 13.7 / 13.7 / 14.1 %, plateau 3.7 / 1.3 / 2.9 %; docs/model.md §8.3)
    "stoker": {f"{what} {ratio:g}": ErrorModel(tol) for ratio in lat.STOKER_RATIOS
               for what, tol in (("shock", 0.03), ("plateau", 0.02))},
}
"""The error model of every metric of every case (``ErrorModel``), keyed by the measure's key; the comments give the
errors measured at each level, coarsest first, that the tolerances are set against (at most 5x above them, or at a
stated floor)."""


def judge(name: str, level: int, measures: list[Measure], coarser: list[Measure] | None = None) -> list[bool]:
    """Attach to each measure its tolerance at ``level`` from its error model (``TOLERANCES[name][key]``) and say
    whether it passes: within that tolerance and, for a metric with an order (``falls``), not above the next coarser
    level's error (``coarser``, the measures of ``level - 1``) unless both sit at the floor."""
    models = TOLERANCES[name]
    r_name = LADDERS[name][0]
    r, r_f = resolution_scale(name, level), resolution_scale(name, len(LADDERS[name][1]) - 1)
    out = []
    previous = {m.key: m for m in coarser or []}
    for m in measures:
        model = models[m.key]
        m.model = model
        m.rule = "==" if model.exact else "<="
        m.tol = model.tolerance(r, r_f)
        m.basis = model.text(r_name, float(LADDERS[name][1][-1]))
        ok = m.holds()
        prev = previous.get(m.key)
        if ok and model.falls and prev is not None and math.isfinite(prev.error):
            ok = m.error <= prev.error or m.error <= model.floor
        out.append(ok)
    return out


def run_case(name: str, level: int, coarser: list[Measure] | None = None):
    """Run one case at one resolution level and return its rows (one per metric) and measures, judged at that
    level (``coarser``: the measures of the level below, for the 'falls' rule)."""
    model, fn, _ = case_entry(name)
    t0 = time.perf_counter()
    out = fn(level)
    wall = time.perf_counter() - t0
    res, resolution, measures = out[:3]
    nodes = out[3] if len(out) > 3 else res.node_count
    passed = judge(name, level, measures, coarser)
    return [Row(name, model, resolution, int(nodes), int(res.steps), round(wall, 3), m.metric, m.error,
                m.tolerance_text, ok) for m, ok in zip(measures, passed, strict=True)], measures


def run_levels(name: str, levels=None, progress=None):
    """Run ``name`` at ``levels`` (default: all, coarsest first), each judged against its own tolerance and the
    level before it. Returns ``[(rows, measures), ...]`` per level."""
    levels = range(case_entry(name)[2]) if levels is None else levels
    out = []
    previous = None
    for level in levels:
        coarser = previous[1] if previous is not None and previous[0] == level - 1 else None
        rows, measures = run_case(name, level, coarser)
        out.append((rows, measures))
        previous = (level, measures)
        if progress:
            for row in rows:
                progress(_format_row(row))
    return out


def run_verification(*, quick: bool = False, cases=None, csv_path: str | None = "verification.csv",
                     progress=print) -> list[Row]:
    """Run every case of ``CASES`` or the named ``cases`` (of ``CASES`` or ``KNOWN_FAILURES``; ``quick``: the
    cheapest resolution only) and write the table to ``csv_path``."""
    rows: list[Row] = []
    for name in (cases or CASES):
        levels = [0] if quick else list(range(case_entry(name)[2]))
        for case_rows, _ in run_levels(name, levels, progress=progress):
            rows.extend(case_rows)
    if csv_path:
        write_csv(rows, csv_path)
    return rows


def write_csv(rows: list[Row], path: str) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow(asdict(row))


def observed_orders(rows: list[Row]) -> dict[tuple[str, str], float]:
    """Observed convergence order per (case, metric) from the two finest resolutions of a '<=' metric whose errors
    are above round-off (1e-12): ``log(e_coarse/e_fine) / log(r_fine/r_coarse)`` with r the node spacing parsed
    from the resolution."""
    out = {}
    by = {}
    for r in rows:
        by.setdefault((r.case, r.metric.split(" [")[0]), []).append(r)
    for key, rs in by.items():
        # an order means something for an error bounded above, not for a '>' or '==' rule, nor for round-off
        if "<=" not in rs[-1].tolerance:
            continue
        if len(rs) < 2 or not all(math.isfinite(x.error) and x.error > 1e-12 for x in rs[-2:]):
            continue
        try:
            h1 = float(rs[-2].resolution.split("=")[1].split()[0])
            h2 = float(rs[-1].resolution.split("=")[1].split()[0])
            if rs[-1].resolution.startswith("points"):  # resolution given as a count, not a spacing
                h1, h2 = 1.0 / h1, 1.0 / h2
        except (IndexError, ValueError):
            continue
        if h1 == h2:
            continue
        out[key] = math.log(rs[-2].error / rs[-1].error) / math.log(h1 / h2)
    return out


def _format_row(r: Row) -> str:
    return (f"{r.case:16s} {r.model:4s} {r.resolution:16s} {r.nodes:7d} {r.steps:7d} {r.wall_s:8.2f}  "
            f"{r.error:10.4g}  {'PASS' if r.passed else 'FAIL'}  {r.metric}  [{r.tolerance}]")


def format_table(rows: list[Row]) -> str:
    head = (f"{'case':16s} {'mod':4s} {'resolution':16s} {'nodes':>7s} {'steps':>7s} {'wall_s':>8s}  "
            f"{'error':>10s}  pass  metric  [tolerance]")
    lines = [head, "-" * len(head)] + [_format_row(r) for r in rows]
    orders = observed_orders(rows)
    if orders:
        lines.append("")
        lines.append("observed order (two finest resolutions):")
        for (case, metric), p in orders.items():
            lines.append(f"  {case:16s} {p:6.2f}  {metric}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------- the document
MARK_BEGIN = "<!-- verification-table:begin (generated: python -m debrisflow.verification --markdown) -->"
MARK_END = "<!-- verification-table:end -->"
DOC_HEAD = """# Verification

`debrisflow verify` runs every case of `debrisflow.verification` at each of its resolutions and judges every row at
its own resolution. A row's tolerance comes from its error model, `tol(r) = max(floor, tol_finest (r /
r_finest)^order)`, with `r` the case's resolution (a node spacing `dx` or `spacing`, a time step `max_dt`, or one
over the column's intervals for `points`). A row whose model has an order must also *fall*: its error is not above
the next coarser resolution's, unless it sits at the floor. Rows marked *exact* must be zero; a *floor* is the
round-off (or sampling) level a row cannot resolve below. Tolerances lie within 5x of the errors measured at each
resolution. Where a claim has no closed form the reference is the converged value, a Richardson estimate from the
two finest resolutions (a regression pin of this solver's converged answer, named so in `debrisflow.verification`).
The known failures, cases that miss their target at the default numerics, are not in the default run nor in this
table: `debrisflow verify --cases stoker` runs the wet-bed dam break, whose shock runs some 14 % ahead of Stoker's
solution at the default artificial viscosity against a target of 3 % (docs/model.md §8.3).

The table below is written by `python -m debrisflow.verification --markdown docs/verification.md` from a full run;
the test suite runs the same cases and checks these figures against its own run.

"""


def _md(text: str) -> str:
    return str(text).replace("|", "\\|")


def markdown_table(rows: list[Row]) -> str:
    """The table of ``rows`` as Markdown (errors to 4 significant digits; no wall times, which vary)."""
    failed = sum(not r.passed for r in rows)
    lines = [f"{len(rows)} rows, {len(rows) - failed} pass, {failed} fail.", "",
             "| case | model | resolution | nodes | steps | metric | error | tolerance | pass |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.case} | {_md(r.model)} | {r.resolution} | {r.nodes} | {r.steps} | {_md(r.metric)} | "
                     f"{r.error:.4g} | {_md(r.tolerance)} | {'yes' if r.passed else 'NO'} |")
    return "\n".join(lines)


def write_markdown(rows: list[Row], path: str) -> None:
    """Write the table of ``rows`` into ``path`` between ``MARK_BEGIN`` and ``MARK_END`` (the file is created with
    its introduction if it does not exist; text outside the markers is kept)."""
    import os

    text = Path(path).read_text(encoding="utf-8") if os.path.exists(path) else DOC_HEAD + MARK_BEGIN + "\n" + MARK_END
    if MARK_BEGIN not in text or MARK_END not in text:
        raise ValueError(f"{path} has no verification table markers ({MARK_BEGIN} ... {MARK_END})")
    head, rest = text.split(MARK_BEGIN, 1)
    _, tail = rest.split(MARK_END, 1)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(head + MARK_BEGIN + "\n" + markdown_table(rows) + "\n" + MARK_END + tail.rstrip("\n") + "\n")


def read_markdown(path: str) -> list[dict]:
    """The rows of the generated table in ``path``: dicts of the Markdown columns (strings, ``\\|`` unescaped)."""
    import re

    text = Path(path).read_text(encoding="utf-8")
    body = text.split(MARK_BEGIN, 1)[1].split(MARK_END, 1)[0]
    keys = ("case", "model", "resolution", "nodes", "steps", "metric", "error", "tolerance", "pass")
    out = []
    for line in body.splitlines():
        if not line.startswith("| ") or line.startswith("| case |"):
            continue
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        out.append(dict(zip(keys, cells, strict=False)))  # a short row is compared field by field
    return out


def _floor_of(tolerance: str) -> float:
    """The noise floor a row's tolerance text states (0 if none)."""
    if "floor " not in tolerance:
        return 0.0
    return float(tolerance.split("floor ", 1)[1].split(";")[0].split()[0])


def compare_markdown(doc_rows: list[dict], rows: list[Row]) -> list[str]:
    """The differences between a document's table (``read_markdown``) and the rows of a fresh run: every row there
    in the same order with the same case, resolution, nodes, steps, metric, tolerance and verdict, and its error
    within the noise of the row: the rounding of its 4 printed digits, or, for a row with a floor, the floor (a
    round-off error is different on another machine). Empty if the document is the run's table."""
    out = []
    if len(doc_rows) != len(rows):
        out.append(f"{len(doc_rows)} rows in the document, {len(rows)} in the run")
    for d, r in zip(doc_rows, rows, strict=False):  # a count mismatch is reported above
        where = f"{r.case} {r.resolution} {r.metric[:50]!r}"
        fresh = {"case": r.case, "model": r.model, "resolution": r.resolution, "nodes": str(r.nodes),
                 "steps": str(r.steps), "metric": r.metric, "tolerance": r.tolerance,
                 "pass": "yes" if r.passed else "NO"}
        for key, value in fresh.items():
            if d.get(key) != value:
                out.append(f"{where}: {key} {d.get(key)!r} in the document, {value!r} in the run")
        try:
            printed = float(d.get("error", "nan"))
        except ValueError:
            out.append(f"{where}: error {d.get('error')!r} is not a number")
            continue
        if math.isnan(r.error) or math.isnan(printed):
            if not (math.isnan(r.error) and math.isnan(printed)):
                out.append(f"{where}: error {printed} in the document, {r.error} in the run")
            continue
        digit = 10.0 ** (math.floor(math.log10(abs(r.error))) - 3) if r.error else 0.0
        noise = max(0.5 * digit * (1 + 1e-9), _floor_of(r.tolerance))
        if abs(printed - r.error) > noise:
            out.append(f"{where}: error {printed:.4g} in the document, {r.error:.4g} in the run")
    return out


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m debrisflow.verification",
                                description="run the verification table; write it as CSV and, optionally, Markdown")
    p.add_argument("--cases", default="", help="comma-separated case names (default: every case but the known "
                   f"failures, {', '.join(KNOWN_FAILURES)}, which run only when named)")
    p.add_argument("--csv", default="verification.csv", help="where to write the CSV table")
    p.add_argument("--markdown", default="", help="a Markdown file to write the table into (between its markers)")
    args = p.parse_args(argv)
    cases = args.cases.split(",") if args.cases else None
    rows = run_verification(cases=cases, csv_path=args.csv, progress=lambda line: print(line, flush=True))
    if args.markdown:
        write_markdown(rows, args.markdown)
    failed = [r for r in rows if not r.passed]
    print(f"\n{len(rows) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
