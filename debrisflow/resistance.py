"""Resistance areas: extra drag from obstacles standing in the flow — forest, buildings (docs/model.md §4.5).

Where a node stands in a resistance area the obstacles take a stress per unit bed area

    τ_res = ½ ρ c_res |v| v min(h, h_eff)

against its velocity ``v`` along the bed: a drag coefficient per area ``c_res`` (1/m; for stems of diameter d at
spacing s with a drag coefficient C_d, ``c_res = C_d d / s²``) acting on the part of the column the obstacles reach,
up to the effective height ``h_eff`` (m). This is the form of AvaFrame's com1DFA resistance force (AvaFrame
documentation, "com1DFA DFA-Kernel theory", section Resistance: ``F_res = -c_res ρ A h_eff |u| u``, ``h_eff =
min(h, h_res)``), whose coefficient has no ½ in it: AvaFrame's ``cResH`` is ``c_res / 2`` here. AvaFrame's
configuration (com1DFACfg.ini, "Resistance model") sets ``cResH = 0.01`` and calls it a development value still to be
calibrated; its equivalent here is ``c_res = 0.02`` 1/m, the default of the scene's ``[resistance] coefficient``.

Per unit mass the drag is the deceleration ``(c_res / 2) (min(h, h_eff) / h) |v|²``: it does not depend on the
density, so in the two-phase model it slows both phases alike. The half kick adds it to the basal law's implicit
speed update (``rheology.implicit_speed``, argument ``drag``), so it can stop a node but never reverse one, and it
sets no time-step limit. A node draws its coefficient from the terrain-grid cell whose centre is nearest (as erosion
and screens do); outside every area the coefficient is 0 and the step takes exactly the arithmetic of a run without
resistance.

Closed form (the verification): a uniform layer sliding on a flat, frictionless bed through a uniform area has
``dv/dt = -k v²`` with ``k = (c_res / 2) min(h, h_eff) / h``, so ``v(t) = v0 / (1 + k v0 t)`` and the distance
travelled is ``ln(1 + k v0 t) / k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import InputError
from .terrain import nearest_cell


@dataclass(frozen=True, eq=False)
class Resistance:
    """Resistance areas (docs/model.md §4.5).

    coefficient : drag coefficient per area ``c_res`` on the terrain grid (1/m, ≥ 0; 0 or NaN outside the areas),
        same shape and row order as ``Terrain.elevation``.
    effective_height : the height the obstacles reach, ``h_eff`` (m, > 0); the drag acts on ``min(h, h_eff)`` of
        the column. ``math.inf`` (the default): on the whole column.
    """

    coefficient: np.ndarray
    effective_height: float = math.inf

    def __post_init__(self):
        c = np.asarray(self.coefficient, dtype=np.float64)
        if c.ndim != 2:
            raise InputError(f"resistance coefficient must be a 2-D grid, got shape {c.shape}")
        c = np.where(np.isnan(c), 0.0, c)
        if not np.all(np.isfinite(c)) or np.any(c < 0):
            raise InputError("resistance coefficient must be finite and >= 0 (1/m)")
        object.__setattr__(self, "coefficient", np.ascontiguousarray(c))
        h = self.effective_height
        if isinstance(h, bool) or not isinstance(h, (int, float, np.floating, np.integer)) or math.isnan(h) or h <= 0:
            raise InputError(f"resistance effective_height must be > 0 (m) or inf, got {h!r}")
        object.__setattr__(self, "effective_height", float(h))

    def to_dict(self) -> dict:
        """What enters the run's attributes: the area covered (cells), the coefficient's range and h_eff."""
        inside = self.coefficient > 0
        return {"cells": int(inside.sum()),
                "coefficient_max_per_m": float(self.coefficient.max()) if inside.any() else 0.0,
                "effective_height_m": self.effective_height}


@kernel
def node_drag(nodes_x, nodes_y, h, coefficient, effective_height, gx0, gy0, gdx, gdy, periodic_x, periodic_y):
    """The drag factor ``k = (c_res / 2) min(h, h_eff) / h`` (1/m) of a node at plan ``(x, y)`` with bed-normal
    height ``h`` (m): the coefficient of the cell whose centre is nearest; 0 off the grid or outside the areas."""
    ny = coefficient.shape[0]
    nx = coefficient.shape[1]
    ci, cj, inside = nearest_cell(nodes_x, nodes_y, gx0, gy0, gdx, gdy, nx, ny, periodic_x, periodic_y)
    if not inside:
        return 0.0
    c = coefficient[cj, ci]
    if c <= 0.0 or h <= 0.0:
        return 0.0
    reach = h if h < effective_height else effective_height
    return 0.5 * c * reach / h


def resistance_areas(resistance, shape: tuple[int, int]) -> tuple[bool, float, np.ndarray]:
    """The resistance areas' fields of the kernels' ``records.Basal`` (Python side): ``(resistance_on,
    resistance_height, resistance_coefficient)``; without them ``False``, inf and a (1, 1) grid of 0, so the
    kernels see one type either way."""
    if resistance is None:
        return False, np.inf, np.zeros((1, 1))
    if not isinstance(resistance, Resistance):
        raise InputError(f"resistance must be a debrisflow.Resistance, got {type(resistance).__name__}")
    if resistance.coefficient.shape != shape:
        raise InputError(f"resistance coefficient grid shape {resistance.coefficient.shape} differs from the "
                         f"terrain's {shape}")
    return True, float(resistance.effective_height), resistance.coefficient


__all__ = ["Resistance", "node_drag", "resistance_areas"]
