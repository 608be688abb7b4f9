"""Independent runs over worker processes: what `--jobs J` means for `all`, ensembles and sweeps.

Every run of this project is deterministic and shares nothing with the others, so running
them in worker processes changes nothing but the wall time. The workers are spawned, not
forked: a forked PyBullet or numba state is not the worker's own. Leaving the pool for any
reason (Ctrl-C, SIGTERM, an error) terminates them.
"""
from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Sequence


def _indexed(job: tuple) -> tuple:
    work, k, item = job
    return k, work(item)


def _leave_sigint_to_the_parent() -> None:
    """A worker ignores Ctrl-C (which the terminal sends to every process of the group): the
    parent stops the pool, and the workers print no tracebacks of their own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_each(work: Callable[[object], object], items: Sequence, jobs: int = 1,
             on_done: Callable[[int, int, object], None] | None = None) -> list:
    """``work(item)`` for every item, the results in the items' order: in this process when
    ``jobs`` is 1 or there is one item, else over ``min(jobs, len(items))`` workers.
    ``on_done(k, done, value)`` is called here as each run ends, in the order they end
    (``done``: how many have ended). ``work`` must be a module-level function (it is
    pickled)."""
    out: list = [None] * len(items)
    if jobs == 1 or len(items) < 2:
        for k, item in enumerate(items):
            out[k] = work(item)
            if on_done is not None:
                on_done(k, k + 1, out[k])
        return out
    with multiprocessing.get_context("spawn").Pool(min(jobs, len(items)),
                                                   initializer=_leave_sigint_to_the_parent
                                                   ) as pool:
        for done, (k, value) in enumerate(pool.imap_unordered(
                _indexed, [(work, k, item) for k, item in enumerate(items)]), start=1):
            out[k] = value
            if on_done is not None:
                on_done(k, done, value)
    return out
