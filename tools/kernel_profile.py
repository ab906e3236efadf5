"""Per-kernel cost of the one-phase step: the kernels ``stepper.advance`` calls, timed one by one from Python.

    python tools/kernel_profile.py [--nodes 100000] [--steps 30] [--warm 20]

The run is built as ``simulate`` builds it (``build.build_run``), advanced ``--warm`` steps by the compiled loop,
then stepped ``--steps`` more times by calling the loop's kernels from Python in the loop's order (half kick,
drift, the force evaluation's parts, half kick, tally, maps, resort). Prints, per kernel, the wall and CPU
microseconds per node-step (median over the steps; the mean for those that run every few steps) and its share; and, for comparison, the compiled loop's own
cost per node-step over the same number of steps. Kernel-by-kernel calls pay Python's call overhead (a few µs
per call), which the compiled loop does not: at 10^4 nodes and more it is below 1 % of a step.

Threads: numba's (``NUMBA_NUM_THREADS``); one thread gives CPU times that machine load moves least.
"""

from __future__ import annotations

import argparse
import inspect
import time
from dataclasses import replace

import numpy as np


def _bench_run(n_nodes):
    from debrisflow.bench import bench_setup, spreading_scene
    from debrisflow.config import Numerics, Output, Physics, Stopping

    material, pp, two = bench_setup("1P")
    terrain, nodes = spreading_scene(n_nodes)
    return terrain, nodes, material, Physics(model="1P"), Numerics(), Output(maps=True), Stopping(at_rest=False)


