"""An independent finite-volume reference for the one-phase equations of the SPH core (docs/model.md §3.1,
§3.3, §4.1–4.2): HLL fluxes with the hydrostatic reconstruction of Audusse et al. (2004), MUSCL-minmod,
SSP-RK2,
the basal law implicit with the Coulomb stop (:mod:`debrisflow.fvref.kernels`). Verification code: nothing on
the user's path (``debrisflow.simulate``) uses it. :func:`solve` runs it; ``python -m debrisflow.fvref`` prints
its verification table (:mod:`debrisflow.fvref.cases`)."""

from .solver import FVSettings, solve, vertical_thickness

__all__ = ["FVSettings", "solve", "vertical_thickness"]
