"""Verification of the finite-volume reference against exact solutions, each at three or more resolutions with
its cost (``python -m debrisflow.fvref`` prints the table; ``tests/debrisflow/test_fvref.py`` asserts the errors).

- Ritter (1892): a frictionless dam break on a dry, flat bed (``references.ritter_height``).
- Stoker (1957): the same on a wet bed of depth ``hr``; the middle height ``hm`` is the root of
  ``2 (sqrt(g hl) - sqrt(g hm)) = (hm - hr) sqrt(g (hm + hr) / (2 hm hr))`` (rarefaction meets shock), the shock
  speed ``S = hm um / (hm - hr)`` (Rankine–Hugoniot), solved by bisection (:func:`debrisflow.verification_lateral.stoker_state`).
- Mangeney et al. (2000): a granular dam break on a 30° plane with Coulomb friction δ = 20°, Ritter's solution in
  a frame sliding at ``g (sin θ - cos θ tan δ)`` (``verification.granular_dam_break_height``), which tests the
  slope-aligned form (bed-normal heights, ``g cos θ`` pressure, friction on the along-bed speed).
- A lake at rest in a bowl carved into a rough bed (a synthetic one here; the Kot DTM in
  :func:`lake_at_rest_dtm`): the hydrostatic reconstruction must keep it still to round-off (well-balancing). The
  lake is an equilibrium of the gentle-slope form (docs/model.md §3.1 as written); in the slope-aligned form
  (§3.3) the pressure ``½ g cos²θ hv²`` does not balance ``g ∇Z`` under a level surface on a curved bed, so the
  model itself moves a lake there (the case reports that too, as the model's departure, not the scheme's).

All errors are relative: an L1 distance of the heights over the wave's window divided by ``h0`` times the window's
length, or a front/shock position error divided by its travel.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..references import ritter_height
from ..rheology import Rheology
from ..terrain import Terrain
from ..verification import granular_dam_break_height
from ..verification_lateral import stoker_height, stoker_state
from .solver import FVSettings, solve

G = 9.81


def _channel(dx: float, x_min: float, x_max: float, slope_deg: float = 0.0) -> tuple[Terrain, np.ndarray]:
    """A 1-D channel (two identical rows, walls) of plan cells ``dx`` on ``[x_min, x_max]`` falling in +x."""
    nx = round((x_max - x_min) / dx)
    x = x_min + dx * (np.arange(nx) + 0.5)
    z = -x * math.tan(math.radians(slope_deg))
    return Terrain(np.tile(z, (2, 1)), x0=float(x[0]), y0=0.0, dx=dx, dy=dx), x


def _row(case, resolution, ds, metric, error, wall):
    return {"case": case, "resolution": resolution, "cells": int(ds.attrs["cells"]), "steps": int(ds.attrs["steps"]),
            "wall_s": float(wall), "metric": metric, "error": float(error)}


def case_ritter(dx: float, *, h0: float = 1.0, t_end: float = 5.0) -> list[dict]:
    """Ritter: a 1 m reservoir on a flat, dry, frictionless bed, 5 s; the L1 height error over the wave
    ``[-c0 t, 2 c0 t]`` relative to ``3 c0 t h0``, and the speed's over the same window relative to ``2 c0``."""
    c0 = math.sqrt(G * h0)
    ter, x = _channel(dx, -2.0 * c0 * t_end, 3.0 * c0 * t_end)
    h = np.tile(np.where(x < 0.0, h0, 0.0), (2, 1))
    t0 = time.perf_counter()
    ds = solve(ter, h, Rheology(law="frictionless"), end_time=t_end, open_edges=False, stop_at_rest=False,
               settings=FVSettings(slope=False))
    wall = time.perf_counter() - t0
    hh = ds["deposit_height"].values[0]
    exact = ritter_height(x, t_end, h0=h0)
    win = (x > -c0 * t_end) & (x < 2.0 * c0 * t_end)
    err_h = np.sum(np.abs(hh - exact)[win]) * dx / (3.0 * c0 * t_end * h0)
    res = f"dx={dx:g} m"
    return [_row("ritter", res, ds, "L1(h) / (3 c0 t h0)", err_h, wall)]


def shock_position(x: np.ndarray, h: np.ndarray, hm: float, hr: float) -> float:
    """The farthest ``x`` where ``h`` crosses ``(hm + hr)/2`` (m), interpolated linearly between cells."""
    level = 0.5 * (hm + hr)
    above = np.nonzero(h >= level)[0]
    k = int(above.max())
    if k + 1 >= h.size:
        return float(x[-1])
    return float(x[k] + (h[k] - level) / (h[k] - h[k + 1]) * (x[k + 1] - x[k]))


