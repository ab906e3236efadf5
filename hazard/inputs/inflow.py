"""Inflow hydrographs (``[inflow]``): material fed in across entry lines while the run goes on.

The section gives the entry lines (straight lines drawn across the channel, their length the section width; or
points with a ``width``, the line then laid across the bed's fall line there) and one hydrograph every line takes:
a CSV series, an inline series or a design event (volume and peak discharge). The core turns each line's
hydrograph into rows of nodes that enter at the critical-flow height and speed of their discharge
(:mod:`debrisflow.inflow`, docs/model.md §4.6); the volume they bring is the series' ``∫ Q dt`` to round-off.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import debrisflow
from debrisflow import Hydrograph, Inflow

from ..common.errors import HazardInputError
from .vectors import LINES, check_inside, feature_names, lines_of, read_layer

POINTS = ("Point",)
STRAIGHT = 1.01  # a line longer than this times its end points' distance is not straight


@dataclass(frozen=True, eq=False)
class InflowLine:
    """One entry line: its name, plan geometry (DTM CRS, m), section width (m), hydrograph and nodes."""

    name: str
    line: object
    width: float
    hydrograph: Hydrograph
    nodes: Inflow
    angle_to_path_deg: float | None = None  # entry direction against the path line's near the line (None: no path)

    def summary(self) -> dict:
        h = self.hydrograph
        speed = math.hypot(self.nodes.vx[0], self.nodes.vy[0])
        return {"name": self.name, "width_m": self.width, "volume_m3": h.volume, "peak_discharge_m3_s": h.peak,
                "start_s": float(h.time[0]), "end_s": float(h.time[-1]), "nodes": self.nodes.count,
                "first_entry_s": float(self.nodes.time[0]), "last_entry_s": float(self.nodes.time[-1]),
                "entry_direction": [float(self.nodes.vx[0] / speed), float(self.nodes.vy[0] / speed)],
                "angle_to_path_deg": self.angle_to_path_deg,
                "closure": "critical flow of each row's mean unit discharge in a rectangular section of the "
                           "line's width (docs/model.md §4.6)"}


def read_hydrograph(section, source: str) -> Hydrograph:
    """The section's hydrograph: the CSV file, the inline pairs or the design event; errors name the file,
    the field and the fix."""
    if section.hydrograph is not None:
        path = Path(section.hydrograph)
        times, flows = [], []
        try:
            with open(path, newline="") as fh:
                rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
        except (OSError, UnicodeDecodeError) as exc:
            raise HazardInputError(path, "file", f"cannot read the hydrograph ({exc})",
                                   "give a CSV file: a header, then time (s), discharge (m³/s) per row") from None
        if len(rows) < 3:
            raise HazardInputError(path, "rows", f"{max(len(rows) - 1, 0)} data row(s)",
                                   "give a header and at least two rows of time (s), discharge (m³/s)")
        for k, row in enumerate(rows[1:], start=2):
            try:
                if len(row) < 2:
                    raise ValueError
                times.append(float(row[0]))
                flows.append(float(row[1]))
            except ValueError:
                raise HazardInputError(path, f"line {k}", f"not two numbers: {','.join(row)!r}",
                                       "write time (s), discharge (m³/s) per line after the header") from None
        return _series(times, flows, path, "time column (s)", "discharge column (m³/s)", "line", 2)
    if section.discharge is not None:
        pairs = list(section.discharge)
        return _series([p[0] for p in pairs], [p[1] for p in pairs], source, "[inflow] discharge",
                       "[inflow] discharge", "pair", 1)
    try:
        return Hydrograph.design_event(float(section.volume), float(section.peak_discharge), shape=section.shape,
                                       rise_time=section.rise_time, start=float(section.start))
    except debrisflow.InputError as exc:
        field = "[inflow] shape" if "shape" in str(exc) else "[inflow] rise_time"
        raise HazardInputError(source, field, *_text_and_fix(exc)) from None


def _text_and_fix(exc) -> tuple[str, str]:
    """The core's message ``"<name>: <what>; <fix>"`` as (what, fix) for a :class:`HazardInputError`."""
    text = str(exc).split(": ", 1)[-1]
    what, _, fix = text.rpartition("; ")
    return (what, fix) if what else (text, "see docs/measures.md, 'Inflow hydrographs'")


