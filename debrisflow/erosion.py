"""Entrainment of bed material by Hungr's law (docs/model.md §7, thesis §5.2).

A moving node takes up bed material at the rate ``eR = Es h |v|`` (m/s of bed lowered) over its bed area
``m / h``, i.e. its volume grows as ``dm/dt = Es |v| m`` — so along its path ``s``, ``m = m0 exp(Es s)`` while
erodible depth remains (``Es = ln(Vf/V0) / l``, 1/m). The erodible depth is a raster (m, 0 outside the erosion
areas); a node draws on the grid cell whose centre is nearest, and never takes more than the cell still holds.
The entrained material joins at rest: the node's momentum is kept, ``v ← v m_old / m_new`` (the ``- v eR / h``
term of docs/model.md §3). In the two-phase model every node (solid and fluid) grows by the same fraction, so the
entrained material has the flow's porosity (the bed's porosity is taken equal to the flow's).

The node loop runs serially: two nodes over one cell must not both take its last centimetre. The bed the flow
sees is lowered by the eroded depth (``eroded`` raster, m, vertical); the chunk driver (``driver``) refreshes the
terrain's slope and curvature grids from it at every observation or snapshot time and every
``driver.BED_REFRESH_STEPS`` steps after one, so the slopes lag the erosion by at most that many steps — a
documented approximation that keeps the step loop free of grid-wide work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import InputError, check_finite_positive
from .records import Entrainment
from .sph import ALIVE, SPEED, VOL, VX, VY, X, Y
from .terrain import nearest_cell


@dataclass(frozen=True, eq=False)
class Erosion:
    """Erodible bed (docs/model.md §7).

    depth : erodible depth on the terrain grid (m, ≥ 0; NaN is read as 0), same shape and row order as
        ``Terrain.elevation``.
    rate : Hungr's entrainment rate ``Es`` (1/m, ≥ 0): a node's volume grows by the factor ``exp(Es s)`` over a
        path ``s`` of erodible bed.
    """

    depth: np.ndarray
    rate: float

    def __post_init__(self):
        d = np.asarray(self.depth, dtype=np.float64)
        if d.ndim != 2:
            raise InputError(f"erosion depth must be a 2-D grid, got shape {d.shape}")
        d = np.where(np.isnan(d), 0.0, d)
        if np.any(d < 0) or not np.all(np.isfinite(d)):
            raise InputError("erosion depth must be finite and >= 0 (m)")
        object.__setattr__(self, "depth", np.ascontiguousarray(d))
        object.__setattr__(self, "rate", check_finite_positive("erosion rate (Es, 1/m)", self.rate, allow_zero=True))


@kernel
def erode(nodes, n, dt, ero, bed):
    """Entrain over the drift of ``dt`` (s) at the half-step speed ``SPEED``: each live moving node grows by
    ``m (exp(Es |v| dt) - 1)`` (capped by the erodible depth left in its cell), its velocity scaled by
    ``m_old / m_new``; ``ero.eroded`` (m) books the lowering per cell. ``ero`` the erodible bed
    (``records.Entrainment``: depth, eroded, Hungr's rate Es), ``bed`` the terrain grid (``records.Bed``).
    Returns the entrained volume (m³); 0 at once when the bed does not erode (``ero.on`` False)."""
    if not ero.on:
        return 0.0
    depth = ero.erodible
    eroded = ero.eroded
    rate = ero.rate
    gx0 = bed.x0
    gy0 = bed.y0
    gdx = bed.dx
    gdy = bed.dy
    periodic_x = bed.periodic_x
    periodic_y = bed.periodic_y
    ny = depth.shape[0]
    nx = depth.shape[1]
    area = gdx * gdy
    total = 0.0
    for i in range(n):
        s = nodes[i, SPEED]
        if nodes[i, ALIVE] == 0.0 or s <= 0.0:
            continue
        ci, cj, inside = nearest_cell(nodes[i, X], nodes[i, Y], gx0, gy0, gdx, gdy, nx, ny, periodic_x, periodic_y)
        if not inside:
            continue
        left = depth[cj, ci] - eroded[cj, ci]
        if left <= 0.0:
            continue
        m = nodes[i, VOL]
        dv = m * math.expm1(rate * s * dt)  # exact growth over the distance s dt drifted
        if dv > left * area:
            dv = left * area
        eroded[cj, ci] += dv / area
        f = m / (m + dv)
        nodes[i, VOL] = m + dv
        nodes[i, VX] *= f
        nodes[i, VY] *= f
        nodes[i, SPEED] = s * f
        total += dv
    return total


def entrainment(erosion, terrain, grids: np.ndarray) -> tuple[Entrainment, np.ndarray, tuple | None]:
    """The erodible bed of a run (Python side): its kernel record (``records.Entrainment``; ``on`` False and
    (1, 1) grids without erosion), the bed grids the run samples — a copy when it erodes, for the bed lowers in
    this run only (the :class:`~debrisflow.Terrain` keeps its own) — and the bed's elevation and validity that the
    chunk driver refills the slopes from (``None`` without erosion)."""
    if erosion is None:
        return Entrainment(False, np.zeros((1, 1)), np.zeros((1, 1)), 0.0), grids, None
    if not isinstance(erosion, Erosion):
        raise InputError(f"erosion must be a debrisflow.Erosion, got {type(erosion).__name__}")
    if erosion.depth.shape != terrain.shape:
        raise InputError(f"erosion depth grid shape {erosion.depth.shape} differs from the terrain's "
                         f"{terrain.shape}")
    grids = grids.copy()
    bed = (grids[..., 0].copy(), grids[..., 6].copy())
    return Entrainment(True, erosion.depth, np.zeros(terrain.shape), float(erosion.rate)), grids, bed
