"""The command-line option groups the study commands share (``ensemble``, ``fit``, ``optimise``): where the runs
go (a Dask scheduler or a ``LocalCluster``) and where the results go (the output folder)."""

from __future__ import annotations

import argparse

#: The help of ``--overwrite``, the same rule in every command (:mod:`hazard.pipeline.outdir`).
OVERWRITE_HELP = ("also write into a folder that holds other files (they are kept: only files this program wrote "
                  "are ever replaced)")


def add_cluster_options(p: argparse.ArgumentParser, *, workers: str = "the cores") -> None:
    """``--scheduler ADDRESS``, ``--workers N`` (``workers``: what the default is, for the help) and ``--threads``:
    :func:`hazard.common.cluster.connect`'s ``scheduler``, ``n_workers`` and ``processes=not threads``."""
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: LocalCluster)")
    p.add_argument("--workers", type=int, default=None, help=f"LocalCluster workers (default: {workers})")
    p.add_argument("--threads", action="store_true", help="LocalCluster workers as threads, not processes")


def add_output_options(p: argparse.ArgumentParser, default: str, *, what: str = "output folder",
                       quiet: bool = True) -> None:
    """``--out DIR`` (default ``default``; ``what`` names it in the help), ``--overwrite`` and, with ``quiet``,
    ``--quiet`` (no progress)."""
    p.add_argument("--out", default=default, help=f"{what} (default {default})")
    p.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    if quiet:
        p.add_argument("--quiet", action="store_true", help="no progress")


__all__ = ["OVERWRITE_HELP", "add_cluster_options", "add_output_options"]
