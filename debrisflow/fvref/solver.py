"""The finite-volume reference solver's Python API: :func:`solve` runs the one-phase equations of the SPH core
(docs/model.md §3.1, §3.3, §4.1–4.2) on the cells of a :class:`debrisflow.Terrain` with the kernels of
:mod:`debrisflow.fvref.kernels` and returns the maps as an ``xarray.Dataset``.

Verification code, not on the user's path: ``debrisflow.simulate`` never calls it. Its purpose is an answer of a
different kind (Eulerian cells, HLL fluxes, hydrostatic reconstruction) to the same equations, to judge the SPH
maps by (``python -m debrisflow.fvref`` prints its own verification table, :mod:`debrisflow.fvref.cases`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..errors import InputError
from ..rheology import Rheology
from ..terrain import Terrain
from . import kernels as K

#: Cells of margin around the wet cells' bounding box (the MUSCL stencil, one stage's spread and one spare).
MARGIN = 3


@dataclass(frozen=True)
class FVSettings:
    """Numerical settings of :func:`solve`.

    cfl : Courant number of a stage, ``dt = cfl / max((|u| + a)/dx + (|v| + a)/dy)``, ``a = sqrt(g cos²θ hv)``
        (≤ 0.5 keeps each forward-Euler stage positive). second_order : MUSCL (minmod) in space; else first order.
    slope : the slope-aligned form of the core (True) or the gentle-slope form (cos θ = 1, no metric, no
        curvature: the equations of docs/model.md §3.1 as written). h_dry : vertical thickness (m) below which a
        cell has no velocity. arrival : bed-normal height (m) that sets ``arrival_time``. speed_height :
        bed-normal height (m) from which a cell's speed enters ``max_flow_speed`` and the rest test. v_rest :
        the run stops when no such cell moves faster (m/s). chunk_steps : steps per call into the kernel loop.
    """

    cfl: float = 0.45
    second_order: bool = True
    slope: bool = True
    h_dry: float = 1e-6
    arrival: float = 0.05
    speed_height: float = 0.01
    v_rest: float = 0.01
    chunk_steps: int = 2000


def vertical_thickness(terrain: Terrain, bed_normal: np.ndarray) -> np.ndarray:
    """Vertical thickness ``hv = h / cos θ`` (m) of a bed-normal thickness ``h`` (m) on the terrain's cells
    (docs/model.md §1: a release thickness is bed-normal)."""
    g = terrain.surface_grids()
    return np.asarray(bed_normal, dtype=np.float64) * np.sqrt(1.0 + g[..., 1] ** 2 + g[..., 2] ** 2)


def _geometry(terrain: Terrain, slope: bool, open_edges: bool) -> np.ndarray:
    grids = terrain.surface_grids()
    ny, nx = grids.shape[:2]
    geo = np.zeros((K.NGEO, ny, nx))
    geo[K.GZ] = grids[..., 0]
    geo[K.GZX] = grids[..., 1]
    geo[K.GZY] = grids[..., 2]
    geo[K.GC2] = 1.0 / (1.0 + grids[..., 1] ** 2 + grids[..., 2] ** 2) if slope else 1.0
    geo[K.GZXX] = grids[..., 3]
    geo[K.GZXY] = grids[..., 4]
    geo[K.GZYY] = grids[..., 5]
    sink = grids[..., 6] < 0.5
    if open_edges:
        sink[0, :] = sink[-1, :] = True
        sink[:, 0] = sink[:, -1] = True
    geo[K.GSINK] = sink
    return np.ascontiguousarray(geo)


def solve(terrain: Terrain, thickness, rheology: Rheology, *, end_time: float, density: float = 2000.0,
          loading_density: float | None = None, velocity=None, bed_normal: bool = True, open_edges: bool = True,
          settings: FVSettings | None = None, gravity: float = 9.81, stop_at_rest: bool = True,
          snapshot_times=()) -> xr.Dataset:
    """Run the finite-volume reference from the thickness grid ``thickness`` (m, on the terrain's cells;
    bed-normal unless ``bed_normal=False``) and plan velocity ``velocity = (u, v)`` (m/s grids, default at rest)
    until ``end_time`` (s) or, with ``stop_at_rest``, until no cell thicker than ``settings.speed_height`` moves
    faster than ``settings.v_rest``.

    ``rheology`` the basal law (docs/model.md §4.1), ``density`` ρ and ``loading_density`` ρb (kg/m³; default ρ,
    a dry flow). ``open_edges``: the grid's outer ring and the nodata cells are sinks (their volume is reported
    as ``volume_left_m3``); else the edges are walls (the 1-D verification cases).

    Returns a Dataset on ``(y, x)`` cell centres: ``max_flow_height`` and ``deposit_height`` (bed-normal, m),
    ``max_flow_speed`` (along the bed, m/s), ``arrival_time`` (s, NaN where never reached), ``final_velocity_x``
    and ``final_velocity_y`` (plan, m/s), and ``snapshot_height`` at ``snapshot_times`` if any; attrs: steps,
    simulated time, wall time, the volumes and the settings."""
    s = settings or FVSettings()
    if not isinstance(terrain, Terrain):
        raise InputError("fvref.solve: terrain must be a debrisflow.Terrain")
    if any(terrain.periodic):
        raise InputError("fvref.solve: periodic terrains are not supported; give a closed or open grid")
    if not isinstance(rheology, Rheology):
        raise InputError("fvref.solve: rheology must be a debrisflow.Rheology")
    if not (0.0 < s.cfl <= 0.5):
        raise InputError(f"fvref.solve: cfl must lie in (0, 0.5], got {s.cfl}")
    if not (end_time > 0.0 and math.isfinite(end_time)):
        raise InputError(f"fvref.solve: end_time must be positive and finite, got {end_time}")
    ny, nx = terrain.shape
    h = np.asarray(thickness, dtype=np.float64)
    if h.shape != (ny, nx) or not np.all(np.isfinite(h)) or np.any(h < 0.0):
        raise InputError(f"fvref.solve: thickness must be a finite, non-negative ({ny}, {nx}) grid")
    geo = _geometry(terrain, s.slope, open_edges)
    hv = vertical_thickness(terrain, h) if (bed_normal and s.slope) else h.copy()
    hv[geo[K.GSINK] > 0.5] = 0.0
    U = np.zeros((3, ny, nx))
    U[0] = hv
    if velocity is not None:
        U[1] = hv * np.asarray(velocity[0], dtype=np.float64)
        U[2] = hv * np.asarray(velocity[1], dtype=np.float64)
    U1 = np.zeros_like(U)
    U2 = np.zeros_like(U)
    work = (np.zeros((4, ny, nx)), np.zeros((4, ny, nx)), np.zeros((4, ny, nx)), np.zeros((ny, nx), np.int8))
    rec = np.zeros((3, ny, nx))
    rec[K.RARR] = np.nan
    lost = np.zeros(1)
    row = rheology.kernel_args()
    p = K.FVParams(g=float(gravity), dx=terrain.dx, dy=terrain.dy, slope=1.0 if s.slope else 0.0, law=int(row[0]),
                   rh=np.array([row], dtype=np.float64), density=float(density),
                   loading_density=float(density if loading_density is None else loading_density),
                   h_dry=float(s.h_dry), cfl=float(s.cfl), arrival=float(s.arrival),
                   speed_height=float(s.speed_height), second_order=1 if s.second_order else 0)
    wet = np.nonzero(U[0] > 0.0)
    if wet[0].size == 0:
        raise InputError("fvref.solve: the thickness grid holds no flow on valid cells")
    box = np.array([max(wet[0].min() - MARGIN, 0), min(wet[0].max() + 1 + MARGIN, ny),
                    max(wet[1].min() - MARGIN, 0), min(wet[1].max() + 1 + MARGIN, nx)], dtype=np.int64)
    cell = terrain.dx * terrain.dy
    released = float(U[0].sum() * cell)
    stops = sorted(float(t) for t in snapshot_times if 0.0 < float(t) <= end_time)
    snaps = []
    t, steps, status = 0.0, 0, "end_time"
    cells_updated = 0
    t0 = time.perf_counter()
    targets = stops + [float(end_time)]
    k = 0
    while k < len(targets):
        target = targets[k]
        box_before = (box[1] - box[0]) * (box[3] - box[2])
        t, n, _, smax, _ = K.advance(U, U1, U2, geo, box, p, work, rec, lost, t, target,
                                           int(s.chunk_steps), MARGIN, float(s.v_rest) if stop_at_rest else -1.0)
        steps += n
        cells_updated += n * 0.5 * (box_before + (box[1] - box[0]) * (box[3] - box[2]))
        if not np.isfinite(t) or not np.all(np.isfinite(U[0, box[0]:box[1], box[2]:box[3]])):
            raise FloatingPointError(f"fvref.solve: non-finite state at t = {t:.3f} s after {steps} steps")
        at_rest = stop_at_rest and smax <= s.v_rest and n < s.chunk_steps and t < target - 1e-12
        if at_rest:
            status = "at_rest"
            break
        if t >= target - 1e-12:
            if k < len(stops):
                snaps.append(_bed_normal(U[0], geo, s.slope))
            k += 1
    wall = time.perf_counter() - t0
    c = np.sqrt(geo[K.GC2]) if s.slope else np.ones((ny, nx))
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(U[0] > s.h_dry, U[1] / np.maximum(U[0], 1e-300), 0.0)
        v = np.where(U[0] > s.h_dry, U[2] / np.maximum(U[0], 1e-300), 0.0)
    x = terrain.x0 + terrain.dx * np.arange(nx)
    y = terrain.y0 + terrain.dy * np.arange(ny)
    final_volume = float(U[0].sum() * cell)
    ds = xr.Dataset(
        {
            "max_flow_height": (("y", "x"), rec[K.RHMAX].copy(),
                                {"units": "m", "long_name": "max over time of the bed-normal flow height"}),
            "max_flow_speed": (("y", "x"), rec[K.RSMAX].copy(),
                               {"units": "m/s", "long_name": "max over time of the along-bed speed where the "
                                f"bed-normal height is at least {s.speed_height:g} m"}),
            "deposit_height": (("y", "x"), U[0] * c, {"units": "m", "long_name": "bed-normal height at the end"}),
            "arrival_time": (("y", "x"), rec[K.RARR].copy(),
                             {"units": "s", "long_name": f"first time the bed-normal height reaches {s.arrival:g} m"}),
            "final_velocity_x": (("y", "x"), u, {"units": "m/s", "long_name": "plan velocity x at the end"}),
            "final_velocity_y": (("y", "x"), v, {"units": "m/s", "long_name": "plan velocity y at the end"}),
        },
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
        attrs={
            "solver": "debrisflow.fvref: HLL + hydrostatic reconstruction, "
                      + ("MUSCL-minmod" if s.second_order else "first order") + ", SSP-RK2, implicit basal law",
            "form": "slope-aligned" if s.slope else "gentle-slope",
            "height_convention": "bed-normal",
            "status": status, "steps": int(steps), "simulated_time_s": float(t), "wall_time_s": float(wall),
            "cell_updates": float(cells_updated), "cells": int(nx * ny),
            "volume_released_m3": released, "volume_final_m3": final_volume,
            "volume_left_m3": float(lost[0]),
            "volume_balance_error_m3": released - final_volume - float(lost[0]),
            "cfl": s.cfl, "dx_m": terrain.dx, "dy_m": terrain.dy,
        },
    )
    if stops:
        ds["snapshot_height"] = (("time", "y", "x"), np.stack(snaps) if snaps else np.zeros((0, ny, nx)),
                                 {"units": "m", "long_name": "bed-normal height"})
        ds = ds.assign_coords(time=("time", np.asarray(stops[:len(snaps)]), {"units": "s"}))
    return ds


def _bed_normal(hv: np.ndarray, geo: np.ndarray, slope: bool) -> np.ndarray:
    return hv * np.sqrt(geo[K.GC2]) if slope else hv.copy()
