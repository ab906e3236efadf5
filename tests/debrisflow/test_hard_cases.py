"""Hard cases stay stable (issue 9, item 6; docs/model.md §8.10): a 50° rock face over a flat (1P and 2P+pwp), a
V-shaped gully, a flow running up an adverse slope and back (Coulomb and frictionless), a DTM with a nodata hole
and a single-cell spike in the path (through the hazard layer, from a GeoTIFF), a 1 cm layer on a 35° slope; and
a lone node over the same terrain features, which must keep its energy.

Every flow runs at the model's defaults (``Numerics()``) and is watched at every observation
(``tests/hard_terrain.Watch``): the whole state finite and the volume books closed to 1e-9 of the released volume.
The Coulomb flows must also keep within free fall from their release points, ``s² / 2g <= Δz + 2 h0 cos θ``, the
allowance of the exact tip of a frictionless dam break (``hard_terrain.dam_break_head``); the frictionless flow,
whose exact particles may exceed that on a slope, its total energy. Each case adds its own physical check. The
lone node runs on the bicubic bed (``Numerics(bed_surface="bicubic")``, docs/model.md §1), the one on which a
bead's motion is conservative, and keeps its energy through every feature; on the default bilinear bed it gains
energy at two features, and those tests are marked ``xfail(strict=True)`` with what was measured.
"""

import dataclasses
import math

import numpy as np
import pytest

import debrisflow as df
from debrisflow.sph import X
import hard_terrain as ht
import hazard_scenes as hs

G = 9.81
BOOK_TOL = 1e-9  # relative: the volume books close to round-off


def _assert_stable(res, watch, head):
    """What every case must satisfy: finite state at every observation, closed volume books, free-fall bound."""
    assert len(watch.frames) >= 3
    assert watch.nonfinite == 0
    assert ht.volume_book(res) <= BOOK_TOL
    assert watch.excess_head <= head, (watch.excess_head, head)


def _run(terrain, nodes, material, *, head, end_time, observe=0.25, at_rest=True, physics=None):
    watch = ht.Watch(terrain, head)
    res = df.simulate(terrain, nodes, material, end_time=end_time, physics=physics,
                      output=df.Output(maps=False, observer=watch, observe_interval=observe),
                      stopping=df.Stopping(at_rest=at_rest))
    return res, watch


# ------------------------------------------------------------------------------------------- rock face
FACE_H0 = 2.0


def _rock_face_run(level):
    terrain = ht.rock_face()
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, FACE_H0), spacing=0.7,
                                      bounds=(2.0, 10.0, -6.0, 6.0))
    rheology = df.Rheology(law="frictional", friction_angle=30.0)
    if level == "1P":
        return _run(terrain, nodes, df.Material(density=2000.0, rheology=rheology), head=ht.dam_break_head(
            FACE_H0, 50.0), end_time=30.0, at_rest=False)
    n0 = 0.42
    material = df.Material(density=(1 - n0) * 2400.0 + n0 * 1000.0, porosity=n0, rheology=rheology)
    pore = df.PorePressure(initial_ratio=0.5, terminal_velocity=1e-3, exponent=2.0, stiffness=1e6,
                           poisson_ratio=0.3)
    return _run(terrain, nodes, material, head=ht.dam_break_head(FACE_H0, 50.0), end_time=30.0, at_rest=False,
                physics=df.Physics(pore_pressure=pore, two_phase=df.TwoPhase(min_porosity=0.4), model="2P+pwp"))