def profile(n_nodes=100_000, steps=30, warm=20):
    from debrisflow import stepper as st
    from debrisflow.build import build_run
    from debrisflow.driver import drive
    from debrisflow.onephase import kick
    from debrisflow.records import Lists, Scratch
    from debrisflow.sph import ALIVE, HEIGHT_FIELDS, NCOL, NPF, gather_fields, pressure_acceleration, sum_heights
    from debrisflow.onephase import node_state
    from debrisflow.refine import merge_rows, split_rows
    from debrisflow.stepper import C_INFLOW_NODES

    terrain, nodes, material, physics, numerics, output, stopping = _bench_run(n_nodes)
    run = build_run(terrain, nodes, material, 1e6, physics, numerics, output, replace(stopping, max_steps=warm),
                    None)
    drive(run, warm, None, None, time.perf_counter())  # compiles (or loads) and brings the flow into motion
    rows, n = run.rows, run.n
    cap = rows.shape[0]
    sample = np.empty((cap, 7))
    lost = np.empty(cap)
    ke_node = np.empty(cap)
    bad = np.empty(cap, dtype=np.int64)
    work = Scratch(np.empty(cap), np.empty(cap), np.empty(cap), np.zeros((1, 4)), np.zeros((1, 2)),
                   np.empty((cap, NPF)))
    split_args = len(inspect.signature(split_rows.py_func).parameters)
    step_takes_bed = "bed" in inspect.signature(st.stable_step.py_func).parameters  # (the bicubic bed's reach)
    entering = np.empty(7)
    merge_flags = np.zeros(cap, dtype=np.bool_)
    split_flags = np.zeros(cap, dtype=np.bool_)
    scratch = np.empty((NCOL, cap)).T
    dp_scratch = np.empty((1, run.cols.dp.shape[1]))
    col_scratch_rows = np.empty((1, 3))
    par, dom, bed, basal, maps = run.par, run.dom, run.bed, run.basal, run.maps
    cl = run.cell_list()
    lists = run.lists
    cl, lists = st.build_lists(rows, n, dom, cl, lists)
    names = ["kick (x2)", "drift", "cell list + neighbour list", "gather fields", "sum heights", "node state",
             "pressure acceleration", "stable step", "tally", "maps", "split", "merge + resort (every resort_interval)"]
    wall = {k: [] for k in names}
    cpu = {k: [] for k in names}

    def timed(name, fn, *args):
        c0 = time.process_time()
        w0 = time.perf_counter()
        out = fn(*args)
        wall[name][-1] += time.perf_counter() - w0
        cpu[name][-1] += time.process_time() - c0
        return out

    t = 0.0
    dt = par.max_dt
    g = par.g
    for k in range(steps):
        for name in names:
            wall[name].append(0.0)
            cpu[name].append(0.0)
        timed("kick (x2)", kick, rows, n, 0.5 * dt, g, basal, bed)
        timed("drift", st.drift, rows, n, dt, bed, dom, sample, lost, bad)
        flags = (split_flags, merge_flags) if split_args > 10 else ()  # (the split pass before it took flags)
        n = timed("split", split_rows, rows, n, n, run.feed.first + run.counters.counts[C_INFLOW_NODES], par,
                  lists.nbr, lists.nown, bed, entering, run.counters, *flags)
        cl, lists = timed("cell list + neighbour list", st.build_lists, rows, n, dom, cl, lists)
        timed("gather fields", gather_fields, rows, n, HEIGHT_FIELDS, work.pf)
        if par.normalise:
            # Shepard's sums, then the heights normalised by them (stepper.evaluate)
            timed("sum heights", sum_heights, rows, work.pf, n, lists.nbr, lists.nown, dom, 1, work.hv_new, work.nu)
            timed("sum heights", sum_heights, rows, work.pf, n, lists.nbr, lists.nown, dom, 2, work.nu, work.hv_new)
        else:
            timed("sum heights", sum_heights, rows, work.pf, n, lists.nbr, lists.nown, dom, 0, work.nu, work.hv_new)
        timed("node state", node_state, rows, n, work.hv_new, g, par.kappa, par.ell_min, par.ell_max, dom.dim,
              work.pf)
        timed("pressure acceleration", pressure_acceleration, rows, work.pf, n, lists.nbr, lists.nown, dom, g,
              par.alpha, False, 0.0, 0.0, work.nu, work.approach)
        dt_next = timed("stable step", st.stable_step, rows, n, g, par.cfl, par.crossing,
                        bed if step_takes_bed else bed.cell, work.approach, par.max_dt)
        timed("kick (x2)", kick, rows, n, 0.5 * dt, g, basal, bed)
        timed("tally", st.tally, rows, n, run.counters, ke_node)
        t += dt
        timed("maps", st.update_maps, rows, n, t, cl, dom, bed, basal, maps)
        if (warm + k + 1) % par.resort_interval == 0:
            timed("merge + resort (every resort_interval)", merge_rows, rows, n, lists.nbr, lists.nown, par, bed,
                  entering, merge_flags)
            n = timed("merge + resort (every resort_interval)", st.resort, rows, cl, run.cols, scratch, dp_scratch,
                      col_scratch_rows)
        dt = dt_next
    live = int(np.count_nonzero(rows[:n, ALIVE]))
    run.n = n
    run.lists = Lists(lists.nbr, lists.nown, lists.noth)
    # the median step's cost, but for the kernels that do not run every step: their mean
    avg = {k: (np.mean if "every" in k else np.median) for k in names}
    per_w = {k: float(avg[k](v)) / live * 1e6 for k, v in wall.items()}
    per_c = {k: float(avg[k](v)) / live * 1e6 for k, v in cpu.items()}
    # the compiled loop over as many steps, on the same flow
    w0 = time.perf_counter()
    c0 = time.process_time()
    loop = drive(run, steps, None, None, time.perf_counter())
    loop_w = (time.perf_counter() - w0) / (loop.step * live) * 1e6
    loop_c = (time.process_time() - c0) / (loop.step * live) * 1e6
    return live, per_w, per_c, loop_w, loop_c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--warm", type=int, default=20)
    a = ap.parse_args(argv)
    live, per_w, per_c, loop_w, loop_c = profile(a.nodes, a.steps, a.warm)
    total_w = sum(per_w.values())
    print(f"{live} nodes, {a.steps} steps after {a.warm}; µs per node-step")
    print(f"{'kernel':32s} {'wall':>8s} {'cpu':>8s} {'share':>7s}")
    for k in per_w:
        print(f"{k:32s} {per_w[k]:8.4f} {per_c[k]:8.4f} {100 * per_w[k] / total_w:6.1f}%")
    print(f"{'sum of kernels':32s} {total_w:8.4f} {sum(per_c.values()):8.4f}")
    print(f"{'the compiled loop':32s} {loop_w:8.4f} {loop_c:8.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
