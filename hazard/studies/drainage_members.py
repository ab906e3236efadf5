"""The screens' drainage in a study's members, checked before anything runs (docs/model.md §6, §6.1).

An ensemble or an optimiser that samples a screen's open fraction, clogging depth, conductivity or filter thickness
(``parameters={"open_fraction": ("uniform", 0.1, 1.0)}``, ``--param open_fraction=uniform:0.1:1``) would otherwise
find out per screen scenario, at run time, that a member cannot be run: a distribution that can draw an open
fraction outside (0, 1] or a clogging depth <= 0, an open fraction or a clogging law on screens that drain ideally
(no conductivity and filter thickness), a drainage attribute the candidates lack. :func:`check_drainage_members`
refuses these up front with a :class:`HazardInputError` (exit 2) naming the file, the field and the fix.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..common.errors import HazardInputError
from ..scene.sections import key_owner
from .sampling import check_distributions, sample_member
from .scenarios import is_hazard_scene, screens_change

#: The ``[screens]`` drainage keys a member may sample: (what it is, unit, lowest value and whether it may be
#: reached, highest value, the rule in words).
BOUNDS = {"open_fraction": ("open fraction", "", 0.0, False, 1.0, "in (0, 1]"),
          "clogging_depth": ("clogging depth", " m", 0.0, False, math.inf, "> 0"),
          "conductivity": ("hydraulic conductivity", " m/s", 0.0, True, math.inf, ">= 0"),
          "filter_thickness": ("filter thickness", " m", 0.0, False, math.inf, "> 0")}
#: The ``[screens]`` attribute keys and the command-line option that gives generated screens the value instead.
OPTIONS = {"permeability_attribute": "--screen-conductivity", "filter_thickness_attribute": "--screen-thickness",
           "open_fraction_attribute": "--screen-open-fraction", "clogging_depth_attribute": "--screen-clogging-depth"}
#: The keys that act only on a screen of finite conductance: an ideal screen drains its whole base.
NEEDS_CONDUCTANCE = ("open_fraction", "clogging_depth")


def support(dist: tuple) -> tuple[float, float]:
    """The smallest and largest value a distribution of :mod:`hazard.studies.sampling` can draw."""
    kind, *p = dist
    if kind in ("uniform", "triangular"):
        return p[0], p[-1]
    if kind == "normal":
        return (p[2], p[3]) if len(p) == 4 else ((p[0], p[0]) if p[1] == 0 else (-math.inf, math.inf))
    # lognormal: above 0, as close to it as the tail goes
    return (p[0], p[0]) if p[1] == 0 else (math.ulp(0.0), math.inf)


def _fix(key: str, name: str) -> str:
    what, unit, lo, _, hi, rule = BOUNDS[key]
    example = {"open_fraction": "uniform:0.1:1", "clogging_depth": "lognormal:0.1:0.5",
               "conductivity": "uniform:0:1e-4", "filter_thickness": "uniform:0.05:0.2"}[key]
    return (f"give a distribution of the {what} {rule} (e.g. {name}={example}; a normal truncated: "
            "normal:MEAN:SD:LO:HI), or drop the member")


def check_drainage_members(scene, candidates, parameters: Mapping[str, tuple] | None, *, members: int = 1,
                           seed: int = 0, source: str = "parameters") -> None:
    """Refuse, before anything runs, members whose screens no scenario could run (module docstring).

    ``candidates``: the screens of the study's placements (a GeoDataFrame; None: no screens); ``parameters``: the
    members' ``{name: distribution}``, ``members`` of them drawn with ``seed`` (:func:`sample_member`); ``source``:
    where the parameters were given (``"--param"`` on the command line). Raises :class:`HazardInputError`."""
    if not is_hazard_scene(scene) or candidates is None or len(candidates) == 0:
        return
    parameters = check_distributions(parameters or {}, source)
    sampled = {}
    for name, dist in parameters.items():
        section, key = key_owner(name)
        if section != "screens" or key not in BOUNDS:
            continue
        what, unit, low, reach, high, rule = BOUNDS[key]
        lo, hi = support(dist)
        if lo < low or (lo == low and not reach) or hi > high:
            bad = lo if (lo < low or (lo == low and not reach)) else hi
            drawn = f"{bad:g}{unit}" if math.isfinite(bad) else f"values without bound {'below' if bad < 0 else 'above'}"
            raise HazardInputError(source, name, f"{dist[0]}:{':'.join(f'{v:g}' for v in dist[1:])} can draw "
                                   f"{drawn}, and a screen's {what} must be {rule}", _fix(key, name))
        sampled[key] = name
    change = screens_change(scene, candidates)
    where = candidates.attrs.get("source", "candidate screens")
    has_k = (change.get("conductivity") is not None or change.get("permeability_attribute") is not None
             or "conductivity" in sampled)
    has_d = (change.get("filter_thickness") is not None or change.get("filter_thickness_attribute") is not None
             or "filter_thickness" in sampled)
    for key in NEEDS_CONDUCTANCE:
        if key in sampled and not (has_k and has_d):
            raise HazardInputError(scene.source, "[screens]", f"the members sample {sampled[key]} ({source}), the "
                                   f"screens' {BOUNDS[key][0]}, and the screens drain ideally (no conductivity and "
                                   "filter thickness: an ideal screen drains its whole base), so every screen "
                                   "scenario would fail", "give [screens] conductivity (or permeability_attribute) and "
                                   "filter_thickness (or --screen-conductivity and --screen-thickness), or drop "
                                   "the member")
    # each member as its scenarios will build it: the scene's checks and the candidates' attribute values
    from ..inputs.screens import screen_drainage

    base = scene.replace(screens=None)
    for m in range(max(1, members) if parameters else 1):
        values = sample_member(parameters, m, seed) if parameters else {}
        label = f"member {m} ({', '.join(f'{k} = {v:.4g}' for k, v in values.items())}): " if values else ""
        try:
            built = base.replace(screens=change, **values)
            screen_drainage(built.screens, candidates, where)
        except HazardInputError as exc:
            first = getattr(exc, "errors", [exc])[0]
            sc = scene.screens
            missing = [(k, getattr(sc, k)) for k in OPTIONS if sc is not None and getattr(sc, k) is not None
                       and getattr(sc, k) not in candidates.columns]
            if missing:  # the scene's attribute, which the candidates lack: it is dropped, and that is the cause
                key, attr = missing[0]
                raise HazardInputError(where, f"attribute {attr!r}", f"the scene's [screens] {key} names it and the "
                                       f"{where} lack it, so that {label}{first.field}: {first.problem}",
                                       f"add a numeric field {attr!r} to the candidates, or give its value with "
                                       f"{OPTIONS[key]}") from None
            raise HazardInputError(first.path, first.field, f"with the {where} in place, {label}{first.problem}",
                                   first.fix) from None


__all__ = ["check_drainage_members", "support"]
