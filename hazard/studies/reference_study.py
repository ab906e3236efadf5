"""The finite-volume reference on real terrain, and the SPH maps against it (docs/model.md §9.1).

The reference (:mod:`debrisflow.fvref`: Eulerian cells, HLL fluxes, a well-balanced bed source, the same
one-phase slope-aligned equations as the SPH core) runs a site of ``/work/shared/data/tirol/<site>``: its
``dtm.tif`` resampled bilinearly to each spacing, its ``features.gpkg`` layer ``release`` filled with 1.0 m
(bed-normal), dry Coulomb friction μ = 0.4 (:data:`hazard.studies.kot_convergence.MU`), to rest. Per spacing it reports
the area with max height above 0.1 m and above 1 m, the runout (the farthest point along the ``path`` layer of a
cell with max height ≥ 0.1 m), the runout angle (``atan(Δz / L)`` from the release's top along the path to the
runout point, the drop on the 5 m DTM, as ``hazard.studies.convergence.level_metrics`` measures it), the peak height and
speed, the 99th percentile of the max speed over the cells above 0.1 m, the steps and the wall time. Then the SPH at its defaults (``hazard.studies.kot_convergence.coulomb_scene`` at
2.25 m, run by ``hazard.pipeline.run``) against the finest reference, measured the same way on its own maps: the area
ratio, the Jaccard index of the > 0.1 m footprints (on the SPH map's grid, the reference sampled bilinearly at
its cell centres), the runout angle difference, the peak height and speed ratios, the areas only one of the two
covers with their median distances from the path line, and the lateral extent per 100 m of path (mean and
median over the bins).

``python -m hazard.studies.reference_study --out DIR [--site kot] [--spacings 5 2.5 1.25] [--no-sph]`` writes
``reference_convergence.csv/.md`` and ``sph_vs_reference.csv/.md`` (and ``lateral_extent.csv``) into DIR. The
data are not shipped: without ``/work/shared`` the study says so and exits 2. Verification code, not a user path.

Status: the reference runs Kot at 5 and 2.5 m and alr at 5 m to :data:`END_TIME` and keeps the volume to
round-off; Kot at 1.25 m and alr at 2.5 m have not been run (their cost). The tables and what they show are in
docs/reference_solver.md.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

#: Where the study's terrains live (read-only development data, not shipped): ``shared/`` beside the
#: repository's checkout, else the workplace's copy.
DATA = next((p for p in (Path(__file__).resolve().parents[3].parent / "shared" / "data" / "tirol",
                         Path("/work/shared/data/tirol")) if p.is_dir()), Path("/work/shared/data/tirol"))
#: Release thickness (m, bed-normal) and the Coulomb coefficient (AvaFrame's Kot case).
RELEASE_THICKNESS = 1.0
AREA_THRESHOLDS = (0.1, 1.0)
RUNOUT_THRESHOLD = 0.1
#: Cells of terrain kept around the path and the release (m): the rest of the DTM is cropped away.
CROP_MARGIN = 400.0
END_TIME = 600.0
BIN = 100.0


class StudyDataMissing(RuntimeError):
    """The study's terrain is not on this machine."""


def site_files(site: str) -> tuple[Path, Path]:
    """The DTM and the features of a site; :class:`StudyDataMissing` naming the folder when absent."""
    folder = DATA / site
    dtm, features = folder / "dtm.tif", folder / "features.gpkg"
    if not (dtm.is_file() and features.is_file()):
        raise StudyDataMissing(f"{folder}: dtm.tif / features.gpkg not found; this study needs the Tyrol data "
                               "under /work/shared (not shipped)")
    return dtm, features


def load_site(site: str):
    """``(dtm DataArray (5 m, nodata masked as NaN), release polygons (GeoSeries), path line)``."""
    import geopandas as gpd
    import rioxarray  # noqa: F401
    import xarray as xr

    dtm_path, features = site_files(site)
    da = xr.open_dataarray(dtm_path, engine="rasterio").squeeze(drop=True)
    nodata = da.rio.nodata
    da = da.astype("float64")
    if nodata is not None:
        da = da.where(da != nodata)
    da = da.rio.write_nodata(np.nan)
    release = gpd.read_file(features, layer="release").to_crs(da.rio.crs).geometry
    path = gpd.read_file(features, layer="path").to_crs(da.rio.crs).geometry.iloc[0]
    if path.geom_type == "MultiLineString":
        import shapely

        path = shapely.line_merge(path)
    return da, release, path