@pytest.mark.parametrize("level", ["1P", "2P+pwp"])
def test_rock_face_deposit_stays_put(level):
    # A 2 m block falls 20 m down a 50° face (φ = 30°) onto the flat; once every node (both phases) is at rest,
    # nothing moves for the remaining 20 s of the run.
    res, watch = _rock_face_run(level)
    assert res.attrs["model"] == level
    _assert_stable(res, watch, watch.head)
    rest = [k for k, (t, s) in enumerate(watch.frames) if t > 0 and s["speed"].max() == 0.0]
    assert rest and watch.frames[rest[0]][0] <= 12.0  # at rest at 10.75 s (1P) and 8.75 s (2P+pwp)
    first = rest[0]
    assert all(watch.frames[k][1]["speed"].max() == 0.0 for k in range(first, len(watch.frames)))
    a, b = watch.frames[first][1], watch.frames[-1][1]
    ia, ib = np.argsort(a["id"]), np.argsort(b["id"])
    assert np.array_equal(a["id"][ia], b["id"][ib])
    moved = np.hypot(a["x"][ia] - b["x"][ib], a["y"][ia] - b["y"][ib])
    assert moved.max() < 0.01
    assert b["x"].max() > ht.face_foot() + 5.0  # it reached the flat (front 36.7 m / 65.1 m, foot 25.2 m)


# ------------------------------------------------------------------------------------------- V-shaped gully
GULLY_DEPTH = 2.5  # m, the release's depth at the thalweg


def test_v_gully_flow_stays_in_the_gully():
    # The V (walls at 35°, 6 m high, rims 8.6 m from the thalweg) filled 2.5 m deep over 15 m, falling at 25° with
    # φ = 20°: in 10 s its front runs 110 m down the gully, and no node climbs out of it.
    terrain = ht.v_gully()
    tan_wall = math.tan(math.radians(35.0))
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.maximum(GULLY_DEPTH - np.abs(y) * tan_wall, 0.0),
                                      spacing=0.5, bounds=(5.0, 20.0, -4.0, 4.0))
    material = df.Material(density=2000.0, rheology=df.Rheology(law="frictional", friction_angle=20.0))
    res, watch = _run(terrain, nodes, material, head=ht.dam_break_head(GULLY_DEPTH, 25.0), end_time=10.0)
    _assert_stable(res, watch, watch.head)
    rim = ht.gully_rim()
    widest = watch.series(lambda s: np.abs(s["y"]).max())
    assert widest.max() < rim  # 3.35 m, the release's own half-width
    # and below the rims: the bed under every node is lower than the walls' top at its x
    above_thalweg = watch.series(lambda s: np.max(s["z"] + s["x"] * math.tan(math.radians(25.0))))
    assert above_thalweg.max() < 6.0
    assert res.final[:, X].max() > 100.0  # it ran: front at 132 m after 10 s


# ------------------------------------------------------------------------------------------- adverse slope
SLOPE_H0 = 1.0


def _counter_slope_run(friction_angle, end_time, at_rest=True):
    terrain = ht.counter_slope()
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, SLOPE_H0), spacing=0.7,
                                      bounds=(2.0, 12.0, -5.0, 5.0))
    law = (df.Rheology(law="frictional", friction_angle=friction_angle) if friction_angle
           else df.Rheology(law="frictionless"))
    return _run(terrain, nodes, df.Material(density=2000.0, rheology=law), head=ht.dam_break_head(SLOPE_H0, 30.0),
                end_time=end_time, observe=0.1, at_rest=at_rest)


def _mean_x(s):
    return float(np.sum(s["volume"] * s["x"]) / np.sum(s["volume"]))


def _highest_on_counter_slope(s):
    up = s["x"] > ht.counter_slope_floor()[1]
    return float(s["z"][up].max()) if up.any() else 0.0


