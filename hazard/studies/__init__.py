"""Studies of many runs: ensembles of measures, sampling and probability maps, convergence with the node spacing,
optimisation, back-analysis, hazard zones.

Its modules are imported on first use (``hazard.studies.<module>`` after ``import hazard``), not by importing this
package."""

from ..common.lazy import submodules

__getattr__ = submodules(__name__)
