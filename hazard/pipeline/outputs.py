"""What a hazard run leaves behind: :class:`HazardResult` and its files.

``write(out_dir)`` puts into ``out_dir``:

- ``hazard.nc`` — the maps of docs/model.md §9 on the DTM grid (CF-1.8, float32, deflated; CRS and transform through
  rioxarray, read back by a plain ``xr.open_dataset``: see :func:`hazard.inputs.grid.write_netcdf`);
- ``<map>.tif`` — one GeoTIFF per map, with the DTM's CRS and transform (float32, NaN as nodata), and its QGIS style
  ``<map>.qml`` (:mod:`hazard.pipeline.qgisstyle`: the quicklook's colours, the map's unit, "not reached" clear);
- ``checkpoints.nc`` — discharge and passed volume per checkpoint line over time (when there are checkpoints);
- ``measures.gpkg`` — the checkpoint lines, screens, dams, resistance areas and inflow lines with their results, as
  vector layers (when there are any), each with its QGIS style in the file's ``layer_styles``;
- ``summary.json`` — volumes, runout, peaks, model level, checkpoints, screens, dams, resistance areas, timing,
  versions, scene hash, and ``output_dir``, the absolute folder the files were written to;
- ``quicklook.png`` — hillshade, maximum flow height, release, inflow lines, resistance areas, screens, dams,
  checkpoints;
- ``snapshots.nc`` — flow height and speed rasters at the scene's snapshot times (when asked for);
- ``intensity_class.tif``, ``hazard_level.tif``, ``zones.gpkg`` — with a ``[zones]`` section, the intensity classes
  and hazard levels (:mod:`hazard.scene.intensity`), also as flag variables in ``hazard.nc`` and areas in
  ``summary.json``.

The output folder is checked before the run (:mod:`hazard.pipeline.outdir`): a run writes only into a folder it creates,
an empty one, or one holding its own earlier outputs (its marker file ``.debrisflow-output.json`` lists them); with
``overwrite`` also beside other files, which it never replaces. The files are written into a staging folder and moved
into place only when all are complete, so a failed or interrupted run leaves the earlier outputs intact.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import debrisflow

from ..common.store import jsonable
from ..inputs.grid import write_netcdf
from .outdir import OutputFolder, check_output_folder
from .qgisstyle import style_measures, write_map_styles

#: The hazard maps: name -> (units, long_name). The core's table (``debrisflow.MAP_OUTPUTS``) plus what the
#: scene adds (docs/model.md §9); every variable of ``hazard.nc`` is declared here, and a test checks it.
MAPS: dict[str, tuple[str, str]] = {name: (units, long_name)
                                    for name, (_, units, long_name, _) in debrisflow.MAP_OUTPUTS.items()}
MAPS.setdefault("erosion_depth", ("m", "depth of bed lowered by entrainment (docs/model.md §7)"))


@dataclass
class HazardResult:
    """The result of :func:`hazard.run_scene`.

    maps : ``xarray.Dataset`` on the DTM grid (dims ``y``, ``x``; the variables of :data:`MAPS`).
    summary : JSON-ready dict (see ``summary.json`` in docs/scenes.md).
    checkpoints : ``xarray.Dataset`` dims ``(checkpoint, time)`` (``None`` without checkpoint lines).
    snapshots : ``xarray.Dataset`` dims ``(time, y, x)`` of flow height and speed (``None`` unless asked for).
    prepared : the checked inputs (:class:`hazard.pipeline.prepare.PreparedScene`), for plots.
    simulation : the core's :class:`debrisflow.SimulationResult`.
    """

    maps: object
    summary: dict
    checkpoints: object = None
    snapshots: object = None
    prepared: object = None
    simulation: object = None

    def write(self, out_dir: str | os.PathLike | OutputFolder, *, geotiff: bool | None = None,
              quicklook: bool | None = None, overwrite: bool = False) -> Path:
        """Write every output into ``out_dir`` and return the folder.

        ``out_dir`` is checked first (:func:`hazard.pipeline.outdir.check_output_folder`: new, empty, or this program's
        own earlier outputs; ``overwrite`` allows other files beside them, never replacing them) unless it is an
        :class:`~hazard.pipeline.outdir.OutputFolder` checked already. The files appear only once all are written."""
        scene = self.prepared.scene if self.prepared is not None else None
        if geotiff is None:
            geotiff = scene.output.geotiff if scene is not None else True
        if quicklook is None:
            quicklook = scene.output.quicklook if scene is not None else True
        folder = out_dir if isinstance(out_dir, OutputFolder) else check_output_folder(
            out_dir, kind="run", outputs=output_files(self.maps.data_vars), overwrite=overwrite)
        tmp = folder.staging()
        try:
            zones = self.zones()
            maps = self.maps
            if zones is not None:
                from ..scene.intensity import add_flag_variables, zone_files

                maps = add_flag_variables(maps, zones)
            write_netcdf(maps, tmp / "hazard.nc")
            files = ["hazard.nc"]
            if geotiff:
                for name in self.maps.data_vars:
                    da = self.maps[name].astype(np.float32)
                    da = da.rio.write_nodata(np.float32(np.nan), encoded=False)
                    da.rio.to_raster(tmp / f"{name}.tif", compress="deflate")
                    files.append(f"{name}.tif")
                files += write_map_styles(self.maps, tmp, _arrival_threshold(self))
            if zones is not None:
                files += zone_files(zones, self.maps, tmp)
            if self.checkpoints is not None:
                write_netcdf(self.checkpoints, tmp / "checkpoints.nc")
                files.append("checkpoints.nc")
            if self.prepared is not None and (self.prepared.checkpoints or self.prepared.screen_polygons
                                              or self.prepared.dams or self.prepared.resistance_areas
                                              or self.prepared.inflow_lines):
                _write_measures(self, tmp / "measures.gpkg")
                style_measures(tmp / "measures.gpkg")
                files.append("measures.gpkg")
            if self.snapshots is not None:
                write_netcdf(self.snapshots, tmp / "snapshots.nc")
                files.append("snapshots.nc")
            if quicklook and self.prepared is not None:
                from .quicklook import quicklook as draw

                draw(self, tmp / "quicklook.png")
                files.append("quicklook.png")
            files.append("summary.json")
            summary = dict(self.summary, files=files, output_dir=str(folder.path))
            if zones is not None:
                summary["zones"] = zones.summary
            (tmp / "summary.json").write_text(json.dumps(jsonable(summary, finite=False), indent=2) + "\n")
            folder.commit(tmp, files)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            if folder.created and folder.path.is_dir() and not any(folder.path.iterdir()):
                folder.path.rmdir()  # the folder this call made, left empty
            raise
        self.summary["files"] = files
        self.summary["output_dir"] = str(folder.path)
        if zones is not None:
            self.summary["zones"] = zones.summary
        return folder.path

    def zones(self, table=None, *, return_period=None):
        """The intensity classes (and hazard levels) of these maps (:func:`hazard.scene.intensity.zones_of`): with
        ``table`` (a :class:`~hazard.scene.intensity.ClassTable` or a file) and ``return_period`` (years) as given, else
        as the scene's ``[zones]`` section asks; None when neither is given nor the scene has the section."""
        from ..scene.intensity import ClassTable, load_table, zones_of

        section = self.prepared.scene.zones if self.prepared is not None else None
        if table is None and return_period is None and section is None:
            return None
        if table is None:
            table = section.table if section is not None else None
        if return_period is None and section is not None:
            return_period = section.return_period
        if not isinstance(table, ClassTable):
            table = load_table(table)
        cached = getattr(self, "_zones", None)
        key = (table, return_period)
        if cached is not None and cached[0] == key:
            return cached[1]
        z = zones_of(self.maps, table, return_period=return_period)
        self._zones = (key, z)
        return z