def test_counter_slope_coulomb_runs_up_below_the_energy_line_and_comes_back():
    # 1 m released on a 30° slope 23-29 m above a 10 m valley floor, an adverse 30° slope beyond, φ = 10°.
    # Energy line (Heim): along its path a node's head z + s²/2g falls at least by μ cos θ per metre of plan
    # travel (the friction's work on planes at most 30° steep), from its release elevation plus the pressure
    # allowance.
    res, watch = _counter_slope_run(10.0, 60.0)
    _assert_stable(res, watch, watch.head)
    assert res.status == "all nodes at rest"
    mu_cos = math.tan(math.radians(10.0)) * math.cos(math.radians(30.0))
    x0: tuple[dict, dict] = ({}, {})
    margin = -math.inf
    for _, s in watch.frames:
        ids = s["id"].tolist()
        for i, x, y in zip(ids, s["x"], s["y"], strict=True):  # a node split off another starts where it was first seen
            x0[0].setdefault(i, x)
            x0[1].setdefault(i, y)
        travel = np.hypot(s["x"] - [x0[0][i] for i in ids], s["y"] - [x0[1][i] for i in ids])
        line = watch.z0[s["id"].astype(int)] + watch.head - mu_cos * travel
        margin = max(margin, float(np.max(s["z"] + s["speed"] ** 2 / (2 * G) - line)))
    # A split (debrisflow.refine) moves the parent half back up the slope by ε ℓ at its speed: its head rises by
    # at most ε ℓ sin 30° (0.25 x 2.2 m x 0.5 = 0.28 m here), its daughter's falls as much (-0.40 m without
    # splitting). Measured +0.34 m: one split-off node 0.07 m thin, at one observation (t = 10.1 s), as it slides
    # back down into the toe of the counter-slope ahead of the returning flow, whose pressure gradient pushes it
    # (0.8 m below its line 0.1 s later). The figure follows the step sequence: +0.10 m when each 0.1 s
    # observation re-evaluated the forces once more (an extra ℓ growth every two steps or so).
    assert margin <= 0.35
    assert max(_highest_on_counter_slope(s) for _, s in watch.frames) > 5.0  # it ran up: 9.3 m above the floor
    mean_x = watch.series(_mean_x)
    peak = int(np.argmax(mean_x))
    assert mean_x[peak] - mean_x[peak:].min() > 10.0  # and came back: 75.9 m -> 49.4 m


def test_counter_slope_frictionless_stays_below_the_release_and_comes_back():
    # Without friction the energy line is level: no part of the flow climbs the counter-slope above the release,
    # and its centre of mass stays below the release's; then it runs back (the maximum is at 10.4 s).
    # The energy may only fall (artificial viscosity, the shock at the foot) while every node is on the DTM (the
    # flow spreads off its sides from 7.7 s); a node-wise free-fall bound does not hold for the exact solution
    # here (hard_terrain.Watch).
    res, watch = _counter_slope_run(None, 15.0, at_rest=False)
    assert watch.nonfinite == 0 and ht.volume_book(res) <= BOOK_TOL
    terrain = ht.counter_slope()
    released = float(watch.frames[0][1]["volume"].sum())  # while none has left (nodes split: count by volume)
    whole = [s for _, s in watch.frames if float(s["volume"].sum()) >= released * (1.0 - 1e-12)]
    assert len(whole) > 50
    energy = np.array([ht.energy(terrain, s) for s in whole])
    assert energy.max() <= energy[0]
    assert energy[-1] < energy[0] - 100.0  # measured: 42.9 lost by 1 s, 402 by 7.7 s (of 28,479)
    start = watch.frames[0][1]
    highest = max(_highest_on_counter_slope(s) for _, s in watch.frames)
    assert 20.0 < highest < float(start["z"].max())  # 27.1 m against the release's 28.7 m
    centre = watch.series(lambda s: float(np.sum(s["volume"] * s["z"]) / np.sum(s["volume"])))
    on_slope = watch.times > 2.0
    assert centre[on_slope].max() < centre[0]  # 25.6 m against 26.0 m
    mean_x = watch.series(_mean_x)
    peak = int(np.argmax(mean_x))
    assert mean_x[peak] - mean_x[-1] > 30.0  # 106.2 m -> 46.7 m


