"""Run a scene: :func:`run_scene` checks the inputs, runs the core and assembles the :class:`HazardResult`.

The scene's measures reach the core as ``simulate`` keywords: the node observer (checkpoints and screen
crossings), integer screen labels, erosion, resistance areas (the coefficient grid), the model level with the path
length, per-area basal laws. Dams reach
it as the terrain itself (the raised bed of :mod:`hazard.inputs.dams`, ``prepared.grid.terrain``).
"""

from __future__ import annotations

import platform
import sys
import time

import numpy as np

import debrisflow
from debrisflow.resources import kernels_ready

from .. import __version__
from ..common.errors import HazardInputError
from ..common.store import jsonable
from ..inputs.checkpoints import CrossingRecorder
from ..scene.scene import Scene
from .outputs import MAPS, HazardResult
from .prepare import PreparedScene, prepare, simulate_arguments


#: Wall time (s) after which a progress line goes into a log (not a terminal) even if no tenth was crossed.
LOG_INTERVAL_S = 30.0


class ProgressBar:
    """Simulated time against wall time on one stderr line, with an estimate of the time left. On a terminal
    the line is redrawn in place; into a log or a pipe (not a terminal) a plain line is written at each tenth
    of the end time (and at least every :data:`LOG_INTERVAL_S` of wall time), not a line of carriage returns."""

    def __init__(self, end_time: float, width: int = 30, stream=None):
        self.end_time = end_time
        self.width = width
        self.stream = stream
        self.start = time.perf_counter()
        self.last = -1.0
        self.tenth = -1  # the last tenth of the end time written (not a terminal)
        self.first = None  # (wall, simulated) at the first observation after t = 0: the rate excludes compiling
        out = self._out()
        self.tty = bool(getattr(out, "isatty", lambda: False)())

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    def update(self, t: float, nodes: int, force: bool = False, final: bool = False) -> None:
        now = time.perf_counter()
        if self.first is None and t > 0:
            self.first = (now, t)
        frac = min(max(t / self.end_time, 0.0), 1.0)
        if self.tty:
            if not force and now - self.last < 0.5:
                return
        else:
            tenth = int(frac * 10)
            if tenth <= self.tenth and not final and now - self.last < LOG_INTERVAL_S:
                return
            self.tenth = max(tenth, self.tenth)
        self.last = now
        bar = "#" * round(frac * self.width)
        eta = ""
        if final:
            eta = "   stepping done"
        elif self.first is not None and t > self.first[1] and now > self.first[0]:
            left = (self.end_time - t) * (now - self.first[0]) / (t - self.first[1])
            eta = f"   ~{_duration(left)} left"
        line = (f"  [{bar:<{self.width}}] t = {t:7.1f} / {self.end_time:.0f} s   wall {now - self.start:6.1f} s"
                f"   nodes {nodes:6d}")
        if self.tty:
            print(f"\r{line}{eta:<18}", end="", file=self._out(), flush=True)
        else:
            print(line + eta, file=self._out(), flush=True)

    def close(self, then: str | None = None) -> None:
        """End the line; ``then`` says what follows (e.g. the outputs being written), on a line of its own."""
        if self.tty:
            print(file=self._out(), flush=True)
        if then:
            print(f"  {then}", file=self._out(), flush=True)


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def run_scene(scene: Scene, out_dir=None, progress: bool = False, *, overwrite: bool = False,
              memory_limit: float | None = None) -> HazardResult:
    """Run ``scene`` and return its :class:`HazardResult`; with ``out_dir`` also write the outputs there.

    ``out_dir`` is checked before anything runs (:mod:`hazard.pipeline.outdir`: a new or empty folder, or one holding
    this program's earlier outputs; ``overwrite`` also allows other files beside them, which are never replaced).
    ``memory_limit`` (bytes; None: the memory available now; ``math.inf``: no check) refuses a scene whose
    estimate exceeds it before any node is seeded (:mod:`hazard.pipeline.resources`).

    Raises :class:`~hazard.common.errors.HazardInputError` (a ``debrisflow.InputError``) for bad input before anything
    runs or is written, :class:`debrisflow.SolverError` if the run fails.
    """
    t_wall = time.perf_counter()
    folder = None
    if out_dir is not None:
        from .outdir import check_output_folder
        from .outputs import output_files

        folder = check_output_folder(out_dir, kind="run", outputs=output_files(), overwrite=overwrite)
    prepared = prepare(scene, memory_limit=memory_limit)
    result = run_prepared(prepared, progress)
    result.summary["run"]["wall_time_s"] = time.perf_counter() - t_wall
    zones = result.zones()  # the scene's [zones] section, if any (hazard.scene.intensity)
    if zones is not None:
        result.summary["zones"] = zones.summary
    if folder is not None:
        result.write(folder)
    return result