def bilinear(da, x, y) -> np.ndarray:
    """Bilinear interpolation of a map on ``(y, x)`` cell centres (either row order) at the points ``x, y``
    (m); NaN outside the map or where a corner is NaN."""
    xs = np.asarray(da["x"].values, dtype=np.float64)
    ys = np.asarray(da["y"].values, dtype=np.float64)
    v = np.asarray(da.values, dtype=np.float64)
    if ys[0] > ys[-1]:
        ys, v = ys[::-1], v[::-1]
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    fx = (x - xs[0]) / (xs[1] - xs[0])
    fy = (y - ys[0]) / (ys[1] - ys[0])
    i = np.clip(np.floor(fx).astype(np.int64), 0, xs.size - 2)
    j = np.clip(np.floor(fy).astype(np.int64), 0, ys.size - 2)
    tx, ty = fx - i, fy - j
    out = ((1 - tx) * (1 - ty) * v[j, i] + tx * (1 - ty) * v[j, i + 1] + (1 - tx) * ty * v[j + 1, i]
           + tx * ty * v[j + 1, i + 1])
    outside = (fx < 0) | (fx > xs.size - 1) | (fy < 0) | (fy > ys.size - 1)
    return np.where(outside, np.nan, out)


def resample(da, spacing: float, bounds):
    """The DTM bilinearly resampled to ``spacing`` (m) over ``bounds = (xmin, ymin, xmax, ymax)``, rows north:
    ``(z, nodata mask, x0, y0)`` with ``x0, y0`` the first cell centre."""
    xmin, ymin, xmax, ymax = bounds
    x = np.arange(xmin + 0.5 * spacing, xmax, spacing)
    y = np.arange(ymin + 0.5 * spacing, ymax, spacing)
    X, Y = np.meshgrid(x, y)
    z = bilinear(da, X, Y)
    mask = ~np.isfinite(z)
    return np.where(mask, 0.0, z), mask, float(x[0]), float(y[0])


def crop_bounds(da, release, path, spacing: float):
    """The study window: the path and the release buffered by :data:`CROP_MARGIN`, inside the DTM."""
    import shapely

    box = shapely.box(*shapely.union_all([path, *release]).bounds).buffer(CROP_MARGIN).bounds
    x, y = da["x"].values, da["y"].values
    half = 0.5 * abs(float(x[1] - x[0]))
    lo_x, hi_x = max(box[0], x.min() - half), min(box[2], x.max() + half)
    lo_y, hi_y = max(box[1], y.min() - half), min(box[3], y.max() + half)
    return lo_x, lo_y, hi_x, hi_y


def release_grid(release, xs, ys) -> np.ndarray:
    """1.0 m (bed-normal) on the cells whose centre lies in a release polygon."""
    import shapely

    X, Y = np.meshgrid(xs, ys)
    inside = np.zeros(X.shape, dtype=bool)
    for poly in release:
        inside |= shapely.contains_xy(poly, X, Y)
    return np.where(inside, RELEASE_THICKNESS, 0.0)


def run_reference(site: str, spacing: float, *, data=None, say=print):
    """Run the reference on ``site`` at ``spacing`` (m); returns ``(maps Dataset, release grid)``."""
    from debrisflow import Rheology, Terrain
    from debrisflow.fvref import FVSettings, solve

    from .kot_convergence import MU

    da, release, path = data or load_site(site)
    bounds = crop_bounds(da, release, path, spacing)
    z, mask, x0, y0 = resample(da, spacing, bounds)
    terrain = Terrain(z, x0=x0, y0=y0, dx=spacing, dy=spacing, nodata_mask=mask if mask.any() else None)
    xs = x0 + spacing * np.arange(z.shape[1])
    ys = y0 + spacing * np.arange(z.shape[0])
    h0 = release_grid(release, xs, ys)
    rheology = Rheology(law="coulomb", friction_angle=math.degrees(math.atan(MU)))
    say(f"  reference {site} at {spacing:g} m: {z.shape[1]} x {z.shape[0]} cells, "
        f"{int(np.count_nonzero(h0))} release cells")
    ds = solve(terrain, h0, rheology, end_time=END_TIME, density=2000.0,
               settings=FVSettings(arrival=0.05, speed_height=0.01, v_rest=0.01))
    return ds, h0


