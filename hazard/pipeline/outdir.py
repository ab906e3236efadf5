"""Output folders that never cost a user a file: the marker, the checks before a run, the commit after it.

A run (or an ensemble) writes only into

- a folder it creates,
- an empty folder, or
- a folder that holds its own earlier outputs, recognised by the marker file :data:`MARKER` it leaves there
  (a JSON record of the files it wrote).

Any other folder is refused before the run, with a :class:`~hazard.common.errors.HazardInputError` (exit 2 on the
command line), unless ``overwrite=True`` (``--overwrite``) is given; even then only files this program wrote are
replaced: an output name that is already taken by a file the program did not write is refused, and no other file in the
folder is touched. An existing path that is a file is always refused. Writability is probed before the run (a temporary
file created and removed), so a read-only folder fails in seconds rather than after the run.

Outputs are written into a hidden staging folder inside the output folder and moved into place file by file with
``os.replace`` only once all of them are complete (interrupts are held off for those few renames:
:func:`hazard.common.interrupts.held`), so a failed or interrupted run leaves the previous outputs as they were. Files
of an earlier run that the new run does not write again are removed only when the marker lists them as this program's.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..common.errors import HazardInputError
from ..common.interrupts import held

#: The marker file in every output folder this program writes.
MARKER = ".debrisflow-output.json"
#: Prefix of the staging folder inside an output folder while a run writes its files.
STAGING_PREFIX = ".debrisflow-staging-"


@dataclass
class OutputFolder:
    """A checked output folder: where, what kind of outputs (``"run"`` or ``"ensemble"``), and which files of it
    are this program's (from its marker; empty for a new or empty folder)."""

    path: Path
    kind: str
    created: bool  # the folder did not exist when it was checked
    own_files: list[str] = field(default_factory=list)
    option: str = "--out"

    def staging(self) -> Path:
        """A new staging folder inside the output folder (the folder is created if needed)."""
        self.path.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.path))

    @contextmanager
    def staged(self):
        """A staging folder (:meth:`staging`) for the block, removed when the block ends however it ends: after a
        :meth:`commit` or :meth:`add` (which move the outputs out of it), or on an error or an interrupt, when
        nothing of it reaches the output folder."""
        tmp = self.staging()
        try:
            yield tmp
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def commit(self, staging: Path, files: list[str]) -> None:
        """Move ``files`` (names relative to ``staging``, possibly in sub-folders) into the output folder,
        remove this program's earlier files that the new set does not contain, and write the marker."""
        with held():
            for name in files:
                target = self.path / name
                target.parent.mkdir(parents=True, exist_ok=True)
                if target.is_dir() and not (staging / name).is_dir():
                    raise HazardInputError(self.path, name, "is a folder where an output file goes",
                                           "move it, or choose another output folder")
                os.replace(staging / name, target)
            for name in self.own_files:
                if name not in files and name != MARKER:
                    stale = self.path / name
                    if stale.is_file():
                        stale.unlink()
            write_marker(self.path, self.kind, files)
            self.own_files = list(files)
        shutil.rmtree(staging, ignore_errors=True)

    def add(self, staging: Path, files: list[str], remove: list[str] = ()) -> None:
        """Move ``files`` from ``staging`` into the folder beside its other outputs (which stay), remove the ones
        named in ``remove`` (only if they are this program's), and list the new set in the marker: how a later
        step (``debrisflow zones``) adds files to a run's folder."""
        with held():
            for name in files:
                os.replace(staging / name, self.path / name)
            gone = [n for n in remove if n in self.own_files and n not in files]
            for name in gone:
                if (self.path / name).is_file():
                    (self.path / name).unlink()
            self.own_files = sorted((set(self.own_files) - set(gone)) | set(files))
            write_marker(self.path, self.kind, self.own_files)

    def mark(self, files: list[str]) -> None:
        """Record ``files`` as this program's (for outputs written in place, as an ensemble store is)."""
        self.path.mkdir(parents=True, exist_ok=True)
        merged = sorted(set(self.own_files) | set(files))
        write_marker(self.path, self.kind, merged)
        self.own_files = merged