def run_prepared(p: PreparedScene, progress: bool = False) -> HazardResult:
    """Run an already prepared scene (``prepare.prepare``, or an ensemble's variant of one) through the core and
    assemble its :class:`HazardResult` (nothing is written)."""
    scene = p.scene
    recorder = CrossingRecorder(checkpoints=p.checkpoints, screens=p.screen_polygons)
    bar = ProgressBar(scene.run.end_time) if progress else None

    def observer(t, state):
        recorder.observe(t, state)
        if bar is not None:
            bar.update(t, int(np.size(state["x"])))

    args, kwargs = simulate_arguments(p, observer)
    snapshot_times = tuple(float(t) for t in scene.output.snapshot_times)
    if progress and not kernels_ready():
        print("  compiling the solver (first run after installing or updating only; a minute or two) ...",
              file=sys.stderr, flush=True)
    try:
        sim = debrisflow.simulate(*args, **kwargs)
    except debrisflow.InputError as exc:
        if isinstance(exc, HazardInputError):
            raise
        # the core checks combinations the scene cannot see alone (e.g. a level the inputs do not support)
        raise HazardInputError(scene.source, "scene", str(exc), "change the scene keys the message names "
                               "(docs/scenes.md)") from None
    if bar is not None:
        bar.update(sim.time, sim.node_count, force=True, final=True)
        bar.close("stepping done; the maps, the summary and the outputs follow ...")
    level = sim.attrs["model"]
    reason = str(sim.attrs["model_choice"]["reason"])
    maps = _maps(p, sim)
    checkpoints = recorder.checkpoint_dataset(sim.volume["released"], p.grid.info["crs"]) if p.checkpoints else None
    snapshots = _snapshot_rasters(p, sim, snapshot_times) if snapshot_times else None
    summary = _summary(p, sim, maps, checkpoints, recorder, level, reason)
    return HazardResult(maps=maps, summary=summary, checkpoints=checkpoints, snapshots=snapshots, prepared=p,
                        simulation=sim)


def _maps(p: PreparedScene, sim):
    """The core's maps on the DTM grid, NaN over DTM nodata, with units and long names from :data:`MAPS`."""
    import xarray as xr

    nodata = p.grid.terrain.nodata_mask
    data = {}
    for name, (units, long_name) in MAPS.items():
        if name in sim.maps:
            values = np.asarray(sim.maps[name].values, dtype=np.float64)
        elif name == "erosion_depth":
            values = np.zeros(p.grid.shape)
        else:  # pragma: no cover - the core's table and MAPS are the same names
            continue
        if nodata is not None:
            values = np.where(nodata, np.nan, values)
        attrs = {"units": units, "long_name": long_name, "grid_mapping": "spatial_ref"}
        if name == "arrival_time":
            attrs["comment"] = f"first time the flow height exceeds {p.scene.run.arrival_threshold} m; NaN: never"
        data[name] = p.grid.dataarray(values, name, attrs)
    ds = xr.Dataset(data, attrs={
        "Conventions": "CF-1.8",
        "title": p.scene.title or "debrisflow hazard maps",
        "source": f"debrisflow {debrisflow.__version__} ({sim.attrs.get('model', '1P')})",
        "history": f"hazard.run_scene, simulated {sim.time:.3f} s",
        "scene_hash": p.scene_hash,
        "height_convention": "bed-normal flow height (thickness measured normal to the bed)",
        "arrival_threshold_m": p.scene.run.arrival_threshold,
    })
    return p.grid.georeference(ds)


