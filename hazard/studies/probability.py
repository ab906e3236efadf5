"""Probability-of-exceedance maps over the members of an uncertain ensemble.

For a hazard layer ``q`` (e.g. ``max_flow_height``, m) and a threshold ``q*``, the probability of exceedance at a
cell is the fraction of members whose map exceeds it there, ``P(q > q*) = (1/M) Σ_m [q_m > q*]``. A cell with no
value in a member (NaN: nodata, or never reached when a map leaves it NaN) counts as not exceeding.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import xarray as xr

#: Default thresholds: flow height (m) and impact pressure (kPa), the usual hazard-zoning breaks.
DEFAULT_THRESHOLDS = {"max_flow_height": (0.5, 1.0, 2.0), "max_impact_pressure": (10.0, 30.0, 100.0)}


def exceedance(stack: xr.DataArray, thresholds: Sequence[float], *, dim: str = "member") -> xr.DataArray:
    """Fraction of ``stack`` along ``dim`` strictly above each threshold.

    ``stack`` has ``dim`` plus the map dims (``y``, ``x``); the result has a ``threshold`` dim (in the layer's
    units, first) and the map dims, values in [0, 1], with ``units = "1"`` and a ``long_name`` naming the layer.
    """
    thresholds = np.asarray(list(thresholds), dtype=np.float64)
    if stack.sizes.get(dim, 0) == 0:
        raise ValueError(f"exceedance needs at least one member along {dim!r}")
    values = stack.values
    axis = stack.dims.index(dim)
    with np.errstate(invalid="ignore"):
        frac = np.stack([np.mean(np.nan_to_num(values, nan=-np.inf) > t, axis=axis) for t in thresholds])
    dims = ("threshold",) + tuple(d for d in stack.dims if d != dim)
    coords = {d: stack.coords[d] for d in dims[1:] if d in stack.coords}
    units = stack.attrs.get("units", "")
    name = stack.name or "layer"
    coords["threshold"] = ("threshold", thresholds, {"units": units, "long_name": f"threshold on {name}"})
    out = xr.DataArray(frac, dims=dims, coords=coords,
                       attrs={"units": "1", "long_name": f"probability that {name} exceeds the threshold",
                              "members": int(stack.sizes[dim])})
    for c, v in stack.coords.items():  # keep scalar coordinates such as spatial_ref (the CRS)
        if v.ndim == 0 and c not in out.coords:
            out = out.assign_coords({c: v})
    return out


def exceedance_maps(members: Iterable[xr.Dataset], thresholds: dict[str, Sequence[float]] | None = None
                    ) -> xr.Dataset:
    """Exceedance maps of several layers over members (datasets of hazard maps on one grid).

    ``members`` may be a generator: maps are counted one member at a time, so an ensemble's maps never need to
    be in memory together. ``thresholds`` maps a layer name to its thresholds (default
    :data:`DEFAULT_THRESHOLDS`). Returns a Dataset with one variable ``probability_<layer>`` per layer, dims
    ``(threshold_<layer>, y, x)``, values in [0, 1].
    """
    thresholds = {k: np.asarray(list(v), dtype=np.float64)
                  for k, v in dict(DEFAULT_THRESHOLDS if thresholds is None else thresholds).items()}
    counts: dict[str, np.ndarray] = {}
    first: xr.Dataset | None = None
    m = 0
    for ds in members:
        if first is None:
            first = ds
        for layer, ts in thresholds.items():
            v = np.nan_to_num(ds[layer].values, nan=-np.inf)
            hit = np.stack([v > t for t in ts]).astype(np.int64)
            counts[layer] = hit if layer not in counts else counts[layer] + hit
        m += 1
    if first is None:
        raise ValueError("exceedance_maps needs at least one member")
    out = {}
    for layer, ts in thresholds.items():
        template = first[layer]
        dim = f"threshold_{layer}"
        coords = {d: template.coords[d] for d in template.dims if d in template.coords}
        coords[dim] = (dim, ts, {"units": template.attrs.get("units", ""), "long_name": f"threshold on {layer}"})
        p = xr.DataArray(counts[layer] / m, dims=(dim,) + template.dims, coords=coords,
                         attrs={"units": "1", "long_name": f"probability that {layer} exceeds the threshold",
                                "members": m})
        for c, v in template.coords.items():  # scalar coordinates such as spatial_ref (the CRS)
            if v.ndim == 0 and c not in p.coords:
                p = p.assign_coords({c: v})
        out[f"probability_{layer}"] = p
    return xr.Dataset(out)


__all__ = ["exceedance", "exceedance_maps", "DEFAULT_THRESHOLDS"]
