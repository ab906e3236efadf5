"""debrisflow — depth-integrated SPH debris-flow solver (the numerical core; numpy and numba only).

The public API:

- :class:`Terrain` — bed elevation on a regular grid;
- :class:`NodeSet` — the initial SPH nodes (seed them with ``NodeSet.from_thickness``; ``NodeSet.spacing`` their
  lattice's node spacing, :func:`lattice_cell_area` the plan area a lattice node stands for);
- :class:`Rheology`, :class:`Material` — the basal law and the material;
- :class:`Numerics`, :class:`Output`, :class:`Stopping` — how to run, what to keep and when to stop;
- :class:`Physics` — what a run models besides the material: the level, pore pressure, two phases, screens,
  erosion, resistance areas, inflow, per-area basal laws;
- :func:`simulate` — run, returning a :class:`SimulationResult` with xarray maps and snapshots;
- :class:`PorePressure` — the pore fluid: columns of excess pore pressure, drag law, skeleton stiffness;
- :class:`ScreenDrainage` — how a drainage screen lets the pore fluid out (open fraction, conductivity and
  thickness of screen and filter cake; ``Physics(screen_drainage=...)``, docs/model.md §6);
- :class:`TwoPhase` — the two-phase model's own parameters (n_min, Sr); ``Physics(model=...)`` picks the level
  (``1P``, ``1P+pwp``, ``2P``, ``2P+pwp`` or ``auto``, docs/model.md §2);
- :class:`Erosion` — an erodible bed (Hungr's law, docs/model.md §7);
- :class:`Resistance` — resistance areas, the drag of obstacles such as forest (docs/model.md §4.5);
- :class:`Hydrograph`, :class:`Inflow` — inflow hydrographs and the nodes they feed in across a line while the run
  goes on (``Physics(inflow=...)``, docs/model.md §4.6).

- :meth:`SimulationResult.final_nodes`, :meth:`SimulationResult.rasterise_snapshot` — the end state by name, a
  snapshot interpolated onto plan points;
- :data:`MAP_OUTPUTS` — the maps a run returns: name -> (layer, units, long_name, scale).

Public modules besides these names (:data:`PUBLIC_MODULES`): ``debrisflow.fields`` (the state layer's tables:
node columns, counters, status codes, map layers; ``docs/fields.md``), ``debrisflow.resources`` (memory and time
estimates before a run), ``debrisflow.rheology`` (the table of basal laws, ``LAWS``, with their parameters, units
and ranges; docs/model.md §4.1), ``debrisflow.bench`` (the throughput benchmark, ``run_bench``), ``debrisflow.fvref`` (an
independent finite-volume solver of the one-phase equations, for verification; docs/reference_solver.md),
``debrisflow.verification`` (the verification cases and their runs, such as the seed's chapter-4 dam break,
``seed_chapter4_run``, which the notebooks and the documents' figures use; docs/verification.md) and
``debrisflow.cli`` (the ``verify``, ``bench`` and ``demo`` commands).
Everything else is the core's inside and may change; ``hazard`` uses only what is public.

See ``docs/model.md`` in the repository for the equations each module implements, and where each is verified.
"""

from .config import Material, Numerics, Output, Physics, ScreenDrainage, Stopping, TwoPhase
from .erosion import Erosion
from .errors import DebrisflowError, InputError, SolverError
from .inflow import Hydrograph, Inflow
from .maps import OUTPUTS as MAP_OUTPUTS
from .nodes import NodeSet, lattice_cell_area
from .porepressure import PorePressure
from .resistance import Resistance
from .rheology import Rheology
from .simulation import SimulationResult, fit_volumes, simulate
from .terrain import Terrain, dam_raise

__version__ = "0.1.0"

#: The submodules that are public API, beside the names of ``__all__``.
PUBLIC_MODULES = ("bench", "cli", "fields", "fvref", "resources", "rheology", "verification")

__all__ = [
    "Terrain", "dam_raise", "NodeSet", "lattice_cell_area", "Rheology", "Material", "Numerics", "Output",
    "Stopping", "Physics", "ScreenDrainage", "simulate",
    "SimulationResult", "fit_volumes", "PorePressure", "TwoPhase", "Erosion", "Resistance", "Hydrograph", "Inflow",
    "DebrisflowError", "InputError",
    "SolverError", "MAP_OUTPUTS", "PUBLIC_MODULES", "__version__",
]
