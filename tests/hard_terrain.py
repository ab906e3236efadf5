"""Synthetic terrains for the stability cases of tests/debrisflow/test_hard_cases.py (docs/model.md §8.10), and the
observer that checks a run's state at every observation.

Each terrain is a plain elevation grid (m) on square cells, x falling downstream, built as a real DTM would hold
it: kinks are not rounded, so the central-difference slopes and curvatures (docs/model.md §1) see them as they
are.
"""

from __future__ import annotations

import math

import numpy as np

import debrisflow as df

G = 9.81


def _grid(x_lo: float, x_hi: float, y_lo: float, y_hi: float, cell: float):
    x = x_lo + cell * np.arange(int(round((x_hi - x_lo) / cell)) + 1)
    y = y_lo + cell * np.arange(int(round((y_hi - y_lo) / cell)) + 1)
    return x, y


def rock_face(*, height: float = 30.0, face_deg: float = 50.0, top: float = 10.0, flat: float = 80.0,
              half_width: float = 25.0, cell: float = 1.0) -> df.Terrain:
    """A plateau (x < 0), a plane face falling ``height`` m at ``face_deg`` (0 <= x <= height / tan), then a flat
    at z = 0 for ``flat`` m; ``2 half_width`` m across (y centred on 0). The face's top and foot are sharp kinks."""
    foot = height / math.tan(math.radians(face_deg))
    x, y = _grid(-top, foot + flat, -half_width, half_width, cell)
    z = np.clip(height - x * math.tan(math.radians(face_deg)), 0.0, height)
    return df.Terrain(np.tile(z, (y.size, 1)), x0=x[0], y0=y[0], dx=cell, dy=cell)


def face_foot(height: float = 30.0, face_deg: float = 50.0) -> float:
    """Plan x (m) of the rock face's foot."""
    return height / math.tan(math.radians(face_deg))


def v_gully(*, slope_deg: float = 25.0, wall_deg: float = 35.0, wall_height: float = 6.0, length: float = 160.0,
            half_width: float = 20.0, cell: float = 1.0) -> df.Terrain:
    """A straight V-shaped gully falling at ``slope_deg`` in +x: walls at ``wall_deg`` rise ``wall_height`` m
    from the thalweg (y = 0) to the rims (:func:`gully_rim`) and stay level beyond them, out to
    ``|y| = half_width``. The thalweg and the rims are sharp kinks."""
    x, y = _grid(0.0, length, -half_width, half_width, cell)
    across = np.minimum(np.abs(y) * math.tan(math.radians(wall_deg)), wall_height)
    z = -x[None, :] * math.tan(math.radians(slope_deg)) + across[:, None]
    return df.Terrain(z, x0=x[0], y0=y[0], dx=cell, dy=cell)


def gully_rim(wall_deg: float = 35.0, wall_height: float = 6.0) -> float:
    """Half-width (m) of the V between its rims."""
    return wall_height / math.tan(math.radians(wall_deg))


def counter_slope(*, drop: float = 30.0, down_deg: float = 30.0, bottom: float = 10.0, up_deg: float = 30.0,
                  rise: float = 60.0, half_width: float = 30.0, cell: float = 1.0) -> df.Terrain:
    """A slope falling ``drop`` m at ``down_deg`` from x = 0, a flat valley floor ``bottom`` m long at z = 0, and
    an adverse slope rising at ``up_deg`` to ``rise`` m (higher than the release, so nothing tops it). The
    breaks of slope are sharp kinks."""
    x1 = drop / math.tan(math.radians(down_deg))
    x2 = x1 + bottom
    x3 = x2 + rise / math.tan(math.radians(up_deg))
    x, y = _grid(-5.0, x3, -half_width, half_width, cell)
    z = np.where(x < x1, drop - x * math.tan(math.radians(down_deg)),
                 np.where(x < x2, 0.0, (x - x2) * math.tan(math.radians(up_deg))))
    z = np.minimum(z, max(drop, rise))
    return df.Terrain(np.tile(z, (y.size, 1)), x0=x[0], y0=y[0], dx=cell, dy=cell)


def counter_slope_floor(drop: float = 30.0, down_deg: float = 30.0, bottom: float = 10.0) -> tuple[float, float]:
    """Plan x (m) where the valley floor begins and ends."""
    x1 = drop / math.tan(math.radians(down_deg))
    return x1, x1 + bottom


