"""The chunk driver of a run (validate → build state → **chunk driver** → result).

The compiled loop (``stepper.advance``) runs many steps per call; Python regains control only between chunks — at
most ``CHUNK_STEPS`` steps, each ending at the next snapshot or observation time — to keep snapshots, call the
observer, print progress, refresh the eroded bed's slopes and check the state. There is no Python work per step.
The loop's state goes from chunk to chunk and the eroded bed is refilled on a schedule of its own
(``BED_REFRESH_STEPS``), so the chunk length changes no result.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from . import stepper
from ._jit import threads_for
from .build import Run, bed_reach
from .errors import SolverError
from .fields import NODE_KEYS
from .records import Clock, Lists
from .sph import ALIVE, X, Y

#: The most steps a compiled chunk takes before Python sees the state (progress, Ctrl-C); results do not depend on
#: it (``stepper.advance`` carries its loop state from chunk to chunk).
CHUNK_STEPS = 200
#: An eroding run's bed slopes are refilled from the lowered bed at every observation or snapshot time and every
#: this many steps after one: a schedule of steps and times, not of chunks, so that it is the same whatever the
#: chunk length (docs/model.md §7).
BED_REFRESH_STEPS = 200


@dataclass
class Loop:
    """What the chunk driver ends with: time (s), steps, status code, snapshots, stepping time (s)."""

    t: float
    step: int
    status: int
    snaps: list
    stepping: float


def drive(run: Run, max_steps: int, observer, observe_interval: float | None, t_wall: float) -> Loop:
    """The chunk driver: compiled chunks of at most :data:`CHUNK_STEPS` steps, each up to the next snapshot or
    observation time; between them the snapshots, the observer, the progress line and the eroded bed (Python,
    never inside the time-step loop). The loop's state goes from chunk to chunk, and the eroded bed is refilled
    on its own schedule (:data:`BED_REFRESH_STEPS`), so the chunk length changes no result."""
    rows, counters, output, end_time = run.rows, run.counters, run.output, run.end_time
    dp = run.cols.dp
    pwp = run.pwp
    t = 0.0
    step = 0
    n = run.n
    status = stepper.REACHED_TIME
    targets = [s for s in output.snapshot_times if s <= end_time]
    snaps: list[tuple] = []
    if targets and targets[0] == 0.0:
        snaps.append((0.0, rows[:n].copy(), dp[:n].copy() if pwp else None))
        targets = targets[1:]
    next_obs = np.inf
    if observer is not None:
        observer(0.0, node_state_dict(rows[:n]))
        next_obs = observe_interval
    entrained_seen = 0.0
    last_print = 0.0
    stepping = 0.0
    # stepper.advance's loop state from chunk to chunk: (dt, live count, fresh, pending, listed); dt < 0 asks the
    # first chunk to evaluate the forces
    carry = (-1.0, 0, True, False, n)
    since_refresh = 0  # steps since the eroded bed was last refilled (or since an observation or snapshot time)
    while True:
        t_stop = min(targets[0] if targets else end_time, next_obs, end_time)
        t_chunk = time.perf_counter()
        dt, count, fresh, pending, listed = carry
        steps = min(CHUNK_STEPS, BED_REFRESH_STEPS - since_refresh, max_steps - step)
        clock = Clock(float(t), float(t_stop), int(step), int(steps), float(dt), bool(fresh), bool(pending),
                      int(listed))
        step_before = step
        with threads_for(n):
            t, step, n, code, cells, reach, wide, nbr, *carry = stepper.advance(
                rows, n, clock, run.dom, run.bed, run.par, run.basal, run.maps, run.cols, run.tp, run.ero, run.feed,
                counters, run.cell_list()._replace(count=int(count)), run.lists)
        run.buffers[0], run.buffers[1], run.buffers[2] = cells, reach, wide
        run.lists = Lists(nbr, run.lists.nown, run.lists.noth)
        stepping += time.perf_counter() - t_chunk
        since_refresh += step - step_before
        refresh = code != stepper.STEP_LIMIT or since_refresh >= BED_REFRESH_STEPS or step >= max_steps
        if refresh:
            since_refresh = 0
        if (refresh and run.ero.on and code != stepper.NOT_FINITE
                and counters.totals[stepper.C_ENTRAINED] > entrained_seen):
            # the bed the flow sees, lowered by what it eroded (slopes refilled on BED_REFRESH_STEPS' schedule)
            bed, valid = run.erosion_bed
            run.terrain.fill_grids(bed - run.ero.eroded, valid, run.bed.grids)
            run.bed.reach[:] = bed_reach(run.bed.grids, run.terrain, run.numerics, run.bed.cell, run.par.ell_max)
            entrained_seen = counters.totals[stepper.C_ENTRAINED]
        if code == stepper.NOT_FINITE:
            live = rows[:n]
            bad = ~np.all(np.isfinite(live[:, :4]), axis=1)
            where = live[np.argmax(bad)] if bad.any() else live[0]
            raise SolverError(
                f"non-finite state at t = {t:.4g} s, step {step}, near x = {where[X]:.4g}, y = {where[Y]:.4g} m "
                f"(model {run.level}); reduce cfl or check the material parameters"
            )
        if output.progress and (time.perf_counter() - last_print > 1.0 or code != stepper.STEP_LIMIT):
            last_print = time.perf_counter()
            print(f"\r  t = {t:8.2f} / {end_time:.2f} s   steps {step:7d}   nodes {int(rows[:n, ALIVE].sum()):7d}"
                  f"   wall {last_print - t_wall:6.1f} s", end="", file=sys.stderr, flush=True)
        if code == stepper.STEP_LIMIT:
            if step >= max_steps:
                status = code
                break
            continue
        if code == stepper.REACHED_TIME and t < end_time:
            if t >= next_obs:
                observer(t, node_state_dict(rows[:n]))
                next_obs = t + observe_interval
            if targets and t >= targets[0]:
                snaps.append((t, rows[:n].copy(), dp[:n].copy() if pwp else None))
                targets = targets[1:]
            continue
        status = code
        break
    if carry[3]:
        # a two-phase resort the last chunk left for the next half kick: the run ends without one
        with threads_for(n):
            n = stepper.settle(rows, run.cell_list()._replace(count=int(carry[1])), run.cols)
    if output.progress:
        print(file=sys.stderr)
    # Times asked for past an early stop see the final (resting) state.
    while targets:
        snaps.append((targets.pop(0), rows[:n].copy(), dp[:n].copy() if pwp else None))
    if observer is not None:
        observer(t, node_state_dict(rows[:n]))
    run.n = n
    return Loop(t=t, step=step, status=status, snaps=snaps, stepping=stepping)


def node_state_dict(rows: np.ndarray) -> dict[str, np.ndarray]:
    """The live nodes of ``rows`` as a dict of 1-D arrays (copies, in the columns' logical dtypes), keyed as
    ``debrisflow.fields.NODE_KEYS`` declares: id, phase (0 solid/mixture, 1 fluid), x, y (m), vx, vy, speed (m/s),
    height (bed-normal, m), volume (m³), porosity (-), basal_excess_pore_pressure (Pa)."""
    live = rows[rows[:, ALIVE] != 0.0]
    return {key: live[:, f.index].astype(f.dtype) for key, f in NODE_KEYS.items()}


__all__ = ["BED_REFRESH_STEPS", "CHUNK_STEPS", "Loop", "drive", "node_state_dict"]
