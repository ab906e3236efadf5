"""Before a scene runs: how many nodes, how much memory, roughly how long — and a refusal when it cannot fit.

The node count comes from the release's plan area and the node spacing (the core's hexagonal lattice puts one
node on ``√3/2 s²``), before a single node is seeded, so a scene that would exhaust the machine is refused in
seconds with its estimate. Memory uses the core's array layout (:mod:`debrisflow.resources`) at the most
expensive model level the scene allows (``auto`` with pore pressure may choose ``2P+pwp``). The time is a rough
guide: steps from a typical signal speed, throughput from ``debrisflow bench``; the progress bar's ETA refines it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import debrisflow
from debrisflow import resources as core

from ..common.errors import HazardInputError

#: Signal speed used for the step estimate (m/s): wave speed plus flow speed of a fast debris flow. The Kot demo
#: (1,097 nodes at 4 m, cfl 0.3) took 5,534 steps over 150 s, i.e. a mean step of 0.027 s, about this speed.
TYPICAL_SIGNAL_SPEED = 50.0
#: Fixed cost per time step (s) that small scenes pay whatever their node count (parallel start-up, chunking).
STEP_OVERHEAD_S = 2e-3


@dataclass(frozen=True)
class Estimate:
    """What a run is expected to need. nodes: release nodes; model: the most expensive level it may run at;
    memory_bytes: solver arrays; steps and seconds: a rough guide if it runs to its end time."""

    nodes: int
    model: str
    column_points: int
    memory_bytes: int
    steps: int
    seconds: float
    cores: int

    def describe(self) -> str:
        """One line for the command line."""
        return (f"estimate: {self.nodes:,} nodes ({self.model}), {format_bytes(self.memory_bytes)} of memory, "
                f"~{self.steps:,} steps, ~{format_seconds(self.seconds)} on {self.cores} core(s) if it runs to "
                "its end time (rough)")

    def to_dict(self) -> dict:
        return {"nodes": self.nodes, "model": self.model, "memory_bytes": self.memory_bytes, "steps": self.steps,
                "seconds": round(self.seconds, 1), "cores": self.cores}


def estimate(*, release_area_m2: float, spacing: float, grid_cells: int, model: str, pore_pressure: bool,
             two_phase_possible: bool, column_points: int, end_time: float, cfl: float,
             erosion: bool = False, cores: int | None = None, extra_nodes: int = 0) -> Estimate:
    """Nodes, memory and time of a run from the release's plan area (m²) and the node spacing (m), plus
    ``extra_nodes`` (an inflow's, counted whole: their rows are held from the start)."""
    cell = debrisflow.lattice_cell_area(spacing)  # the core's hexagonal lattice
    block = int(math.ceil(release_area_m2 / cell)) if release_area_m2 > 0 else 0
    nodes = max(1, block + int(extra_nodes))
    level = worst_level(model, pore_pressure, two_phase_possible)
    points = column_points if level.endswith("+pwp") else 0
    memory = core.memory_estimate(nodes, level, points, grid_cells, erosion)
    kappa = debrisflow.Numerics().smoothing  # the core's default smoothing length over node spacing
    steps = max(1, int(math.ceil(end_time * TYPICAL_SIGNAL_SPEED / (cfl * kappa * spacing))))
    cores = cores or _cores()
    seconds = steps * (nodes / core.node_steps_per_second(level, cores) + STEP_OVERHEAD_S)
    return Estimate(nodes=nodes, model=level, column_points=points, memory_bytes=int(memory), steps=steps,
                    seconds=float(seconds), cores=cores)


def worst_level(model: str, pore_pressure: bool, two_phase_possible: bool) -> str:
    """The most expensive model level a run may use: the requested one, or for ``auto`` the fullest the inputs
    allow."""
    if model != "auto":
        return model
    if not pore_pressure:
        return "1P"
    return "2P+pwp" if two_phase_possible else "1P+pwp"


def available_memory() -> int:
    """Bytes of memory available to a new process now (psutil, a dependency of dask.distributed)."""
    import psutil

    return int(psutil.virtual_memory().available)


def check_memory(est: Estimate, limit: float | None, *, source: str) -> None:
    """Refuse a run whose estimate exceeds ``limit`` bytes (None: the memory available now; ``math.inf``: no
    check), naming the scene, the estimate and the fix."""
    if limit is not None and math.isinf(limit):
        return
    what = "the memory available now" if limit is None else "the memory limit"
    limit = available_memory() if limit is None else float(limit)
    if est.memory_bytes > limit:
        raise HazardInputError(
            source, "[run] node_spacing",
            f"about {est.nodes:,} nodes ({est.model}) need about {format_bytes(est.memory_bytes)} of memory, more "
            f"than {what} ({format_bytes(limit)}); nothing was run",
            "coarsen [run] node_spacing (memory falls with its square; --node-spacing on the command line), or "
            "raise the limit with --memory-limit (e.g. --memory-limit 64G, or none)")


def parse_size(text: str) -> float:
    """``"8G"``, ``"512M"``, ``"2.5GB"``, ``"none"`` → bytes (``math.inf`` for none)."""
    t = str(text).strip().upper().removesuffix("B").removesuffix("I")
    if t in ("NONE", "OFF", "0", "INF"):
        return math.inf
    scale = {"K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30, "T": 2 ** 40}
    factor = 1
    if t and t[-1] in scale:
        factor, t = scale[t[-1]], t[:-1]
    try:
        value = float(t) * factor
    except ValueError:
        raise HazardInputError("--memory-limit", "memory limit", f"{text!r} is not a size",
                               "give e.g. 8G, 512M or none") from None
    if value <= 0:
        raise HazardInputError("--memory-limit", "memory limit", f"{text!r} is not positive",
                               "give e.g. 8G, 512M or none")
    return value


def format_bytes(n: float) -> str:
    for unit, size in (("GB", 2 ** 30), ("MB", 2 ** 20), ("kB", 2 ** 10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} B"


def format_seconds(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def _cores() -> int:
    try:
        import numba

        return int(numba.get_num_threads())
    except Exception:  # pragma: no cover - numba is a dependency; a stripped install still gets an estimate
        return os.cpu_count() or 1


__all__ = ["Estimate", "available_memory", "check_memory", "estimate", "format_bytes", "parse_size",
           "worst_level"]