# ------------------------------------------------------------------------------------------ measures

def footprint_cells(max_height, threshold: float):
    """Cell centres ``(x, y)`` with max height ≥ ``threshold`` (m) of a map on ``(y, x)``."""
    h = np.nan_to_num(np.asarray(max_height.values, dtype=np.float64))
    jj, ii = np.nonzero(h >= threshold)
    return max_height["x"].values[ii], max_height["y"].values[jj]


def _dtm_height(da, x, y) -> float:
    return float(bilinear(da, [x], [y])[0])


def measures(max_height, max_speed, release_xy, path, dtm) -> dict:
    """The study's quantities of one map (module docstring); ``release_xy`` the release cells' centres."""
    import shapely

    h = np.nan_to_num(np.asarray(max_height.values, dtype=np.float64))
    x, y = max_height["x"].values, max_height["y"].values
    cell = abs(float(x[1] - x[0])) * abs(float(y[1] - y[0]))
    out = {f"area_above_{t:g}m_m2": float(np.count_nonzero(h > t) * cell) for t in AREA_THRESHOLDS}
    fx, fy = footprint_cells(max_height, RUNOUT_THRESHOLD)
    along = shapely.line_locate_point(path, shapely.points(fx, fy))
    runout = float(along.max()) if along.size else 0.0
    top = float(shapely.line_locate_point(path, shapely.points(*release_xy)).min())
    a, b = path.interpolate(top), path.interpolate(runout)
    drop = _dtm_height(dtm, a.x, a.y) - _dtm_height(dtm, b.x, b.y)
    out["runout_m"] = runout
    out["release_top_m"] = top
    out["runout_angle_deg"] = math.degrees(math.atan2(drop, runout - top)) if runout > top else None
    out["peak_height_m"] = float(np.nanmax(h))
    speed = np.nan_to_num(np.asarray(max_speed.values, dtype=np.float64))
    out["peak_speed_m_s"] = float(speed.max())
    # a single cell's maximum can be a front's spike; the 99th percentile over the footprint is the flow's
    out["speed_p99_m_s"] = float(np.percentile(speed[h > RUNOUT_THRESHOLD], 99.0)) if np.any(h > RUNOUT_THRESHOLD) else 0.0
    return out


def lateral_extent(max_height, path, threshold: float = RUNOUT_THRESHOLD, bin_m: float = BIN) -> dict:
    """Per ``bin_m`` of path (keyed by the bin's start, m): the footprint's width across the path (m), the
    spread of the signed distances from the line of the cells with max height ≥ ``threshold`` whose nearest
    point of the line falls in the bin."""
    import shapely

    fx, fy = footprint_cells(max_height, threshold)
    if fx.size == 0:
        return {}
    pts = shapely.points(fx, fy)
    s = shapely.line_locate_point(path, pts)
    p0 = shapely.line_interpolate_point(path, np.maximum(s - 1.0, 0.0))
    p1 = shapely.line_interpolate_point(path, np.minimum(s + 1.0, path.length))
    tx = shapely.get_x(p1) - shapely.get_x(p0)
    ty = shapely.get_y(p1) - shapely.get_y(p0)
    foot = shapely.line_interpolate_point(path, s)
    dx = fx - shapely.get_x(foot)
    dy = fy - shapely.get_y(foot)
    side = np.sign(tx * dy - ty * dx)
    d = side * np.hypot(dx, dy)
    out = {}
    for k in np.unique(np.floor(s / bin_m)):
        sel = np.floor(s / bin_m) == k
        out[float(k * bin_m)] = float(d[sel].max() - d[sel].min())
    return out


def jaccard(sph_height, ref_height, threshold: float = RUNOUT_THRESHOLD) -> float:
    """Jaccard index of the footprints (max height > ``threshold``) on the SPH map's grid, the reference map
    interpolated bilinearly to its cell centres."""
    a = np.nan_to_num(np.asarray(sph_height.values, dtype=np.float64)) > threshold
    X, Y = np.meshgrid(sph_height["x"].values, sph_height["y"].values)
    b = np.nan_to_num(bilinear(ref_height, X, Y)) > threshold
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else float("nan")


