"""Scenes that differ from a prepared base scene only in their screens, dams and material parameters.

An ensemble runs one base scene many times with other screens, other dams and other friction, ``Ru`` or
permeability. Reading the DTM, checking the layers against it and seeding the release are the same every time, so
they are done once (:func:`hazard.prepare.prepare` on the base) and each scenario re-derives only what it changes:
its screen masks (rasterised on the base's grid), its material and its pore-pressure configuration, and for other
dams the raised bed (on the base's DTM as read: :func:`hazard.dams.prepare_dams`), the checkpoints' orientation on
it and the erodible depth under it. The release is reused when the raised bed leaves the terrain the release nodes
were seeded on exactly as it was (elevation, slopes and curvatures sampled at every node); a dam that reaches into
the release area is prepared in full. Anything else that differs (the DTM, the resistance areas, the release
geometry or thickness, the node spacing, erosion, checkpoints, the path line) falls back to a full
:func:`~hazard.prepare.prepare`, so the result is always what ``prepare(scene)`` would give.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .errors import HazardInputError

#: Sections whose content must equal the base's for its preparation to be reused.
REUSED_SECTIONS = ("dtm", "inflow", "dams", "resistance", "erosion", "checkpoints", "path")


def _same_value(a, b) -> bool:
    """Identical objects, or equal plain values (data objects — GeoDataFrames, DataArrays — by identity only)."""
    if a is b:
        return True
    plain = (str, int, float, bool, tuple, type(None))
    return isinstance(a, plain) and isinstance(b, plain) and type(a) is type(b) and a == b


def _same_section(a, b, ignore: tuple[str, ...] = ()) -> bool:
    if a is b:
        return True
    if a is None or b is None or type(a) is not type(b):
        return False
    return all(_same_value(getattr(a, f.name), getattr(b, f.name))
               for f in dataclasses.fields(a) if f.name not in ignore)


def reusable(base, scene, *, dams: bool = False) -> bool:
    """True when ``scene`` differs from ``base.scene`` (a PreparedScene's) only in screens, material, pore
    pressure, the release's ``pore_pressure_ratio`` and run/output keys that preparation does not use (and, with
    ``dams``, in its ``[dams]``)."""
    b = base.scene
    sections = tuple(s for s in REUSED_SECTIONS if not (dams and s == "dams"))
    return (all(_same_section(getattr(b, s), getattr(scene, s)) for s in sections)
            and _same_section(b.release, scene.release, ignore=("pore_pressure_ratio",))
            and _same_value(b.run.node_spacing, scene.run.node_spacing))


def prepare_variant(base, scene):
    """The :class:`~hazard.prepare.PreparedScene` of ``scene``, reusing ``base`` (the base scene's) where it can."""
    from .prepare import prepare
    from .scene import material_of, pore_pressure_of

    if reusable(base, scene):
        terrain = {}
    elif reusable(base, scene, dams=True):
        terrain = _dams(base, scene)
        if terrain is None:
            return prepare(scene)
    else:
        return prepare(scene)
    changes = dict(scene=scene, material=material_of(scene), pore_pressure=pore_pressure_of(scene),
                   **_screens(terrain.get("grid", base.grid), scene), **terrain)
    # Every field of the base that names its scene follows the new one (scene_hash goes into the outputs).
    names = {f.name for f in dataclasses.fields(base)}
    if "scene_hash" in names:
        changes["scene_hash"] = scene.hash()
    return dataclasses.replace(base, **changes)


def _screens(grid, scene) -> dict:
    """Screen masks and attributes on ``grid``, checked as :func:`hazard.prepare.prepare` checks them."""
    from .prepare import feature_names, source_name
    from .vectors import POLYGONS, attribute_values, check_inside, read_layer

    out = {"screen_labels": None, "screen_polygons": [], "screen_names": [], "screen_permeability": []}
    sc = scene.screens
    if sc is None:
        return out
    name = source_name(sc.path, "screens")
    gdf = read_layer(sc.path, layer=sc.layer, name=name, dtm_crs=grid.crs, kinds=POLYGONS, what="screen polygons",
                     section="[screens]")
    check_inside(gdf, grid, name=name, what="screen polygon", data_required=True)
    polygons = list(gdf.geometry.values)
    permeability = []
    if sc.permeability_attribute is not None:
        permeability = [float(v) for v in attribute_values(gdf, sc.permeability_attribute, name=name,
                                                            what="screen hydraulic conductivity", unit="m/s")]
    # all_touched, as prepare does: a screen a cell or two wide must not vanish between cell centres
    labels = grid.rasterize([(g, k + 1) for k, g in enumerate(polygons)], all_touched=True, dtype="int32")
    for k in range(len(polygons)):
        if not np.any(labels == k + 1):
            raise HazardInputError(name, f"feature {k} geometry", "screen covers no DTM cell",
                                   "draw it at least one cell wide")
    out.update(screen_labels=labels, screen_polygons=polygons, screen_names=feature_names(gdf, "name", "screen"),
               screen_permeability=permeability)
    return out


def ground_grid(prepared):
    """The grid of ``prepared`` with the DTM's own bed (no dam raised): the grid itself, or its terrain built again
    from the DTM as read (the same function on the same array as :meth:`hazard.grid.DtmGrid.open`, so the same
    terrain)."""
    if prepared.bed_raise is None:
        return prepared.grid
    from .dtm import terrain_from_dtm

    return dataclasses.replace(prepared.grid, terrain=terrain_from_dtm(prepared.grid.dtm)[0])


def _dams(base, scene) -> dict | None:
    """The fields of ``base`` that ``scene``'s other ``[dams]`` change — ``grid``, ``dams``, ``bed_raise``,
    ``checkpoints``, ``erodible_depth`` — as :func:`hazard.prepare.prepare` derives them; None when the release
    would be seeded otherwise (a dam on the terrain under its nodes) or a raster release, which then needs the full
    preparation."""
    import shapely

    from .checkpoints import orient_checkpoint
    from .dams import prepare_dams
    from .prepare import source_name

    if scene.release.thickness_raster is not None:
        return None
    ground = ground_grid(base)
    if scene.dams is None:
        dams, raised, grid = [], None, ground
    else:
        dams, raised = prepare_dams(scene.dams, ground, source_name(scene.dams.path, "dams"))
        grid = ground.with_raised_bed(raised)
    nodes = base.release.nodes
    before, after = base.grid.terrain.sample(nodes.x, nodes.y), grid.terrain.sample(nodes.x, nodes.y)
    if not all(np.array_equal(before[k], after[k]) for k in before):
        return None
    erodible = base.erodible_depth
    if erodible is not None:
        old = base.bed_raise if base.bed_raise is not None else np.zeros(grid.shape)
        new = raised if raised is not None else np.zeros(grid.shape)
        if np.any((old > 0) & ~(new > 0)):
            return None  # the depth under a dam taken away is not kept in the base
        if raised is not None:
            erodible = np.where(raised > 0, 0.0, erodible)  # a dam is built, not erodible debris (as prepare)
    checkpoints = [orient_checkpoint(c.name, shapely.LineString(c.vertices), base.path_line, grid.terrain)
                   for c in base.checkpoints]
    return {"grid": grid, "dams": dams, "bed_raise": raised, "erodible_depth": erodible, "checkpoints": checkpoints}


def run_variant(base, scene, progress: bool = False):
    """Run ``scene`` from the prepared ``base`` (what :func:`hazard.run_scene` does, without preparing again);
    returns its :class:`~hazard.outputs.HazardResult`."""
    from .run import run_prepared

    t0 = time.perf_counter()
    prepared = prepare_variant(base, scene)
    result = run_prepared(prepared, progress)
    result.summary["run"]["wall_time_s"] = time.perf_counter() - t0
    return result


__all__ = ["ground_grid", "prepare_variant", "run_variant", "reusable"]
