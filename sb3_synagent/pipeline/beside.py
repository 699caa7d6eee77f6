"""Two independent trainings at once: one in a second process beside this one's.

A training here steps its physics on up to 2 threads, but the second one adds only about 15 %
(docs/results/throughput.md): the rest of a step holds one core. So on a machine of few cores
two trainings side by side, each on one physics thread, finish sooner than one after the other
(a stage's student and its baselines, which share nothing until the table). The second process
is started by ``spawn`` (no state inherited but what is passed), with this process's torch
threads, and it ends when this one does, however this one ends; an error in it is raised
here once the block ends, and a killed pair resumes each run from its own checkpoint when the
same command runs again.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


def _die_with_parent() -> None:
    """Linux: be sent SIGTERM when the process that started this one dies (killed too), so a
    rerun of the command never finds this run still training; elsewhere nothing."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def _second(threads: int, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
    _die_with_parent()  # first: importing torch takes seconds
    import torch

    from sb3_synagent.wrappers.selfplay import set_physics_threads

    torch.set_num_threads(threads)
    set_physics_threads(1)
    fn(*args, **kwargs)


@contextmanager
def beside(what: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Iterator[None]:
    """``fn(*args, **kwargs)`` in a second process while the block runs, both on one physics
    thread; waits for it at the end of the block and raises if it failed (``what`` names it).
    An error in the block stops the second process first (its run resumes later)."""
    import torch

    from sb3_synagent.wrappers.selfplay import physics_threads_setting, set_physics_threads

    before = physics_threads_setting()
    second = multiprocessing.get_context("spawn").Process(
        target=_second, args=(torch.get_num_threads(), fn, args, kwargs), name=what, daemon=True
    )
    set_physics_threads(1)
    second.start()
    try:
        yield
    except BaseException:
        second.terminate()
        second.join()
        raise
    finally:
        set_physics_threads(before)
    if second.is_alive():
        print(f"waiting for {what} (training in a second process, pid {second.pid})")
    second.join()
    if second.exitcode != 0:
        raise RuntimeError(
            f"{what}, trained in a second process, failed (exit code {second.exitcode}; its "
            "error is printed above): run the same command again to resume it, or set "
            "'baselines_beside: false' to train it after the student in this process"
        )