def footprint_difference(sph_height, ref_height, path, threshold: float = RUNOUT_THRESHOLD) -> dict:
    """Where the footprints (max height > ``threshold``) differ, on the SPH map's grid with the reference
    sampled as :func:`jaccard` does: the area (m²) only the SPH covers and only the reference covers, and the
    median distance from the path line (m) of each of the two."""
    import shapely

    a = np.nan_to_num(np.asarray(sph_height.values, dtype=np.float64)) > threshold
    X, Y = np.meshgrid(sph_height["x"].values, sph_height["y"].values)
    b = np.nan_to_num(bilinear(ref_height, X, Y)) > threshold
    cell = abs(float(sph_height["x"][1] - sph_height["x"][0])) * abs(float(sph_height["y"][1] - sph_height["y"][0]))
    out = {}
    for name, sel in (("sph_only", a & ~b), ("reference_only", b & ~a)):
        out[f"area_{name}_m2"] = float(np.count_nonzero(sel) * cell)
        d = shapely.distance(path, shapely.points(X[sel], Y[sel]))
        out[f"median_distance_from_path_{name}_m"] = float(np.median(d)) if d.size else None
    return out


# ------------------------------------------------------------------------------------------ tables

def _write(out: Path, name: str, rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r[k]) for k in keys) + " |")
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")


