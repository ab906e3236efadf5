"""The core's records of a scene's material: its basal law (``debrisflow.Rheology``), the ``debrisflow.Material``
and the pore-pressure columns' ``debrisflow.PorePressure`` (None without ``[pore_pressure]``). A ``scene`` here is a
:class:`~hazard.scene.scene.Scene`."""

from __future__ import annotations

from dataclasses import fields

import debrisflow

from .sections import LAW_PARAMETER_DEFAULTS, MaterialSection


def rheology_of(m: MaterialSection) -> debrisflow.Rheology:
    """The core's :class:`debrisflow.Rheology` for a ``[material]`` section. A parameter at its scene default
    (:data:`LAW_PARAMETER_DEFAULTS`: the friction angle) is left out for a law that does not take it; any other key
    the law does not take is an error (the core says which)."""
    kwargs = {p.name: getattr(m, p.name) for p in debrisflow.rheology.PARAMETERS if getattr(m, p.name) is not None}
    law = debrisflow.rheology.LAW_CODES.get(m.law)
    taken = {p.name for p in debrisflow.rheology.LAWS[law].parameters} if law is not None else set()
    for name, default in LAW_PARAMETER_DEFAULTS.items():
        if name not in taken and kwargs.get(name) == default:
            del kwargs[name]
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
