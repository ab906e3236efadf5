"""Why the SPH footprint on Kot is wider than the finite-volume reference's: one ingredient switched at a time
(docs/reference_solver.md, "Why the SPH map is wider"; docs/model.md §8, §9).

The case is the reference study's (:mod:`hazard.studies.reference_study`): the shipped Kot scene as a dry Coulomb
flow, μ = 0.4, release 1 m, to rest (:func:`hazard.studies.kot_convergence.coulomb_scene`), run through
``hazard.pipeline.run`` at ``--spacing`` (m). Each row of :data:`VARIANTS` changes one thing against the
defaults (the first row):

- a :class:`debrisflow.Numerics` field (smoothing floor and growth cap, Courant number, artificial viscosity,
  node splitting and merging), given to the core as the scene's own numerics with that field replaced;
- or, for an ingredient the configuration does not expose, a study-only patch applied in a fresh process whose
  numba cache is its own (``DIR/numba_<name>``), so the constants and the wrapped kernels are compiled in and no
  cached kernel of the defaults is touched: the map's footprint rule (``maps.COVERED``, the fill fraction at
  which a grid point counts as inside), the pressure scaled by an earth-pressure coefficient K (``P = K ½ g
  cos²θ hv²``; K = 0 leaves sliding blocks coupled only by the artificial viscosity), and the curvature term
  left out of the basal normal stress (``g_n = cos θ g``; the centripetal term of the motion stays); and, not
  compiled, the bed's curvature grids by compact three-point second differences (``Terrain.fill_grids``);
- or the bed: the DTM resampled bilinearly to 2.5 m, the reference's bed (``reference_study.resample``), so the
  slopes and curvatures the nodes sample come from central differences over 5 m instead of 10 m (the maps are
  then on that 2.5 m grid).

The core's code and defaults are not changed.

Each variant's maps go to ``DIR/sph_<name>.nc``; the table ``ablation_kot.csv/.md`` gives against the
reference map at 2.5 m (``reference_kot_2.5m.nc`` in DIR or in ``--reference``, as the reference study leaves
it) the areas above 0.1 and 1 m, the Jaccard index of the 0.1 m footprints and the areas only one of the two
covers, the runout angle, the peak height, the 99th-percentile speed, the mean lateral extent per 100 m of path,
the steps and the wall time (a row with a compiled patch includes compiling it). ``ablation_bins_kot.csv/.md``
breaks the footprints of the reference and of :data:`BINNED` down along the path (:func:`binned_areas`).

``python tools/ablation_study.py --out DIR [--spacing 2.25] [--only NAME,...] [--reuse]
[--reference DIR]``. Without ``/work/shared`` (the DTM the measures use) it says so and exits 2. A study, not
a user path: it lives in tools/ because it patches the core's internals (hazard uses only the core's public
API).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from hazard.studies import reference_study as rs

#: name -> (what it changes, Numerics fields, study patches: ``(kind, value)``, a tuple of them, or None). The
#: first row is the baseline; the rows after ``bed_2.5m`` combine it with one more change (its interactions).
VARIANTS = {
    "defaults": ("the defaults", {}, None),
    "covered_0.75": ("footprint rule: fill fraction >= 0.75 (default 0.5)", {}, ("covered", 0.75)),
    "covered_0.9": ("footprint rule: fill fraction >= 0.9 (default 0.5)", {}, ("covered", 0.9)),
    "ell_floor_0.5": ("smoothing-length floor 0.5 of the release's (default 0.25)", {"min_smoothing_ratio": 0.5}, None),
    "kappa_1.0": ("smoothing length κ = 1.0 (default 1.2)", {"smoothing": 1.0}, None),
    "kappa_1.5": ("smoothing length κ = 1.5 (default 1.2)", {"smoothing": 1.5}, None),
    "ell_cap_3": ("smoothing-length growth cap 3 (default 10)", {"max_smoothing_growth": 3.0}, None),
    "curvature_off": ("no curvature in the basal normal stress", {}, ("no_normal_curvature", 1.0)),
    "pressure_K0.5": ("pressure times K = 0.5", {}, ("earth_pressure", 0.5)),
    "pressure_off": ("pressure off (K = 0): sliding blocks", {}, ("earth_pressure", 0.0)),
    "no_split_merge": ("node splitting and merging off", {"split_ratio": 0.0, "merge_ratio": 0.0}, None),
    "no_split": ("node splitting off", {"split_ratio": 0.0}, None),
    "no_merge": ("node merging off", {"merge_ratio": 0.0}, None),
    "plain_heights": ("heights by the plain sum, not normalised near edges", {"normalise_heights": False}, None),
    "defaults_again": ("the defaults, run again (run-to-run spread)", {}, None),
    "cfl_0.2": ("Courant number 0.2 (default 0.4)", {"cfl": 0.2}, None),
    "alpha_0.2": ("artificial viscosity α = 0.2 (default 0.1)", {"artificial_viscosity": 0.2}, None),
    "alpha_0": ("artificial viscosity α = 0", {"artificial_viscosity": 0.0}, None),
    "curvature_compact": ("bed curvature by the compact 3-point second differences (default: central differences "
                          "of the central-difference slopes, a 5-point stencil)", {}, ("compact_curvature", 1.0)),
    "bed_2.5m": ("bed: the DTM resampled bilinearly to 2.5 m, as the reference's", {}, ("bed", 2.5)),
    "bed_2.5m+covered_0.75": ("bed 2.5 m and footprint rule 0.75", {}, (("bed", 2.5), ("covered", 0.75))),
    "bed_2.5m+pressure_K0.5": ("bed 2.5 m and pressure times 0.5", {}, (("bed", 2.5), ("earth_pressure", 0.5))),
    "bed_2.5m+alpha_0.2": ("bed 2.5 m and α = 0.2", {"artificial_viscosity": 0.2}, ("bed", 2.5)),
}
#: The patches that change compiled code (run with a numba cache of their own).
COMPILED_PATCHES = ("covered", "earth_pressure", "no_normal_curvature")


# ------------------------------------------------------------------------------------------ the study patches

def apply_patch(kind: str, value: float) -> None:
    """Install a study patch in this process before any kernel is compiled (its numba cache must be private:
    :func:`run_one`'s parent sets ``NUMBA_CACHE_DIR``)."""
    import debrisflow.maps as maps
    import debrisflow.onephase as onephase
    import debrisflow.stepper as stepper
    import numba
    from numba import prange
    from debrisflow.sph import PRES, PRESSURE_FIELDS, copy_fields

    if kind == "covered":
        maps.COVERED = float(value)  # a global numba freezes into ``maps.accumulate`` when it compiles
    elif kind == "earth_pressure":
        k_earth = float(value)
        state = onephase.node_state

        # not cached (a closure over the coefficient), compiled in this process only
        @numba.njit(parallel=True, nogil=True, error_model="numpy")
        def node_state_k(nodes, n, hv_new, g, kappa, ell_min, ell_max, dim, pf):
            state(nodes, n, hv_new, g, kappa, ell_min, ell_max, dim, pf)
            for i in prange(n):
                nodes[i, PRES] *= k_earth
                copy_fields(nodes, i, PRESSURE_FIELDS, pf)

        stepper.node_state = node_state_k
    elif kind == "no_normal_curvature":
        step = onephase.basal_step

        @numba.njit(nogil=True, error_model="numpy")
        def basal_flat(nodes, i, vx, vy, dt, g, curv, gg, law, rh, density, loading_density, height, drag):
            step(nodes, i, vx, vy, dt, g, 0.0, gg, law, rh, density, loading_density, height, drag)

        onephase.basal_step = basal_flat
    elif kind == "compact_curvature":
        from debrisflow.terrain import Terrain

        fill = Terrain.fill_grids

        def fill_compact(self, z, valid, out):
            fill(self, z, valid, out)
            # the second differences over one cell each way (interior points; the edges keep the default's)
            out[:, 1:-1, 3] = (z[:, 2:] - 2.0 * z[:, 1:-1] + z[:, :-2]) / self.dx ** 2
            out[1:-1, 1:-1, 4] = (z[2:, 2:] - z[2:, :-2] - z[:-2, 2:] + z[:-2, :-2]) / (4.0 * self.dx * self.dy)
            out[1:-1, :, 5] = (z[2:] - 2.0 * z[1:-1] + z[:-2]) / self.dy ** 2

        Terrain.fill_grids = fill_compact
    else:
        raise ValueError(f"unknown patch {kind!r}")


def finer_bed(terrain, spacing: float):
    """``terrain`` (a :class:`debrisflow.Terrain`) resampled bilinearly to ``spacing`` (m) over its own extent, as
    the reference resamples the DTM (``reference_study.resample``); nodata stays nodata."""
    import xarray as xr
    from debrisflow import Terrain

    z = np.asarray(terrain.elevation, dtype=np.float64)
    if terrain.nodata_mask is not None:
        z = np.where(terrain.nodata_mask, np.nan, z)
    ny, nx = z.shape
    da = xr.DataArray(z, dims=("y", "x"), coords={"y": terrain.y0 + terrain.dy * np.arange(ny),
                                                  "x": terrain.x0 + terrain.dx * np.arange(nx)})
    bounds = (terrain.x0 - 0.5 * terrain.dx, terrain.y0 - 0.5 * terrain.dy,
              terrain.x0 + (nx - 0.5) * terrain.dx, terrain.y0 + (ny - 0.5) * terrain.dy)
    zz, mask, x0, y0 = rs.resample(da, spacing, bounds)
    return Terrain(zz, x0=x0, y0=y0, dx=spacing, dy=spacing, nodata_mask=mask if mask.any() else None)


def patches_of(name: str) -> list[tuple[str, float]]:
    """A variant's study patches as a list of ``(kind, value)``."""
    patch = VARIANTS[name][2]
    if patch is None:
        return []
    return [patch] if isinstance(patch[0], str) else list(patch)


def run_one(name: str, spacing: float, out: Path) -> None:
    """Run one variant in this process and write ``out/sph_<name>.nc`` (its steps and wall time as attributes)."""
    what, fields, patch = VARIANTS[name]
    patches = dict(patches_of(name))
    for kind, value in patches.items():
        if kind != "bed":
            apply_patch(kind, value)
    from unittest import mock

    from hazard.pipeline import run as pipeline_run
    from hazard.pipeline.prepare import prepare, simulate_arguments
    from hazard.studies.kot_convergence import coulomb_scene

    def arguments(p, observer=None):
        args, kwargs = simulate_arguments(p, observer)
        kwargs["numerics"] = dataclasses.replace(kwargs["numerics"], **fields)
        return args, kwargs

    p = prepare(coulomb_scene(spacing))
    t0 = time.perf_counter()
    if "bed" in patches:
        # the core on the finer bed, its maps on that grid (the pipeline's maps are on the DTM's)
        import debrisflow

        args, kwargs = arguments(p)
        sim = debrisflow.simulate(finer_bed(args[0], patches["bed"]), *args[1:], **kwargs)
        maps, steps, released = sim.maps, sim.steps, sim.volume["released"]
    else:
        with mock.patch.object(pipeline_run, "simulate_arguments", arguments):
            result = pipeline_run.run_prepared(p)
        maps, steps = result.maps, result.summary["run"]["steps"]
        released = result.simulation.volume["released"]
    wall = time.perf_counter() - t0
    maps = maps.assign_attrs(variant=name, change=what, steps=int(steps), volume_released_m3=float(released),
                                    wall_time_s=float(wall), spacing_m=float(spacing),
                                    numerics=json.dumps(fields), patch=json.dumps(patch))
    maps.to_netcdf(out / f"sph_{name}.nc")
    print(f"  {name}: {maps.attrs['steps']} steps, {wall:.0f} s", flush=True)


def spawn(name: str, spacing: float, out: Path) -> int:
    """Run a variant in a child process (a patched one with its own numba cache); returns its exit code."""
    env = dict(os.environ)
    if any(kind in COMPILED_PATCHES for kind, _ in patches_of(name)):
        env["NUMBA_CACHE_DIR"] = str(out / f"numba_{name}")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--out", str(out), "--spacing", str(spacing),
           "--one", name]
    return subprocess.run(cmd, env=env).returncode


