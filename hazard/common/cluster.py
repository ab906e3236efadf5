"""The Dask cluster every study of many runs uses: connect to one (or start a ``LocalCluster``), share data with
its workers as a task's result, submit, and take the results as they complete, with one progress line on
stderr. A task whose worker dies is a failed result, not a crash; an interrupt cancels what is still running."""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Callable, Mapping
from contextlib import contextmanager


@contextmanager
def connect(client=None, scheduler: str | None = None, *, n_workers: int | None = None,
            threads_per_worker: int = 1, processes: bool = True):
    """A ``distributed.Client``: the one given, one connected to ``scheduler`` (an address), or a new
    ``LocalCluster`` with ``n_workers`` (default: the machine's cores) single-threaded workers, processes by
    default (``processes=False`` runs workers as threads in this process, which the nogil kernels allow).
    Clusters and clients made here are closed on exit; a given client is left open."""
    import distributed

    if client is not None:
        yield client
        return
    if scheduler:
        c = distributed.Client(scheduler, set_as_default=False)
        try:
            yield c
        finally:
            c.close()
        return
    import logging

    import dask

    n = n_workers or max(os.cpu_count() or 1, 1)
    # One scenario at a time per worker thread (no tasks queued on a worker): scenarios are long, and a worker
    # that dies (killed, out of memory) then takes down only the scenario it was running.
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=threads_per_worker,
                                           processes=processes, dashboard_address=":0", silence_logs=logging.ERROR)
    c = distributed.Client(cluster, set_as_default=False)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def share(client, value, *, key: str | None = None):
    """``value`` on the cluster as the result of a task (a future): if the workers holding it die (killed, out of
    memory), the scheduler computes it again from the task instead of cancelling every task that needs it, as
    it would for scattered data. ``key`` names it on the dashboard (default: Dask's)."""
    if key is None:
        return client.submit(_identity, value, pure=False)
    return client.submit(_identity, value, pure=False, key=key)


def _identity(value):
    return value


def unique_token() -> str:
    """16 hex digits unique to this process and moment: keeps the task keys of two studies on one cluster apart."""
    return hashlib.sha256(f"{os.getpid()}-{time.time_ns()}".encode()).hexdigest()[:16]


def failure(exc: BaseException) -> str:
    """How a record states a failed task: ``"KilledWorker: ..."``."""
    return f"{type(exc).__name__}: {exc}"


def each_result(client, futures: Mapping, failed: Callable, handle: Callable) -> None:
    """``handle(task, record)`` for each of ``futures`` (``{future: task}``) as it completes: its result, or
    ``failed(task, exc)`` where the future raises (its worker died, the task could not be unpickled). On any
    exception, an interrupt included (also one raised by ``handle``), the futures still running are cancelled."""
    import distributed

    try:
        for f in distributed.as_completed(list(futures), loop=client.loop):
            try:
                rec = f.result()
            except Exception as exc:
                rec = failed(futures[f], exc)
            handle(futures[f], rec)
    except BaseException:
        client.cancel(list(futures))
        raise


def collect(client, futures: Mapping, failed: Callable, *, progress: bool = True, label: str = "") -> list:
    """The results of ``futures`` (``{future: task}``) in the order they complete (:func:`each_result`). With
    ``progress`` one stderr line, ``label`` before the count. Records carry ``status``."""
    out = []
    t0 = time.perf_counter()

    def handle(task, rec):
        out.append(rec)
        if progress:
            bad = sum(r["status"] != "ok" for r in out)
            print(f"\r  {label}{len(out)}/{len(futures)} runs, {bad} failed, {time.perf_counter() - t0:6.1f} s  ",
                  end="", file=sys.stderr, flush=True)

    each_result(client, futures, failed, handle)
    if progress:
        print(file=sys.stderr)
    return out


class Progress:
    """One stderr line: scenarios done of total, failures, elapsed and estimated remaining time."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.failed = total, enabled, 0, 0
        self.t0 = time.perf_counter()

    def update(self, rec: dict) -> None:
        self.done += 1
        self.failed += rec.get("status") != "ok"
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        width = 24
        fill = int(width * self.done / self.total)
        print(f"\r  [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} scenarios, "
              f"{self.failed} failed, {el:6.1f} s elapsed, ~{eta:5.0f} s left  ", end="", file=sys.stderr,
              flush=True)

    def close(self) -> None:
        if self.enabled and self.done:
            print(file=sys.stderr)


__all__ = ["Progress", "collect", "connect", "each_result", "failure", "share", "unique_token"]
