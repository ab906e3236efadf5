"""Footprints of a run's maps and how two footprints compare: the cells a map reaches, their Jaccard index, a
one-cell dilation, and a footprint as a polygon layer (docs/model.md §9.2). Used by the back-analysis and by any
study that compares two maps."""

from __future__ import annotations

import numpy as np

from ..common.errors import HazardInputError

#: Observation kinds: which map's footprint is compared with the polygon.
KINDS = {"affected": "max_flow_height", "deposit": "deposit_height"}


def footprint(maps, kind: str = "affected", threshold: float = 0.05) -> np.ndarray:
    """The cells (bool, DTM order) where the run's ``max_flow_height`` (``kind="deposit"``: ``deposit_height``)
    reaches ``threshold`` m."""
    return np.nan_to_num(np.asarray(maps[KINDS[kind]].values, dtype=float), nan=0.0) >= threshold


def jaccard(a: np.ndarray, b: np.ndarray) -> float:
    """``|a ∩ b| / |a ∪ b|`` of two boolean grids (1 for two empty ones)."""
    union = int(np.count_nonzero(a | b))
    return 1.0 if union == 0 else int(np.count_nonzero(a & b)) / union


def dilate(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one cell across each edge (4-neighbours)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def footprint_layer(maps, kind: str = "affected", threshold: float = 0.05):
    """The run's footprint (:func:`footprint`) as one polygon following the cell edges (a GeoDataFrame in the
    maps' CRS): a synthetic observation to test a fit against."""
    from ..scene.intensity import class_polygons

    codes = footprint(maps, kind, threshold).astype(np.uint8)
    gdf = class_polygons(codes, [kind], maps.rio.transform(recalc=True), maps.rio.crs, what="kind")
    if len(gdf) == 0:
        raise HazardInputError("maps", KINDS[kind], f"no cell reaches {threshold} m", "lower the threshold")
    return gdf


__all__ = ["KINDS", "dilate", "footprint", "footprint_layer", "jaccard"]