# ------------------------------------------------------------------------------------------ the table

def row_of(name: str, maps, ref, rel_xy, path, dtm) -> dict:
    """The study's quantities of one variant's maps against the reference map ``ref``."""
    h = maps["max_flow_height"]
    m = rs.measures(h, maps["max_flow_speed"], rel_xy, path, dtm)
    lat_s = rs.lateral_extent(h, path)
    lat_r = rs.lateral_extent(ref["max_flow_height"], path)
    both = [b for b in lat_s if b in lat_r]
    diff = rs.footprint_difference(h, ref["max_flow_height"], path)
    return {"variant": name, "change": maps.attrs.get("change", ""),
            "area_above_0.1m_m2": m["area_above_0.1m_m2"], "area_above_1m_m2": m["area_above_1m_m2"],
            "jaccard_0.1m": rs.jaccard(h, ref["max_flow_height"]),
            "sph_only_m2": diff["area_sph_only_m2"], "reference_only_m2": diff["area_reference_only_m2"],
            "runout_angle_deg": m["runout_angle_deg"], "peak_height_m": m["peak_height_m"],
            "speed_p99_m_s": m["speed_p99_m_s"],
            "lateral_extent_mean_m": float(np.mean([lat_s[b] for b in both])) if both else None,
            "steps": int(maps.attrs.get("steps", 0)), "wall_s": float(maps.attrs.get("wall_time_s", 0.0))}


