"""``debrisflow zones``: intensity classes and hazard zones of outputs already written (:mod:`hazard.scene.intensity`
classifies; this module reads and writes the folders).

- one run's folder (``run``/``demo`` output): its ``hazard.nc`` classified, the zone files added to the folder
  (``intensity_class.tif``, ``zones.gpkg``, the flag variables in ``hazard.nc``, ``zones`` in ``summary.json``),
  with ``--return-period T`` also the hazard levels of that scenario;
- several runs with one return period each (``--return-period 30 100 300``): each folder gets its own zones, and
  the hazard levels of all of them together (each cell keeps its highest level) go to a new folder ``--out``;
- an ensemble's store (``debrisflow ensemble --out``): per placement, the probability over its members that the
  intensity reaches each class, and the class reached with at least ``--confidence`` of the members (default 0.5:
  the median member's class), written to ``zones.nc``, ``zones/<placement>_intensity_class.tif``, ``zones.gpkg``
  (one layer per placement) and ``zones.json``.

Exit codes as the other commands: 2 for bad input (a folder without this program's outputs, a bad class table),
with the file, the field and the fix.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import textwrap
from pathlib import Path

import numpy as np

from ..common.errors import HazardInputError
from ..common.qml import style_zones
from ..scene.intensity import (
    NODATA,
    ZONE_FILES,
    ClassTable,
    Zones,
    add_flag_variables,
    cell_area,
    class_areas,
    class_polygons,
    combine,
    format_areas,
    load_table,
    write_class_raster,
    zone_files,
    zones_of,
)

HELP = "intensity classes and hazard zones of a run's (or an ensemble's) maps"
#: What the command writes into an ensemble store.
ENSEMBLE_FILES = ("zones.nc", "zones.gpkg", "zones.json", "zones")
#: What it writes into the ``--out`` folder of several runs combined.
COMBINED_FILES = ("hazard_level.tif", "hazard_level.tif.aux.xml", "hazard_level.qml", "intensity_class.tif",
                  "intensity_class.tif.aux.xml", "intensity_class.qml", "zones.gpkg", "zones.nc", "zones.json")


def _folder_kind(folder: Path) -> str:
    """``"run"`` or ``"ensemble"`` for a folder holding this program's outputs, else the error saying so."""
    from ..pipeline.outdir import read_marker

    marker = read_marker(folder) if folder.is_dir() else None
    if marker is not None and marker.get("kind") == "ensemble" and (folder / "index.json").is_file():
        return "ensemble"
    if marker is not None and marker.get("kind", "run") == "run" and (folder / "hazard.nc").is_file():
        return "run"
    raise HazardInputError(folder, "OUT_DIR", "is not the output folder of a debrisflow run or ensemble (no "
                           "marker .debrisflow-output.json with hazard.nc or index.json)",
                           "give a folder that `debrisflow run`, `demo` or `ensemble` wrote")


def _read_maps(folder: Path):
    import xarray as xr

    with xr.open_dataset(folder / "hazard.nc", decode_coords="all") as ds:
        maps = ds.load()
    return maps.drop_vars([v for v in ("intensity_class", "hazard_level") if v in maps])


def written_line(z: Zones, redrawn: bool) -> str:
    """The last line ``debrisflow zones`` prints on a run's folder."""
    written = "intensity_class.tif" + (", hazard_level.tif" if z.hazard is not None else "")
    return (f"written: {written}, zones.gpkg (and their QGIS styles, .qml); hazard.nc and summary.json updated"
            + (", quicklook.png redrawn with the zones" if redrawn else ""))