def _cell(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:,.4g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


def run_sph(site: str, say=print):
    """The SPH at its defaults on Kot: ``hazard.studies.kot_convergence.coulomb_scene`` at 2.25 m, run by ``hazard.pipeline.run``;
    returns ``(maps, summary, wall s)``."""
    if site != "kot":
        raise ValueError("the SPH comparison runs the shipped Kot scene only")
    from .kot_convergence import FINEST, coulomb_scene
    from ..pipeline.prepare import prepare
    from ..pipeline.run import run_prepared

    t0 = time.perf_counter()
    result = run_prepared(prepare(coulomb_scene(FINEST)))
    wall = time.perf_counter() - t0
    say(f"  SPH kot at {FINEST:g} m: {result.summary['run']['steps']} steps, {wall:.0f} s")
    return result.maps, result.summary, wall


def study(site: str, spacings, out_dir, *, sph: bool = True, reuse: bool = False, say=print) -> dict:
    """Run the reference at each spacing (coarsest first) and, with ``sph``, the SPH on Kot; write the tables.
    ``reuse``: take the maps a run before left in ``out_dir`` (``reference_<site>_<spacing>m.nc``,
    ``sph_<site>.nc``) instead of running them again."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = load_site(site)
    dtm, release, path = data
    rows, maps = [], {}
    import xarray as xr

    for spacing in sorted(spacings, reverse=True):
        saved = out / f"reference_{site}_{spacing:g}m.nc"
        if reuse and saved.is_file():
            ds = xr.load_dataset(saved)
            h0 = release_grid(release, ds["x"].values, ds["y"].values)
            say(f"  reference {site} at {spacing:g} m: reused {saved}")
        else:
            ds, h0 = run_reference(site, spacing, data=data, say=say)
        jj, ii = np.nonzero(h0)
        rel_xy = (ds["x"].values[ii], ds["y"].values[jj])
        m = measures(ds["max_flow_height"], ds["max_flow_speed"], rel_xy, path, dtm)
        row = {"site": site, "spacing_m": spacing, "cells": ds.attrs["cells"], **m,
               "steps": ds.attrs["steps"], "simulated_s": ds.attrs["simulated_time_s"],
               "wall_s": ds.attrs["wall_time_s"], "status": ds.attrs["status"],
               "volume_balance_error_m3": ds.attrs["volume_balance_error_m3"],
               "volume_released_m3": ds.attrs["volume_released_m3"]}
        rows.append(row)
        maps[spacing] = ds
        if not (reuse and saved.is_file()):
            ds.to_netcdf(saved)
        say("    " + ", ".join(f"{k}={_cell(v)}" for k, v in row.items() if k not in ("site",)))
        _write(out, f"reference_convergence_{site}", rows)
    result = {"reference": rows}
    if sph:
        saved = out / f"sph_{site}.nc"
        if reuse and saved.is_file():
            smaps = xr.load_dataset(saved)
            summary, wall = {"run": {"steps": smaps.attrs.get("steps")}}, smaps.attrs.get("wall_time_s")
        else:
            smaps, summary, wall = run_sph(site, say=say)
            smaps = smaps.assign_attrs(steps=int(summary["run"]["steps"]), wall_time_s=float(wall))
            smaps.to_netcdf(saved)
        fine = maps[min(maps)]
        sx = smaps["max_flow_height"]
        # the release's top, measured on the reference's release cells for both (one definition)
        h0 = release_grid(release, fine["x"].values, fine["y"].values)
        jj, ii = np.nonzero(h0)
        rel_xy = (fine["x"].values[ii], fine["y"].values[jj])
        ms = measures(sx, smaps["max_flow_speed"], rel_xy, path, dtm)
        mr = measures(fine["max_flow_height"], fine["max_flow_speed"], rel_xy, path, dtm)
        lat_s = lateral_extent(sx, path)
        lat_r = lateral_extent(fine["max_flow_height"], path)
        bins = sorted(set(lat_s) | set(lat_r))
        lat_rows = [{"along_path_from_m": b, "sph_width_m": lat_s.get(b), "reference_width_m": lat_r.get(b)}
                    for b in bins]
        _write(out, f"lateral_extent_{site}", lat_rows)
        both = [b for b in bins if b in lat_s and b in lat_r]
        cmp_rows = []
        for key in ("area_above_0.1m_m2", "area_above_1m_m2", "runout_m", "runout_angle_deg", "peak_height_m",
                    "peak_speed_m_s", "speed_p99_m_s"):
            a, b = ms[key], mr[key]
            ratio = a / b if (a is not None and b) else None
            diff = a - b if (a is not None and b is not None) else None
            cmp_rows.append({"quantity": key, "sph": a, "reference": b, "sph_minus_reference": diff,
                             "sph_over_reference": ratio})
        cmp_rows.append({"quantity": "jaccard_footprint_0.1m", "sph": jaccard(sx, fine["max_flow_height"]),
                         "reference": 1.0, "sph_minus_reference": None, "sph_over_reference": None})
        diff = footprint_difference(sx, fine["max_flow_height"], path)
        cmp_rows.append({"quantity": "area_covered_by_one_only_0.1m_m2", "sph": diff["area_sph_only_m2"],
                         "reference": diff["area_reference_only_m2"], "sph_minus_reference": None,
                         "sph_over_reference": None})
        cmp_rows.append({"quantity": "its_median_distance_from_path_m",
                         "sph": diff["median_distance_from_path_sph_only_m"],
                         "reference": diff["median_distance_from_path_reference_only_m"],
                         "sph_minus_reference": None, "sph_over_reference": None})
        if both:
            ws = np.array([lat_s[b] for b in both])
            wr = np.array([lat_r[b] for b in both])
            cmp_rows.append({"quantity": "lateral_extent_mean_m_per_100m_bin", "sph": float(ws.mean()),
                             "reference": float(wr.mean()), "sph_minus_reference": float((ws - wr).mean()),
                             "sph_over_reference": float(ws.mean() / wr.mean())})
            cmp_rows.append({"quantity": "lateral_extent_median_m_per_100m_bin", "sph": float(np.median(ws)),
                             "reference": float(np.median(wr)),
                             "sph_minus_reference": float(np.median(ws) - np.median(wr)),
                             "sph_over_reference": float(np.median(ws) / np.median(wr))})
        cmp_rows.append({"quantity": "steps", "sph": summary["run"]["steps"], "reference": fine.attrs["steps"], "sph_minus_reference": None, "sph_over_reference": None})
        cmp_rows.append({"quantity": "wall_s", "sph": wall, "reference": fine.attrs["wall_time_s"],
                         "sph_minus_reference": None, "sph_over_reference": None})
        _write(out, f"sph_vs_reference_{site}", cmp_rows)
        result.update(sph=cmp_rows, lateral=lat_rows)
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m hazard.studies.reference_study", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder for the tables and maps")
    p.add_argument("--site", default="kot", choices=("kot", "alr", "wog"))
    p.add_argument("--spacings", type=float, nargs="+", default=[5.0, 2.5, 1.25])
    p.add_argument("--no-sph", action="store_true", help="the reference only")
    p.add_argument("--reuse", action="store_true", help="reuse the maps a run before left in --out")
    args = p.parse_args(argv)
    try:
        res = study(args.site, args.spacings, args.out, sph=not args.no_sph and args.site == "kot",
                    reuse=args.reuse)
    except StudyDataMissing as exc:
        print(f"reference study skipped: {exc}", file=sys.stderr)
        return 2
    print(f"written to {args.out}: {len(res['reference'])} reference levels")
    return 0


if __name__ == "__main__":
    sys.exit(main())
