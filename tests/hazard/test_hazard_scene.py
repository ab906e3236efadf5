"""hazard.scene.scene: scene files, the Python API, replace() and hash()."""

from __future__ import annotations

import re
from pathlib import Path

import hazard_scenes as hs
import pytest

from hazard import HazardInputError, Scene
from hazard.scene.sections import MaterialSection, ReleaseSection, SECTIONS, reference_table

README = Path(__file__).resolve().parents[2] / "README.md"
SCENES_DOC = README.parent / "docs" / "scenes.md"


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


def test_every_key_is_documented_in_the_scenes_page():
    text = SCENES_DOC.read_text()
    table = text.split("<!-- scene-keys:start")[1].split("-->", 1)[1].split("<!-- scene-keys:end -->")[0]
    assert table.strip() == reference_table(), "docs/scenes.md's key table is stale: python -m hazard.scene --docs"
    for name, cls in SECTIONS.items():
        for f in cls.__dataclass_fields__.values():
            assert f"| `[{name}]` | `{f.name}` |" in text, f"[{name}] {f.name} missing from docs/scenes.md"
    assert reference_table().count("\n") > 40


def test_section_objects_are_accepted():
    scene = Scene(dtm={"path": hs.plane_dtm()}, release=ReleaseSection(path=hs.release_gdf(), thickness=1.0),
                  material=MaterialSection(law="bingham", viscosity=100.0, yield_stress=500.0))
    assert scene.material.law == "bingham"