def _quicklook_with_zones(summary: dict, maps, z: Zones, target: Path) -> bool:
    """Redraw a run's ``quicklook.png`` with the panels of ``z`` into ``target``. It needs the run's scene again
    (the release, screens and lines it draws): False, and nothing drawn, when the scene file is gone or has
    changed since the run (its hash differs from the summary's)."""
    import math

    from ..pipeline.outputs import HazardResult
    from ..pipeline.prepare import prepare
    from ..pipeline.quicklook import quicklook
    from ..scene.scene import Scene

    path = summary.get("scene")
    if not path or not Path(path).is_file():
        return False
    try:
        scene = Scene.from_toml(path)
        run = summary.get("scene_content", {}).get("run", {})
        scene = scene.replace(**{f"run_{k}": run[k] for k in ("node_spacing", "end_time") if k in run})
        if scene.hash() != summary.get("scene_hash"):
            return False
        p = prepare(scene, memory_limit=math.inf)
    except HazardInputError:
        return False
    quicklook(HazardResult(maps=maps, summary=summary, checkpoints=None, snapshots=None, prepared=p,
                           simulation=None), target, zones=z)
    return True


def write_run_zones(run_dir, table: ClassTable | None = None, *, return_period: float | None = None) -> Zones:
    """Classify the maps of a run's output folder and add the zones to it (replacing those of an earlier call):
    the class rasters, ``zones.gpkg``, the flag variables in ``hazard.nc``, ``zones`` in ``summary.json``. The
    files appear only once all are written."""
    from ..inputs.grid import write_netcdf
    from ..pipeline.outdir import OutputFolder, read_marker

    folder = Path(run_dir).expanduser().resolve()
    if _folder_kind(folder) != "run":
        raise HazardInputError(folder, "OUT_DIR", "is an ensemble store, not a run's folder",
                               "use write_ensemble_zones for an ensemble")
    maps = _read_maps(folder)
    z = zones_of(maps, table, return_period=return_period)
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    own = list(read_marker(folder).get("files", []))
    out = OutputFolder(folder, "run", created=False, own_files=own)
    with out.staged() as tmp:
        files = zone_files(z, maps, tmp)
        if "quicklook.png" in own and _quicklook_with_zones(summary, maps, z, tmp / "quicklook.png"):
            files.append("quicklook.png")
            z.quicklook_redrawn = True  # for the command's last line (not part of the zones' summary)
        write_netcdf(add_flag_variables(maps, z), tmp / "hazard.nc")
        stale = [f for f in ZONE_FILES if f not in files]
        summary["zones"] = z.summary
        summary["files"] = sorted((set(summary.get("files", [])) - set(stale)) | set(files))
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        out.add(tmp, files + ["hazard.nc", "summary.json"], remove=stale)
    return z


def write_combined_zones(run_dirs, return_periods, out_dir, table: ClassTable | None = None, *,
                         overwrite: bool = False) -> Zones:
    """Each run's zones with its return period (years) written into its folder, and the hazard levels of all
    together (each cell its highest level; the highest intensity class) into ``out_dir``: ``hazard_level.tif``,
    ``intensity_class.tif``, ``zones.gpkg``, ``zones.nc`` and ``zones.json``. The runs must share one grid."""
    from ..inputs.grid import write_netcdf
    from ..pipeline.outdir import check_output_folder

    if len(run_dirs) != len(return_periods):
        raise HazardInputError("command line", "--return-period", f"{len(return_periods)} return period(s) for "
                               f"{len(run_dirs)} folders", "give one return period (years) per folder, in order")
    table = load_table(None) if table is None else table
    folder = check_output_folder(out_dir, kind="zones", outputs=COMBINED_FILES, overwrite=overwrite)
    zones, grids = [], []
    for d, t in zip(run_dirs, return_periods, strict=True):
        zones.append(write_run_zones(d, table, return_period=t))
        grids.append(_read_maps(Path(d).expanduser().resolve()))
    first = grids[0]
    for d, g in zip(run_dirs[1:], grids[1:], strict=True):
        if g.sizes != first.sizes or not (np.array_equal(g.x, first.x) and np.array_equal(g.y, first.y)):
            raise HazardInputError(d, "hazard.nc", "is on another grid than the first folder's",
                                   "combine runs of scenes on the same DTM")
    z = combine(zones, return_periods)
    cell = cell_area(first)
    z.summary = {**zones[0].summary, "runs": [str(Path(d).resolve()) for d in run_dirs],
                 "return_periods_a": [float(t) for t in return_periods],
                 "probability_classes": [table.probability_names[table.probability_class(t)]
                                         for t in return_periods],
                 "intensity_area_m2": class_areas(z.intensity, [c.name for c in table.classes], cell),
                 "hazard_area_m2": class_areas(z.hazard, [lv.name for lv in table.levels], cell)}
    with folder.staged() as tmp:
        files = zone_files(z, first, tmp)
        write_netcdf(add_flag_variables(first[["max_flow_height"]], z).drop_vars("max_flow_height"),
                     tmp / "zones.nc")
        (tmp / "zones.json").write_text(json.dumps(z.summary, indent=2) + "\n")
        folder.commit(tmp, files + ["zones.nc", "zones.json"])
    return z


