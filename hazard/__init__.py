"""hazard — the GIS layer around the ``debrisflow`` core: DTM rasters and polygons in, georeferenced hazard maps
out. It imports ``debrisflow``; the core never imports it.

The public names: :class:`Scene` (a scene file, TOML, or a scene built in Python, checked key by key),
:func:`run_scene` (check the scene against its DTM, run the core, return a :class:`HazardResult` with maps on the
DTM grid, a summary and the checkpoint time series; ``HazardResult.write`` writes ``hazard.nc``, GeoTIFFs,
``summary.json``, ``quicklook.png``), :data:`MAPS` and :class:`HazardInputError` (file, field, fix).

The code lives in rooms, each a subpackage; a room imports only from the rooms above it in this list:

- ``common``: errors, interrupts, names in messages, the Dask cluster (``cluster``), the result store's JSON and
  index (``store``), the command-line option groups (``options``);
- ``scene``: the scene's keys (``sections``), their checks (``checks``), the :class:`Scene` itself (``scene``),
  the core's material records of it (``material``), the intensity class tables (``intensity``), the Kot demo
  scene (``demo``);
- ``inputs``: rasters (``dtm``) and the DTM grid (``grid``), vector layers (``vectors``), the release
  (``release``), dams, inflow lines, resistance areas, screens, checkpoint lines;
- ``pipeline``: one run: the core's inputs from a scene (``prepare``), the run (``run``), its outputs
  (``outputs``) and output folders (``outdir``), the quicklook and its map style (``quicklook``, ``mapstyle``), the
  resource estimate (``resources``);
- ``studies``: many runs: ensembles (``ensemble``, ``scenarios``, ``ranking``, ``candidates``, ``placements``,
  ``variants``, ``sampling``, ``probability``), convergence with the node spacing (``convergence``,
  ``kot_convergence``), optimisation (``optimise``), back-analysis (``backanalysis``), hazard zones (``zones``);
- ``cli``: the ``debrisflow`` command.

The names above are imported on first use (``hazard.Scene``, ``from hazard import run_scene``,
``hazard.studies.ensemble``), not by ``import hazard``: the core and the GIS stack take seconds to import, and
``debrisflow --help`` needs neither.
"""

import importlib
import os

from .common.lazy import submodules

# Before the core's first parallel kernel starts OpenMP: GNU OpenMP threads otherwise spin between parallel
# regions, and on a machine busier than its cores a run becomes tens of times slower (measured: 18 s against
# 0.4 s for a 200-node scene at load 6 on 2 cores). A user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {"MAPS": "pipeline.outputs", "HazardInputError": "common.errors", "HazardResult": "pipeline.outputs",
            "run_scene": "pipeline.run", "Scene": "scene.scene"}

__all__ = ["MAPS", "HazardInputError", "HazardResult", "Scene", "run_scene"]


_submodule = submodules(__name__)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value  # later lookups skip this function
        return value
    return _submodule(name)  # hazard.scene, hazard.studies, ... (the rooms) without importing them first


def __dir__():
    return sorted(set(globals()) | set(__all__))
