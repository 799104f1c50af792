"""Work on a Dask cluster (``--dask ADDRESS`` of twin.sweep, twin.calibrate and twin.reproduce).

``--dask tcp://host:8786`` sends the work to a running scheduler; ``--dask local:N`` starts a
``LocalCluster`` of N single-threaded worker processes on this machine. The optional package
``distributed`` (``pip install 'feed-drive-twin[cluster]'``) is imported only here, only when used.

A task is a function of this package and one item (a chunk of variants, a job): the workers need only
the package installed. The paths of shipped files in a task's configurations (the model, the parameter
files) are the client's; each worker reads its own copy of the same file (:func:`_rebased`); a user's own
model or parameter file must be at the same path on every worker (a shared folder). A task's numbers do
not depend on the worker that runs it (every random source draws from the run's own seed).

Faults (docs/scale-out.md): a worker that dies mid-task has its task re-run on another (the
scheduler's ``allowed-failures``, 3 by default); a scheduler that cannot be reached within
CONNECT_TIMEOUT_S, or a cluster without a worker for WORKERS_TIMEOUT_S, is a one-line error; a
scheduler lost mid-run is a ClusterError at once when its connection closes, within distributed's
``comm.timeouts.tcp`` (30 s) when it falls silent.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import logging
import re
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError
from pathlib import Path
from typing import Any

from control import DEFAULT_PARAMS_FILE
from twin.errors import SimulationError, TwinError
from twin.plant.feed_drive import DEFAULT_MODEL
from twin.sim.simulation import RunConfig

EXTRA = "feed-drive-twin[cluster]"
"""The optional extra that installs distributed."""
CONNECT_TIMEOUT_S = 10.0
"""Longest wait for the scheduler to answer at the start [s]."""
WORKERS_TIMEOUT_S = 60.0
"""Longest time the cluster may have no worker, at the start or during a run [s]."""
POLL_S = 0.5
"""How often the client looks at the cluster while it waits for results [s]."""
MAX_LOCAL_WORKERS = 256
_ADDRESS = re.compile(r"(tcp|tls|ws|wss|inproc)://[^\s/]+")


class ClusterError(SimulationError):
    """The cluster failed under the work (its scheduler was lost, no worker was left): the run failed, exit 1."""


def dask_address(text: str) -> str:
    """argparse type of ``--dask``: ``local:N`` or a scheduler address ``tcp://host:port``; refuses the
    option at once when distributed is not installed."""
    local = re.fullmatch(r"local:(\d+)", text)
    if local and not 1 <= int(local.group(1)) <= MAX_LOCAL_WORKERS:
        raise argparse.ArgumentTypeError(f"'{text}': a local cluster has 1 to {MAX_LOCAL_WORKERS} workers")
    if not local and not _ADDRESS.fullmatch(text):
        raise argparse.ArgumentTypeError(f"'{text}' is neither local:N nor a scheduler address such as "
                                         "tcp://host:8786")
    if importlib.util.find_spec("distributed") is None:
        raise argparse.ArgumentTypeError(f"needs the optional package distributed: pip install '{EXTRA}'")
    return text


def add_dask_option(parser: argparse.ArgumentParser) -> None:
    """The ``--dask ADDRESS`` option every command that can run on a cluster has."""
    parser.add_argument("--dask", type=dask_address, default=None, metavar="ADDRESS",
                        help="run on a Dask cluster: a scheduler's address (tcp://host:8786) or local:N to start "
                             f"N worker processes here (needs '{EXTRA}'; docs/scale-out.md)")


def _anchors() -> dict[str, str]:
    """The folders of the shipped files on this machine, by name."""
    return {"models": str(DEFAULT_MODEL.parent), "control": str(DEFAULT_PARAMS_FILE.parent)}


def _rebased(item: Any, client: dict[str, str], here: dict[str, str]) -> Any:
    """``item`` with every RunConfig path inside a client's shipped folder moved to this machine's copy
    of that folder (the client's install may live elsewhere); RunConfigs are found in lists, tuples and
    dataclasses."""
    if isinstance(item, RunConfig):
        changes = {}
        for f in dataclasses.fields(item):
            value = getattr(item, f.name)
            if isinstance(value, Path):
                for name, folder in client.items():
                    if value.is_relative_to(folder):
                        changes[f.name] = Path(here[name]) / value.relative_to(folder)
                        break
        return dataclasses.replace(item, **changes)
    if isinstance(item, list | tuple):
        return type(item)(_rebased(x, client, here) for x in item)
    if dataclasses.is_dataclass(item) and not isinstance(item, type):
        return dataclasses.replace(item, **{f.name: _rebased(getattr(item, f.name), client, here)
                                            for f in dataclasses.fields(item) if f.init})
    return item


def _on_worker(function: Callable, item: Any, client_anchors: dict[str, str], kwargs: dict) -> Any:
    """A task: ``function(item, **kwargs)`` with the item's shipped paths this worker's own."""
    return function(_rebased(item, client_anchors, _anchors()), **kwargs)


def _quiet_distributed() -> None:
    """distributed logs every lost connection and closing worker with tracebacks, from its own threads and
    until the process ends; the commands say what happened in one line instead."""
    import distributed  # noqa: F401  (its logging configuration first, then the levels over it)

    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] in ("distributed", "tornado")]:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


class Cluster:
    """A client of a Dask scheduler (and the LocalCluster of ``local:N``), as a context manager."""

    def __init__(self, address: str):
        self.address = address
        self._stack = contextlib.ExitStack()
        self.client = None

    def __enter__(self) -> Cluster:
        try:
            _quiet_distributed()
            self.client = self._connect()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()

    def _connect(self):
        import distributed

        local = re.fullmatch(r"local:(\d+)", self.address)
        target = self.address
        if local:
            # single-threaded workers: a chunk's physics runs on one thread, a process per core
            target = self._stack.enter_context(distributed.LocalCluster(
                n_workers=int(local.group(1)), threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, silence_logs=logging.CRITICAL))
        try:
            client = self._stack.enter_context(distributed.Client(target, timeout=f"{CONNECT_TIMEOUT_S}s"))
        except (OSError, TimeoutError) as exc:
            raise TwinError(f"--dask {self.address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
                            f"({exc})") from None
        try:
            client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
        except TimeoutError:
            raise ClusterError(f"--dask {self.address}: the scheduler has no worker after {WORKERS_TIMEOUT_S:g} s "
                               "(start some with: dask worker ADDRESS)") from None
        return client

    def threads(self) -> int:
        """The worker threads of the cluster now (each runs one task at a time)."""
        return sum(self.client.nthreads().values()) or 1

    def results(self, function: Callable, items: Sequence, **kwargs) -> Iterator[tuple[int, Any]]:
        """``(i, function(items[i], **kwargs))`` as the tasks finish on the cluster, in any order. An error
        raised by a task is raised here; the tasks not finished are cancelled when the caller stops
        iterating (an interrupt, an error)."""
        from distributed import KilledWorker, wait

        anchors = _anchors()
        futures = {self.client.submit(_on_worker, function, item, anchors, kwargs, pure=False): i
                   for i, item in enumerate(items)}
        pending = set(futures)
        without_workers = None
        try:
            while pending:
                try:
                    finished = wait(list(pending), timeout=POLL_S, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    finished = set()
                except (CancelledError, OSError):   # distributed cancels every future when its scheduler is lost
                    raise self._lost(len(futures) - len(pending), len(futures)) from None
                if self.client.status != "running":
                    raise self._lost(len(futures) - len(pending), len(futures))
                without_workers = None if finished else self._check_workers(without_workers)
                for future in finished:
                    pending.discard(future)
                    if future.status == "cancelled":
                        raise self._lost(len(futures) - len(pending), len(futures))
                    try:
                        result = future.result()
                    except KilledWorker:
                        raise ClusterError(f"--dask {self.address}: a task was on every worker that died under it "
                                           "(distributed.scheduler.allowed-failures)") from None
                    except (CancelledError, OSError):
                        if future.status == "error":    # the task's own error
                            raise
                        # the scheduler went while its result came back (a CommClosedError is an OSError)
                        raise self._lost(len(futures) - len(pending) - 1, len(futures)) from None
                    yield futures[future], result
        finally:
            if pending and self.client.status == "running":
                self.client.cancel(list(pending), force=True)

    def map(self, function: Callable, items: Sequence, done: Callable[[], None] = lambda: None, **kwargs) -> list:
        """``function(item)`` of every item on the cluster, in the items' order (a process pool's map);
        ``done()`` after each one finishes."""
        out: dict[int, Any] = {}
        for index, result in self.results(function, list(items), **kwargs):
            out[index] = result
            done()
        return [out[i] for i in range(len(out))]

    def _check_workers(self, since: float | None) -> float | None:
        """Since when the cluster has had no worker (None: it has some); raises ClusterError past
        WORKERS_TIMEOUT_S (the scheduler would wait for one forever)."""
        if self.client.scheduler_info().get("workers"):
            return None
        now = time.monotonic()
        if since is not None and now - since > WORKERS_TIMEOUT_S:
            raise ClusterError(f"--dask {self.address}: no worker left for {WORKERS_TIMEOUT_S:g} s")
        return since or now

    def _lost(self, done: int, total: int) -> ClusterError:
        return ClusterError(f"--dask {self.address}: lost the Dask scheduler after {done} of {total} tasks")
