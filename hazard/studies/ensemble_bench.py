"""Speed figures of the ensemble engine: scaling over workers and the scheduler's overhead per scenario.

:func:`run_bench` runs ``n`` equally costly scenarios (members of the base scene under a friction angle that
varies by a hundredth of a degree) through :func:`hazard.studies.ensemble.run_ensemble` on LocalClusters of 1 and 2
workers, as processes and as threads (the kernels release the GIL), after a warm-up run on the same cluster (so
numba's cache load and the first compile are not counted). The CPU share of each row (CPU time of the scenarios
over wall time × workers) tells how much of the cores the workers got: on a machine busy with other work the
speed-up falls short of the worker count by that share. The overhead per scenario is measured twice: with a
null runner (the engine's own cost: scheduling, the store, the index, the NetCDF of a tiny map) and on the real
runs as ``(wall × workers − Σ scenario time) / n``.

Printed, never asserted: timings depend on the machine.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from types import SimpleNamespace

import numpy as np
import xarray as xr

from . import ensemble


def null_run(scene, out_dir=None, progress=False):
    """A runner that does no work: a 2 × 2 map and an empty summary (for the engine's overhead)."""
    z = np.zeros((2, 2))
    maps = xr.Dataset({"max_flow_height": (("y", "x"), z, {"units": "m"}),
                       "max_impact_pressure": (("y", "x"), z, {"units": "kPa"})},
                      coords={"x": [0.0, 1.0], "y": [0.0, 1.0]})
    return SimpleNamespace(maps=maps, summary={"checkpoints": {}, "volume": {}}, checkpoints=None)


def _friction(scene) -> float:
    mat = getattr(scene, "material", None)
    phi = getattr(mat, "friction_angle", None) if mat is not None else getattr(scene, "friction_angle", None)
    return float(phi) if phi is not None else 20.0


def _timed_run(scene, n, client, runner, workers, out, numba_threads):
    """Warm every worker with one scenario each, then time ``n`` scenarios; (wall s, Σ scenario s)."""
    phi = _friction(scene)
    params = {"friction_angle": ("uniform", phi - 0.01, phi + 0.01)}
    ensemble.run_ensemble(scene, None, members=max(workers, 2), parameters=params, seed=99, client=client,
                          runner=runner, out_dir=os.path.join(out, "warm"), resume=False, progress=False,
                          keep_maps=0, numba_threads=numba_threads)
    t0 = time.perf_counter()
    res = ensemble.run_ensemble(scene, None, members=n, parameters=params, seed=1, client=client, runner=runner,
                                out_dir=os.path.join(out, "run"), resume=False, progress=False, keep_maps=0,
                                numba_threads=numba_threads)
    wall = time.perf_counter() - t0
    return wall, float(res.scenarios["wall_time"].sum()), float(res.scenarios["cpu_time"].sum()), res.failed


#: (workers, processes, kernel threads per scenario): the ensemble's scaling with one kernel thread per scenario,
#: workers as threads, and one worker whose scenarios use the core's parallel kernels on every core instead.
CONFIGS = ((1, True, 1), (2, True, 1), (2, False, 1), (1, True, 2))


def run_bench(scene, *, n: int = 8, runner=None, configs=CONFIGS, null_scenarios: int = 40,
              null_processes: bool = True, progress=print) -> list[dict]:
    """Time ``n`` scenarios of ``scene`` per ``(workers, processes, numba_threads)`` config; returns one row per
    config plus a ``null`` row. Each row: ``config``, ``workers``, ``wall_s``, ``per_scenario_s``, ``speedup``
    (against the first config), ``overhead_s`` (per scenario)."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="ensemble-bench-") as tmp:
        for k, (w, proc, nt) in enumerate(configs):
            name = (f"{w} worker{'s' if w > 1 else ''} ({'processes' if proc else 'threads'}), "
                    f"{nt} kernel thread{'s' if nt > 1 else ''}")
            with ensemble.connect(n_workers=w, processes=proc) as c:
                wall, busy, cpu, failed = _timed_run(scene, n, c, runner, w, os.path.join(tmp, f"c{k}"), nt)
            # The share of the worker slots' time that was CPU: 1 on an idle machine; below it when other
            # processes take the cores (or, with several kernel threads, not counted: the other threads' CPU).
            row = {"config": name, "workers": w, "wall_s": wall, "per_scenario_s": wall / n,
                   "overhead_s": max(wall * w - busy, 0.0) / n, "failed": failed,
                   "cpu_share": cpu / (wall * w) if nt == 1 else float("nan")}
            row["speedup"] = rows[0]["wall_s"] / wall if rows else 1.0
            rows.append(row)
            if progress:
                progress(_row_text(row))
        with ensemble.connect(n_workers=2, processes=null_processes) as c:
            ensemble.run_ensemble(scene, None, members=2, parameters={"friction_angle": ("uniform", 20, 21)},
                                  client=c, runner=null_run, out_dir=os.path.join(tmp, "nw"), progress=False,
                                  keep_maps=0)
            t0 = time.perf_counter()
            ensemble.run_ensemble(scene, None, members=null_scenarios,
                                  parameters={"friction_angle": ("uniform", 20, 21)}, client=c, runner=null_run,
                                  out_dir=os.path.join(tmp, "null"), progress=False, keep_maps=0)
            wall = time.perf_counter() - t0
        kind = "processes" if null_processes else "threads"
        row = {"config": f"null runner, {null_scenarios} scenarios, 2 workers ({kind})", "workers": 2,
               "wall_s": wall, "per_scenario_s": wall / null_scenarios, "overhead_s": wall / null_scenarios,
               "speedup": float("nan"), "failed": 0, "cpu_share": float("nan")}
        rows.append(row)
        if progress:
            progress(_row_text(row))
    return rows


def _row_text(r: dict) -> str:
    sp = f"{r['speedup']:.2f}x" if np.isfinite(r["speedup"]) else "-"
    share = f"{r['cpu_share']:.2f}" if np.isfinite(r["cpu_share"]) else "-"
    return (f"{r['config']:<50} {r['wall_s']:8.2f} s  {r['per_scenario_s']:7.3f} s/scenario  speed-up {sp:>6}  "
            f"overhead {r['overhead_s']:.3f} s/scenario  CPU share {share:>4}")


def main(argv=None) -> int:
    """``python -m hazard.studies.ensemble_bench [SCENE.toml] [--n 8] [--spacing M]``: print the figures (default: the
    demo scene)."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m hazard.studies.ensemble_bench", description=__doc__.split("\n\n")[0])
    p.add_argument("scene", nargs="?", default=None, help="scene file (default: the demo scene, hazard/data/kot)")
    p.add_argument("--n", type=int, default=8, help="scenarios per configuration")
    p.add_argument("--spacing", type=float, default=None, help="node spacing (m) instead of the scene's")
    p.add_argument("--end-time", type=float, default=None, help="simulated time (s) instead of the scene's")
    a = p.parse_args(argv)
    from ..scene.demo import scene_path
    from ..scene.scene import Scene

    path = a.scene or scene_path()
    scene = Scene.from_toml(path)
    if a.spacing:
        scene = scene.replace(node_spacing=a.spacing)
    if a.end_time:
        scene = scene.replace(end_time=a.end_time)
    print(f"ensemble bench: {a.n} scenarios of {path} per configuration, on {os.cpu_count()} cores", flush=True)
    rows = run_bench(scene, n=a.n, progress=lambda s: print(s, flush=True))
    two = next((r for r in rows if r["workers"] == 2), None)
    if two:
        print(f"speed-up 2 vs 1 worker: {two['speedup']:.2f}x (target >= 1.7x); "
              f"engine overhead per scenario: {rows[-1]['overhead_s']:.3f} s (target < 1 s)")
    print(f"load average during the bench: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          "(other processes on the machine slow every row)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
