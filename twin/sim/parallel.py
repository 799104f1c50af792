"""Independent runs on worker processes: the one process pool of run_many, the reproduction and the
calibration's searches."""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")


def leave_signals_to_the_parent() -> None:
    """A process-pool worker's initializer: ignore Ctrl-C and SIGTERM (a terminal sends them to the
    whole process group), so that the parent stops the pool and no run is cut off inside a worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def worker_pool(processes: int) -> ProcessPoolExecutor:
    """A pool of ``processes`` workers that leave the signals to this process."""
    return ProcessPoolExecutor(max_workers=processes, initializer=leave_signals_to_the_parent)


def map_processes(function: Callable[[Item], Result], items: Sequence[Item], processes: int,
                  done: Callable[[], None] = lambda: None) -> list[Result]:
    """``function(item)`` of every item, in the items' order, on ``processes`` worker processes (1, or
    a single item: in this process); ``done()`` after each one finishes. The first error raised by a
    run is raised here. On Ctrl-C or SIGTERM the runs not yet started are dropped, those under way
    finish, and the interrupt is raised."""
    if processes == 1 or len(items) <= 1:
        out = []
        for item in items:
            out.append(function(item))
            done()
        return out
    with worker_pool(processes) as pool:
        futures = [pool.submit(function, item) for item in items]
        try:
            for future in as_completed(futures):
                future.result()
                done()
        except KeyboardInterrupt:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        return [future.result() for future in futures]