def output_files(maps=None) -> tuple[str, ...]:
    """Every file name a run may write into its output folder (the GeoTIFFs of ``maps``, default :data:`MAPS`)."""
    names = list(maps if maps is not None else MAPS)
    from ..scene.intensity import ZONE_FILES

    return ("hazard.nc", "checkpoints.nc", "measures.gpkg", "snapshots.nc", "quicklook.png", "summary.json",
            *(f"{n}.tif" for n in names), *(f"{n}.qml" for n in names), *ZONE_FILES)


def _arrival_threshold(result: HazardResult) -> float:
    """The run's arrival threshold (m): where its maps count as reached."""
    if result.prepared is not None:
        return float(result.prepared.scene.run.arrival_threshold)
    return float(result.maps.attrs.get("arrival_threshold_m", 0.05))


def _write_measures(result: HazardResult, path: Path) -> None:
    """Checkpoint lines, screens and dams with their results as vector layers (for QGIS): layer ``checkpoints``
    (volume passed m³, ratio to released, peak speed m/s), layer ``screens`` (crossed and drained volume m³),
    layer ``dams`` (3-D lines, Z the crest elevation m; length m, crest height above ground m, flank slope °,
    raised volume m³), which a ``[dams]`` section reads back as the same crests; layer ``resistance`` (polygons;
    area m², DTM cells, coefficient c_res 1/m, effective height m), which a ``[resistance]`` section reads back with
    ``coefficient_attribute = "coefficient_per_m"``."""
    import geopandas as gpd
    import shapely

    p = result.prepared
    crs = p.grid.crs
    if p.checkpoints:
        rows = {c["name"]: c for c in result.summary.get("checkpoints", [])}
        gpd.GeoDataFrame(
            {"name": [cp.name for cp in p.checkpoints],
             "volume_passed_m3": [rows[cp.name]["volume_passed_m3"] for cp in p.checkpoints],
             "ratio_to_released": [rows[cp.name]["ratio_to_released"] for cp in p.checkpoints],
             "peak_speed_m_s": [rows[cp.name]["peak_speed_m_s"] for cp in p.checkpoints]},
            geometry=[shapely.LineString(cp.vertices) for cp in p.checkpoints], crs=crs,
        ).to_file(path, layer="checkpoints")
    if p.screen_polygons:
        screens = result.summary.get("screens", [])
        gpd.GeoDataFrame(
            {"name": [s["name"] for s in screens],
             "crossed_volume_m3": [s["crossed_volume_m3"] for s in screens],
             "drained_volume_m3": [np.nan if s["drained_volume_m3"] is None else s["drained_volume_m3"]
                                   for s in screens]},
            geometry=list(p.screen_polygons), crs=crs,
        ).to_file(path, layer="screens")
    if p.dams:
        rows = [d.summary() for d in p.dams]
        columns = ("name", "length_m", "crest_height_min_m", "crest_height_max_m", "slope_deg", "crest_width_m",
                   "volume_m3")
        gpd.GeoDataFrame({c: [r[c] for r in rows] for c in columns},
                         geometry=[d.crest_line() for d in p.dams], crs=crs).to_file(path, layer="dams")
    if p.resistance_areas:
        rows = [a.summary(p.resistance_height) for a in p.resistance_areas]
        columns = ("name", "area_m2", "cells", "coefficient_per_m")
        data = {c: [r[c] for r in rows] for c in columns}
        data["effective_height_m"] = [np.nan if r["effective_height_m"] is None else r["effective_height_m"]
                                      for r in rows]
        gpd.GeoDataFrame(data, geometry=[a.polygon for a in p.resistance_areas], crs=crs).to_file(
            path, layer="resistance")
    if p.inflow_lines:
        rows = [f.summary() for f in p.inflow_lines]
        columns = ("name", "width_m", "volume_m3", "peak_discharge_m3_s", "start_s", "end_s", "nodes")
        gpd.GeoDataFrame({c: [r[c] for r in rows] for c in columns},
                         geometry=[f.line for f in p.inflow_lines], crs=crs).to_file(path, layer="inflow")