def reference_row(ref, rel_xy, path, dtm) -> dict:
    """The reference's own quantities, as a row of the table."""
    h = ref["max_flow_height"]
    m = rs.measures(h, ref["max_flow_speed"], rel_xy, path, dtm)
    lat = rs.lateral_extent(h, path)
    return {"variant": "reference_2.5m", "change": "finite-volume reference at 2.5 m",
            "area_above_0.1m_m2": m["area_above_0.1m_m2"], "area_above_1m_m2": m["area_above_1m_m2"],
            "jaccard_0.1m": 1.0, "sph_only_m2": 0.0, "reference_only_m2": 0.0,
            "runout_angle_deg": m["runout_angle_deg"], "peak_height_m": m["peak_height_m"],
            "speed_p99_m_s": m["speed_p99_m_s"], "lateral_extent_mean_m": float(np.mean(list(lat.values()))),
            "steps": int(ref.attrs["steps"]), "wall_s": float(ref.attrs["wall_time_s"])}


def write_table(out: Path, name: str, rows: list[dict]) -> None:
    """``rows`` as ``out/<name>.csv`` and as a Markdown table ``out/<name>.md`` (4 significant digits, thousands
    separated)."""
    import csv

    keys = list(rows[0])
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    def cell(v):
        if v is None:
            return "n/a"
        if isinstance(v, float):
            return f"{v:,.4g}" if abs(v) < 1000 else f"{v:,.0f}"
        return str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows]
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")