def write_ensemble_zones(store, table: ClassTable | None = None, *, confidence: float = 0.5,
                         return_period: float | None = None) -> dict:
    """Per placement of an ensemble store, the probability over its ok members that the intensity class reaches
    each class (``probability_intensity``, dims ``placement``, ``intensity``, ``y``, ``x``) and the class reached by
    at least ``confidence`` of them (``intensity_class``; with ``return_period`` also ``hazard_level``); written
    into the store as ``zones.nc``, ``zones/<placement>_intensity_class.tif``, ``zones.gpkg`` (layer
    ``intensity_<placement>``) and ``zones.json`` (areas per placement, m²). Returns that summary."""
    import xarray as xr

    from ..common.store import read_index
    from ..inputs.grid import write_netcdf
    from ..pipeline.outdir import OutputFolder, read_marker
    from ..scene.intensity import classify, flag_variable, hazard_levels
    from .ensemble import INDEX_VERSION, load_maps

    if not 0 < confidence <= 1:
        raise HazardInputError("command line", "--confidence", f"must lie in (0, 1], got {confidence}",
                               "give the fraction of members a class must reach, e.g. 0.5")
    folder = Path(store).expanduser().resolve()
    if _folder_kind(folder) != "ensemble":
        raise HazardInputError(folder, "OUT_DIR", "is a run's folder, not an ensemble store",
                               "use write_run_zones for a run")
    table = load_table(None) if table is None else table
    index = read_index(str(folder / "index.json"), INDEX_VERSION)
    placements: dict[str, list[str]] = {}
    for key, rec in sorted(index["scenarios"].items()):
        if rec.get("status") == "ok" and rec.get("file"):
            placements.setdefault(key.split("#")[0], []).append(key)
    if not placements:
        raise HazardInputError(folder / "index.json", "scenarios", "no finished scenario with maps",
                               "run the ensemble to its end first")
    names = [c.name for c in table.classes]
    n = len(names)
    out = OutputFolder(folder, "ensemble", created=False, own_files=list(read_marker(folder).get("files", [])))
    summary = {"table": table.name, "table_file": table.origin, "confidence": confidence, "placements": {}}
    with out.staged() as tmp:
        (tmp / "zones").mkdir()
        probs, chosen, levels, template = [], [], [], None
        for placement, keys in placements.items():
            counts = None
            for key in keys:  # one member's maps in memory at a time
                maps = load_maps(str(folder), key)
                min_height = table.min_height if table.min_height is not None else \
                    float(maps.attrs.get("arrival_threshold_m", 0.05))
                codes = classify(maps, table, min_height=min_height)
                reached = np.stack([(codes >= k) & (codes != NODATA) for k in range(1, n + 1)]).astype(np.int32)
                counts = reached if counts is None else counts + reached
                if template is None:
                    template = maps
                    nodata = codes == NODATA
            p = counts / len(keys)
            # the highest class reached by at least the confidence fraction of the members
            cls = np.zeros(p.shape[1:], dtype=np.uint8)
            for k in range(1, n + 1):
                cls[p[k - 1] >= confidence - 1e-12] = k
            cls[nodata] = NODATA
            probs.append(p)
            chosen.append(cls)
            entry = {"members": len(keys), "intensity_area_m2": class_areas(cls, names, cell_area(template))}
            if return_period is not None:
                lv = hazard_levels(cls, return_period, table)
                levels.append(lv)
                entry["return_period_a"] = float(return_period)
                entry["hazard_area_m2"] = class_areas(lv, [x.name for x in table.levels], cell_area(template))
            summary["placements"][placement] = entry
            stem = re.sub(r"[^A-Za-z0-9_.+-]+", "_", placement)
            write_class_raster(tmp / "zones" / f"{stem}_intensity_class.tif", cls, template.rio.transform(),
                               template.rio.crs, names, [c.colour for c in table.classes],
                               f"intensity class reached by >= {confidence:g} of the members, {placement}")
            polys = class_polygons(cls, names, template.rio.transform(), template.rio.crs, what="intensity")
            polys.to_file(tmp / "zones.gpkg", layer=f"intensity_{placement}")
            style_zones(tmp / "zones.gpkg", table, {f"intensity_{placement}": "intensity"})
        hm = template["max_flow_height"]
        ds = xr.Dataset(coords={c: hm.coords[c] for c in hm.coords})
        ds = ds.assign_coords(placement=("placement", list(placements)), intensity=("intensity", names))
        ds["probability_intensity"] = xr.DataArray(
            np.stack(probs), dims=("placement", "intensity", *hm.dims),
            attrs={"units": "1", "long_name": "fraction of the members whose intensity class reaches the class",
                   "grid_mapping": hm.attrs.get("grid_mapping", "spatial_ref")})
        flags = [flag_variable(c, hm, names, f"intensity class reached by >= {confidence:g} of the members",
                               table) for c in chosen]
        ds["intensity_class"] = xr.concat(flags, dim="placement").assign_coords(placement=list(placements))
        if levels:
            lf = [flag_variable(c, hm, [x.name for x in table.levels], "hazard level", table) for c in levels]
            ds["hazard_level"] = xr.concat(lf, dim="placement").assign_coords(placement=list(placements))
        ds.attrs = {"Conventions": "CF-1.8", "title": "intensity classes per placement over the ensemble members",
                    "class_table": table.origin, "confidence": confidence}
        write_netcdf(ds, tmp / "zones.nc")
        (tmp / "zones.json").write_text(json.dumps(summary, indent=2) + "\n")
        files = ["zones.nc", "zones.gpkg", "zones.json"]
        if (folder / "zones").is_dir() and "zones" in out.own_files:
            shutil.rmtree(folder / "zones")
        out.add(tmp, files + ["zones"])
    return summary