def format_table(summary: dict) -> str:
    """The short result table the command line prints."""
    v = summary["volumes_m3"]
    p = summary["peaks"]
    r = summary["run"]
    rows = [
        ("model", f"{summary['model']['level']} ({summary['model']['reason']})"),
        ("nodes", f"{summary['nodes']['count']:,} nodes at {summary['nodes']['spacing_m']:.2f} m"),
        ("steps / simulated", f"{r['steps']:,} / {r['simulated_time_s']:.1f} s ({r['status']})"),
        ("wall time", f"{r['wall_time_s']:.1f} s"),
        ("released", f"{v['released']:,.0f} m³"
         + (f" (inflow {v['inflow']:,.0f} m³ of {v['inflow_planned']:,.0f} m³)" if "inflow" in v else "")),
        ("entrained", f"{v['entrained']:,.0f} m³"),
        ("drained", f"{v['drained']:,.0f} m³"),
        ("left the DTM", f"{v['left_terrain']:,.0f} m³"),
        ("final", f"{v['final']:,.0f} m³"),
        ("max flow height", f"{p['max_flow_height_m']:.2f} m"),
        ("max speed", f"{p['max_flow_speed_m_s']:.1f} m/s"),
        ("max impact pressure", f"{p['max_impact_pressure_kPa']:,.0f} kPa"),
        ("affected area", f"{p['affected_area_m2']:,.0f} m²"),
    ]
    run = summary.get("runout")
    if run:
        rows.append(("runout along path", f"{run['runout_m']:,.0f} m of {run['path_length_m']:,.0f} m"))
    for c in summary.get("checkpoints", []):
        text = (f"{c['volume_passed_m3']:,.0f} m³ passed ({100 * c['ratio_to_released']:.0f} % of released), "
                f"peak {c['peak_speed_m_s']:.1f} m/s")
        rows.append((f"checkpoint {c['name']}", text))
    for s in summary.get("screens", []):
        drained = s["drained_volume_m3"]
        rows.append((f"screen {s['name']}", f"{s['crossed_volume_m3']:,.0f} m³ crossed, drained "
                     + (f"{drained:,.0f} m³" if drained is not None else "n/a")))
    for d in summary.get("dams", []):
        low, high = f"{d['crest_height_min_m']:.1f}", f"{d['crest_height_max_m']:.1f}"
        rows.append((f"dam {d['name']}", f"{d['length_m']:,.0f} m, crest {low if low == high else low + '–' + high} m "
                     f"above ground, {d['volume_m3']:,.0f} m³ of raised bed"))
    for f in summary.get("inflow", []):
        rows.append((f"inflow {f['name']}", f"{f['volume_m3']:,.0f} m³, peak {f['peak_discharge_m3_s']:,.0f} m³/s "
                     f"over {f['start_s']:.0f}–{f['end_s']:.0f} s across {f['width_m']:.0f} m, {f['nodes']:,} nodes"))
    for a in summary.get("resistance", []):
        reach = "the whole flow" if a["effective_height_m"] is None else f"up to {a['effective_height_m']:g} m"
        rows.append((f"resistance {a['name']}", f"{a['area_m2']:,.0f} m², c_res {a['coefficient_per_m']:g} 1/m "
                     f"on {reach}"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {val}" for k, val in rows)


__all__ = ["MAPS", "HazardResult", "format_table", "output_files"]