def tabulate(names, out: Path, reference: Path) -> list[dict]:
    """The table of the variants whose maps are in ``out`` (in :data:`VARIANTS`' order), written to
    ``ablation_kot.csv/.md``."""
    import xarray as xr

    dtm, release, path = rs.load_site("kot")
    ref = xr.load_dataset(reference / "reference_kot_2.5m.nc")
    h0 = rs.release_grid(release, ref["x"].values, ref["y"].values)
    jj, ii = np.nonzero(h0)
    rel_xy = (ref["x"].values[ii], ref["y"].values[jj])
    rows = [reference_row(ref, rel_xy, path, dtm)]
    for name in names:
        f = out / f"sph_{name}.nc"
        if f.is_file():
            rows.append(row_of(name, xr.load_dataset(f), ref, rel_xy, path, dtm))
    write_table(out, "ablation_kot", rows)
    maps = {"reference_2.5m": ref, **{n: xr.load_dataset(out / f"sph_{n}.nc") for n in BINNED
                                      if n in names and (out / f"sph_{n}.nc").is_file()}}
    write_table(out, "ablation_bins_kot", binned_areas(maps, path))
    return rows


#: The variants whose footprints :func:`binned_areas` breaks down along the path.
BINNED = ("defaults", "covered_0.75", "pressure_K0.5", "bed_2.5m")
#: Along-path bins (m) and height thresholds (m) of that breakdown.
PATH_BIN = 200.0
BIN_THRESHOLDS = (0.01, 0.1, 1.0)


def binned_areas(maps: dict, path) -> list[dict]:
    """Where along the path each map covers ground: per :data:`PATH_BIN` of path (the cells' nearest point of
    the line) the area (m²) with max height above each of :data:`BIN_THRESHOLDS`, one row per map and bin."""
    import shapely

    rows = []
    for name, ds in maps.items():
        h = np.nan_to_num(np.asarray(ds["max_flow_height"].values, dtype=np.float64))
        x, y = ds["x"].values, ds["y"].values
        cell = abs(float(x[1] - x[0])) * abs(float(y[1] - y[0]))
        jj, ii = np.nonzero(h > min(BIN_THRESHOLDS))
        along = shapely.line_locate_point(path, shapely.points(x[ii], y[jj]))
        k = np.floor(along / PATH_BIN)
        for b in np.unique(k):
            sel = k == b
            rows.append({"map": name, "along_path_from_m": float(b * PATH_BIN),
                         **{f"area_above_{t:g}m_m2": float(np.count_nonzero(h[jj[sel], ii[sel]] > t) * cell)
                            for t in BIN_THRESHOLDS}})
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python tools/ablation_study.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="output folder for the maps and the table")
    p.add_argument("--spacing", type=float, default=2.25, help="SPH node spacing, m (default 2.25)")
    p.add_argument("--only", default=None, help="comma-separated variants (default: all); " + ", ".join(VARIANTS))
    p.add_argument("--reuse", action="store_true", help="keep the maps of variants already in --out")
    p.add_argument("--reference", default=None, help="folder holding reference_kot_2.5m.nc (default: --out)")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)  # the child process of one variant
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        rs.site_files("kot")
    except rs.StudyDataMissing as exc:
        print(f"ablation study skipped: {exc}", file=sys.stderr)
        return 2
    if args.one:
        run_one(args.one, args.spacing, out)
        return 0
    names = list(VARIANTS) if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        p.error(f"unknown variants {unknown}; choose from {list(VARIANTS)}")
    reference = Path(args.reference) if args.reference else out
    for name in names:
        if args.reuse and (out / f"sph_{name}.nc").is_file():
            continue
        if spawn(name, args.spacing, out) != 0:
            print(f"  {name}: failed", file=sys.stderr)
        tabulate(names, out, reference)
    rows = tabulate(names, out, reference)
    print((out / "ablation_kot.md").read_text())
    print(f"written to {out}: {len(rows) - 1} variants")
    return 0


if __name__ == "__main__":
    sys.exit(main())