# ------------------------------------------------------------------ issue 11, point 10: messages
def _with(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def test_every_scene_problem_is_reported_at_once(tmp_path):
    """Screens without [pore_pressure], a typo, a bad value in two sections: all four in one message."""
    path = hs.write_scene(tmp_path)
    _with(path, "[run]\n", "[screens]\npath = \"layers.gpkg\"\nlayer = \"screens\"\n\n[run]\n")
    _with(path, "friction_angle = 18.0", "friction_angle = -18.0")
    _with(path, "end_time = 25.0", "end_time = 0.0\nend_tme = 3.0")
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    from hazard.common.errors import HazardInputErrors

    assert isinstance(e.value, HazardInputErrors)
    fields = [x.field for x in e.value.errors]
    assert fields == ["[run] end_tme", "[material] friction_angle", "[run] end_time", "[screens]"]
    msg = str(e.value)
    assert msg.startswith(f"{path}: 4 problems:\n")
    assert "  [screens]: screens drain pore pressure, and this scene has no [pore_pressure] section" in msg
    assert "add a [pore_pressure] section" in msg
    assert "did you mean 'end_time'?" in msg
    assert e.value.field == "[run] end_tme" and e.value.fix  # the first problem's, for callers that read one


def test_one_problem_keeps_the_one_line_message(tmp_path):
    path = _with(hs.write_scene(tmp_path), "friction_angle = 18.0", "friction_angle = 95.0")
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    assert type(e.value) is HazardInputError
    assert str(e.value) == (f"{path}: [material] friction_angle: must lie in (0, 90) degrees, got 95.0; give basal "
                            "friction angle φb (frictional, voellmy, coulomb), in (0, 90) (°)")


def test_screens_need_pore_pressure_and_the_reference_says_so(tmp_path):
    scene = Scene.from_toml(hs.write_scene(tmp_path))
    with pytest.raises(HazardInputError, match=r"\[screens\]: screens drain pore pressure"):
        scene.replace(screens=hs.screen_gdf())
    assert "Screens drain the pore pressure: the scene needs a `[pore_pressure]` section" in reference_table()


def test_dimensionless_keys_have_no_stray_unit(tmp_path):
    path = _with(hs.write_scene(tmp_path), "[run]\n", "[run]\nstop_at_rest = 3\n")
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    assert str(e.value).endswith("give end the run once every node is at rest")
    assert "(-)" not in str(e.value)


@pytest.mark.parametrize("edit, words", [
    (("[material]", "[materail]"), ("materail", "did you mean 'material'?")),
    (("[run]\n", "[run]\nnode_spaceing = 2.0\n"), ("[run] node_spaceing", "did you mean 'node_spacing'?")),
    (("[run]\n", "[run]\nzzz = 2.0\n"), ("[run] zzz", "unknown key; use one of")),
])
def test_unknown_names_get_the_nearest_one(tmp_path, edit, words):
    path = _with(hs.write_scene(tmp_path), *edit)
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    for w in words:
        assert w in str(e.value)
    assert "did you mean" not in str(e.value) or words[-1].startswith("did you mean")


def test_unknown_flat_keyword_gets_the_nearest_one(tmp_path):
    scene = Scene.from_toml(hs.write_scene(tmp_path))
    with pytest.raises(HazardInputError, match="did you mean 'friction_angle'"):
        scene.replace(fricton_angle=3.0)
    with pytest.raises(HazardInputError, match="did you mean 'run_end_time'"):
        scene.replace(run_end_tim=3.0)


def _literal_blocks(doc: str) -> list[str]:
    """The ``::`` code blocks of a docstring, dedented."""
    import inspect
    import textwrap

    blocks = []
    for part in inspect.cleandoc(doc).split("::\n\n")[1:]:
        lines = []
        for line in part.splitlines():
            if line and not line.startswith(" "):
                break
            lines.append(line)
        blocks.append(textwrap.dedent("\n".join(lines)))
    return blocks


def test_scene_docstring_example_runs_with_what_it_imports():
    """help(hazard.Scene)'s example uses only names it imports (issue 11: it used names hazard does not export)."""
    blocks = _literal_blocks(Scene.__doc__)
    assert len(blocks) == 2
    namespace = {"dem": hs.plane_dtm(), "polygons": hs.release_gdf()}
    for block in blocks:
        exec(compile(block, "<Scene docstring>", "exec"), namespace)
    scene, same = namespace["scene"], namespace["same"]
    assert scene.release.thickness == 2.0 and scene.material.turbulence == 500.0
    assert scene.hash() == same.hash()


def test_docs_summary_excerpt_has_the_demo_scene_hash():
    """docs/scenes.md's summary.json excerpt shows the hash the demo writes (Scene.hash() of hazard/data/kot/scene.toml)."""
    import json as _json

    text = SCENES_DOC.read_text()
    start = text.index("`summary.json` of the demo")
    excerpt = text[text.index("```json", start) + len("```json"):text.index("```", text.index("```json", start) + 7)]
    shown = _json.loads(excerpt)["scene_hash"]
    demo = Scene.from_toml(README.parent / "hazard" / "data" / "kot" / "scene.toml")
    assert shown == demo.hash()


def test_laws_and_their_keys_are_the_cores():
    """The scene's basal laws and ``[material]`` law keys come from the core's table (``debrisflow.rheology``):
    every name and alias, every parameter with its unit; a parameter the scene defaults (the friction angle) is
    left out for a law that does not take it."""
    import debrisflow
    from debrisflow import rheology
    from hazard.scene.material import rheology_of
    from hazard.scene.sections import LAWS

    assert set(LAWS) == set(rheology.LAW_CODES)
    keys = {f.name: f for f in MaterialSection.__dataclass_fields__.values()}
    for p in rheology.PARAMETERS:
        assert keys[p.name].metadata["unit"] == p.unit and p.meaning in keys[p.name].metadata["doc"]
    assert rheology_of(MaterialSection(law="newtonian", viscosity=10.0)) == debrisflow.Rheology(
        law="newtonian", viscosity=10.0)
    assert rheology_of(MaterialSection(law="coulomb")).friction_angle == 20.0


def test_the_demo_scene_keeps_its_hash():
    """The hash the user guide shows for the demo scene (docs/scenes.md's summary.json): a basal law or a screen
    key (and their keys) added to the core stays out of the hash of a scene that does not use it. (The hash last
    changed with the scene itself, when the demo began to run until its flow has practically stopped.)"""
    from hazard.scene.demo import scene_path

    assert Scene.from_toml(scene_path()).hash() == "d9ce4159b162e5f81984e4339a3e1eb2c14a46636d62a88c9b80d2e55b2014f0"
    assert "d9ce4159b162e5f81984e4339a3e1eb2c14a46636d62a88c9b80d2e55b2014f0" in \
        (README.parent / "docs" / "scenes.md").read_text()