# ------------------------------------------------------------------------------------------- 1 cm on 35°
def test_one_centimetre_layer_on_35_degrees_slides_as_the_closed_form():
    # A 1 cm layer (10 m x 10 m) on a 35° plane with φ = 25° < 35°: inside the layer the pressure gradient is
    # zero, so it accelerates as a block, u = g t (sin θ - tan φ cos θ) = 1.88 t m/s along the bed.
    h0 = 0.01
    terrain = df.Terrain.inclined_plane(slope_deg=35.0, length=120.0, width=40.0, spacing=1.0, y0=-20.0)
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, h0), spacing=0.5,
                                      bounds=(2.0, 12.0, -5.0, 5.0))
    material = df.Material(density=2000.0, rheology=df.Rheology(law="frictional", friction_angle=25.0))
    res, watch = _run(terrain, nodes, material, head=ht.dam_break_head(h0, 35.0), end_time=4.0, observe=0.5,
                      at_rest=False)
    _assert_stable(res, watch, watch.head)
    th = math.radians(35.0)
    accel = G * (math.sin(th) - math.tan(math.radians(25.0)) * math.cos(th))
    # the edges spread by the layer's own pressure, at most as a dam break's tip does: 2 sqrt(g h0 cos θ)
    spread = 2 * math.sqrt(G * h0 * math.cos(th))
    for t, s in watch.frames[1:]:
        exact = accel * t
        assert abs(np.median(s["speed"]) / exact - 1) < 0.005  # measured: 0 to 1e-4
        assert np.abs(s["speed"] - exact).max() < spread  # 0.036 m/s (±3.9 %) at 0.5 s against 0.57 m/s
        own = s["id"] < nodes.count  # the release's nodes (the front's daughters of splits are thinner)
        assert abs(np.median(s["height"][own]) / h0 - 1) < 0.05  # still 1 cm (0.97 cm at 4 s)
    assert watch.times[-1] == pytest.approx(4.0)


# ------------------------------------------------------------------------------------------- hole and spike
HOLE = (130.0, 145.0, 67.5, 82.5)  # x, y ranges from (X0, Y0) of the nodata cells: 3 x 2 cells of 5 m
SPIKE = (82.5, 77.5)  # the spiked cell's centre, from (X0, Y0)


def _hole_and_spike_dtm(path, spike_height):
    """The hazard tests' plane (25° for 200 m, then flat; 5 m cells) written as a GeoTIFF with -9999 nodata in
    the HOLE cells and one cell raised by ``spike_height`` m at SPIKE, both in the release's path."""
    da = hs.plane_dtm()
    x, y = np.meshgrid(da.x.values - hs.X0, da.y.values - hs.Y0)
    z = da.values.copy()
    z[np.unravel_index(np.argmin(np.hypot(x - SPIKE[0], y - SPIKE[1])), z.shape)] += spike_height
    hole = (x > HOLE[0]) & (x < HOLE[1]) & (y > HOLE[2]) & (y < HOLE[3])
    z[hole] = -9999.0
    da.copy(data=z).rio.write_nodata(-9999.0).rio.to_raster(path)
    return path, hole


def _run_hole_and_spike(tmp_path, monkeypatch, spike_height, friction_angle):
    """The scene through ``hazard.run_scene`` with the core's ``simulate`` wrapped so that a Watch sees every
    observation the run makes."""
    import hazard

    path, hole = _hole_and_spike_dtm(tmp_path / "dtm.tif", spike_height)
    scene = hazard.Scene.build(dtm=str(path), release=hs.release_gdf(), release_thickness_attribute="thickness",
                               law="coulomb", friction_angle=friction_angle, node_spacing=3.0, end_time=60.0,
                               path=hs.path_gdf(), observe_interval=0.25)
    seen = {}
    simulate = df.simulate

    def watched(terrain, *args, **kw):
        watch = seen["watch"] = ht.Watch(terrain, ht.dam_break_head(hs.THICKNESS, hs.SLOPE_DEG))
        inner = kw["output"].observer

        def observer(t, state):
            inner(t, state)
            watch(t, state)

        kw["output"] = dataclasses.replace(kw["output"], observer=observer)
        return simulate(terrain, *args, **kw)

    monkeypatch.setattr(df, "simulate", watched)
    return hazard.run_scene(scene), seen["watch"], hole