def _snapshot_rasters(p: PreparedScene, sim, times):
    """Flow height (m) and speed (m/s) on the DTM grid at ``times``, from the core's node snapshots by the
    core's SPH interpolation (docs/model.md §8; ``SimulationResult.rasterise_snapshot``)."""
    import xarray as xr

    snaps = sim.snapshots
    if snaps is None:
        return None
    terrain = p.grid.terrain
    gx, gy = np.meshgrid(terrain.x, terrain.y)
    heights, speeds, kept = [], [], []
    for t in times:
        k = int(np.argmin(np.abs(snaps["time"].values - t)))
        f = sim.rasterise_snapshot(k, gx, gy)
        heights.append(f["height"])
        speeds.append(np.where(f["height"] > 0, f["speed"], 0.0))
        kept.append(float(t))
    ds = xr.Dataset(
        {"flow_height": (("time", "y", "x"), np.stack([p.grid.to_dtm(h) for h in heights]),
                         {"units": "m", "long_name": "bed-normal flow height"}),
         "flow_speed": (("time", "y", "x"), np.stack([p.grid.to_dtm(s) for s in speeds]),
                        {"units": "m s-1", "long_name": "depth-averaged flow speed"})},
        coords={"time": ("time", np.asarray(kept), {"units": "s", "long_name": "simulated time"}),
                "y": p.grid.dtm[p.grid.dtm.rio.y_dim].values, "x": p.grid.dtm[p.grid.dtm.rio.x_dim].values},
        attrs={"Conventions": "CF-1.8",
               "title": f"{p.scene.title or 'debrisflow'}: flow height and speed at the snapshot times",
               "source": f"debrisflow {debrisflow.__version__} ({sim.attrs.get('model', '1P')})",
               "history": f"hazard.run_scene, simulated {sim.time:.3f} s", "scene_hash": p.scene_hash})
    return p.grid.georeference(ds)


