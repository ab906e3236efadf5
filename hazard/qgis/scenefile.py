"""The scene file a run from QGIS layers writes next to its outputs: the layers the user picked (exported to one
GeoPackage beside it), the material law and its parameters, the node spacing and end time, as a TOML scene file
in the format of docs/scenes.md, so that the run can be repeated from the command line.

Standard library only (it runs inside QGIS's Python); ``tests/hazard/test_qgis_command.py`` reads what it writes
with :class:`hazard.Scene`.
"""

from __future__ import annotations

import math

#: The first line of every scene file the plugin writes: how the plugin knows a folder's scene file is its own.
HEADER = "# scene written by the debrisflow QGIS plugin: rerun with `debrisflow run scene.toml`"
#: The GeoPackage beside the scene file that holds the exported layers.
LAYERS_FILE = "scene-layers.gpkg"
#: The basal laws the algorithm offers (the core's, docs/scenes.md "[material]").
LAWS = ("voellmy", "coulomb", "frictional", "bingham", "herschel_bulkley", "newtonian", "frictionless")
#: The layer roles a run from layers takes: role -> (scene section, the key naming its attribute or None).
ROLES = {"release": "release", "screens": "screens", "dams": "dams", "inflow": "inflow",
         "resistance": "resistance", "checkpoints": "checkpoints", "path": "path"}


def toml_value(value) -> str:
    """``value`` (str, bool, int, float or a list of them) as TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"not a finite number: {value}")
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML for {type(value).__name__}")


def scene_text(sections: dict[str, dict], *, title: str = "", extra: str = "") -> str:
    """A scene file of ``sections`` (section -> key -> value; keys with value None left out), after the
    plugin's :data:`HEADER` and ``title``; ``extra`` (TOML the user typed: further keys and sections) at the end."""
    lines = [HEADER]
    if title:
        lines.append(f"title = {toml_value(title)}")
    for name, keys in sections.items():
        keys = {k: v for k, v in keys.items() if v is not None}
        lines += ["", f"[{name}]"] + [f"{k} = {toml_value(v)}" for k, v in keys.items()]
    if extra and extra.strip():
        lines += ["", "# added in the algorithm's dialog", extra.strip()]
    return "\n".join(lines) + "\n"


def layers_scene(dtm: str, layers: dict[str, str], *, thickness_attribute: str | None = None,
                 thickness: float | None = None, material: dict | None = None, pore_pressure: dict | None = None,
                 attributes: dict[str, dict] | None = None, node_spacing: float | None = None,
                 end_time: float | None = None, out_dir: str = ".", title: str = "", extra: str = "") -> str:
    """The scene file of a run from layers: ``dtm`` the DTM raster's path; ``layers`` role (:data:`ROLES`) -> the
    layer's name in :data:`LAYERS_FILE`; the release's ``thickness_attribute`` or one ``thickness`` (m);
    ``material`` the ``[material]`` keys (``law`` and its parameters); ``pore_pressure`` the ``[pore_pressure]``
    keys (None: none); ``attributes`` role -> further keys of its section (e.g. ``{"screens":
    {"permeability_attribute": "k"}}``); ``node_spacing`` (m), ``end_time`` (s) into ``[run]``; ``out_dir`` the
    ``[output] dir``."""
    attributes = attributes or {}
    sections: dict[str, dict] = {"dtm": {"path": dtm}}
    if "release" not in layers:
        raise ValueError("a run needs a release layer")
    for role in ROLES:
        if role not in layers:
            continue
        keys = {"path": LAYERS_FILE, "layer": layers[role]}
        if role == "release":
            if thickness_attribute:
                keys["thickness_attribute"] = thickness_attribute
            else:
                keys["thickness"] = float(thickness if thickness is not None else 1.0)
        keys.update(attributes.get(role, {}))
        sections[ROLES[role]] = keys
        if role == "release":
            sections["material"] = dict(material or {"law": "voellmy"})
            if pore_pressure is not None:
                sections["pore_pressure"] = dict(pore_pressure)
    sections["run"] = {"node_spacing": node_spacing, "end_time": end_time}
    sections["output"] = {"dir": out_dir}
    return scene_text(sections, title=title, extra=extra)


def is_plugin_scene(text: str) -> bool:
    """Whether a scene file's text is one the plugin wrote (its first line is :data:`HEADER`)."""
    return text.splitlines()[:1] == [HEADER]


__all__ = ["HEADER", "LAWS", "LAYERS_FILE", "ROLES", "is_plugin_scene", "layers_scene", "scene_text", "toml_value"]