def test_nodata_hole_and_spike_in_the_path(tmp_path, monkeypatch):
    # A 20 m single-cell spike and a 15 m x 10 m nodata hole in the path of a 2 m release (φ = 20°). The hole is a
    # sink (docs/model.md §8.7): nodes that reach it leave the run with their volume booked, and the summary says
    # so; the maps are NaN over it and finite everywhere else. The spike is flowed around and over.
    result, watch, hole = _run_hole_and_spike(tmp_path, monkeypatch, 20.0, 20.0)
    sim = result.simulation
    _assert_stable(sim, watch, watch.head)
    volumes = result.summary["volumes_m3"]
    assert abs(volumes["balance_error"]) <= BOOK_TOL * volumes["released"]
    assert sim.status == "all nodes at rest"
    # nodes left, and every one of them from next to the hole, none across the DTM's edge
    assert sim.volume["nodes_left_terrain"] > 0  # 12 nodes, 196 m³
    last_seen = {}
    for _, s in watch.frames:
        last_seen.update(zip(s["id"].tolist(), zip(s["x"] - hs.X0, s["y"] - hs.Y0, strict=True), strict=True))
    final = set(sim.final_nodes()["id"].tolist())
    gone = [xy for i, xy in last_seen.items() if i not in final]
    # a node goes when it leaves the terrain or is merged into another (debrisflow.refine): every ID the run gave
    # (the release's and the daughters') is at the end, off the terrain or merged; a daughter may be given and
    # merged between two observations, so the watch sees at most that many go
    ended = sim.volume["nodes_left_terrain"] + sim.attrs["merges"]
    assert result.summary["nodes"]["count"] + sim.attrs["splits"] - len(final) == ended
    assert sim.volume["nodes_left_terrain"] <= len(gone) <= ended
    reach = 3 * hs.CELL  # the last observation was at most 0.25 s before, at most ~10 m/s
    near = [(x, y) for x, y in gone
            if HOLE[0] - reach < x < HOLE[1] + reach and HOLE[2] - reach < y < HOLE[3] + reach]
    assert len(near) >= sim.volume["nodes_left_terrain"]
    notes = " ".join(result.summary["notes"])
    assert "check nodata holes in the path" in notes and "or of a nodata area" in notes
    # maps: NaN exactly over the hole (the DTM is north-up, the maps follow it)
    height = result.maps["max_flow_height"]
    x, y = np.meshgrid(height.x.values - hs.X0, height.y.values - hs.Y0)
    in_hole = (x > HOLE[0]) & (x < HOLE[1]) & (y > HOLE[2]) & (y < HOLE[3])
    assert np.array_equal(np.isnan(height.values), in_hole) and in_hole.sum() == hole.sum() == 6
    speed = result.maps["max_flow_speed"].values
    assert np.isfinite(speed[~in_hole]).all()
    # the flow passed the spike and the hole and ran out onto the flat
    assert result.summary["runout"]["deposit_front_m"] > HOLE[1] + 20.0  # 208.5 m; the slope ends at 200 m
    drop = float(np.nanmax(watch.z0) - np.nanmin(hs.plane_dtm().values))
    assert np.nanmax(speed) < math.sqrt(2 * G * (drop + watch.head))


@pytest.fixture(scope="module")
def fast_over_spike(tmp_path_factory):
    """The hole-and-spike scene with φ = 10°: (result, watch)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        result, watch, _ = _run_hole_and_spike(tmp_path_factory.mktemp("spike"), monkeypatch, 20.0, 10.0)
    return result, watch


def test_fast_flow_over_a_spike_stays_finite_and_booked(fast_over_spike):
    # φ = 10°: the flow meets the spike at up to 17 m/s and all of it runs off the DTM's far end (too little
    # friction to stop on the 200 m flat). What a fast node does to its energy there: test_lone_node_keeps_its_energy
    result, watch = fast_over_spike
    assert len(watch.frames) >= 3 and watch.nonfinite == 0
    assert ht.volume_book(result.simulation) <= BOOK_TOL
    assert result.simulation.status == "all nodes left the terrain"


# ------------------------------------------------------------------------------------------- a lone node
def _lone_node(terrain, x0, y0, v0, end_time, bed_surface="bicubic"):
    """One frictionless node (no neighbours, so no pressure), released at (x0, y0) at v0 m/s along +x, on the
    bicubic bed (``Numerics(bed_surface="bicubic")``: the one surface, the bed's reaction as the turn of the
    velocity over a drift, the bed-turning limit of the step; docs/model.md §1, §3.3, §8.5)."""
    nodes = df.NodeSet(x=[x0], y=[y0], volume=[1.0], height=[1.0], vx=[v0])
    watch = ht.Watch(terrain, 0.0, cubic=bed_surface == "bicubic")
    df.simulate(terrain, nodes, df.Material(density=1000.0, rheology=df.Rheology(law="frictionless")),
                end_time=end_time, output=df.Output(maps=False, observer=watch, observe_interval=0.05),
                stopping=df.Stopping(at_rest=False), numerics=df.Numerics(bed_surface=bed_surface))
    return watch


def _excess(watch, x_range):
    """The node's head gain ``s²/2g - Δz - v0²/2g`` (m) at the observations with x in ``x_range``."""
    out = []
    for _, s in watch.frames:
        if s["x"].size and x_range[0] < s["x"][0] < x_range[1]:
            out.append(s["speed"][0] ** 2 / (2 * G) - (watch.z0[0] - s["z"][0]))
    return np.array(out) - watch.frames[0][1]["speed"][0] ** 2 / (2 * G)


