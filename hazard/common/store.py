"""The result store: one JSON encoder for every summary, record and index the program writes, atomic writes (a
temporary name, then one rename, so a reader never sees half a file), and the index of a store of runs."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping

import numpy as np


def jsonable(obj, *, finite: bool = True):
    """A JSON-safe copy of ``obj``: mappings with string keys, lists for tuples and arrays, Python numbers for
    numpy scalars, paths and other objects as strings. With ``finite`` a non-finite float becomes None (strict
    JSON, ``null``); without, it stays (``json`` writes ``NaN`` / ``Infinity``, as a summary's maps' NaN maxima
    have always been written)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v, finite=finite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, finite=finite) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), finite=finite)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if (math.isfinite(obj) or not finite) else None
    if obj is None or isinstance(obj, (str, int, bool)):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def replace_atomically(path: str | os.PathLike, write: Callable[[str], None]) -> None:
    """``write(tmp)`` writes the file at a temporary name beside ``path``, which then replaces ``path`` in one
    rename: a reader (or a resumed run after an interrupt) sees the old file or the new one, never a torn one."""
    tmp = os.fspath(path) + ".part"
    write(tmp)
    os.replace(tmp, path)


def read_index(path: str | os.PathLike, version: int) -> dict:
    """A store's index (``{"version": version, "scenarios": {key: record}}``); an empty one when the file is
    missing, torn or of another version (everything then runs again)."""
    empty = {"version": version, "scenarios": {}}
    if not os.path.exists(path):
        return empty
    try:
        with open(path) as f:
            index = json.load(f)
    except (OSError, json.JSONDecodeError):
        return empty  # a torn index: run everything again
    if index.get("version") != version or not isinstance(index.get("scenarios"), dict):
        return empty
    return index


def write_index(path: str | os.PathLike, index: dict) -> None:
    """Rewrite a store's index atomically (non-finite metrics stay ``NaN``, as the index has always held them)."""
    text = json.dumps(jsonable(index, finite=False), indent=1)

    def write(tmp):
        with open(tmp, "w") as f:
            f.write(text)

    replace_atomically(path, write)


__all__ = ["jsonable", "read_index", "replace_atomically", "write_index"]
