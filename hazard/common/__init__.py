"""Shared machinery of the GIS layer: errors, interrupts, the Dask cluster, the result store, the command-line option
groups.

Its modules are imported on first use (``hazard.common.<module>`` after ``import hazard``), not by importing this
package."""

from .lazy import submodules

__getattr__ = submodules(__name__)