def _series(times, flows, source, time_field: str, flow_field: str, unit: str, first: int) -> Hydrograph:
    """A checked series; messages name the ``unit`` ("line", "pair") numbered from ``first``."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(flows, dtype=float)
    if np.any(q < 0):
        k = int(np.argmax(q < 0))
        raise HazardInputError(source, flow_field, f"discharge {q[k]:g} m³/s at t = {t[k]:g} s ({unit} "
                               f"{k + first}) is negative",
                               "give discharges >= 0 (m³/s)")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise HazardInputError(source, time_field, f"time is not increasing at {unit} {k + 1 + first} ({t[k]:g} s, "
                               f"then {t[k + 1]:g} s)", "give strictly increasing times (s)")
    try:
        return Hydrograph(t, q, name=str(source))
    except debrisflow.InputError as exc:
        raise HazardInputError(source, flow_field, str(exc), "fix the series (time s, discharge m³/s)") from None


def _straight_ends(geom, name: str, k: int):
    parts = lines_of(geom)
    if len(parts) != 1:
        raise HazardInputError(name, f"feature {k} geometry", "the entry line has several parts",
                               "draw one straight line across the channel")
    line = parts[0]
    (x0, y0), (x1, y1) = line.coords[0][:2], line.coords[-1][:2]
    chord = math.hypot(x1 - x0, y1 - y0)
    if chord == 0 or line.length > STRAIGHT * chord:
        raise HazardInputError(name, f"feature {k} geometry", f"the entry line is not straight (length "
                               f"{line.length:.1f} m between end points {chord:.1f} m apart)",
                               "draw it as one straight segment across the channel")
    return (x0, y0), (x1, y1), line


def _point_ends(point, width: float, terrain):
    """A line of ``width`` centred at ``point``, across the bed's fall line there."""
    import shapely

    s = terrain.sample(np.array([point.x]), np.array([point.y]))
    gx, gy = float(s["dzdx"][0]), float(s["dzdy"][0])
    g = math.hypot(gx, gy)
    ux, uy = (-gy / g, gx / g) if g > 0 else (1.0, 0.0)  # across the gradient; flat: the core refuses it
    a = (point.x - 0.5 * width * ux, point.y - 0.5 * width * uy)
    b = (point.x + 0.5 * width * ux, point.y + 0.5 * width * uy)
    return a, b, shapely.LineString([a, b])


def prepare_inflow(section, grid, spacing: float, name: str, source: str, gravity: float = 9.81):
    """The entry lines of an ``[inflow]`` section on ``grid`` (a :class:`hazard.inputs.grid.DtmGrid`), each with its
    nodes, and all nodes as one :class:`debrisflow.inflow.Inflow` (sorted by entry time)."""
    hydrograph = read_hydrograph(section, source)
    gdf = read_layer(section.path, layer=section.layer, name=name, dtm_crs=grid.crs, kinds=LINES + POINTS,
                     what="inflow lines or points", section="[inflow]")
    # the extent here; nodata along the line is the core's check, at the nodes' entry points
    check_inside(gdf, grid, name=name, what="inflow line", data_required=False)
    names = feature_names(gdf, "name", "inflow")
    lines: list[InflowLine] = []
    for k, geom in enumerate(gdf.geometry.values):
        if geom.geom_type == "Point":
            if section.width is None:
                raise HazardInputError(source, "[inflow] width", "missing: the layer has points",
                                       "give width = <m> (the channel's width at the point), or draw lines")
            a, b, line = _point_ends(geom, float(section.width), grid.terrain)
        else:
            a, b, line = _straight_ends(geom, name, k)
        try:
            nodes = Inflow.from_hydrograph(grid.terrain, hydrograph, a, b, spacing, gravity=gravity,
                                           initial_ratio=section.initial_ratio,
                                           solid_fraction=section.solid_fraction)
        except debrisflow.InputError as exc:
            raise HazardInputError(name, f"feature {k} geometry", *_text_and_fix(exc)) from None
        lines.append(InflowLine(name=names[k], line=line, width=float(line.length), hydrograph=hydrograph,
                                nodes=nodes))
    return lines, Inflow.combine([entry.nodes for entry in lines])


def check_against_path(lines: list[InflowLine], path_line, name: str) -> list[InflowLine]:
    """Each line's entry direction (down the bed's gradient) against the path line's direction where the path
    passes the line (within twice its width): refused when the inflow would run back up the path (more than 90°),
    else recorded (``angle_to_path_deg``). A line far from the path is left as it is."""
    import dataclasses

    out = []
    for k, f in enumerate(lines):
        centre = f.line.centroid
        if path_line.distance(centre) > 2.0 * f.width:
            out.append(f)
            continue
        s = path_line.project(centre)
        a = path_line.interpolate(max(s - 5.0, 0.0))
        b = path_line.interpolate(min(s + 5.0, path_line.length))
        tx, ty = b.x - a.x, b.y - a.y
        speed = math.hypot(f.nodes.vx[0], f.nodes.vy[0])
        cos = (tx * f.nodes.vx[0] + ty * f.nodes.vy[0]) / (math.hypot(tx, ty) * speed)
        angle = math.degrees(math.acos(min(max(cos, -1.0), 1.0)))
        if angle > 90.0:
            raise HazardInputError(name, f"feature {k} geometry", f"the inflow enters down the bed's gradient, "
                                   f"{angle:.0f}° from the path line's direction there: it would run back up the path",
                                   "draw the line across the channel the path follows, and the path from the release "
                                   "down to the runout zone")
        out.append(dataclasses.replace(f, angle_to_path_deg=angle))
    return out


__all__ = ["InflowLine", "check_against_path", "prepare_inflow", "read_hydrograph"]
