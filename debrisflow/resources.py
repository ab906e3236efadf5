"""What a run will need before it starts: memory per node from the array layout, and a rough step cost.

The hazard layer uses these to print an estimate before a run and to refuse one that cannot fit in memory
(``hazard.pipeline.resources``); ``debrisflow bench`` reports the same bytes per node next to its measured throughput.
"""

from __future__ import annotations

from .maps import NLAYER
from .sph import NCOL, NPF

#: Node-steps per second and per core at about 10⁵ nodes, by model level, for a node *row* (a two-phase level
#: has two rows per release node). From ``debrisflow bench`` on this project's reference machine (2 cores,
#: README.md "Speed"); a guide for estimates, not a promise: small scenes and busy machines are slower.
NODE_STEPS_PER_CORE_S = {"1P": 0.65e6, "1P+pwp": 0.54e6, "2P": 0.38e6, "2P+pwp": 0.33e6}


#: Width of a node's row in the neighbour list (``neighbours.neighbour_list``, int32): the ~19 nodes within
#: ``2 G ℓ`` of a node (up to 23 measured in the benchmark's spreading layer) and the list's spare eighth; twice
#: that when the other set is listed too.
LIST_WIDTH = {False: 30, True: 54}


def bytes_per_node(two_phase: bool = False) -> int:
    """Solver memory per node row (bytes) from the array layout: node rows (NCOL float64), the step's work arrays
    (summed heights, number density, step sizes, cell index, order, terrain sample ×7, lost, flags, old porosity,
    permutation scratch ×NCOL), the neighbour list (``LIST_WIDTH`` int32 and two int32 counts), the pair passes'
    compact copy of the neighbours' fields (``sph.NPF`` float64) and the larger of the two per-pass copies in
    cell order (the walk's 5 fields, the map pass's 8) and, in two-phase runs, the cross-set fields (4) and the
    bend scratch (2)."""
    rows = NCOL * 8
    work = 8 * 5 + 7 * 8 + 8 + 8 + 8 + NCOL * 8
    neighbours = 4 * (LIST_WIDTH[two_phase] + 2)
    copies = NPF * 8 + 8 * 8
    return rows + work + neighbours + copies + (6 * 8 if two_phase else 0)


def bytes_per_column(points: int) -> int:
    """Pore-pressure memory per node row (bytes): the column, its modal work rows (2 x points), its copy for
    permutation, the per-node coefficients and the step's per-node scratch (8 rows, plus the old height, label
    and flag)."""
    return 8 * (points + 2 * points + points + 3 + 3 + 8 + 2) + 1


def bytes_per_release_node(model: str, points: int) -> int:
    """Memory per release node of a level (bytes): one row (1P) or a solid and a fluid row (2P), each with a
    column when the level carries pore pressure (the fluid rows' columns stay empty but allocated); 1P keeps
    ``Numerics().split_reserve`` free rows per row for the nodes that split at fronts (``refine.split_rows``)."""
    from .config import Numerics

    two = model.startswith("2P")
    per_row = bytes_per_node(two) + (bytes_per_column(points) if model.endswith("+pwp") else 0)
    return int(per_row * (2 if two else 1.0 + (Numerics().split_reserve if model == "1P" else 0.0)))


def bytes_per_grid_cell(erosion: bool = False) -> int:
    """Memory per terrain cell (bytes): the bed and its slopes and curvatures (about 8 float64 layers), the map
    accumulator (NLAYER layers) and the maps handed back as xarray (about twice the accumulator), the erodible
    depth and eroded bed when erosion is on."""
    return 8 * (8 + 3 * NLAYER + (3 if erosion else 0))


def memory_estimate(release_nodes: int, model: str, column_points: int, grid_cells: int,
                    erosion: bool = False) -> int:
    """Bytes a run needs: nodes at ``model`` (``1P``, ``1P+pwp``, ``2P``, ``2P+pwp``) with ``column_points``-point
    pore-pressure columns, on a terrain of ``grid_cells`` cells."""
    return (release_nodes * bytes_per_release_node(model, column_points)
            + grid_cells * bytes_per_grid_cell(erosion))


def node_steps_per_second(model: str, cores: int) -> float:
    """Rough throughput of a level on ``cores`` cores, in release-node steps per second."""
    rows = 2 if model.startswith("2P") else 1
    return NODE_STEPS_PER_CORE_S[model] * max(1, cores) / rows


__all__ = ["NODE_STEPS_PER_CORE_S", "LIST_WIDTH", "bytes_per_node", "bytes_per_column", "bytes_per_release_node",
           "bytes_per_grid_cell", "memory_estimate", "node_steps_per_second", "kernels_ready"]


def kernels_ready() -> bool:
    """Whether the time-step kernel is compiled already, in this process or in numba's on-disk cache (else the
    first run compiles it, which takes a minute or two)."""
    import os

    from . import stepper

    kernel = stepper.advance
    if kernel.signatures:
        return True
    try:  # numba keeps its cache index beside the module; its layout is numba's own, so fail towards "compile"
        return os.path.exists(kernel._cache._cache_file._index_path)
    except AttributeError:
        return False
