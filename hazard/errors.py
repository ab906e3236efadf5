"""Exceptions of the GIS layer.

``HazardInputError`` is a :class:`debrisflow.InputError` (so the command line maps it to exit code 2) whose
message always names the file, the field and the fix: ``"{path}: {field}: {problem}; {fix}"``.
"""

from __future__ import annotations

import os

import debrisflow


class HazardInputError(debrisflow.InputError):
    """An input file (raster, vector layer, scene file) is invalid; the message says which file, what and how to fix."""

    def __init__(self, path: str | os.PathLike, field: str, problem: str, fix: str):
        self.path = os.fspath(path)
        self.field = field
        self.problem = problem
        self.fix = fix
        super().__init__(f"{self.path}: {field}: {problem}; {fix}")
