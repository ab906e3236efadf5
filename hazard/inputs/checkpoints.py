"""Checkpoint lines and screen crossings from observations of the nodes (docs/model.md §6, §9; the seed's Table 5.2).

Between two observations at ``t0 < t1`` each node moved along the segment from its position at ``t0`` to its
position at ``t1`` (straight, a good approximation when the observation interval is short against the time the
flow takes to cross a cell). A node whose segment crosses a checkpoint polyline carries its volume (m³, at ``t1``)
across it, signed ``+1`` downstream and ``-1`` upstream. Downstream is along the path line where the checkpoint
crosses it, else down the terrain's slope at the checkpoint's middle. Then

- discharge over the interval ``Q = Σ sign_i V_i / (t1 - t0)`` (m³/s), reported at ``t1``;
- volume passed ``Σ Q Δt`` (m³), its running integral;
- peak speed at the checkpoint: the largest speed (m/s, at either end of the interval) of a crossing node.

A screen's crossed volume is the volume of the distinct nodes whose segments touched the screen polygon, each
counted once, at the first time it did.

The segment tests are vectorised over nodes (numpy for the polylines, shapely for the polygons after a bounding
box filter), so an observation costs a few array passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Checkpoint:
    """A checkpoint polyline: ``name``, ``vertices`` (k, 2) in m, ``downstream`` sign per segment (+1 when a
    crossing from the segment's right to its left goes downstream, else -1)."""

    name: str
    vertices: np.ndarray
    downstream: np.ndarray


def orient_checkpoint(name: str, line, path_line=None, terrain=None) -> Checkpoint:
    """A :class:`Checkpoint` with its downstream direction from the path line (or the downslope direction)."""
    import shapely

    v = np.asarray(line.coords, dtype=np.float64)[:, :2]
    e = np.diff(v, axis=0)
    direction = None
    if path_line is not None:
        hit = shapely.intersection(line, path_line)
        if not hit.is_empty:
            p = shapely.get_coordinates(hit)[0]
            s = path_line.project(shapely.Point(p))
            a = np.asarray(path_line.interpolate(max(s - 1.0, 0.0)).coords[0][:2])
            b = np.asarray(path_line.interpolate(min(s + 1.0, path_line.length)).coords[0][:2])
            direction = b - a
    if direction is None and terrain is not None:
        mid = line.interpolate(0.5, normalized=True)
        s = terrain.sample([mid.x], [mid.y])
        direction = -np.array([s["dzdx"][0], s["dzdy"][0]])
    if direction is None or not np.any(direction):
        direction = np.array([1.0, 0.0])
    cross = e[:, 0] * direction[1] - e[:, 1] * direction[0]
    return Checkpoint(name=name, vertices=v, downstream=np.where(cross >= 0, 1.0, -1.0))


def crossings(a: np.ndarray, b: np.ndarray, cp: Checkpoint) -> np.ndarray:
    """Net signed crossings (+1 downstream, -1 upstream, 0 none) of the moves ``a[i] -> b[i]`` ((n, 2), m)
    through the polyline. A move through a vertex counts once (segments are half-open at their end)."""
    d = b - a
    net = np.zeros(a.shape[0])
    for k in range(cp.vertices.shape[0] - 1):
        p = cp.vertices[k]
        e = cp.vertices[k + 1] - p
        denom = d[:, 0] * e[1] - d[:, 1] * e[0]
        ap = p - a
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (ap[:, 0] * e[1] - ap[:, 1] * e[0]) / denom  # along the move
            u = (ap[:, 0] * d[:, 1] - ap[:, 1] * d[:, 0]) / denom  # along the segment
        hit = (denom != 0.0) & (s > 0.0) & (s <= 1.0) & (u >= 0.0) & (u < 1.0)
        # e × d > 0: the move goes from the segment's right to its left
        side = np.sign(e[0] * d[:, 1] - e[1] * d[:, 0])
        net += np.where(hit, side * cp.downstream[k], 0.0)
    return net


@dataclass
class CrossingRecorder:
    """Observer of a run: give it ``observe(t, state)`` calls (``state`` a dict of 1-D arrays ``id, x, y, speed,
    volume`` of the live nodes) and read :meth:`checkpoint_dataset` and :attr:`screen_crossed` afterwards."""

    checkpoints: list[Checkpoint]
    screens: list = field(default_factory=list)  # shapely polygons, screen k+1 is screens[k]
    times: list = field(default_factory=list)
    discharge: list = field(default_factory=list)  # per observation after the first: (ncp,) m³/s
    peak_speed: np.ndarray | None = None
    screen_crossed: np.ndarray | None = None
    _prev: dict | None = None
    _seen: list | None = None

    def __post_init__(self):
        import shapely

        self.peak_speed = np.zeros(len(self.checkpoints))
        self.screen_crossed = np.zeros(len(self.screens))
        self._seen = [np.zeros(0, dtype=np.int64) for _ in self.screens]
        for s in self.screens:
            shapely.prepare(s)
        self._bounds = [s.bounds for s in self.screens]

    def observe(self, t: float, state: dict) -> None:
        ids = np.asarray(state["id"]).astype(np.int64)
        x = np.asarray(state["x"], dtype=np.float64)
        y = np.asarray(state["y"], dtype=np.float64)
        speed = np.asarray(state["speed"], dtype=np.float64)
        vol = np.asarray(state["volume"], dtype=np.float64)
        alive = np.isfinite(x) & np.isfinite(y)
        now = {"t": float(t), "id": ids[alive], "x": x[alive], "y": y[alive], "speed": speed[alive],
               "volume": vol[alive]}
        if "x0" in state:
            now["x0"] = np.asarray(state["x0"], dtype=np.float64)[alive]
            now["y0"] = np.asarray(state["y0"], dtype=np.float64)[alive]
        prev = self._prev
        self._prev = now
        if prev is None:
            self.times.append(float(t))
            self.discharge.append(np.zeros(len(self.checkpoints)))
            self._touch_screens(now["id"], np.c_[now["x"], now["y"]], np.c_[now["x"], now["y"]], now["volume"])
            return
        dt = now["t"] - prev["t"]
        if dt <= 0.0:
            return
        _, i_prev, i_now = np.intersect1d(prev["id"], now["id"], assume_unique=True, return_indices=True)
        a = np.c_[prev["x"][i_prev], prev["y"][i_prev]]
        b = np.c_[now["x"][i_now], now["y"][i_now]]
        v = now["volume"][i_now]
        s = np.maximum(prev["speed"][i_prev], now["speed"][i_now])
        if "x0" in state and now["id"].size > i_now.size:
            # nodes that entered since the last observation (an inflow): their segment starts at the entry point
            new = np.setdiff1d(np.arange(now["id"].size), i_now, assume_unique=True)
            a = np.r_[a, np.c_[now["x0"][new], now["y0"][new]]]
            b = np.r_[b, np.c_[now["x"][new], now["y"][new]]]
            v = np.r_[v, now["volume"][new]]
            s = np.r_[s, now["speed"][new]]
            i_now = np.r_[i_now, new]
        q = np.zeros(len(self.checkpoints))
        for c, cp in enumerate(self.checkpoints):
            net = crossings(a, b, cp)
            q[c] = float(np.sum(net * v)) / dt
            if np.any(net != 0):
                self.peak_speed[c] = max(self.peak_speed[c], float(s[net != 0].max()))
        self.times.append(now["t"])
        self.discharge.append(q)
        self._touch_screens(now["id"][i_now], a, b, v)

    def _touch_screens(self, ids, a, b, v) -> None:
        import shapely

        if not self.screens or ids.size == 0:
            return
        for k, (poly, (x0, y0, x1, y1)) in enumerate(zip(self.screens, self._bounds, strict=True)):
            near = ~((np.maximum(a[:, 0], b[:, 0]) < x0) | (np.minimum(a[:, 0], b[:, 0]) > x1)
                     | (np.maximum(a[:, 1], b[:, 1]) < y0) | (np.minimum(a[:, 1], b[:, 1]) > y1))
            near &= ~np.isin(ids, self._seen[k])
            if not near.any():
                continue
            segs = shapely.linestrings(np.stack([a[near], b[near]], axis=1))
            hit = shapely.intersects(poly, segs)
            if hit.any():
                new = ids[near][hit]
                self._seen[k] = np.union1d(self._seen[k], new)
                self.screen_crossed[k] += float(v[near][hit].sum())

    def checkpoint_dataset(self, released_volume: float, crs: str | None = None):
        """``xarray.Dataset`` dims ``(checkpoint, time)``: ``discharge`` (m³/s), ``passed_volume`` (m³); per
        checkpoint ``volume_passed`` (m³), ``ratio_to_released`` (-) and ``peak_speed`` (m/s)."""
        import xarray as xr

        names = [cp.name for cp in self.checkpoints]
        times = np.asarray(self.times, dtype=np.float64)
        q = np.asarray(self.discharge, dtype=np.float64).reshape(times.size, len(names)).T
        dt = np.diff(times, prepend=times[:1])
        passed = np.cumsum(q * dt[None, :], axis=1)
        total = passed[:, -1] if times.size else np.zeros(len(names))
        return xr.Dataset(
            {
                "discharge": (("checkpoint", "time"), q, {
                    "units": "m3 s-1", "long_name": "net volume flux through the checkpoint line, positive "
                    "downstream, averaged over the observation interval ending at time"}),
                "passed_volume": (("checkpoint", "time"), passed, {
                    "units": "m3", "long_name": "net volume passed downstream through the line since the start"}),
                "volume_passed": (("checkpoint",), total, {"units": "m3", "long_name": "net volume passed"}),
                "ratio_to_released": (("checkpoint",), total / released_volume if released_volume > 0 else total,
                                      {"units": "1", "long_name": "volume passed / volume released"}),
                "peak_speed": (("checkpoint",), self.peak_speed.copy(), {
                    "units": "m s-1", "long_name": "largest speed of a node crossing the line"}),
            },
            coords={"checkpoint": ("checkpoint", names, {"long_name": "checkpoint line"}),
                    "time": ("time", times, {"units": "s", "long_name": "simulated time"}),
                    "geometry_wkt": ("checkpoint", [_wkt(cp.vertices) for cp in self.checkpoints],
                                     {"long_name": "the checkpoint line (WKT, in crs)"})},
            # rioxarray reads a global "crs" attribute (ds.rio.crs); an empty one would make it raise
            attrs={"Conventions": "CF-1.8", **({"crs": crs} if crs else {})},
        )


def _wkt(vertices: np.ndarray) -> str:
    return "LINESTRING (" + ", ".join(f"{x:.3f} {y:.3f}" for x, y in vertices) + ")"


__all__ = ["Checkpoint", "CrossingRecorder", "crossings", "orient_checkpoint"]
