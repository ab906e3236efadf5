"""The QGIS plugin's parts that need no QGIS, in the test's own Python: the command as a separate process (its
progress line, Cancel as SIGINT, exit codes), the scene file of a run from layers, ``debrisflow qgis-install``,
and that the plugin's modules import nothing QGIS's Python lacks. (tests/hazard/test_qgis_plugin.py runs them in
QGIS.)"""

from __future__ import annotations

import ast
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from hazard.qgis import command as cmd
from hazard.qgis import install as inst
from hazard.qgis import scenefile

PLUGIN_DIR = Path(cmd.__file__).resolve().parent


def test_progress_lines_of_a_run_and_a_study():
    assert cmd.progress_of("  [#####      ] t =    30.0 / 120 s   wall   12.0 s   nodes   1100") == 0.25
    assert cmd.progress_of("  [######..] 3/12 scenarios, 0 failed,   10.0 s elapsed, ~   30 s left  ") == 0.25
    assert cmd.progress_of("outputs written to /x (3.0 s)") is None


FAKE = textwrap.dedent("""\
    import os, sys, time
    mode = sys.argv[1]
    if mode == "env":
        print(os.environ.get("PYTHONPATH", "<none>"))
        sys.exit(0)
    if mode == "bad":
        print("run: checking", flush=True)
        print("error: scene.toml, [release] path: no such file\\n  fix: give the release layer", file=sys.stderr)
        sys.exit(2)
    try:
        for i in range(1, 1000):
            print(f"\\r  [#] t = {i:7.1f} / 1000 s", end="", file=sys.stderr, flush=True)
            time.sleep(0.02)
    except KeyboardInterrupt:
        print("\\ninterrupted (SIGINT): the run stopped and nothing was written", file=sys.stderr, flush=True)
        sys.exit(130)
    """)


@pytest.fixture
def fake(tmp_path):
    path = tmp_path / "fake.py"
    path.write_text(FAKE)
    return [sys.executable, str(path)]


def test_exit_2_gives_the_message_word_for_word(fake):
    lines = []
    out = cmd.run([*fake, "bad"], on_line=lambda s, t: lines.append((s, t)))
    assert out.code == 2 and ("stdout", "run: checking") in lines
    assert cmd.failure(out) == "error: scene.toml, [release] path: no such file\n  fix: give the release layer"


def test_cancel_sends_sigint_and_reports_the_interrupted_line(fake):
    seen = []
    out = cmd.run([*fake, "loop"], on_progress=seen.append, cancelled=lambda: len(seen) >= 5)
    assert out.cancelled and out.code == 130
    assert cmd.failure(out) == "interrupted (SIGINT): the run stopped and nothing was written"
    # the progress bar's carriage returns end lines: each redraw is read as it comes
    assert seen[:5] == [0.001, 0.002, 0.003, 0.004, 0.005]


def test_the_command_runs_without_qgis_pythons_variables(fake, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/usr/share/qgis/python")
    out = cmd.run([*fake, "env"])
    assert out.code == 0 and cmd.failure(out) is None and out.stdout == "<none>"


def test_which_command(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    assert cmd.find_command("", tmp_path) is None
    exe = tmp_path / "venv-debrisflow"
    exe.write_text("")
    (tmp_path / cmd.COMMAND_FILE).write_text(f"{exe}\n")
    assert cmd.find_command("", tmp_path) == str(exe)
    assert cmd.find_command(" /opt/other/debrisflow ", tmp_path) == "/opt/other/debrisflow"


def test_the_scene_file_of_a_run_from_layers_is_a_scene_file():
    text = scenefile.layers_scene("/data/dtm.tif", {"release": "release", "screens": "screens"},
                                  thickness_attribute="thickness", material={"law": "voellmy", "density": 2000.0,
                                                                             "friction_angle": 30.0},
                                  pore_pressure={"hydraulic_conductivity": 1e-6, "oedometer_modulus": 5e7},
                                  attributes={"screens": {"permeability_attribute": "k"},
                                              "release": {"pore_pressure_ratio": 0.8}},
                                  node_spacing=12.0, title='Kot "test"', extra="[zones]\nreturn_period = 100")
    assert scenefile.is_plugin_scene(text)
    data = tomllib.loads(text)
    assert data["title"] == 'Kot "test"'
    assert data["release"] == {"path": scenefile.LAYERS_FILE, "layer": "release", "thickness_attribute": "thickness",
                               "pore_pressure_ratio": 0.8}
    assert data["screens"]["permeability_attribute"] == "k" and data["run"] == {"node_spacing": 12.0}
    assert data["zones"] == {"return_period": 100} and data["output"] == {"dir": "."}
    from hazard.scene.sections import SECTIONS

    assert set(data) - {"title"} <= set(SECTIONS)


def test_qgis_install_links_the_plugin_and_records_the_command(tmp_path, capsys):
    from hazard import cli

    profile = tmp_path / "profile"
    assert cli.main(["qgis-install", "--profile", str(profile)]) == 0
    printed = capsys.readouterr().out
    target = profile / "python" / "plugins" / inst.PLUGIN
    assert target.is_symlink() and target.resolve() == PLUGIN_DIR and str(target) in printed
    assert (profile / cmd.COMMAND_FILE).read_text().strip() == inst.this_command()
    assert cli.main(["qgis-install", "--profile", str(profile), "--copy"]) == 0  # replaces its own link
    assert not target.is_symlink() and sorted(p.name for p in target.iterdir()) == sorted(inst.PLUGIN_FILES)
    (profile / "python" / "plugins" / inst.PLUGIN / "metadata.txt").write_text("[general]\nname=other\n")
    assert cli.main(["qgis-install", "--profile", str(profile)]) == 2
    assert "is taken by a folder that is not this plugin" in capsys.readouterr().err


def test_the_plugins_modules_need_only_qgis_and_the_standard_library():
    """QGIS's Python has neither hazard nor debrisflow nor numpy: the plugin's files import only each other, the
    standard library, QGIS and Processing. Every module of the folder but the installer is part of the plugin."""
    modules = {p.name for p in PLUGIN_DIR.glob("*.py")} - {"install.py"}
    assert modules == {n for n in inst.PLUGIN_FILES if n.endswith(".py")}
    allowed = set(sys.stdlib_module_names) | {"qgis", "processing"}
    for name in sorted(modules):
        tree = ast.parse((PLUGIN_DIR / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                tops = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                tops = [node.module.split(".")[0]]
            else:
                continue
            assert set(tops) <= allowed, f"{name}:{node.lineno} imports {tops}"
    import hazard.qgis

    assert callable(hazard.qgis.classFactory)


def test_the_commands_help_lists_qgis_install():
    from hazard import cli

    assert cli.PLUGIN_HELP["qgis-install"] == inst.HELP
    assert "qgis-install" in cli.build_parser(cli._plugins(["--help"])).format_help()


def test_the_plugins_metadata_ships_with_the_package():
    """QGIS loads a plugin only with its metadata.txt: a non-editable install must carry it (package data)."""
    config = tomllib.loads((PLUGIN_DIR.parents[1] / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "qgis/metadata.txt" in config["package-data"]["hazard"]
    meta = (PLUGIN_DIR / "metadata.txt").read_text()
    assert "name=debrisflow" in meta and "hasProcessingProvider=yes" in meta
    # the plugin is the toolkit's: one version (QGIS's plugin manager reads it from here)
    project = tomllib.loads((PLUGIN_DIR.parents[1] / "pyproject.toml").read_text())["project"]
    assert f"\nversion={project['version']}\n" in meta
