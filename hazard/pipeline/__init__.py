"""One run: the core's inputs prepared from a scene, the run itself, its outputs and output folders, the quicklook and
its map style, the resource estimate.

Its modules are imported on first use (``hazard.pipeline.<module>`` after ``import hazard``), not by importing this
package."""

from ..common.lazy import submodules

__getattr__ = submodules(__name__)