def read_marker(folder: Path) -> dict | None:
    """The marker record of ``folder``, or None when it has none (or an unreadable one)."""
    try:
        record = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("writer") != "debrisflow":
        return None
    return record


def write_marker(folder: Path, kind: str, files: list[str]) -> None:

    record = {"writer": "debrisflow", "kind": kind, "version": __version__,
              "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "files": sorted(files),
              "note": "written by debrisflow: this folder holds its outputs; debrisflow replaces only the files "
                      "listed here"}
    tmp = folder / (MARKER + ".part")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(tmp, folder / MARKER)


def check_output_folder(path: str | os.PathLike, *, kind: str = "run", outputs: tuple[str, ...] = (),
                        overwrite: bool = False, option: str = "--out") -> OutputFolder:
    """Check that ``path`` may receive this program's outputs, before anything runs.

    kind : ``"run"`` (a scene's maps and summary) or ``"ensemble"`` (an ensemble's store).
    outputs : the file (or sub-folder) names the program will write, to refuse a clash with a user's file.
    overwrite : allow a folder that holds other files (they are kept; a clash with an output name is still refused).
    option : how the user named the folder, for messages (``--out``, ``[output] dir``, ``out_dir``).

    Raises :class:`~hazard.common.errors.HazardInputError` naming the folder, what is in the way and the fix.
    """
    folder = Path(path).expanduser().resolve()
    if folder.exists() and not folder.is_dir():
        raise HazardInputError(folder, option, "is an existing file, not a folder; nothing was written and the file "
                               "is untouched", "give a folder name that does not exist yet (it will be created)")
    if not folder.exists():
        _probe_writable(_existing_parent(folder), option, folder)
        return OutputFolder(folder, kind, created=True, option=option)
    marker = read_marker(folder)
    entries = sorted(p.name for p in folder.iterdir() if not p.name.startswith(STAGING_PREFIX))
    own = list(marker.get("files", [])) if marker else []
    if marker is not None:
        if marker.get("kind", "run") != kind:
            raise HazardInputError(folder, option, f"holds the outputs of a debrisflow {marker.get('kind')}, not "
                                   f"of a {kind}", "choose another output folder")
    foreign = [name for name in entries if not _is_own(name, own)]
    if foreign and not overwrite:
        shown = ", ".join(foreign[:6]) + (f" and {len(foreign) - 6} more" if len(foreign) > 6 else "")
        raise HazardInputError(folder, option, f"is a folder that holds files debrisflow did not write ({shown}); "
                               "nothing was written and they are untouched",
                               "give a new or empty folder, or add --overwrite to write the outputs beside them "
                               "(files debrisflow did not write are never replaced)")
    clashes = [name for name in outputs if name in entries and name not in own]
    if clashes:
        raise HazardInputError(folder, option, f"already holds {', '.join(clashes)}, not written by debrisflow "
                               "(no marker lists it); nothing was written and it is untouched",
                               "move that file, or choose another output folder")
    _probe_writable(folder, option, folder)
    return OutputFolder(folder, kind, created=False, own_files=own, option=option)


def _is_own(name: str, own: list[str]) -> bool:
    """A folder entry this program wrote: listed in the marker, the marker itself, or a ``.part`` file of a
    listed one left by an interrupted write."""
    return name in own or name in (MARKER, MARKER + ".part") or (name.endswith(".part") and name[:-5] in own)


def _existing_parent(folder: Path) -> Path:
    parent = folder.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise HazardInputError(folder, "output folder", f"{parent} is a file, so the folder cannot be created",
                               "choose an output folder under an existing folder")
    return parent


def _probe_writable(where: Path, option: str, folder: Path) -> None:
    try:
        with tempfile.NamedTemporaryFile(prefix=".debrisflow-probe-", dir=where):
            pass
    except OSError as exc:
        reason = os.strerror(exc.errno) if exc.errno else str(exc)
        if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
            reason += f" ({where} cannot be written)"
        raise HazardInputError(folder, option, f"cannot be written: {reason}; checked before the run, nothing "
                               "was run", "choose a folder you can write to") from None


__all__ = ["MARKER", "OutputFolder", "check_output_folder", "read_marker"]