class Watch:
    """An observer for ``simulate(output=Output(observer=..., observe_interval=...))`` that checks what every state
    must satisfy and keeps what the cases measure.

    At every observation: every array of the state finite (``nonfinite`` counts the observations where one was
    not), and the free-fall bound. A node's kinetic head ``s² / 2g`` (``s`` its speed along the bed, m/s) may not
    exceed its drop from where it was released, ``Δz = Z(release) - Z(now)`` (bed elevations, m), plus an
    allowance ``head`` (m) for the pressure of the release pushing it: ``excess_head`` is the largest
    ``s²/2g - Δz`` seen (m), ``freefall_ratio`` the largest ``s / sqrt(2 g (Δz + head))``.

    The allowance (:func:`dam_break_head`): on a frictionless plane at ``θ`` the tip of a dam break of depth
    ``h0`` runs at ``u = 2 sqrt(g h0 cos θ) + g sin θ t`` (Ritter's front, from the Riemann invariant of the
    shallow-water equations), so ``u² = 4 g h0 cos θ + 2 g Δz`` exactly: a pressure head of ``2 h0 cos θ``. It is a
    yardstick, not a theorem: the exact solution's particles behind the tip are pushed later, at the bulk's
    speed, and on a slope gain more — a particle that the rarefaction reaches at ``t0`` has
    ``u² - 2 g Δz = 4 c² (1 - r)² + 2 a c t (r - r³)``, ``r = (t0/t)^(1/3)``, ``c = sqrt(g h0 cos θ)``, ``a`` the
    bulk's acceleration along the bed, up to 2.62 m of head at 4 s for 1 m on a frictionless 30° plane against
    the tip's 1.73 m. Friction cuts ``a`` to ``g (sin θ - tan φ cos θ)`` and takes its work from every particle;
    the Coulomb cases of tests/debrisflow/test_hard_cases.py stay well inside ``2 h0 cos θ``, and a frictionless flow
    is checked by its total energy instead (:func:`energy`).

    ``frames`` keeps ``(t, state)`` of every observation, the state with the bed elevation ``z`` (m) added
    (copies of the live nodes; the cases are small), sampled on the bed the run moves on (``cubic``: the
    bicubic surface of ``Numerics(bed_surface="bicubic")``).
    """

    def __init__(self, terrain: df.Terrain, head: float, g: float = G, cubic: bool = False):
        self.terrain = terrain
        self.cubic = cubic
        self.head = float(head)
        self.g = g
        self.z0: np.ndarray | None = None
        self.nonfinite = 0
        self.excess_head = -math.inf
        self.freefall_ratio = 0.0
        self.frames: list[tuple[float, dict]] = []

    def __call__(self, t: float, state: dict) -> None:
        if not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in state.values()):
            self.nonfinite += 1
            return
        ids = state["id"].astype(np.int64)
        z = self.terrain.sample(state["x"], state["y"], cubic=self.cubic)["elevation"]
        if self.z0 is None:
            self.z0 = np.full(int(ids.max()) + 1 if ids.size else 0, np.nan)
            self.z0[ids] = z
        if ids.size and ids.max() >= self.z0.size:
            self.z0 = np.r_[self.z0, np.full(int(ids.max()) + 1 - self.z0.size, np.nan)]
        new = np.isnan(self.z0[ids])
        if np.any(new):
            # a node split off another since the last observation (debrisflow.refine): held from here on to its
            # head when first seen, which its parent's bound covered
            self.z0[ids[new]] = z[new] + state["speed"][new] ** 2 / (2.0 * self.g)
        self.frames.append((t, {k: np.array(v) for k, v in state.items()} | {"z": z}))
        if not ids.size:
            return
        dz = self.z0[ids] - z
        kinetic = state["speed"] ** 2 / (2.0 * self.g)
        self.excess_head = max(self.excess_head, float(np.max(kinetic - dz)))
        bound = np.sqrt(2.0 * self.g * np.maximum(dz + self.head, 1e-300))
        self.freefall_ratio = max(self.freefall_ratio, float(np.max(state["speed"] / bound)))

    @property
    def times(self) -> np.ndarray:
        return np.array([t for t, _ in self.frames])

    def series(self, fn) -> np.ndarray:
        """``fn(state)`` at every observation kept."""
        return np.array([fn(s) for _, s in self.frames])


def energy(terrain: df.Terrain, state: dict, g: float = G) -> float:
    """Mechanical energy of the live nodes per unit density (m⁵/s²): kinetic ``½ s²``, the bed's potential
    ``g Z`` and the layer's own ``½ g h cos θ`` (its centre of mass half a bed-normal height above the bed), each
    times the node's volume."""
    s = terrain.sample(state["x"], state["y"])
    cos = 1.0 / np.sqrt(1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2)
    return float(np.sum(state["volume"] * (0.5 * state["speed"] ** 2 + g * s["elevation"]
                                           + 0.5 * g * state["height"] * cos)))


def spike_plane(*, height: float = 20.0, cell: float = 5.0) -> df.Terrain:
    """A flat 400 m x 105 m (5 m cells) with one cell raised by ``height`` m at x = 100, y = 50."""
    z = np.zeros((21, 80))
    z[int(round(50.0 / cell)), int(round(100.0 / cell))] = height
    return df.Terrain(z, dx=cell, dy=cell)


def dam_break_head(h0: float, slope_deg: float) -> float:
    """The pressure head (m) the front of a frictionless dam break of depth ``h0`` (m) on a plane at ``slope_deg``
    gains beyond free fall, ``2 h0 cos θ`` (see :class:`Watch`)."""
    return 2.0 * h0 * math.cos(math.radians(slope_deg))


def volume_book(res: df.SimulationResult) -> float:
    """What the volume books leave open, relative to the released volume: released + entrained - on the terrain
    at the end - left the terrain - drained (``res.volume``, m³)."""
    v = res.volume
    open_ = (v["released"] + v.get("entrained", 0.0) - v["final"] - v["left_terrain"] - v.get("drained", 0.0))
    return abs(open_) / v["released"]