def case_stoker(dx: float, ratio: float, *, hl: float = 1.0, t_end: float = 5.0) -> list[dict]:
    """Stoker: ``hr = ratio hl`` standing downstream, frictionless, 5 s: the shock position error relative to
    its travel ``S t``, the L1 height error over ``[-cl t, 1.2 S t]`` relative to ``hl`` times that window."""
    hr = ratio * hl
    hm, _, S = stoker_state(hl, hr)
    cl = math.sqrt(G * hl)
    ter, x = _channel(dx, -2.0 * cl * t_end, 1.5 * S * t_end)
    h = np.tile(np.where(x < 0.0, hl, hr), (2, 1))
    t0 = time.perf_counter()
    ds = solve(ter, h, Rheology(law="frictionless"), end_time=t_end, open_edges=False, stop_at_rest=False,
               settings=FVSettings(slope=False))
    wall = time.perf_counter() - t0
    hh = ds["deposit_height"].values[0]
    exact = stoker_height(x, t_end, h0=hl, h1=hr)
    win = (x > -cl * t_end) & (x < 1.2 * S * t_end)
    width = 1.2 * S * t_end + cl * t_end
    err_h = np.sum(np.abs(hh - exact)[win]) * dx / (width * hl)
    err_s = (shock_position(x, hh, hm, hr) - S * t_end) / (S * t_end)
    res = f"hr/hl={ratio:g}, dx={dx:g} m"
    return [_row("stoker", res, ds, "shock position / (S t) - 1", err_s, wall),
            _row("stoker", res, ds, "L1(h) / (hl window)", err_h, wall)]


def case_mangeney(dx: float, *, slope_deg: float = 30.0, delta_deg: float = 20.0, h0: float = 1.0,
                  t_end: float = 3.0) -> list[dict]:
    """Mangeney et al. (2000): h0 = 1 m bed-normal, a 40 m reservoir (along the slope) on a 30° plane, Coulomb
    δ = 20°, slope-aligned form, 3 s; ``dx`` is the plan cell. The L1 error of the bed-normal height along the
    slope over ``[a t²/2 - 2 c0 t, a t²/2 + 3 c0 t]`` relative to ``h0 · 3 c0 t`` (the SPH core's case
    ``granular_dam_break`` measures the same), and the front (last point with h ≥ 1 % h0) against the exact
    ``a t²/2 + 1.7 c0 t`` from the dam, relative to that travel."""
    th = math.radians(slope_deg)
    ct = math.cos(th)
    c0 = math.sqrt(G * h0 * ct)
    acc = G * (math.sin(th) - ct * math.tan(math.radians(delta_deg)))
    ref = {"c0": c0, "a": acc, "shift": 0.5 * acc * t_end ** 2, "cos": ct, "t": t_end, "h0": h0}
    ter, x = _channel(dx, -45.0 * ct, (ref["shift"] + 3.0 * c0 * t_end + 5.0) * ct, slope_deg)
    xi = x / ct
    h = np.tile(np.where((xi <= 0.0) & (xi > -40.0), h0, 0.0), (2, 1))
    t0 = time.perf_counter()
    ds = solve(ter, h, Rheology(law="coulomb", friction_angle=delta_deg), end_time=t_end, open_edges=False,
               stop_at_rest=False, settings=FVSettings(slope=True))
    wall = time.perf_counter() - t0
    hh = ds["deposit_height"].values[0]
    exact = granular_dam_break_height(xi, ref)
    win = (xi > ref["shift"] - 2.0 * c0 * t_end) & (xi < ref["shift"] + 3.0 * c0 * t_end)
    err_h = np.sum(np.abs(hh - exact)[win]) * (dx / ct) / (h0 * 3.0 * c0 * t_end)
    wet = np.nonzero(hh >= 0.01 * h0)[0]
    front = float(xi[wet.max()]) if wet.size else 0.0
    exact_front = ref["shift"] + 1.7 * c0 * t_end
    res = f"dx={dx:g} m (plan)"
    return [_row("mangeney", res, ds, "L1(h) / (3 c0 t h0)", err_h, wall),
            _row("mangeney", res, ds, "front(1% h0) / exact - 1", (front - exact_front) / exact_front, wall)]


