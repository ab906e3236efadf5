"""Reproducible to the bit: a run's result does not depend on the chunk length between the compiled loop's
returns to Python, nor on whether numba compiled the kernels in this process or loaded them from its cache
(so a resumed ensemble does not depend on which worker compiled first)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import debrisflow.driver as driver
from debrisflow import (Material, NodeSet, Output, Physics, PorePressure, Rheology, Stopping, Terrain, TwoPhase,
                        simulate)
from debrisflow.erosion import Erosion

ROOT = Path(__file__).resolve().parents[2]
N0 = 0.42


def _plane():
    return Terrain.inclined_plane(slope_deg=30.0, length=80.0, width=30.0, spacing=1.0)


def _block(terrain):
    return NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, 1.5), spacing=1.0,
                                  bounds=(8.0, 20.0, 9.0, 21.0))


def run_one_phase(steps: int = 60):
    """A Coulomb block sliding onto an erodible strip: resorts, node splits at its thinning front, erosion."""
    terrain = _plane()
    depth = np.zeros(terrain.shape)
    depth[:, terrain.shape[1] // 3:] = 0.3
    return simulate(terrain, _block(terrain),
                    Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=22.0)),
                    end_time=30.0, output=Output(maps=True), stopping=Stopping(max_steps=steps),
                    physics=Physics(erosion=Erosion(depth=depth, rate=0.01)))


def run_two_phase(steps: int = 45):
    """The same block as two node sets (2P): its resorts wait for the next half kick."""
    terrain = _plane()
    mix = Material(density=(1 - N0) * 2400.0 + N0 * 1000.0, porosity=N0,
                   rheology=Rheology(law="frictional", friction_angle=25.0))
    return simulate(terrain, _block(terrain), mix, end_time=30.0, output=Output(maps=True),
                    stopping=Stopping(at_rest=False, max_steps=steps),
                    physics=Physics(model="2P", two_phase=TwoPhase(min_porosity=0.4),
                                    pore_pressure=PorePressure(terminal_velocity=1.0, exponent=2.0, stiffness=1e6,
                                                               poisson_ratio=0.3)))


def arrays(res) -> dict[str, np.ndarray]:
    """What a run computed: the final rows, the maps, time and steps."""
    return {"final": np.asarray(res.final), "maps": res.maps.to_array().values,
            "clock": np.array([res.time, res.steps])}


def assert_bit_identical(a: dict, b: dict, what: str):
    for key in a:
        assert a[key].shape == b[key].shape, f"{what}: {key} shapes {a[key].shape} against {b[key].shape}"
        same = np.array_equal(a[key], b[key], equal_nan=True)
        if not same:
            diff = np.nanmax(np.abs(np.nan_to_num(a[key]) - np.nan_to_num(b[key])))
            pytest.fail(f"{what}: {key} differs, by up to {diff:.3g}")


@pytest.mark.parametrize("run", [run_one_phase, run_two_phase], ids=["1P", "2P"])
def test_the_chunk_length_changes_no_result(run, monkeypatch):
    results = {}
    for chunk in (7, 50, 200):
        monkeypatch.setattr(driver, "CHUNK_STEPS", chunk)
        results[chunk] = arrays(run())
    assert results[200]["clock"][1] > 40  # the runs take several resort intervals and cross chunk ends
    for chunk in (7, 50):
        assert_bit_identical(results[200], results[chunk], f"{chunk}-step chunks against 200")


_CHILD = """
import sys
import numpy as np
sys.path.insert(0, {tests!r})
import test_reproducible as t
out = {{}}
for name, run in (("1P", t.run_one_phase), ("2P", t.run_two_phase)):
    for key, a in t.arrays(run()).items():
        out[name + "/" + key] = a
np.savez(sys.argv[1], **out)
"""


@pytest.mark.slow  # a fresh compile of every kernel: a minute or two
def test_compiled_and_cache_loaded_kernels_give_one_result(tmp_path):
    """One process compiles the kernels into an empty cache, the next loads them from it: the same bits."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                                         if p]))
    script = tmp_path / "child.py"
    script.write_text(_CHILD.format(tests=str(Path(__file__).resolve().parent)))
    results = []
    for name in ("compiled", "cached"):
        out = tmp_path / f"{name}.npz"
        subprocess.run([sys.executable, str(script), str(out)], env=env, cwd=str(ROOT), check=True, timeout=3600)
        with np.load(out) as f:
            results.append({k: f[k] for k in f.files})
    assert_bit_identical(results[0], results[1], "cache-loaded against compiled")