LONE_NODE = [
    pytest.param(lambda: df.Terrain.inclined_plane(slope_deg=30.0, length=400.0, width=20.0, spacing=1.0,
                                                   y0=-10.0), 5.0, 0.0, 0.0, 6.0, (5.0, 400.0), 1e-6,
                 id="30-degree plane"),
    pytest.param(ht.counter_slope, 2.0, 0.0, 0.0, 5.2, (56.0, 62.0), 0.05,
                 id="concave 30-degree kink, 1 m cells"),  # +0.005 m
    # At 23 m/s through the kink on 0.25 m cells the node gained 8.62 m of head while the centripetal term was
    # sampled at the step's ends (0.5 m cells: 0.70 m); with that term as the turn of the bed crossed
    # (stepper.follow_bed) and steps that follow the bend (Numerics.bed_turn), +0.001 m, and so at any release
    # point (a fraction of a cell later it had gained up to 0.35 m with the bend followed but the term sampled;
    # the bend not followed, bed_turn = 1, +0.009 m)
    pytest.param(lambda: ht.counter_slope(cell=0.25), 2.0, 0.0, 0.0, 5.2, (56.0, 62.0), 0.05,
                 id="concave 30-degree kink, 0.25 m cells"),  # +0.001 m
    pytest.param(lambda: ht.counter_slope(cell=0.25), 2.1, 0.0, 0.0, 5.2, (56.0, 62.0), 0.05,
                 id="concave 30-degree kink, 0.25 m cells, released 0.1 m later"),  # +0.001 m
    pytest.param(lambda: ht.counter_slope(cell=0.5), 2.3, 0.0, 0.0, 5.2, (56.0, 62.0), 0.05,
                 id="concave 30-degree kink, 0.5 m cells, released 0.3 m later"),  # +0.001 m
    pytest.param(ht.rock_face, -8.0, 0.0, 10.0, 6.0, (5.0, 20.0), 0.1,
                 id="convex top of the 50-degree face at 10 m/s"),  # -0.035 m
    # The spike is a hill 20 m high on the bicubic bed: a node needs more than 20 m of head to pass over its top
    # (at 15 m/s, 11.5 m, it comes back: test_lone_node_turns_back_below_a_spike_it_cannot_climb)
    pytest.param(ht.spike_plane, 50.0, 50.0, 22.0, 8.0, (115.0, 400.0), 0.1,
                 id="straight over a single-cell 20 m spike at 22 m/s"),  # +0.020 m
    # 0.98 m gained while the node moved by slopes interpolated bilinearly from central differences, not the
    # gradient of the elevation it had (the force was not conservative)
    pytest.param(ht.spike_plane, 50.0, 52.5, 15.0, 8.0, (115.0, 400.0), 0.1,
                 id="past a single-cell 20 m spike at 15 m/s, 2.5 m beside its centre"),  # -0.51 m
    pytest.param(ht.spike_plane, 50.0, 55.0, 15.0, 8.0, (115.0, 400.0), 0.1,
                 id="past a single-cell 20 m spike at 15 m/s, 5 m beside its centre"),  # +0.009 m
]


