"""hazard.scene: scene files, the Python API, replace() and hash()."""

from __future__ import annotations

import re
from pathlib import Path

import hazard_scenes as hs
import pytest

from hazard import HazardInputError, Scene
from hazard.scene import SECTIONS, MaterialSection, ReleaseSection, reference_table

README = Path(__file__).resolve().parent.parent / "README.md"


def test_from_toml_resolves_paths_relative_to_the_file(tmp_path):
    scene = Scene.from_toml(hs.write_scene(tmp_path))
    assert scene.dtm.path == str(tmp_path / "dtm.tif")
    assert scene.release.path == str(tmp_path / "layers.gpkg") and scene.release.layer == "release"
    assert scene.material.friction_angle == 18.0 and scene.material.turbulence == 500.0
    assert scene.run.node_spacing == 3.0 and scene.run.end_time == 25.0
    assert scene.title == "synthetic plane"
    assert scene.screens is None and scene.pore_pressure is None


def test_build_in_memory_matches_file_defaults():
    scene = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0,
                        friction_angle=25.0, end_time=10.0)
    assert scene.release.thickness == 2.0 and scene.material.friction_angle == 25.0
    assert scene.run.end_time == 10.0 and scene.material.law == "voellmy"
    assert scene.source == "<scene>"


def test_replace_returns_a_new_scene_with_overrides(tmp_path):
    scene = Scene.from_toml(hs.write_scene(tmp_path))
    other = scene.replace(friction_angle=30.0, release_thickness=1.5, run_end_time=5.0)
    assert other.release.thickness_attribute is None  # one value replaces the per-polygon attribute
    assert other.material.friction_angle == 30.0 and other.release.thickness == 1.5 and other.run.end_time == 5.0
    assert scene.material.friction_angle == 18.0 and scene.release.thickness is None  # unchanged
    with_pwp = scene.replace(porosity=0.4, hydraulic_conductivity=1e-4, oedometer_modulus=1e6,
                             pore_pressure_ratio=0.8)
    assert with_pwp.pore_pressure.hydraulic_conductivity == 1e-4 and with_pwp.release.pore_pressure_ratio == 0.8
    screened = with_pwp.replace(screens=hs.screen_gdf())
    assert screened.screens.path is not None
    assert screened.replace(screens=None).screens is None
    with pytest.raises(HazardInputError, match="no such scene key"):
        scene.replace(fricton_angle=3.0)


def test_hash_is_stable_and_tracks_content(tmp_path):
    a = Scene.from_toml(hs.write_scene(tmp_path))
    b = Scene.from_toml(tmp_path / "scene.toml")
    assert a.hash() == b.hash() and re.fullmatch(r"[0-9a-f]{64}", a.hash())
    assert a.replace(friction_angle=19.0).hash() != a.hash()
    assert a.replace(output_dir=str(tmp_path / "elsewhere")).hash() == a.hash()
    before = a.hash()
    hs.write_dtm(tmp_path / "dtm.tif", hs.plane_dtm(slope_deg=26.0))  # same path, new bytes
    assert Scene.from_toml(tmp_path / "scene.toml").hash() != before
    m1 = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0)
    m2 = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0)
    assert m1.hash() == m2.hash()


def test_every_key_is_documented_in_the_readme():
    text = README.read_text()
    table = text.split("<!-- scene-keys:start")[1].split("-->", 1)[1].split("<!-- scene-keys:end -->")[0]
    assert table.strip() == reference_table(), "README's key table is stale: python -m hazard.scene --readme"
    for name, cls in SECTIONS.items():
        for f in cls.__dataclass_fields__.values():
            assert f"| `[{name}]` | `{f.name}` |" in text, f"[{name}] {f.name} missing from README.md"
    assert reference_table().count("\n") > 40


def test_section_objects_are_accepted():
    scene = Scene(dtm={"path": hs.plane_dtm()}, release=ReleaseSection(path=hs.release_gdf(), thickness=1.0),
                  material=MaterialSection(law="bingham", viscosity=100.0, yield_stress=500.0))
    assert scene.material.law == "bingham"