def _summary(p: PreparedScene, sim, maps, checkpoints, recorder, level, reason) -> dict:
    import shapely

    vol = sim.volume
    released = float(vol["released"])
    cell_area = p.grid.terrain.dx * p.grid.terrain.dy
    mfh = maps["max_flow_height"].values
    affected = np.nan_to_num(mfh) >= p.scene.run.arrival_threshold
    peaks = {
        "max_flow_height_m": _nanmax(mfh),
        "max_flow_speed_m_s": _nanmax(maps["max_flow_speed"].values),
        "max_impact_pressure_kPa": _nanmax(maps["max_impact_pressure"].values),
        "max_deposit_height_m": _nanmax(maps["deposit_height"].values),
        "max_erosion_depth_m": _nanmax(maps["erosion_depth"].values),
        "max_basal_excess_pore_pressure_kPa": _nanmax(maps["max_basal_excess_pore_pressure"].values),
        "last_arrival_time_s": _nanmax(maps["arrival_time"].values),
        "affected_area_m2": float(affected.sum() * cell_area),
    }
    summary: dict = {
        "title": p.scene.title,
        "scene": p.scene.source,
        "scene_hash": p.scene_hash,
        "scene_content": p.scene.to_dict(),
        "model": {"level": level, "reason": reason, "choice": jsonable(sim.attrs.get("model_choice"), finite=False)},
        "nodes": {"count": int(p.release.nodes.count if p.release is not None else 0)
                  + int(p.inflow.count if p.inflow is not None else 0), "spacing_m": p.node_spacing,
                  "final": int(sim.node_count)},
        "release": p.release.summary() if p.release is not None else None,
        "estimate": p.estimate.to_dict() if p.estimate is not None else None,
        "volumes_m3": {
            "released": released,
            "entrained": float(vol.get("entrained", 0.0)),
            "drained": float(vol.get("drained", 0.0)),
            "left_terrain": float(vol["left_terrain"]),
            "final": float(vol["final"]),
        },
        "peaks": peaks,
        "run": {"status": sim.status, "simulated_time_s": float(sim.time), "end_time_s": p.scene.run.end_time,
                "steps": int(sim.steps), "wall_time_s": None, "solver_wall_time_s": float(sim.wall_time),
                "stepping_time_s": float(sim.stepping_time)},
        "grid": {"crs": p.grid.info["crs"], "shape": list(p.grid.shape),
                 "resolution_m": list(p.grid.info["resolution"]), "nodata_cells": p.grid.info["nodata_cells"]},
        "versions": _versions(),
        "notes": [],  # filled by _notes: what a reader of the maps must know
    }
    v = summary["volumes_m3"]
    if p.inflow is not None:
        # released = the block's volume + what entered; the hydrographs' integral is the plan
        v["inflow"] = float(vol["inflow"])
        v["inflow_planned"] = float(vol["inflow_planned"])
        v["inflow_waiting"] = float(vol["inflow_waiting"])
        summary["inflow"] = [line.summary() for line in p.inflow_lines]
    v["balance_error"] = (v["released"] + v["entrained"] - v["final"] - v["left_terrain"]
                          - (v["drained"] if str(level).startswith("2P") else 0.0))  # 1P keeps its drained fluid
    if p.path_line is not None:
        line = p.path_line
        ys, xs = np.nonzero(affected)
        xc = maps["x"].values[xs]
        yc = maps["y"].values[ys]
        along = shapely.line_locate_point(line, shapely.points(xc, yc)) if xs.size else np.zeros(0)
        sx = np.concatenate([p.release.nodes.x if p.release is not None else [],
                             p.inflow.x if p.inflow is not None else []])
        sy = np.concatenate([p.release.nodes.y if p.release is not None else [],
                             p.inflow.y if p.inflow is not None else []])
        start = shapely.line_locate_point(line, shapely.points(sx, sy))
        final = sim.final_nodes()
        front = shapely.line_locate_point(line, shapely.points(final["x"], final["y"])) if final["x"].size else []
        runout = float(along.max()) if along.size else 0.0
        point = line.interpolate(runout)
        summary["runout"] = {
            "path_length_m": float(line.length),
            "release_top_m": float(start.min()),
            "runout_m": runout,
            "runout_point": [float(point.x), float(point.y)],
            "deposit_front_m": float(np.max(front)) if len(front) else None,
            "definition": "farthest distance along the path line of a cell whose max flow height reaches the "
                          "arrival threshold (deposit_front_m: of a node at the end)",
        }
    if checkpoints is not None:
        summary["checkpoints"] = [
            {"name": str(n), "volume_passed_m3": float(checkpoints["volume_passed"].values[k]),
             "ratio_to_released": float(checkpoints["ratio_to_released"].values[k]),
             "peak_speed_m_s": float(checkpoints["peak_speed"].values[k])}
            for k, n in enumerate(checkpoints["checkpoint"].values)]
    if p.screen_polygons:
        by_screen = vol["drained_by_screen"]  # screens always run with pore pressure (the core insists)
        screens = []
        for k, name in enumerate(p.screen_names):
            drained = float(by_screen.get(k + 1, 0.0))
            screens.append({
                "name": name, "area_m2": float(p.screen_polygons[k].area),
                "cells": int(np.sum(p.screen_labels == k + 1)),
                "crossed_volume_m3": float(recorder.screen_crossed[k]),
                "drained_volume_m3": drained,
                "hydraulic_conductivity_m_s": p.screen_permeability[k] if p.screen_permeability else None,
            })
            if p.screen_drainage:  # a screen of its own conductance (docs/model.md §6); else ideal
                d = p.screen_drainage[k]
                screens[-1].update(hydraulic_conductivity_m_s=d.conductivity, filter_thickness_m=d.thickness,
                                   open_fraction=d.open_fraction, conductance_per_s=d.conductance)
                if d.clogs:  # the clogging law (docs/model.md §6.1): its depth and the open fraction it left
                    screens[-1].update(clogging_depth_m=d.clogging_depth,
                                       open_fraction_final=float(vol["open_fraction_by_screen"][k + 1]))
        summary["screens"] = screens
    if p.dams:
        summary["dams"] = [dam.summary() for dam in p.dams]
    if p.resistance_areas:
        summary["resistance"] = [a.summary(p.resistance_height) for a in p.resistance_areas]
    summary["notes"] = _notes(p, sim, maps, summary, affected)
    return summary


#: Speed (m/s) above which a node still counts as moving when the run ends (at its end time or by the energy
#: criterion).
MOVING_SPEED = 0.01


def edge_cells(p: PreparedScene) -> np.ndarray:
    """The cells on the DTM's border and those next to its nodata (bool, in the maps' order, the DTM's rows and
    columns as read): a flow there is cut off by the edge of the terrain."""
    nodata = p.grid.terrain.nodata_mask
    if nodata is not None:  # the core's terrain order (rows south to north) into the maps' (the DTM's)
        nodata = p.grid.to_dtm(nodata)
    edge = np.zeros(p.grid.shape, dtype=bool)
    edge[0, :] = edge[-1, :] = True
    edge[:, 0] = edge[:, -1] = True
    if nodata is not None:  # cells next to nodata are an edge too
        near = nodata.copy()
        near[1:, :] |= nodata[:-1, :]
        near[:-1, :] |= nodata[1:, :]
        near[:, 1:] |= nodata[:, :-1]
        near[:, :-1] |= nodata[:, 1:]
        edge |= near & ~nodata
    return edge


