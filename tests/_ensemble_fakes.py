"""A fast stand-in for a scene and its runner, for the ensemble engine's tests.

``FakeScene`` has the interface the engine uses (``replace``, ``hash``, ``path_line``, ``screens``, ``dams``);
``fake_run`` returns maps and a summary that depend only on the scene, in a known way: each screen or dam in place
cuts the volume passed by its ``strength`` (m³) and the flow height map by 10 % per measure; ``friction_angle``
lowers the flow height. A screen named ``boom`` raises a solver error; one named ``kill`` kills its worker process
(SIGKILL), and ``killonce`` does so only on its first attempt (the flag file named by
``$DEBRISFLOW_TEST_KILL_FLAG`` records it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import signal
from types import SimpleNamespace

import numpy as np
import xarray as xr

import debrisflow


@dataclasses.dataclass(frozen=True)
class FakeScene:
    screens: object = None
    friction_angle: float = 30.0
    pore_pressure_ratio: float = 0.5
    path_line: object = None
    released: float = 1000.0
    dams: object = None

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def hash(self) -> str:
        h = hashlib.sha256(json.dumps({"phi": self.friction_angle, "ru": self.pore_pressure_ratio,
                                       "v": self.released}).encode())
        if self.screens is not None:
            for name, geom in zip(self.screens["name"], self.screens.geometry, strict=True):
                h.update(name.encode() + geom.wkb)
        if self.dams is not None:
            for name, geom, height in zip(self.dams["name"], self.dams.geometry, self.dams["height"], strict=True):
                h.update(b"dam" + name.encode() + geom.wkb + float(height).hex().encode())
        return h.hexdigest()


def fake_run(scene, out_dir=None, progress=False):
    measures = [m for m in (scene.screens, scene.dams) if m is not None]
    names = [n for m in measures for n in m["name"]]
    if "kill" in names:
        os.kill(os.getpid(), signal.SIGKILL)
    if "killonce" in names:
        flag = os.environ["DEBRISFLOW_TEST_KILL_FLAG"]
        if not os.path.exists(flag):
            open(flag, "w").close()
            os.kill(os.getpid(), signal.SIGKILL)
    if "boom" in names:
        raise debrisflow.SolverError("non-finite state at t = 3 s (a fake failure)")
    strength = float(sum(m["strength"].sum() for m in measures))
    passed = scene.released - strength
    y = np.arange(0.0, 40.0, 2.0)
    x = np.arange(0.0, 60.0, 2.0)
    X, Y = np.meshgrid(x, y)
    height = (3.0 - 0.05 * (scene.friction_angle - 30.0)) * np.exp(-((X - 30) ** 2 + (Y - 20) ** 2) / 200.0)
    height = height * 0.9 ** len(names)
    speed = 2.0 * height
    pressure = 2.0 * speed**2
    attrs = {"units": "m"}
    maps = xr.Dataset({
        "max_flow_height": (("y", "x"), height, {"units": "m", "long_name": "max flow height"}),
        "max_flow_speed": (("y", "x"), speed, {"units": "m s-1", "long_name": "max flow speed"}),
        "max_impact_pressure": (("y", "x"), pressure, {"units": "kPa", "long_name": "max impact pressure"}),
    }, coords={"x": ("x", x, attrs), "y": ("y", y, attrs)})
    summary = {"checkpoints": {"cp": {"volume_passed_m3": passed, "ratio_to_released": passed / scene.released,
                                      "peak_speed_m_s": 10.0 - len(names)}},
               "runout_m": 500.0 - 10.0 * len(names), "volume": {"released": scene.released}}
    return SimpleNamespace(maps=maps, summary=summary, checkpoints=None)


@dataclasses.dataclass(frozen=True)
class CoreScene:
    """A real but small run on the core: the demo's synthetic chute (coarse nodes, a short simulated time),
    without the GIS layer. Screens are ignored (the 1P core has none); ``friction_angle`` is the Voellmy angle."""

    screens: object = None
    friction_angle: float = 11.0
    end_time: float = 20.0
    spacing: float = 6.0
    path_line: object = None

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def hash(self) -> str:
        return hashlib.sha256(json.dumps([self.friction_angle, self.end_time, self.spacing]).encode()).hexdigest()


def core_run(scene, out_dir=None, progress=False):
    from debrisflow.demo import load_scene

    terrain, release = load_scene()
    nodes = debrisflow.NodeSet.from_thickness(terrain, release, spacing=scene.spacing)
    material = debrisflow.Material(density=2000.0, rheology=debrisflow.Rheology(
        law="voellmy", friction_angle=scene.friction_angle, turbulence=500.0))
    r = debrisflow.simulate(terrain, nodes, material, end_time=scene.end_time,
                            output=debrisflow.Output(maps=True, progress=False))
    summary = {"checkpoints": {}, "runout_m": None, "volume": r.volume}
    return SimpleNamespace(maps=r.maps, summary=summary, checkpoints=None)