# --------------------------------------------------------------------------------------------------- command
def add_parser(subparsers, formatter_class=argparse.RawDescriptionHelpFormatter) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "zones", help=HELP, formatter_class=formatter_class,
        description=textwrap.fill(
            "Intensity classes of a run's maps by a class table (default: the Swiss federal debris-flow criteria), "
            "and with --return-period the hazard levels through the table's matrix. Writes intensity_class.tif "
            "(uint8, colour table), zones.gpkg (a polygon per class), the flag variables in hazard.nc and the "
            "areas in summary.json into the run's folder.", width=100),
        epilog="examples:\n"
        "  debrisflow zones debrisflow-out                       intensity classes of the demo's maps\n"
        "  debrisflow zones debrisflow-out --return-period 100   and the hazard levels of a 100-year scenario\n"
        "  debrisflow zones r30 r100 r300 --return-period 30 100 300 --out hazard-map\n"
        "                                                        three scenarios into one hazard map\n"
        "  debrisflow zones kot-ensemble --confidence 0.5        per placement over an ensemble's members\n\n"
        "exit codes: 0 done, 2 bad input (the message names the file, the field and the fix).")
    p.add_argument("out_dir", nargs="+", metavar="OUT_DIR", help="a run's output folder (or several, one per "
                   "--return-period), or an ensemble's store")
    p.add_argument("--table", default=None, metavar="FILE", help="class table (TOML; format in docs/zones.md, "
                   "'Intensity and hazard zones'; default: the built-in Swiss debris-flow table)")
    p.add_argument("--return-period", type=float, nargs="+", default=None, metavar="T",
                   help="return period of each run's scenario, years: adds the hazard levels")
    p.add_argument("--out", default=None, metavar="DIR", help="with several runs: the folder for the combined "
                   "hazard map (new, empty, or one this command wrote)")
    p.add_argument("--confidence", type=float, default=0.5, help="ensembles: the fraction of a placement's members "
                   "that must reach a class for the map to show it (default: 0.5)")
    p.add_argument("--overwrite", action="store_true", help="with --out: also write into a folder that holds "
                   "other files (they are kept)")
    return p


