"""Exceptions of the GIS layer.

``HazardInputError`` is a :class:`debrisflow.InputError` (so the command line maps it to exit code 2) whose
message always names the file, the field and the fix: ``"{path}: {field}: {problem}; {fix}"``.
``HazardInputErrors`` is one of them holding several such problems found in one pass (a scene's checks), so a
user fixes them all at once instead of one per run.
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


class HazardInputErrors(HazardInputError):
    """Several problems in one input, found in one pass; ``errors`` holds each (a :class:`HazardInputError`).

    Its own ``path``, ``field``, ``problem`` and ``fix`` are the first problem's; the message lists them all, one
    a line: ``"{path}: 3 problems:\n  {field}: {problem}; {fix}\n  ..."``.
    """

    def __init__(self, errors):
        self.errors = list(errors)
        first = self.errors[0]
        super().__init__(first.path, first.field, first.problem, first.fix)
        lines = [f"{self.path}: {len(self.errors)} problems:"]
        lines += [f"  {e.field}: {e.problem}; {e.fix}" for e in self.errors]
        self.args = ("\n".join(lines),)


def raise_all(errors) -> None:
    """Raise nothing for no errors, the error itself for one, :class:`HazardInputErrors` for several."""
    errors = list(errors)
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise HazardInputErrors(errors)
