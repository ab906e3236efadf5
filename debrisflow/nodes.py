"""SPH nodes: the user-facing node set, and the row layout the kernels use.

A :class:`NodeSet` is what a run starts from: plan positions (m), plan velocities (m/s), fictitious volumes
``m`` (m³, docs/model.md §8) and the bed-normal heights (m) the release prescribes at the nodes.

Inside a run the nodes live in one float64 array, one row per node, with the columns ``debrisflow.fields``
declares (``NODE_COLUMNS``: name, index, dtype, unit, meaning, levels, lifetime; listed in ``docs/fields.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, check_finite_positive
from .terrain import Terrain


@dataclass(frozen=True, eq=False)
class NodeSet:
    """Initial SPH nodes.

    x, y : plan positions (m). volume : fictitious volumes m (m³), > 0. height : bed-normal height at each
    node (m), > 0. vx, vy : plan velocities (m/s), zero by default. initial_ratio : optional per-node
    pore-pressure ratio ``Ru`` at release (-, 0..1.5; docs/model.md §5), overriding ``PorePressure.initial_ratio`` —
    for releases whose areas start differently saturated. rheology_index : optional per-node index (int ≥ 0)
    into ``Physics(rheologies=[...])``, for release areas of different basal laws or parameters. spacing : the
    node spacing ``s`` of the plan lattice the nodes stand on (m; ``from_thickness`` sets it), or ``None`` for
    nodes placed otherwise; a run's level choice takes its time-step scale from it (docs/model.md §2).
    """

    x: np.ndarray
    y: np.ndarray
    volume: np.ndarray
    height: np.ndarray
    vx: np.ndarray | None = None
    vy: np.ndarray | None = None
    initial_ratio: np.ndarray | None = None
    rheology_index: np.ndarray | None = None
    spacing: float | None = None

    def __post_init__(self):
        arrays = {}
        n = None
        for name in ("x", "y", "volume", "height", "vx", "vy", "initial_ratio"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.ascontiguousarray(a, dtype=np.float64).ravel()
            if n is None:
                n = a.size
            elif a.size != n:
                raise InputError(f"node arrays differ in length: {name} has {a.size}, x has {n}")
            if not np.all(np.isfinite(a)):
                raise InputError(f"node {name} has NaN or inf values")
            arrays[name] = a
        if n == 0:
            raise InputError("the node set is empty: the release has no node (is the release area empty?)")
        if np.any(arrays["volume"] <= 0):
            raise InputError("node volume must be > 0 (m3)")
        if np.any(arrays["height"] <= 0):
            raise InputError("node height must be > 0 (m); a release thickness <= 0 gives no flow")
        if "initial_ratio" in arrays and (np.any(arrays["initial_ratio"] < 0) or np.any(arrays["initial_ratio"] > 1.5)):
            raise InputError("node initial_ratio (Ru) must lie in [0, 1.5]")
        if self.rheology_index is not None:
            idx = np.asarray(self.rheology_index).ravel()
            if idx.size != n or not np.all(np.isfinite(idx)) or np.any(idx < 0) or np.any(idx != np.round(idx)):
                raise InputError(f"node rheology_index must hold {n} integers >= 0")
            object.__setattr__(self, "rheology_index", idx.astype(np.int64))
        if self.spacing is not None:
            object.__setattr__(self, "spacing", check_finite_positive("spacing (node spacing, m)", self.spacing))
        for name in ("vx", "vy"):
            if name not in arrays:
                arrays[name] = np.zeros(n)
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @property
    def count(self) -> int:
        return self.x.size

    @property
    def total_volume(self) -> float:
        return float(self.volume.sum())

    @classmethod
    def from_thickness(cls, terrain: Terrain, thickness, *, spacing: float, bounds=None,
                       lattice: str = "hexagonal") -> "NodeSet":
        """Nodes on a plan lattice of ``spacing`` (m) wherever the bed-normal ``thickness`` > 0.

        ``thickness`` is a callable ``f(x, y) -> h`` (m, arrays in, array out), or an array on the terrain grid
        (sampled at the nodes bilinearly). ``bounds`` = (xmin, xmax, ymin, ymax) limits the lattice (default:
        the terrain extent). ``lattice`` is ``hexagonal`` (default: rows ``spacing √3/2`` apart, every other
        row shifted by half a spacing — the arrangement SPH nodes settle into, so a layer at rest stays at rest;
        on a square lattice nodes slowly rearrange and a lake at rest starts to stir) or ``square``. In a
        periodic direction the lattice is stretched slightly to fit the period. A node's volume is its vertical
        thickness times its plan cell, ``m = h / cos θ · cell area``.
        """
        spacing = check_finite_positive("spacing (node spacing, m)", spacing)
        if lattice not in ("hexagonal", "square"):
            raise InputError(f"lattice must be 'hexagonal' or 'square', got {lattice!r}")
        xmin, xmax, ymin, ymax = bounds if bounds is not None else terrain.extent
        hexagonal = lattice == "hexagonal"
        row = lattice_row(spacing, lattice)
        nx = int(np.floor((xmax - xmin) / spacing))
        ny = int(np.floor((ymax - ymin) / row))
        if bounds is None and terrain.periodic[0]:
            nx = max(int(round((xmax - xmin) / spacing)), 1)
        if bounds is None and terrain.periodic[1]:
            ny = max(int(round((ymax - ymin) / row)), 2)
            ny += ny % 2 if hexagonal else 0  # whole pairs of shifted rows across the period
        if nx < 1 or ny < 1:
            raise InputError(f"spacing {spacing} m is larger than the seeding area {bounds}")
        ddx = (xmax - xmin) / nx if (bounds is None and terrain.periodic[0]) else spacing
        ddy = (ymax - ymin) / ny if (bounds is None and terrain.periodic[1]) else row
        xs = xmin + ddx * (np.arange(nx) + 0.5)
        ys = ymin + ddy * (np.arange(ny) + 0.5)
        X, Y = np.meshgrid(xs, ys)
        if hexagonal:
            X = X + 0.5 * ddx * (np.arange(ny)[:, None] % 2) - 0.25 * ddx
        X = X.ravel()
        Y = Y.ravel()
        cell_area = ddx * ddy
        if callable(thickness):
            h = np.asarray(thickness(X, Y), dtype=np.float64).ravel()
        else:
            grid = np.asarray(thickness, dtype=np.float64)
            if grid.shape != terrain.shape:
                raise InputError(f"thickness grid shape {grid.shape} differs from the terrain's {terrain.shape}")
            if np.any(grid < 0) or not np.all(np.isfinite(grid)):
                raise InputError("thickness grid must be finite and >= 0 (m)")
            t2 = Terrain(grid, x0=terrain.x0, y0=terrain.y0, dx=terrain.dx, dy=terrain.dy,
                         periodic=terrain.periodic)
            h = t2.sample(X, Y)["elevation"]
        if np.any(~np.isfinite(h)):
            raise InputError("thickness gave NaN or inf at some nodes")
        if np.any(h < 0):
            raise InputError("thickness must be >= 0 (m), got negative values")
        s = terrain.sample(X, Y)
        keep = (h > 0) & (s["valid"] > 0.5)
        if not keep.any():
            raise InputError("no node has a positive thickness on the terrain: the release is empty or off the DTM")
        cos = 1.0 / np.sqrt(1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2)
        vol = h / cos * cell_area
        return cls(x=X[keep], y=Y[keep], volume=vol[keep], height=h[keep], spacing=spacing)


def lattice_row(spacing: float, lattice: str = "hexagonal") -> float:
    """The distance between the rows of a plan lattice of node spacing ``spacing`` (m): ``s √3/2`` on the
    hexagonal lattice (every other row shifted by half a spacing), ``s`` on the square one."""
    return spacing * (np.sqrt(3.0) / 2.0 if lattice == "hexagonal" else 1.0)


def lattice_cell_area(spacing: float, lattice: str = "hexagonal") -> float:
    """The plan area one node of a lattice of node spacing ``spacing`` (m) stands for (m²): ``s² √3/2`` on the
    hexagonal lattice, ``s²`` on the square one (an unstretched lattice; ``NodeSet.from_thickness`` stretches it
    to fit a periodic direction)."""
    return spacing * spacing * np.sqrt(3.0) / 2.0 if lattice == "hexagonal" else spacing * spacing