def main(args) -> int:
    table = load_table(args.table)
    dirs = [Path(d) for d in args.out_dir]
    periods = args.return_period
    for t in periods or ():
        if not (np.isfinite(t) and t > 0):
            raise HazardInputError("command line", "--return-period", f"must be > 0 years, got {t:g}",
                                   "give each scenario's return period in years, e.g. 30, 100 or 300")
    if len(dirs) > 1 or (periods is not None and len(periods) > 1) or args.out is not None:
        if args.out is None:
            raise HazardInputError("command line", "--out", f"{len(dirs)} folders given without --out",
                                   "give --out DIR for the combined hazard map of several runs")
        if periods is None:
            raise HazardInputError("command line", "--return-period", "missing for several folders",
                                   "give one return period (years) per folder")
        for d in dirs:
            if _folder_kind(d.resolve()) != "run":
                raise HazardInputError(d.resolve(), "OUT_DIR", "is an ensemble store", "combine runs' folders")
        z = write_combined_zones(dirs, periods, args.out, table, overwrite=args.overwrite)
        print(f"zones of {len(dirs)} runs -> {Path(args.out).resolve()}")
        print(format_areas(z.summary))
        return 0
    folder = dirs[0].expanduser().resolve()
    period = periods[0] if periods else None
    if _folder_kind(folder) == "ensemble":
        summary = write_ensemble_zones(folder, table, confidence=args.confidence, return_period=period)
        print(f"zones of the ensemble in {folder} ({summary['table']}, class reached by >= {args.confidence:g} "
              "of the members):")
        width = max(len(p) for p in summary["placements"])
        for placement, entry in summary["placements"].items():
            areas = ", ".join(f"{k} {v:,.0f} m²" for k, v in entry["intensity_area_m2"].items())
            print(f"  {placement:<{width}}  {entry['members']} member(s): intensity {areas}")
            if "hazard_area_m2" in entry:
                levels = ", ".join(f"{k} {v:,.0f} m²" for k, v in entry["hazard_area_m2"].items())
                print(f"  {'':<{width}}  hazard level ({entry['return_period_a']:g} a): {levels}")
        print(f"written: zones.nc, zones.gpkg, zones.json, zones/ in {folder}")
        return 0
    z = write_run_zones(folder, table, return_period=period)
    print(f"zones of {folder}")
    print(format_areas(z.summary))
    print(written_line(z, getattr(z, "quicklook_redrawn", False)))
    return 0


__all__ = ["COMBINED_FILES", "ENSEMBLE_FILES", "HELP", "add_parser", "main", "write_combined_zones",
           "write_ensemble_zones", "write_run_zones"]
