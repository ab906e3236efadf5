"""The ``debrisflow`` command as QGIS runs it: a separate process of the environment the user named, never QGIS's
own Python. Which command (:func:`find_command`), how its progress line reads (:func:`progress_of`), running it
with its output streamed and Cancel sent as SIGINT (:func:`run`), and what its exit code means
(:func:`failure`): 2 the command's message word for word, 130 interrupted with nothing partial, 1 a solver failure.

Standard library only: this module runs inside QGIS's Python (which has no ``hazard``) and is tested outside it.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

#: The command's name on PATH.
NAME = "debrisflow"
#: The file ``debrisflow qgis-install`` writes into the QGIS profile: the absolute command it was run with.
COMMAND_FILE = "debrisflow-command.txt"
#: Variables of QGIS's own Python that must not reach the command's (another Python, another environment).
SCRUBBED = ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONEXECUTABLE", "PYTHONUSERBASE", "VIRTUAL_ENV",
            "CONDA_PREFIX", "__PYVENV_LAUNCHER__")
#: Exit codes of the command.
DONE, FAILED, BAD_INPUT, INTERRUPTED = 0, 1, 2, 130

_RUN_LINE = re.compile(r"t =\s*([0-9.]+)\s*/\s*([0-9.]+) s")
_SCENARIOS = re.compile(r"(\d+)/(\d+) (?:scenarios|runs|members|placements|levels)")


def find_command(setting: str = "", profile: str | os.PathLike | None = None) -> str | None:
    """The ``debrisflow`` executable: ``setting`` (the provider's setting) when given, else the one
    ``debrisflow qgis-install`` recorded in ``profile`` (:data:`COMMAND_FILE`), else the one on PATH; None when
    none is found."""
    if setting and setting.strip():
        return setting.strip()
    if profile is not None:
        recorded = Path(profile) / COMMAND_FILE
        if recorded.is_file():
            text = recorded.read_text(encoding="utf-8").strip()
            if text and Path(text).exists():
                return text
    return shutil.which(NAME)


def clean_environment(env: dict | None = None) -> dict:
    """``env`` (default: this process's) without QGIS's Python variables (:data:`SCRUBBED`): the command runs in
    its own environment as it does from a terminal."""
    env = dict(os.environ if env is None else env)
    for name in SCRUBBED:
        env.pop(name, None)
    env["PYTHONUNBUFFERED"] = "1"  # its lines as they come, not when a buffer fills
    return env


def progress_of(line: str) -> float | None:
    """The fraction done (0..1) a progress line of the command says, or None: a run's ``t = 12.5 / 300 s``, a
    study's ``3/16 scenarios``."""
    m = _RUN_LINE.search(line)
    if m and float(m.group(2)) > 0:
        return min(float(m.group(1)) / float(m.group(2)), 1.0)
    m = _SCENARIOS.search(line)
    if m and int(m.group(2)) > 0:
        return min(int(m.group(1)) / int(m.group(2)), 1.0)
    return None


@dataclass
class Outcome:
    """A finished command: its exit code and what it printed (stdout, stderr), and whether Cancel stopped it."""

    argv: list[str]
    code: int
    stdout: str = ""
    stderr: str = ""
    cancelled: bool = False
    seconds: float = 0.0
    lines: list[str] = field(default_factory=list)


def _reader(stream, name: str, out: queue.Queue) -> None:
    """Put each line of ``stream`` into ``out`` as ``(name, text)``; a carriage return ends a line too (a
    progress bar redrawn in place)."""
    buf = ""
    while True:
        chunk = stream.read1(4096)  # what is there, not a full buffer: lines as they come
        if not chunk:
            break
        buf += chunk.decode("utf-8", errors="replace")
        parts = re.split(r"[\r\n]", buf)
        buf = parts.pop()
        for p in parts:
            out.put((name, p))
    if buf:
        out.put((name, buf))
    out.put((name, None))


def _interrupt(proc: subprocess.Popen) -> None:
    """Ask the command to stop as Ctrl-C does: SIGINT (on Windows CTRL_BREAK_EVENT to its process group)."""
    if sys.platform == "win32":
        proc.send_signal(signal.CTRL_BREAK_EVENT)
    else:
        proc.send_signal(signal.SIGINT)


def run(argv: list[str], *, on_line=None, on_progress=None, cancelled=None, cwd=None, env=None,
        poll: float = 0.1, grace: float = 120.0) -> Outcome:
    """Run ``argv`` (the command and its arguments) to its end and return its :class:`Outcome`.

    ``on_line(stream, text)`` gets every line as it comes (``stream`` ``"stdout"`` or ``"stderr"``);
    ``on_progress(fraction)`` every progress line's fraction (:func:`progress_of`); ``cancelled()`` is asked every
    ``poll`` seconds, and once it says True the command gets SIGINT (once) and is waited for: it stops, writes
    nothing partial and exits 130. After ``grace`` seconds more it is killed."""
    creation = subprocess.CREATE_NEW_PROCESS_GROUP if sys.platform == "win32" else 0
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            cwd=cwd, env=clean_environment(env), creationflags=creation)
    lines: queue.Queue = queue.Queue()
    readers = [threading.Thread(target=_reader, args=(s, n, lines), daemon=True)
               for s, n in ((proc.stdout, "stdout"), (proc.stderr, "stderr"))]
    for r in readers:
        r.start()
    text = {"stdout": [], "stderr": []}
    seen = []
    open_streams = 2
    stopped_at = None
    while open_streams:
        try:
            name, line = lines.get(timeout=poll)
        except queue.Empty:
            name = line = None
        if name is not None:
            if line is None:
                open_streams -= 1
            else:
                text[name].append(line)
                seen.append(line)
                fraction = progress_of(line)
                if fraction is not None and on_progress is not None:
                    on_progress(fraction)
                if on_line is not None:
                    on_line(name, line)
        if stopped_at is None and cancelled is not None and cancelled() and proc.poll() is None:
            _interrupt(proc)
            stopped_at = time.perf_counter()
        if stopped_at is not None and time.perf_counter() - stopped_at > grace and proc.poll() is None:
            proc.kill()
    code = proc.wait()
    for r in readers:
        r.join(timeout=1.0)
    proc.stdout.close()
    proc.stderr.close()
    return Outcome(list(argv), code, "\n".join(text["stdout"]), "\n".join(text["stderr"]), stopped_at is not None,
                   time.perf_counter() - t0, seen)


def error_message(stderr: str) -> str:
    """The command's message of a bad input, as it printed it: from its ``error:`` line to the end."""
    lines = stderr.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("error:"):
            return "\n".join(lines[i:]).strip()
    return stderr.strip()


def failure(outcome: Outcome) -> str | None:
    """What the algorithm reports as its error, or None when the command succeeded: exit 2 the command's message
    word for word; 130 its interrupted line; 1 its failure lines; anything else the code and the last lines."""
    if outcome.code == DONE:
        return None
    if outcome.code == BAD_INPUT:
        return error_message(outcome.stderr)
    tail = [ln for ln in outcome.stderr.splitlines() if ln.strip()]
    if outcome.code == INTERRUPTED:
        said = [ln for ln in tail if ln.startswith("interrupted")]
        return said[-1] if said else "interrupted: the command stopped and wrote nothing"
    if outcome.code == FAILED:
        said = [ln for ln in tail if ln.startswith(("solver failure", "error"))]
        return "\n".join(said or tail[-5:])
    return f"{outcome.argv[0]} exited with code {outcome.code}:\n" + "\n".join(tail[-10:])


__all__ = ["BAD_INPUT", "COMMAND_FILE", "DONE", "FAILED", "INTERRUPTED", "NAME", "Outcome", "clean_environment",
           "error_message", "failure", "find_command", "progress_of", "run"]
