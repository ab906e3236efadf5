"""The run's typed groups (``Physics``, ``Output``, ``Stopping``), the node set's spacing and the lattice's cell."""

import math

import numpy as np
import pytest

import debrisflow as df
from debrisflow.config import config_hash, to_dict
from debrisflow.errors import InputError


def _plane_block(spacing=1.0):
    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=40.0, width=20.0, spacing=1.0)
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=spacing,
                                      bounds=(5.0, 12.0, 6.0, 14.0))
    return terrain, nodes


def test_the_observer_does_not_enter_the_configuration_hash():
    seen = []
    quiet = df.Output(maps=False)
    watched = df.Output(maps=False, observer=lambda t, s: seen.append(t), observe_interval=0.5)
    assert "observer" not in to_dict(watched) and "observe_interval" not in to_dict(watched)
    assert config_hash(quiet) == config_hash(watched)
    assert "max_steps" not in to_dict(df.Stopping(max_steps=3))


@pytest.mark.parametrize("bad", [-1, 2.5, True, "10"])
def test_max_steps_must_be_a_whole_number(bad):
    with pytest.raises(InputError, match="max_steps"):
        df.Stopping(max_steps=bad)


@pytest.mark.parametrize("group, value", [("physics", df.Output()), ("numerics", df.Stopping()),
                                          ("output", df.Physics()), ("stopping", df.Numerics())])
def test_a_group_of_the_wrong_type_is_named(group, value):
    terrain, nodes = _plane_block()
    with pytest.raises(InputError, match=f"{group} must be a debrisflow"):
        df.simulate(terrain, nodes, df.Material(), end_time=1.0, **{group: value})


def test_max_steps_and_the_observer_come_through_their_groups():
    terrain, nodes = _plane_block()
    times = []
    res = df.simulate(terrain, nodes, df.Material(), end_time=10.0,
                      output=df.Output(maps=False, observer=lambda t, s: times.append(t), observe_interval=1.0),
                      stopping=df.Stopping(at_rest=False, max_steps=3))
    assert res.steps == 3 and res.status == "step limit"
    assert times[0] == 0.0 and times[-1] == res.time and len(times) == 2  # three steps stay short of 1 s


def test_a_lattice_node_set_carries_its_spacing_and_cell():
    terrain, nodes = _plane_block(spacing=1.5)
    assert nodes.spacing == 1.5
    assert df.lattice_cell_area(1.5) == pytest.approx(1.5 * 1.5 * math.sqrt(3.0) / 2.0, rel=1e-15)
    assert df.lattice_cell_area(1.5, "square") == 2.25
    # a node's volume is its vertical thickness times the lattice cell (cos 30° on the plane)
    assert np.allclose(nodes.volume, df.lattice_cell_area(1.5) / math.cos(math.radians(30.0)), rtol=1e-12)
    assert df.fit_volumes(terrain, nodes).spacing == 1.5
    hand = df.NodeSet(x=nodes.x, y=nodes.y, volume=nodes.volume, height=nodes.height)
    assert hand.spacing is None
    with pytest.raises(InputError, match="spacing"):
        df.NodeSet(x=nodes.x, y=nodes.y, volume=nodes.volume, height=nodes.height, spacing=-1.0)
