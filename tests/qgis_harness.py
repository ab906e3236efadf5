"""The plugin in a real QGIS, from the test's Python: a scratch profile with the plugin installed by
``debrisflow qgis-install``, a ``debrisflow`` command running this tree, and :func:`drive`, which runs an
algorithm through ``processing.run`` in QGIS's own Python (tests/qgis_driver.py). Shared by
tests/hazard/test_qgis_plugin.py and tools/qgis_screenshot.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KOT = ROOT / "hazard" / "data" / "kot"
DRIVER = ROOT / "tests" / "qgis_driver.py"
#: QGIS's Python: the distribution's, which its bindings (python3-qgis) belong to.
QGIS_PYTHON = os.environ.get("QGIS_PYTHON", "/usr/bin/python3")


def qgis_present() -> bool:
    """Whether QGIS's Python imports ``qgis.core``."""
    try:
        p = subprocess.run([QGIS_PYTHON, "-c", "import qgis.core"], capture_output=True, timeout=60,
                           env=dict(os.environ, QT_QPA_PLATFORM="offscreen"))
    except (OSError, subprocess.TimeoutExpired):
        return False
    return p.returncode == 0


def setup(tmp: Path) -> tuple[Path, Path]:
    """The plugin installed into ``tmp/profile`` and a ``debrisflow`` command of this tree (as an environment's
    console script: this tree on this Python, whatever QGIS's Python has): ``(plugins folder, command)``."""
    from hazard.qgis.install import install

    command = tmp / "debrisflow"
    command.write_text(f"#!/bin/sh\nPYTHONPATH={ROOT} exec {sys.executable} -m hazard.cli \"$@\"\n")
    command.chmod(0o755)
    target, recorded = install(tmp / "profile", command=str(command))
    assert target.is_symlink() and target.resolve() == ROOT / "hazard" / "qgis" and recorded == str(command)
    return target.parent, command


def drive(plugins, command, tmp_path, algorithm=None, parameters=None, *, timeout=600, **extra) -> dict:
    """Run ``algorithm`` with ``parameters`` in QGIS (tests/qgis_driver.py); its JSON result."""
    case = {"plugins": str(plugins), "command": str(command), "algorithm": algorithm,
            "parameters": parameters or {}, **extra}
    path = tmp_path / f"case-{len(list(tmp_path.glob('case-*')))}.json"
    path.write_text(json.dumps(case))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["QT_QPA_PLATFORM"] = "offscreen"
    p = subprocess.run([QGIS_PYTHON, str(DRIVER), str(path)], capture_output=True, text=True, env=env,
                       timeout=timeout, cwd=tmp_path)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("DRIVER-RESULT ")]
    assert p.returncode == 0 and lines, p.stdout[-3000:] + p.stderr[-3000:]
    return json.loads(lines[-1][len("DRIVER-RESULT "):])


def kot_layers_parameters(out, spacing: float, end_time: float, **changes) -> dict:
    """``debrisflow:run_layers`` with the Kot scene's layers and keys (hazard/data/kot/scene.toml; its erosion as
    a further section) at ``spacing`` (m) and ``end_time`` (s), written to ``out``."""
    p = {"DTM": str(KOT / "dtm.tif"), "RELEASE": f"{KOT / 'features.gpkg'}|layername=release",
         "THICKNESS_FIELD": "thickness", "RU": 0.8,
         "SCREENS": f"{KOT / 'screens.gpkg'}|layername=screens", "SCREEN_K_FIELD": "hydraulic_conductivity",
         "CHECKPOINTS": f"{KOT / 'screens.gpkg'}|layername=checkpoints", "CHECKPOINT_NAME": "name",
         "PATH": f"{KOT / 'features.gpkg'}|layername=path", "LAW": 0, "DENSITY": 2000.0, "FRICTION_ANGLE": 30.0,
         "TURBULENCE": 400.0, "MATERIAL_KEYS": "fluid_density = 1000", "POROSITY": 0.4, "CONDUCTIVITY": 1e-6,
         "MODULUS": 5e7, "NODE_SPACING": spacing, "END_TIME": end_time,
         "SECTIONS": f'[erosion]\npath = "{KOT / "features.gpkg"}"\nlayer = "entrainment"\n'
                     'depth_attribute = "thickness"\nrate = 0.005',
         "OUTPUT": str(out)}
    p.update(changes)
    return p