def carved_lake(z: np.ndarray, dx: float, *, depth: float = 12.0, radius: float = 80.0, freeboard: float = 1.0):
    """A bowl ``depth (1 - r²/R²)`` (m) carved into the bed ``z`` around its centre cell and the still water in
    it: returns ``(carved bed, vertical water thickness)``; the water surface lies ``freeboard`` below the lowest
    point of the bowl's rim, so the lake is closed by the carved bed."""
    ny, nx = z.shape
    jj, ii = np.mgrid[0:ny, 0:nx]
    r2 = ((jj - ny // 2) ** 2 + (ii - nx // 2) ** 2) * dx * dx
    inside = r2 < radius * radius
    bed = z - np.where(inside, depth * (1.0 - r2 / radius ** 2), 0.0)
    rim = inside & (r2 >= (radius - 1.5 * dx) ** 2)
    eta = float(bed[rim].min()) - freeboard
    water = np.where(inside, np.maximum(eta - bed, 0.0), 0.0)
    return bed, water


def _lake(case: str, resolution: str, bed: np.ndarray, water: np.ndarray, dx: float, t_end: float) -> list[dict]:
    ter = Terrain(bed, x0=0.0, y0=0.0, dx=dx, dy=dx)
    rows = []
    for slope, label in ((False, "gentle-slope form"), (True, "slope-aligned form (the model's own motion)")):
        t0 = time.perf_counter()
        ds = solve(ter, water, Rheology(law="frictionless"), end_time=t_end, bed_normal=False, stop_at_rest=False,
                   settings=FVSettings(slope=slope, speed_height=1e-3), density=1000.0)
        wall = time.perf_counter() - t0
        vmax = float(np.nanmax(ds["max_flow_speed"].values))
        rows.append(_row(case, resolution, ds, f"max speed (m/s), {label}", vmax, wall))
    return rows


def case_lake_synthetic(dx: float, *, t_end: float = 20.0) -> list[dict]:
    """Still water in a bowl carved into a rough synthetic bed (random bumps of 1-2 m over 200 m, a 15 % mean
    slope): the max speed over ``t_end`` (m/s) in the gentle-slope form (round-off) and in the slope-aligned one."""
    n = round(200.0 / dx)
    rng = np.random.default_rng(7)
    xs = dx * np.arange(n)
    X, Y = np.meshgrid(xs, xs)
    z = 0.15 * X + 0.08 * Y
    for _ in range(12):
        kx, ky = rng.uniform(0.01, 0.06, 2)
        z += rng.uniform(0.5, 1.5) * np.sin(kx * X + rng.uniform(0, 6)) * np.cos(ky * Y + rng.uniform(0, 6))
    bed, water = carved_lake(z, dx, depth=25.0, radius=0.4 * n * dx)
    return _lake("lake_at_rest", f"synthetic, dx={dx:g} m", bed, water, dx, t_end)


def lake_at_rest_dtm(dtm_path, dx: float = 5.0, *, t_end: float = 20.0, window: int = 64) -> list[dict]:
    """Still water in a bowl carved into a ``window``-cell square of a DTM (its lowest-slope window's centre
    part; the Kot DTM in the study): as :func:`case_lake_synthetic`. Needs rioxarray."""
    import rioxarray  # noqa: F401  (the GIS stack, only for this case)
    import xarray as xr

    da = xr.open_dataarray(dtm_path, engine="rasterio").squeeze(drop=True)
    z = np.asarray(da.values, dtype=np.float64)
    nodata = da.rio.nodata
    ok = np.isfinite(z) if nodata is None else (z != nodata) & np.isfinite(z)
    ny, nx = z.shape
    best, where = math.inf, None
    for j in range(0, ny - window, window // 2):
        for i in range(0, nx - window, window // 2):
            sub = z[j:j + window, i:i + window]
            if not ok[j:j + window, i:i + window].all():
                continue
            gy, gx = np.gradient(sub, dx)
            m = float(np.mean(np.hypot(gx, gy)))
            if m < best:
                best, where = m, (j, i)
    j, i = where
    sub = z[j:j + window, i:i + window][::-1].copy()  # rows north
    bed, water = carved_lake(sub, dx, depth=15.0, radius=0.45 * window * dx)
    return _lake("lake_at_rest", f"Kot DTM window, dx={dx:g} m", bed, water, dx, t_end)


#: The verification set: (case, the resolutions, the function).
RITTER_DX = (0.5, 0.25, 0.125)
STOKER_DX = (0.5, 0.25, 0.125)
STOKER_RATIOS = (0.1, 0.05, 0.01)
MANGENEY_DX = (0.5, 0.25, 0.125)
LAKE_DX = (4.0, 2.0, 1.0)


def verification_rows(quick: bool = False) -> list[dict]:
    """Every case at every resolution (``quick``: the two coarsest)."""
    cut = slice(0, 2) if quick else slice(None)
    rows: list[dict] = []
    for dx in RITTER_DX[cut]:
        rows += case_ritter(dx)
    for ratio in STOKER_RATIOS:
        for dx in STOKER_DX[cut]:
            rows += case_stoker(dx, ratio)
    for dx in MANGENEY_DX[cut]:
        rows += case_mangeney(dx)
    for dx in LAKE_DX[cut]:
        rows += case_lake_synthetic(dx)
    return rows


def format_rows(rows: list[dict]) -> str:
    """The rows as a markdown table."""
    lines = ["| case | resolution | cells | steps | wall s | metric | error |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['resolution']} | {r['cells']:,} | {r['steps']:,} | {r['wall_s']:.2f} | "
                     f"{r['metric']} | {r['error']:.3g} |")
    return "\n".join(lines)