def test_lone_node_turns_back_below_a_spike_it_cannot_climb():
    # Straight at the 20 m spike (a hill 20 m high on the bicubic bed) with 11.5 m of head: the node climbs its
    # flank to about that height, stops, and slides back the way it came. Up and back down the same flank the
    # step's error, first order in Numerics.bed_turn, adds up instead of cancelling as it does through a kink
    # or past the spike: +0.34 m at the default 0.5 (+0.21 m at 0.3, +0.07 m at 0.1, +0.61 m at 1).
    watch = _lone_node(ht.spike_plane(), 50.0, 50.0, 15.0, 8.0)
    head = 15.0 ** 2 / (2 * G)
    assert watch.nonfinite == 0
    top = max(float(s["z"][0]) for _, s in watch.frames if s["x"].size)
    assert 0.9 * head < top < head + 0.5  # 11.6 m against 11.47 m
    back = [(t, s) for t, s in watch.frames if s["x"].size and t > 5.0 and s["x"][0] < 85.0]
    assert back and np.all(np.diff([s["x"][0] for _, s in back]) <= 0.0)  # on the plane again, going back
    assert back[0][1]["x"][0] - back[-1][1]["x"][0] > 10.0  # 84.3 m -> 68.6 m
    gain = max(s["speed"][0] ** 2 / (2 * G) - (watch.z0[0] - s["z"][0]) for _, s in back) - head
    assert gain <= 0.5  # +0.34 m


DEFAULT_BED_GAINS = [
    pytest.param(lambda: ht.counter_slope(cell=0.25), 2.0, 0.0, 0.0, 5.2, (56.0, 62.0), 0.05,
                 id="concave 30-degree kink, 0.25 m cells", marks=pytest.mark.xfail(
                     strict=True, raises=AssertionError, reason=(
                         "on the default bilinear bed the node arrives at 23 m/s and leaves the kink with 8.62 m "
                         "more head than it brought (0.5 m cells: 0.70 m; 1 m cells: -0.23 m): the centripetal "
                         "term is sampled at the step's ends and a lone node's step crosses the whole kink, whose "
                         "curvature lives on four 0.25 m cells. On the bicubic bed, +0.001 m (above)."))),
    pytest.param(ht.spike_plane, 50.0, 52.5, 15.0, 8.0, (115.0, 400.0), 0.1,
                 id="past a single-cell 20 m spike at 15 m/s, 2.5 m beside its centre", marks=pytest.mark.xfail(
                     strict=True, raises=AssertionError, reason=(
                         "on the default bilinear bed the node comes out on the flat with 0.98 m more head: it "
                         "moves by slopes and curvatures interpolated bilinearly from central differences "
                         "(docs/model.md §1), which are not the gradient and Hessian of one surface, so round a "
                         "feature a few cells wide the force is not conservative. On the bicubic bed, -0.51 m."))),
]


def _on(bed_surface, params):
    """The cases of ``params`` on the bed ``bed_surface``, named by it."""
    return [pytest.param(*p.values, bed_surface, id=f"{bed_surface}: {p.id}", marks=p.marks) for p in params]


@pytest.mark.parametrize("build,x0,y0,v0,end_time,beyond,tolerance,bed_surface",
                         _on("bicubic", LONE_NODE) + _on("bilinear", DEFAULT_BED_GAINS))
def test_lone_node_keeps_its_energy(build, x0, y0, v0, end_time, beyond, tolerance, bed_surface):
    # Alone and frictionless, a node moves on the bed as a bead on a wire: s²/2g + Z is constant. Checked where
    # the bed is plane again beyond the feature (``beyond``: x range, m), the feature itself crossed.
    watch = _lone_node(build(), x0, y0, v0, end_time, bed_surface=bed_surface)
    gain = _excess(watch, beyond)
    assert watch.nonfinite == 0 and gain.size > 0
    assert gain.max() <= tolerance
