"""A round's candidate fits side by side in worker processes.

The workers are forked, so each starts with the record and its column cache as they are when
the round starts (copy-on-write); each job is a pure function of that state, so its result is
the same bits as in this process, in any order and with any number of workers. What a worker
adds to its cache stays in it. Where forking is not possible (no `fork` start method, or
inside a daemonic worker such as a process pool's or a fleet's) the jobs run here, in turn.
"""

import multiprocessing as mp
import os

_TASK = None      # (function, items) of the map under way, read by the forked workers


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # not on Linux
        return os.cpu_count() or 1


def _can_fork() -> bool:
    return "fork" in mp.get_all_start_methods() and not mp.current_process().daemon


def _job(i):
    fn, items = _TASK
    return fn(items[i])


def ordered_map(fn, items, workers: int):
    """fn(item) for every item, yielded in the items' order as they finish, in `workers`
    forked processes (here, in turn, for one worker or one item)."""
    global _TASK
    items = list(items)
    workers = min(int(workers), len(items))
    if workers <= 1 or not _can_fork():
        for item in items:
            yield fn(item)
        return
    _TASK = (fn, items)
    try:
        with mp.get_context("fork").Pool(workers) as pool:
            yield from pool.imap(_job, range(len(items)))
    finally:
        _TASK = None
