"""The core's records of a scene's material: its basal law (``debrisflow.Rheology``), the ``debrisflow.Material``
and the pore-pressure columns' ``debrisflow.PorePressure`` (None without ``[pore_pressure]``). A ``scene`` here is a
:class:`~hazard.scene.scene.Scene`."""

from __future__ import annotations

from dataclasses import fields

import debrisflow

from .sections import MaterialSection


def rheology_of(m: MaterialSection) -> debrisflow.Rheology:
    """The core's :class:`debrisflow.Rheology` for a ``[material]`` section. The default friction angle is left
    out for laws without friction; any other key the law does not take is an error (the core says which)."""
    kwargs = {name: getattr(m, name) for name in ("friction_angle", "turbulence", "viscosity", "yield_stress")
              if getattr(m, name) is not None}
    if m.law not in ("voellmy", "frictional", "coulomb") and kwargs.get("friction_angle") == \
            MaterialSection.friction_angle:
        del kwargs["friction_angle"]
    return debrisflow.Rheology(law=m.law, **kwargs)


def material_of(scene) -> debrisflow.Material:
    m = scene.material
    return debrisflow.Material(density=m.density, rheology=rheology_of(m), porosity=m.porosity,
                               fluid_density=m.fluid_density)


def pore_pressure_of(scene) -> debrisflow.PorePressure | None:
    p = scene.pore_pressure
    if p is None:
        return None
    kwargs = {f.name: getattr(p, f.name) for f in fields(p) if getattr(p, f.name) is not None}
    ru = scene.release.pore_pressure_ratio if scene.release is not None else 0.0
    return debrisflow.PorePressure(initial_ratio=ru, **kwargs)


__all__ = ["material_of", "pore_pressure_of", "rheology_of"]
