"""Inflow hydrographs: material that enters the terrain across a line while the run goes on (docs/model.md §4.6).

A :class:`Hydrograph` is a discharge ``Q(t)`` (m³/s) over time (s), piecewise linear between its points (a
measured or designed series), or a design event from its volume and peak discharge
(:meth:`Hydrograph.design_event`, triangular by default). :meth:`Inflow.from_hydrograph` turns it into SPH nodes
that cross a straight line of width ``W`` on the terrain:

- **Rows.** The nodes enter in rows across the line, ``round(W / s)`` nodes a row at the node spacing ``s``
  (at least one). Row ``k`` carries exactly the volume that crossed the line over its interval ``[t_k, t_k+1]``,
  ``V_k = ∫ Q dt`` of the piecewise-linear series (a closed form per segment), split equally over the row's
  nodes; the intervals tile the hydrograph, so the rows together carry ``∫ Q dt`` to round-off. A row's entry
  time is the centroid of its volume in time, ``∫ t Q dt / V_k``: the time its middle is on the line.
- **Closure (critical flow).** Over its interval a row moves one spacing ``s`` (plan) downstream, at the speed
  and height of critical flow of its mean unit discharge ``q = V_k / (W Δt)`` in a rectangular section of width
  ``W``: ``u = (g cos θ q)^(1/3)`` along the bed, ``h = q / u = (q² / (g cos θ))^(1/3)`` bed-normal (Froude number
  1 with the model's bed-normal gravity ``g cos θ``). ``Δt`` is the interval that makes the plan distance
  ``u cos θ Δt`` equal ``s``: ``Δt² V(Δt) = s³ W / (g cos⁴ θ)``, whose left side grows with ``Δt``, so each
  interval has one solution (bisection). Critical flow because it is the one state a section passes a given
  discharge in without a basal law: the flow the line feeds then accelerates or slows to the slope's own normal
  flow downstream, as the channel below a control section does. ``θ`` is the bed's slope along the entry
  direction, averaged over the line (a channel's cross slope at its bottom is ignored).
- **Direction.** The line's normal, pointing down the mean bed gradient along the line; a line drawn along the
  fall line (more than 60° from across it) is refused.

Inside the compiled loop (``stepper.advance``) the node rows of the inflow wait after the live rows, sorted by entry
time; :func:`enter_rows` moves each into the live block once the run's time reaches its entry time, placed
``(t - t_entry) v`` downstream of the line so that the rows keep their spacing whatever the time step. The run's
``volume["released"]`` grows as they enter (``counters`` ``C_INFLOW_VOLUME``).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import InputError
from .fields import COUNTS, TOTALS
from .records import Feed
from .sph import FLUID, HV, ID, NCOL, PHASE, SOLID, VOL, VX, VY, X, Y
from .terrain import Terrain, place_node

C_INFLOW_NODES = COUNTS["C_INFLOW_NODES"].index
C_INFLOW_VOLUME = TOTALS["C_INFLOW_VOLUME"].index

#: Design-event shapes :meth:`Hydrograph.design_event` knows.
SHAPES = ("triangular", "rectangular")
#: Default rise time of the triangular design event, as a fraction of its duration: a steep front and a longer
#: recession, the shape of a debris-flow surge.
RISE_FRACTION = 0.25
MAX_ANGLE_DEG = 60.0  # largest angle between the line's normal and the mean downslope direction


@dataclass(frozen=True, eq=False)
class Hydrograph:
    """Discharge ``discharge`` (m³/s, ≥ 0) at times ``time`` (s, strictly increasing), linear in between and 0
    outside. ``name`` names the series in messages."""

    time: np.ndarray
    discharge: np.ndarray
    name: str = "hydrograph"

    def __post_init__(self):
        t = np.ascontiguousarray(self.time, dtype=np.float64).ravel()
        q = np.ascontiguousarray(self.discharge, dtype=np.float64).ravel()
        if t.size != q.size:
            raise InputError(f"{self.name}: time has {t.size} values, discharge {q.size}; give one discharge per time")
        if t.size < 2:
            raise InputError(f"{self.name}: needs at least two (time, discharge) points, got {t.size}")
        for label, a in (("time", t), ("discharge", q)):
            if not np.all(np.isfinite(a)):
                k = int(np.argmax(~np.isfinite(a)))
                raise InputError(f"{self.name}: {label} at point {k} is {a[k]}; give finite numbers")
        if t[0] < 0:
            raise InputError(f"{self.name}: time starts at {t[0]:g} s; the run starts at 0 s, give times >= 0")
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            raise InputError(f"{self.name}: time is not increasing at point {k + 1} ({t[k]:g} s, then {t[k + 1]:g} "
                             "s); give strictly increasing times")
        if np.any(q < 0):
            k = int(np.argmax(q < 0))
            raise InputError(f"{self.name}: discharge {q[k]:g} m3/s at t = {t[k]:g} s is negative; give Q >= 0")
        if not np.any(q > 0):
            raise InputError(f"{self.name}: discharge is 0 throughout; give the event's discharges (m3/s)")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "discharge", q)

    @classmethod
    def design_event(cls, volume: float, peak_discharge: float, *, shape: str = "triangular",
                     rise_time: float | None = None, start: float = 0.0, name: str = "design event") -> Hydrograph:
        """The design event of ``volume`` (m³) and peak discharge ``peak_discharge`` (m³/s) from ``start`` (s).

        ``triangular``: 0 at ``start``, the peak at ``start + rise_time``, 0 again at ``start + 2 V / Qp`` (the
        duration that holds the volume); ``rise_time`` defaults to ``RISE_FRACTION`` (a quarter) of the duration
        and must lie strictly between 0 and it. ``rectangular``: ``Qp`` over ``V / Qp`` (no rise time)."""
        for label, v in (("volume (m3)", volume), ("peak_discharge (m3/s)", peak_discharge)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: {label} must be a finite number > 0, got {v!r}")
        if not (math.isfinite(start) and start >= 0):
            raise InputError(f"{name}: start must be a finite time >= 0 (s), got {start!r}")
        if shape not in SHAPES:
            raise InputError(f"{name}: unknown shape {shape!r}; choose one of {list(SHAPES)}")
        if shape == "rectangular":
            if rise_time is not None:
                raise InputError(f"{name}: a rectangular event has no rise_time; remove it or use shape "
                                 "'triangular'")
            duration = volume / peak_discharge
            return cls(np.array([start, start + duration]), np.array([peak_discharge, peak_discharge]), name)
        duration = 2.0 * volume / peak_discharge
        rise = RISE_FRACTION * duration if rise_time is None else rise_time
        if not (math.isfinite(rise) and 0 < rise < duration):
            raise InputError(f"{name}: rise_time {rise:g} s does not fit the triangle: volume {volume:g} m3 at peak "
                             f"{peak_discharge:g} m3/s lasts 2 V / Qp = {duration:g} s; give a rise time in "
                             f"(0, {duration:g}) s, a larger volume or a smaller peak")
        return cls(np.array([start, start + rise, start + duration]), np.array([0.0, peak_discharge, 0.0]), name)

    @property
    def volume(self) -> float:
        """``∫ Q dt`` (m³), the trapezoid sum (exact for the piecewise-linear series)."""
        t, q = self.time, self.discharge
        return float(np.sum(0.5 * (q[1:] + q[:-1]) * np.diff(t)))

    @property
    def peak(self) -> float:
        return float(self.discharge.max())

    def moments(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``V(t) = ∫₀ᵗ Q dτ`` (m³) and ``M(t) = ∫₀ᵗ τ Q dτ`` (m³ s) at times ``t``, in closed form per segment."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        tk, q = self.time, self.discharge
        dt = np.diff(tk)
        slope = np.diff(q) / dt
        seg_v = q[:-1] * dt + 0.5 * slope * dt * dt
        seg_m = tk[:-1] * seg_v + 0.5 * q[:-1] * dt * dt + slope * dt ** 3 / 3.0
        cum_v = np.concatenate([[0.0], np.cumsum(seg_v)])
        cum_m = np.concatenate([[0.0], np.cumsum(seg_m)])
        tc = np.clip(t, tk[0], tk[-1])
        k = np.clip(np.searchsorted(tk, tc, side="right") - 1, 0, tk.size - 2)
        u = tc - tk[k]
        part_v = q[k] * u + 0.5 * slope[k] * u * u
        part_m = tk[k] * part_v + 0.5 * q[k] * u * u + slope[k] * u ** 3 / 3.0
        return cum_v[k] + part_v, cum_m[k] + part_m


def row_intervals(hydrograph: Hydrograph, spacing: float, width: float, g_eff: float) -> np.ndarray:
    """The rows' interval bounds ``t_0 < t_1 < ...`` (s) over the hydrograph: each interval solves
    ``Δt² (V(t+Δt) - V(t)) = s³ W / g_eff`` (module docstring), the last one ends at the series' end."""
    target = spacing ** 3 * width / g_eff
    t_end = float(hydrograph.time[-1])
    first = hydrograph.discharge > 0
    # from the first point whose discharge (or the next one's) is > 0: no empty rows before the event
    k0 = max(int(np.argmax(first)) - 1, 0)
    t = float(hydrograph.time[k0])
    bounds = [t]
    tk, qk = hydrograph.time.tolist(), hydrograph.discharge.tolist()
    cum = hydrograph.moments(hydrograph.time)[0].tolist()

    def v_of(s):  # V(s), scalar: the bisection calls it some forty times a row
        k = min(max(bisect.bisect_right(tk, s) - 1, 0), len(tk) - 2)
        u = min(max(s, tk[0]), tk[-1]) - tk[k]
        return cum[k] + qk[k] * u + 0.5 * (qk[k + 1] - qk[k]) / (tk[k + 1] - tk[k]) * u * u

    while t_end - t > 1e-12 * max(t_end, 1.0):
        v0 = v_of(t)
        span = t_end - t
        if span * span * (v_of(t_end) - v0) <= target:
            t = t_end
        else:
            lo, hi = 0.0, span
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if mid * mid * (v_of(t + mid) - v0) < target:
                    lo = mid
                else:
                    hi = mid
                if hi - lo <= 1e-10 * hi:
                    break
            t = t + hi
        bounds.append(t)
    return np.asarray(bounds)