def _notes(p: PreparedScene, sim, maps, summary: dict, affected: np.ndarray) -> list[str]:
    """The conditions a reader must know to read the maps right: flow past the path's end, volume leaving the
    DTM or reaching its edge, flow still moving at the end time (the deposit map then says so), a step limit,
    a volume book that does not close."""
    notes = []
    v = summary["volumes_m3"]
    released = max(v["released"], 1e-300)
    run = summary.get("runout")
    cell = max(p.grid.terrain.dx, p.grid.terrain.dy)
    if run and run["runout_m"] >= run["path_length_m"] - 1.5 * cell:
        notes.append(f"flow past the path's end: the flow reached the end of the path line, so the runout is at least "
                     f"its length ({run['path_length_m']:.0f} m), not measured; extend [path] beyond the runout zone")
    if v["left_terrain"] > 1e-9 * released:
        notes.append(f"flow left the DTM: {v['left_terrain']:,.0f} m³ ({100 * v['left_terrain'] / released:.1f} % of "
                     f"released, {sim.volume.get('nodes_left_terrain', 0)} nodes); the maps miss where it went; "
                     "enlarge the DTM or check nodata holes in the path")
    if np.any(affected & edge_cells(p)):
        notes.append("flow at the DTM's edge: the flow reached the edge of the DTM (or of a nodata area), so the maps "
                     "are cut there; enlarge the DTM")
    final = sim.final_nodes()
    node_speed = np.hypot(final["vx"], final["vy"])
    speed = float(np.max(node_speed)) if node_speed.size else 0.0
    moving = node_speed > MOVING_SPEED
    summary["run"]["max_speed_at_end_m_s"] = speed
    summary["run"]["moving_volume_at_end_m3"] = float(np.sum(final["volume"][moving]))
    if sim.status == "reached end time" and speed > MOVING_SPEED:
        text = (f"still moving at the end time: the fastest node ran at {speed:.2f} m/s at {sim.time:.0f} s, so "
                "deposit_height is the flow height then, not a final deposit; raise [run] end_time")
        notes.append(text)
        maps["deposit_height"].attrs["comment"] = ("NOT a final deposit: " + text)
        maps.attrs["still_moving_at_end"] = 1
    elif sim.status == "kinetic energy below threshold" and speed > MOVING_SPEED:
        # the energy criterion ends a run whose last nodes creep on; say how much, so the deposit is read right
        share = summary["run"]["moving_volume_at_end_m3"] / max(v["final"], 1e-300)
        notes.append(f"practically at rest: the kinetic energy fell below {p.scene.run.kinetic_energy_fraction:g} "
                     f"of its peak at {sim.time:,.0f} s ([run] kinetic_energy_fraction); {int(moving.sum())} nodes "
                     f"({100 * share:.1f} % of the final volume) still moved faster than {MOVING_SPEED:g} m/s, the "
                     f"fastest at {speed:.2f} m/s")
    elif sim.status == "step limit":
        notes.append(f"step limit: the run stopped at its step limit at {sim.time:.1f} s; the maps are incomplete")
    if v.get("inflow_waiting", 0.0) > 0.0:
        notes.append(f"inflow cut by the end time: {v['inflow_waiting']:,.0f} m³ of the hydrograph "
                     f"({100 * v['inflow_waiting'] / max(v['inflow_planned'], 1e-300):.1f} %) had not entered at "
                     f"{sim.time:.0f} s; raise [run] end_time past the hydrograph's end")
    if abs(v["balance_error"]) > 1e-6 * released:
        notes.append(f"volume book open: released + entrained - final - left - drained = {v['balance_error']:.3g} m³ "
                     f"({v['balance_error'] / released:.2e} of released)")
    return notes


def _nanmax(a) -> float:
    a = np.asarray(a, dtype=np.float64)
    return float(np.nanmax(a)) if np.isfinite(a).any() else 0.0


def _versions() -> dict:
    import geopandas
    import numba
    import rioxarray
    import shapely
    import xarray

    return {"debrisflow": debrisflow.__version__, "hazard": __version__, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "xarray": xarray.__version__,
            "rioxarray": rioxarray.__version__, "geopandas": geopandas.__version__, "shapely": shapely.__version__}


__all__ = ["ProgressBar", "run_prepared", "run_scene"]
