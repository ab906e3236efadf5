"""Reference runs for refactors: thirteen short runs that together take every kernel path of the core (one- and
two-phase, pore-pressure columns, screens, erosion, dams, resistance areas, an inflow hydrograph, node splitting and
merging, every basal law, the 1-D flume), saved so that two versions of the code can be compared to the bit.

    python tools/reference_runs.py save OUT.npz     # run them (run it twice: compare cache-loaded kernels)
    python tools/reference_runs.py compare A.npz B.npz

``compare`` prints, per run and array, the largest absolute difference; it exits 1 unless every array is
bit-identical. A development tool: not part of the package, not run by the tests.
"""

from __future__ import annotations

import math
import sys

import numpy as np


def _plane_runs():
    import debrisflow as df

    out = {}
    plane = df.Terrain.inclined_plane(slope_deg=30.0, length=120.0, width=40.0, spacing=1.0)

    def block(terrain, h=1.5, bounds=(10.0, 25.0, 12.0, 28.0), spacing=1.0):
        return df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, h), spacing=spacing, bounds=bounds)

    laws = {
        "bingham_2d": df.Rheology(law="bingham", viscosity=50.0, yield_stress=300.0),
        "newtonian_2d": df.Rheology(law="newtonian", viscosity=200.0),
        "coulomb_erosion_2d": df.Rheology(law="frictional", friction_angle=22.0),
    }
    for name, rh in laws.items():
        physics = df.Physics()
        if name == "coulomb_erosion_2d":
            depth = np.zeros(plane.shape)
            depth[:, : plane.shape[1] // 2] = 0.5
            physics = df.Physics(erosion=df.Erosion(depth=depth, rate=0.01))
        res = df.simulate(plane, block(plane), df.Material(density=2000.0, rheology=rh), end_time=6.0,
                          physics=physics, output=df.Output(maps=True))
        out[name] = res
    from debrisflow import verification as v

    out["ritter_1d"] = v.case_ritter(0)[0]
    out["seed_ch4_2p_pwp_screen_1d"] = v.seed_chapter4_run(screen_length=5.0, dx=1.0, end_time=4.0, points=21)[0]
    return out


def _kot_runs():
    import hazard
    from hazard.scene.demo import scene_path
    from hazard import Scene

    base = Scene.from_toml(scene_path())
    folder = scene_path().parent
    scenes = {
        "kot_demo_auto": base.replace(run_node_spacing=12.0, run_end_time=40.0),
        "kot_1p_voellmy_screens": base.replace(run_node_spacing=12.0, run_end_time=40.0, run_model="1P+pwp"),
        "kot_2p_pwp_screens": base.replace(run_node_spacing=12.0, run_end_time=30.0, run_model="2P+pwp"),
        "kot_1p_voellmy": base.replace(screens=None, pore_pressure=None, release_pore_pressure_ratio=0.0,
                                       run_node_spacing=12.0, run_end_time=40.0, run_model="1P"),
        "kot_2p_drained": base.replace(screens=None, run_node_spacing=12.0, run_end_time=30.0, run_model="2P"),
        "kot_measures": Scene.from_toml(folder / "scene_measures.toml").replace(run_node_spacing=12.0,
                                                                                run_end_time=40.0),
        "kot_hydrograph": Scene.from_toml(folder / "scene_hydrograph.toml").replace(run_node_spacing=12.0,
                                                                                    run_end_time=40.0),
        "kot_coulomb_refine": base.replace(screens=None, erosion=None, pore_pressure=None,
                                           release_pore_pressure_ratio=0.0, material_law="coulomb",
                                           friction_angle=math.degrees(math.atan(0.4)), material_turbulence=None,
                                           material_porosity=None, run_model="1P", run_end_time=60.0,
                                           run_node_spacing=9.0, output_snapshot_times=[]),
    }
    return {name: hazard.run_scene(s).simulation for name, s in scenes.items()}


def _arrays(res) -> dict[str, np.ndarray]:
    a = {"final": np.asarray(res.final), "scalars": np.array([res.time, res.steps] + [
        float(v) for _, v in sorted(res.volume.items()) if np.isscalar(v)])}
    if res.maps is not None:
        for name in sorted(res.maps.data_vars):
            a[f"map_{name}"] = np.asarray(res.maps[name].values)
    return a


def save(path: str) -> None:
    runs = {**_plane_runs(), **_kot_runs()}
    flat = {}
    for name, res in runs.items():
        for key, arr in _arrays(res).items():
            flat[f"{name}/{key}"] = arr
        print(f"{name}: {res.steps} steps, {res.node_count} nodes, status {res.status}, t = {res.time:.3f} s")
    np.savez(path, **flat)
    print(f"saved {len(runs)} runs to {path}")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    bad = 0
    for key in sorted(set(a.files) | set(b.files)):
        if key not in a.files or key not in b.files:
            print(f"{key}: only in {'A' if key in a.files else 'B'}")
            bad += 1
            continue
        x, y = a[key], b[key]
        if x.shape != y.shape:
            print(f"{key}: shapes {x.shape} / {y.shape}")
            bad += 1
            continue
        same = np.array_equal(x, y, equal_nan=True)
        diff = np.nanmax(np.abs(x - y)) if x.size and not same else 0.0
        if not same:
            bad += 1
        print(f"{key}: {'identical' if same else f'max |diff| {diff:.3e}'}")
    print("bit-identical" if bad == 0 else f"{bad} arrays differ")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "save":
        save(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        print(__doc__)
        sys.exit(2)
