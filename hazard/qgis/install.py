"""``debrisflow qgis-install [--profile DIR] [--copy]``: put the QGIS plugin (this folder) into a QGIS profile as
``python/plugins/debrisflow_qgis`` — a link to the installed package by default, so that upgrading the toolkit
upgrades the plugin, or a copy — and record this environment's ``debrisflow`` command in the profile
(:data:`.command.COMMAND_FILE`), which the provider runs unless its setting names another. Prints where.

The default profile is QGIS's ``default`` profile of this user (Linux ``~/.local/share/QGIS/QGIS3``, macOS
``~/Library/Application Support/QGIS/QGIS3``, Windows ``%APPDATA%\\QGIS\\QGIS3``). Exit 2 when the target is taken
by something that is not this plugin.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

from .command import COMMAND_FILE, NAME

HELP = "install the QGIS plugin (a Processing provider for every command) into a QGIS profile"
#: The plugin's folder name in a profile (not ``debrisflow``: that would shadow the package in QGIS's Python).
PLUGIN = "debrisflow_qgis"
#: The files of this folder the plugin consists of (a copy takes these).
PLUGIN_FILES = ("__init__.py", "metadata.txt", "plugin.py", "provider.py", "algorithms.py", "command.py",
                "layers.py", "scenefile.py", "settings.py")


def default_profile() -> Path:
    """This user's QGIS ``default`` profile folder."""
    if sys.platform == "win32":
        base = Path(os.environ.get("APPDATA", Path.home() / "AppData" / "Roaming")) / "QGIS" / "QGIS3"
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support" / "QGIS" / "QGIS3"
    else:
        base = Path(os.environ.get("XDG_DATA_HOME", Path.home() / ".local" / "share")) / "QGIS" / "QGIS3"
    return base / "profiles" / "default"


def this_command() -> str | None:
    """The ``debrisflow`` command of the environment this runs in: beside its Python, else on PATH."""
    bindir = Path(sys.executable).parent
    for name in (NAME, NAME + ".exe"):
        if (bindir / name).is_file():
            return str(bindir / name)
    return shutil.which(NAME)


def _ours(target: Path) -> bool:
    meta = target / "metadata.txt"
    return meta.is_file() and "name=debrisflow" in meta.read_text(encoding="utf-8", errors="replace")


def install(profile: Path | None = None, *, copy: bool = False, command: str | None = None) -> tuple[Path, str | None]:
    """Install the plugin into ``profile`` (default :func:`default_profile`); returns the plugin's folder there and
    the command recorded. Raises ``FileExistsError`` when the folder is taken by something else."""
    from hazard.common.errors import HazardInputError

    profile = Path(profile) if profile is not None else default_profile()
    source = Path(__file__).resolve().parent
    plugins = profile / "python" / "plugins"
    target = plugins / PLUGIN
    if target.is_symlink() or target.exists():
        if not (target.is_symlink() or _ours(target)):
            raise HazardInputError(target, "--profile", "is taken by a folder that is not this plugin",
                                   "remove it, or give another --profile")
        if target.is_symlink() or target.is_file():
            target.unlink()
        else:
            shutil.rmtree(target)
    plugins.mkdir(parents=True, exist_ok=True)
    if copy:
        target.mkdir()
        for name in PLUGIN_FILES:
            shutil.copy2(source / name, target / name)
    else:
        target.symlink_to(source, target_is_directory=True)
    command = command or this_command()
    if command:
        (profile / COMMAND_FILE).write_text(command + "\n", encoding="utf-8")
    return target, command


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("qgis-install", help=HELP, description=__doc__.split("\n\n")[0])
    p.add_argument("--profile", default=None, metavar="DIR", help="the QGIS profile folder (default: this user's "
                   "'default' profile)")
    p.add_argument("--copy", action="store_true", help="copy the plugin's files instead of linking them (a link "
                   "follows upgrades of the toolkit; Windows without developer mode needs --copy)")
    return p


def main(args) -> int:
    target, command = install(Path(args.profile).expanduser() if args.profile else None, copy=args.copy)
    how = "copied into" if args.copy else "linked as"
    print(f"QGIS plugin {how} {target}")
    if command:
        print(f"it runs {command} (recorded in {target.parent.parent.parent / COMMAND_FILE}; change it in "
              "Processing > Options > Providers > debrisflow)")
    else:
        print("no debrisflow command found in this environment: name it in Processing > Options > Providers")
    print("restart QGIS and tick 'debrisflow' in Plugins > Manage and Install Plugins > Installed; its algorithms "
          "are in the Processing toolbox under 'debrisflow'")
    return 0