@dataclass(frozen=True, eq=False)
class Inflow:
    """Nodes that enter during the run, sorted by entry time (docs/model.md §4.6).

    time : entry time of each node (s, non-decreasing). x, y : plan position on the entry line (m). vx, vy : plan
    velocity at entry (m/s). volume : node volume (m³, the mixture's). height : bed-normal height at entry (m).
    initial_ratio : pore-pressure ratio ``Ru`` of each node (-, 0..1.5; None: ``PorePressure.initial_ratio``).
    solid_fraction : solid volume fraction of each node in the two-phase model (-, in (0, 1); None: one minus the
    material's porosity). rheology_index : index into ``Physics(rheologies=[...])`` (None: 0).
    planned : ``∫ Q dt`` of the hydrographs (m³), what the nodes carry. lines : ``(x0, y0, x1, y1, width)`` of each
    entry line, for reports.
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    volume: np.ndarray
    height: np.ndarray
    initial_ratio: np.ndarray | None = None
    solid_fraction: np.ndarray | None = None
    rheology_index: np.ndarray | None = None
    planned: float = 0.0
    lines: tuple = ()

    def __post_init__(self):
        n = np.asarray(self.time).size
        for name in ("time", "x", "y", "vx", "vy", "volume", "height", "initial_ratio", "solid_fraction"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.ascontiguousarray(a, dtype=np.float64).ravel()
            if a.size != n:
                raise InputError(f"inflow arrays differ in length: {name} has {a.size}, time has {n}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"inflow {name} has NaN or inf values")
            object.__setattr__(self, name, a)
        if n == 0:
            raise InputError("the inflow has no node")
        if np.any(np.diff(self.time) < 0):
            raise InputError("inflow nodes must be sorted by entry time (Inflow.combine sorts them)")
        if self.time[0] < 0:
            raise InputError("inflow entry times must be >= 0 (s)")
        if np.any(self.volume <= 0) or np.any(self.height <= 0):
            raise InputError("inflow node volumes (m3) and heights (m) must be > 0")
        if self.initial_ratio is not None and (np.any(self.initial_ratio < 0) or np.any(self.initial_ratio > 1.5)):
            raise InputError("inflow initial_ratio (Ru) must lie in [0, 1.5]")
        if self.solid_fraction is not None and (np.any(self.solid_fraction <= 0) or np.any(self.solid_fraction >= 1)):
            raise InputError("inflow solid_fraction must lie in (0, 1)")
        if self.rheology_index is not None:
            idx = np.asarray(self.rheology_index).ravel()
            if idx.size != n or np.any(idx < 0) or np.any(idx != np.round(idx)):
                raise InputError(f"inflow rheology_index must hold {n} integers >= 0")
            object.__setattr__(self, "rheology_index", idx.astype(np.int64))

    @property
    def count(self) -> int:
        return int(self.time.size)

    @property
    def total_volume(self) -> float:
        return float(self.volume.sum())

    @classmethod
    def from_hydrograph(cls, terrain: Terrain, hydrograph: Hydrograph, start: tuple[float, float],
                        end: tuple[float, float], spacing: float, *, gravity: float = 9.81,
                        initial_ratio: float | None = None, solid_fraction: float | None = None,
                        rheology_index: int | None = None) -> Inflow:
        """The nodes of ``hydrograph`` entering across the straight line from ``start`` to ``end`` (plan m; its
        length is the section width ``W``) at node spacing ``spacing`` (m), by the rows and the critical-flow
        closure of the module docstring."""
        if not isinstance(hydrograph, Hydrograph):
            raise InputError(f"hydrograph must be a debrisflow.inflow.Hydrograph, got {type(hydrograph).__name__}")
        spacing = float(spacing)
        if not (math.isfinite(spacing) and spacing > 0):
            raise InputError(f"inflow node spacing must be > 0 (m), got {spacing}")
        x0, y0 = map(float, start)
        x1, y1 = map(float, end)
        width = math.hypot(x1 - x0, y1 - y0)
        name = hydrograph.name
        if not width > 0:
            raise InputError(f"{name}: the entry line has no length; give two distinct end points")
        across = max(1, int(round(width / spacing)))
        f = (np.arange(across) + 0.5) / across
        px = x0 + f * (x1 - x0)
        py = y0 + f * (y1 - y0)
        s = terrain.sample(px, py)
        if np.any(s["valid"] < 0.5):
            k = int(np.argmax(s["valid"] < 0.5))
            raise InputError(f"{name}: the entry line leaves the terrain or crosses nodata (at x = {px[k]:.2f}, "
                             f"y = {py[k]:.2f} m); draw it inside the DTM")
        gx, gy = float(s["dzdx"].mean()), float(s["dzdy"].mean())
        grad = math.hypot(gx, gy)
        nx, ny = -(y1 - y0) / width, (x1 - x0) / width
        if grad == 0.0:
            raise InputError(f"{name}: the bed is flat along the entry line, so it has no downslope direction; "
                             "draw the line across a sloping channel")
        if nx * gx + ny * gy > 0:
            nx, ny = -nx, -ny
        cos_angle = -(nx * gx + ny * gy) / grad
        if cos_angle < math.cos(math.radians(MAX_ANGLE_DEG)):
            raise InputError(f"{name}: the entry line runs along the slope (its normal is "
                             f"{math.degrees(math.acos(min(cos_angle, 1.0))):.0f}° from the downslope direction, "
                             f"more than {MAX_ANGLE_DEG:.0f}°); draw it across the channel")
        tan_theta = -(nx * gx + ny * gy)
        cos_theta = 1.0 / math.sqrt(1.0 + tan_theta * tan_theta)
        g_eff = gravity * cos_theta ** 4
        bounds = row_intervals(hydrograph, spacing, width, g_eff)
        v, m = hydrograph.moments(bounds)
        vol = np.diff(v)
        keep = vol > 0
        t_lo, t_hi = bounds[:-1][keep], bounds[1:][keep]
        vol = vol[keep]
        centre = np.diff(m)[keep] / vol
        centre = np.clip(centre, t_lo, t_hi)
        # the mean unit discharge's critical flow; the plan speed that covers s in the interval
        q = vol / (width * (t_hi - t_lo))
        u = (gravity * cos_theta * q) ** (1.0 / 3.0)  # along the bed
        h = q / u  # bed-normal
        plan = u * cos_theta
        rows = vol.size
        node_vol = np.repeat(vol / across, across)
        n = node_vol.size
        time = np.repeat(centre, across)
        out = cls(time=time, x=np.tile(px, rows), y=np.tile(py, rows), vx=np.repeat(plan * nx, across),
                  vy=np.repeat(plan * ny, across), volume=node_vol, height=np.repeat(h, across),
                  initial_ratio=None if initial_ratio is None else np.full(n, float(initial_ratio)),
                  solid_fraction=None if solid_fraction is None else np.full(n, float(solid_fraction)),
                  rheology_index=None if rheology_index is None else np.full(n, int(rheology_index)),
                  planned=hydrograph.volume, lines=((x0, y0, x1, y1, width),))
        return out

    @classmethod
    def combine(cls, parts: list[Inflow]) -> Inflow:
        """Several inflows as one, sorted by entry time (stable: rows of one line stay together). A per-node
        field given by some parts only is filled with the default where missing (Ru: NaN, taken as
        ``PorePressure.initial_ratio``; solid fraction: NaN, one minus the porosity; rheology index: 0)."""
        parts = list(parts)
        if not parts:
            raise InputError("no inflow to combine")
        if len(parts) == 1:
            return parts[0]
        time = np.concatenate([p.time for p in parts])
        order = np.argsort(time, kind="stable")

        def cat(name, fill):
            if all(getattr(p, name) is None for p in parts):
                return None
            return np.concatenate([getattr(p, name) if getattr(p, name) is not None else np.full(p.count, fill)
                                   for p in parts])[order]

        ru = cat("initial_ratio", np.nan)
        sf = cat("solid_fraction", np.nan)
        out = cls.__new__(cls)
        fields = dict(time=time[order], x=np.concatenate([p.x for p in parts])[order],
                      y=np.concatenate([p.y for p in parts])[order], vx=np.concatenate([p.vx for p in parts])[order],
                      vy=np.concatenate([p.vy for p in parts])[order],
                      volume=np.concatenate([p.volume for p in parts])[order],
                      height=np.concatenate([p.height for p in parts])[order], initial_ratio=ru, solid_fraction=sf,
                      rheology_index=cat("rheology_index", 0), planned=float(sum(p.planned for p in parts)),
                      lines=tuple(line for p in parts for line in p.lines))
        # NaN marks "the default" in a combined set; the per-part checks have already run
        for k, v in fields.items():
            object.__setattr__(out, k, v)
        return out


@kernel
def enter_rows(nodes, n, t, feed, counters, bed, cols, sample):
    """Move the waiting inflow rows whose entry time is ``<= t`` into the live block ``nodes[:n]``: row ``p``
    (``p >= n``, the next waiting one, ``first + counters.counts[C_INFLOW_NODES]``) is copied to row ``n`` with its pore
    column and column coefficients, and placed ``(t - entry[p]) v`` downstream of its entry point (terrain
    resampled there; it stays on the line if that point is off the terrain). ``feed`` the rows' entry times and
    first row, ``bed`` the terrain, ``cols`` the pore-pressure columns (``records.Feed``, ``records.Bed``,
    ``records.Columns``). Returns the new ``n``."""
    entry = feed.entry
    first = feed.first
    pwp = cols.on
    dp = cols.dp
    col = cols.col
    total = nodes.shape[0]
    p = first + counters.counts[C_INFLOW_NODES]
    while p < total and entry[p] <= t:
        if p != n:
            for c in range(NCOL):
                nodes[n, c] = nodes[p, c]
            if pwp:
                for z in range(dp.shape[1]):
                    dp[n, z] = dp[p, z]
                for r in range(col.shape[0]):
                    col[r, n] = col[r, p]
        lag = t - entry[p]
        if lag > 0.0:
            # off the terrain there, it stays on the line
            place_node(nodes, n, nodes[n, X] + lag * nodes[n, VX], nodes[n, Y] + lag * nodes[n, VY], bed, sample)
        counters.totals[C_INFLOW_VOLUME] += nodes[n, VOL]
        n += 1
        p += 1
    counters.counts[C_INFLOW_NODES] = p - first
    return n


def next_entry(entry, first, counters) -> float:
    """The entry time of the next waiting row (s), +inf when none waits (Python side)."""
    p = first + counters.counts[C_INFLOW_NODES]
    return float(entry[p]) if p < entry.size else math.inf


def with_inflow(nodes, inflow):
    """One node set of the block release's nodes and then the inflow's (at their entry points), for the rows
    (Python side)."""
    from .nodes import NodeSet

    if inflow is None:
        return nodes
    parts = ([nodes] if nodes is not None else []) + [inflow]
    return NodeSet(x=np.concatenate([p.x for p in parts]), y=np.concatenate([p.y for p in parts]),
                   volume=np.concatenate([p.volume for p in parts]), height=np.concatenate([p.height for p in parts]),
                   vx=np.concatenate([p.vx for p in parts]), vy=np.concatenate([p.vy for p in parts]))


def solid_fraction(inflow, porosity: float) -> np.ndarray:
    """Each inflow node's solid fraction: its own, or one minus the material's porosity (NaN or unset)."""
    default = 1.0 - porosity
    if inflow.solid_fraction is None:
        return np.full(inflow.count, default)
    return np.where(np.isnan(inflow.solid_fraction), default, inflow.solid_fraction)


def split_inflow(rows: np.ndarray, inflow, porosity: float, first_id: int) -> np.ndarray:
    """Two-phase rows of the inflow's mixture rows: each node's solid row then its fluid row, side by side (both
    enter at the node's entry time), with the volumes and heights of the node's solid fraction; ids from
    ``first_id`` on (Python side)."""
    if rows.shape[0] == 0:
        return rows
    sf = solid_fraction(inflow, porosity)
    out = np.repeat(rows, 2, axis=0)
    out[0::2, PHASE] = SOLID
    out[1::2, PHASE] = FLUID
    for c in (VOL, HV):
        out[0::2, c] *= sf
        out[1::2, c] *= 1.0 - sf
    out[:, ID] = first_id + np.arange(out.shape[0])
    return out


def feed_rows(entry: np.ndarray, first: int) -> Feed:
    """The inflow's kernel record (``records.Feed``): the entry time per row (s; 0 for the live block) and the
    first inflow row (Python side)."""
    return Feed(entry, int(first))


__all__ = ["Hydrograph", "Inflow", "SHAPES", "RISE_FRACTION", "row_intervals", "enter_rows", "with_inflow",
           "solid_fraction", "split_inflow", "feed_rows"]
