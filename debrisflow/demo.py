"""``debrisflow demo``: a debris flow down a synthetic chute onto its fan, on terrain shipped in ``data/``.

The scene (``debrisflow/data/chute_fan.npz``) is synthetic: a 5 m grid, a channel falling at 32° that flattens to 3° on
the fan, with a 2 m thick elliptical release near the top. It is made by :func:`make_chute_fan` (run this
module with ``--write-data`` to regenerate it). The run uses a Voellmy law and writes the hazard maps as NetCDF.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .config import Material, Numerics, Output, Stopping
from .errors import InputError
from .nodes import NodeSet
from .rheology import Rheology
from .simulation import simulate
from .terrain import Terrain

DATA_NAME = "chute_fan.npz"


def make_chute_fan() -> dict:
    """Elevation (m) of the synthetic chute and fan, and the release thickness (m), on a 5 m grid."""
    dx = 5.0
    x = np.arange(0.0, 1200.0 + dx / 2, dx)
    y = np.arange(-300.0, 300.0 + dx / 2, dx)
    slope = np.radians(3.0 + 29.0 * np.clip(1.0 - x / 800.0, 0.0, 1.0) ** 2)
    profile = -np.concatenate([[0.0], np.cumsum(0.5 * (np.tan(slope[1:]) + np.tan(slope[:-1])) * dx)])
    depth = 15.0 * np.clip((800.0 - x) / 300.0, 0.0, 1.0)  # channel depth fades out onto the fan
    X, Y = np.meshgrid(x, y)
    z = profile[None, :] + depth[None, :] * (1.0 - np.exp(-(Y / 40.0) ** 2)) + 1500.0
    release = np.where(((X - 150.0) / 60.0) ** 2 + (Y / 30.0) ** 2 < 1.0, 2.0, 0.0)
    return {"elevation": z.astype(np.float64), "release_thickness": release, "x0": x[0], "y0": y[0], "dx": dx,
            "dy": dx}


def data_dir() -> Path:
    """The core demo's data folder, shipped inside the package (``debrisflow/data``, package data)."""
    here = Path(__file__).resolve().parent / "data"
    if not (here / DATA_NAME).exists():
        raise InputError(f"demo data {here / DATA_NAME} not found; reinstall the package (`pip install .` from a "
                         "checkout): its data files are missing")
    return here


def load_scene(path: Path | None = None):
    path = path or data_dir() / DATA_NAME
    with np.load(path) as d:
        terrain = Terrain(d["elevation"], x0=float(d["x0"]), y0=float(d["y0"]), dx=float(d["dx"]),
                          dy=float(d["dy"]))
        release = d["release_thickness"]
    return terrain, release


def run_demo(out_dir: str | Path = "debrisflow-out", *, spacing: float = 3.0, progress: bool = True):
    """Run the demo and write ``out_dir/demo_maps.nc``; returns ``(result, path)``."""
    terrain, release = load_scene()
    nodes = NodeSet.from_thickness(terrain, release, spacing=spacing)
    material = Material(density=2000.0, rheology=Rheology(law="voellmy", friction_angle=11.0, turbulence=500.0))
    result = simulate(terrain, nodes, material, end_time=300.0, numerics=Numerics(),
                      output=Output(maps=True, progress=progress),
                      stopping=Stopping(at_rest=True, kinetic_energy_fraction=1e-3))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "demo_maps.nc"
    result.maps.attrs["title"] = "debrisflow demo: synthetic chute and fan"
    result.maps.to_netcdf(path)
    return result, path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="debrisflow demo", description=__doc__)
    p.add_argument("--out", default="debrisflow-out", help="output folder (default: debrisflow-out)")
    p.add_argument("--write-data", action="store_true", help="regenerate debrisflow/data/chute_fan.npz and exit")
    a = p.parse_args(argv)
    if a.write_data:
        target = Path(__file__).resolve().parent.parent / "data" / DATA_NAME
        np.savez_compressed(target, **make_chute_fan())
        print(f"wrote {target}")
        return 0
    t0 = time.perf_counter()
    result, path = run_demo(a.out)
    m = result.maps
    print(f"demo: {result.node_count} nodes, {result.steps} steps, t = {result.time:.1f} s ({result.status}), "
          f"wall {time.perf_counter() - t0:.1f} s")
    print(f"  released {result.volume['released']:.0f} m3, on terrain at the end {result.volume['final']:.0f} m3, "
          f"left the terrain {result.volume['left_terrain']:.0f} m3")
    print(f"  max flow height {float(m.max_flow_height.max()):.2f} m, max speed {float(m.max_flow_speed.max()):.1f} "
          f"m/s, max impact pressure {float(m.max_impact_pressure.max()):.0f} kPa")
    print(f"maps written to {path.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
