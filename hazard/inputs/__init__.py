"""The inputs on the DTM: rasters and the grid, vector layers, the release, dams, inflow lines, resistance areas,
screens, checkpoint lines.

Its modules are imported on first use (``hazard.inputs.<module>`` after ``import hazard``), not by importing this
package."""

from ..common.lazy import submodules

__getattr__ = submodules(__name__)
