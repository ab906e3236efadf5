"""Throughput benchmark: ``debrisflow bench``.

A square release, 2 m thick, spreading down a 30° plane (frictional, φ = 20°) with the hazard maps accumulated
every step, at about 10⁴, 10⁵ and 10⁶ release nodes, for each model level: ``1P``, ``1P+pwp`` (a 10-point
pore-pressure column per node), ``2P`` (a solid and a fluid node per release node) and ``2P+pwp`` (10-point
columns on the solid nodes). Prints a table and writes ``bench.csv`` with the columns
``model, nodes, steps, wall_s, node_steps_per_s, bytes_per_node, compile_s``; ``nodes`` counts solid and
fluid nodes, ``bytes_per_node`` is per release (solid) node.

- ``wall_s`` times the stepping only (setup and compilation excluded: the kernels are warmed up first).
- ``bytes_per_node``: the solver's arrays per node (node rows, per-step work arrays and the cell list),
  from their sizes; plus the measured growth of the process's peak resident memory for the largest run.
- ``compile_s``: the first call of the kernels in this process (loading from the on-disk cache when warm).
Separately it measures, in a fresh interpreter with a warm cache, ``import debrisflow`` plus the first step.
"""

from __future__ import annotations

import csv
import math
import resource
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np

from .config import Material, Numerics, Output, Physics, Stopping, TwoPhase
from .nodes import NodeSet
from .rheology import Rheology
from .resources import bytes_per_column, bytes_per_node, bytes_per_release_node  # noqa: F401 (re-exported)
from .simulation import simulate
from .terrain import Terrain

COLUMNS = ("model", "nodes", "steps", "wall_s", "node_steps_per_s", "bytes_per_node", "compile_s")


def spreading_scene(n_nodes: int, *, spacing: float = 1.0, slope_deg: float = 30.0):
    """Terrain and nodes for about ``n_nodes`` nodes in a square release on an inclined plane."""
    side = math.sqrt(n_nodes) * spacing
    margin = 60.0
    cell = 2.0
    length = side + 2 * margin
    terrain = Terrain.inclined_plane(slope_deg=slope_deg, length=length, width=length, spacing=cell,
                                     x0=-margin, y0=-margin)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, 2.0), spacing=spacing,
                                   bounds=(0.0, side, 0.0, side))
    return terrain, nodes


BENCH_POINTS = 10


def bench_setup(model: str, points: int = BENCH_POINTS):
    """Material, pore-pressure and two-phase descriptions of the benchmark flow at ``model``."""
    from .porepressure import PorePressure

    pore = model != "1P"
    material = Material(density=2000.0, porosity=0.4 if pore else None,
                        rheology=Rheology(law="frictional", friction_angle=20.0))
    pp = PorePressure(points=points, initial_ratio=0.5, terminal_velocity=1e-2, exponent=2.0,
                      stiffness=1e6, poisson_ratio=0.3) if pore else None
    two = TwoPhase(min_porosity=0.3) if model.startswith("2P") else None
    return material, pp, two


def run_bench(sizes=(10_000, 100_000, 1_000_000), steps=(200, 60, 20), csv_path: str | None = "bench.csv",
              progress=print, models=("1P", "1P+pwp", "2P", "2P+pwp")) -> list[dict]:
    """Rows per model and size (``bench_setup`` gives each level's description)."""
    numerics = Numerics()
    out = Output(maps=True)
    stop = Stopping(at_rest=False)
    rows = []
    for model in models:
        material, pp, two = bench_setup(model)
        t0 = time.perf_counter()
        terrain, nodes = spreading_scene(400)
        simulate(terrain, nodes, material, end_time=1e6, physics=Physics(model=model, pore_pressure=pp, two_phase=two),
                 numerics=numerics, output=out, stopping=replace(stop, max_steps=2))
        compile_s = time.perf_counter() - t0
        rows += _bench_model(model, material, pp, two, numerics, out, stop, sizes, steps, compile_s, progress)
    if csv_path:
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow(r)
    return rows


def _bench_model(model, material, pp, two, numerics, out, stop, sizes, steps, compile_s, progress):
    rows = []
    for n, k in zip(sizes, steps, strict=True):
        terrain, nodes = spreading_scene(n)
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        res = simulate(terrain, nodes, material, end_time=1e6,
                       physics=Physics(model=model, pore_pressure=pp, two_phase=two), numerics=numerics, output=out,
                       stopping=replace(stop, max_steps=k))
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        count = nodes.count * (2 if model.startswith("2P") else 1)
        row = {
            "model": model, "nodes": count, "steps": res.steps, "wall_s": round(res.stepping_time, 3),
            "node_steps_per_s": round(count * res.steps / res.stepping_time),
            "bytes_per_node": bytes_per_release_node(model, pp.points if pp else 0), "compile_s": round(compile_s, 2),
        }
        row["_rss_growth_per_node"] = (rss1 - rss0) * 1024 / nodes.count
        rows.append(row)
        if progress:
            progress(f"{row['model']:6s} {row['nodes']:9d} {row['steps']:6d} {row['wall_s']:9.2f} "
                     f"{row['node_steps_per_s']:12.3e} {row['bytes_per_node']:7d}   (peak RSS growth "
                     f"{row['_rss_growth_per_node']:.0f} B/release node)")
    return rows


def first_step_time() -> float:
    """Seconds for ``import debrisflow`` plus a one-step run, in a fresh interpreter (warm cache)."""
    code = ("import time; t=time.perf_counter(); import debrisflow as d; import numpy as np; "
            "from debrisflow.bench import spreading_scene; te, no = spreading_scene(400); "
            "d.simulate(te, no, d.Material(), end_time=1e6, stopping=d.Stopping(at_rest=False, max_steps=1)); "
            "print(time.perf_counter()-t)")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm the cache
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def format_rows(rows) -> str:
    head = f"{'model':6s} {'nodes':>9s} {'steps':>6s} {'wall_s':>9s} {'node-steps/s':>12s} {'B/node':>7s} compile_s"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['model']:6s} {r['nodes']:9d} {r['steps']:6d} {r['wall_s']:9.2f} "
                     f"{r['node_steps_per_s']:12.3e} {r['bytes_per_node']:7d} {r['compile_s']:9.2f}")
    return "\n".join(lines)
