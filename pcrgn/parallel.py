"""One way to run many independent jobs: in this process, or on Ray (local or a cluster).

The evaluator, both data collectors and the grasp labeller share it, and its progress bar. Jobs are yielded as they
finish, so callers can save each result at once and resume after an interruption.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


def in_process(workers: int, address: str | None) -> bool:
    """Whether `run_jobs` runs here rather than on Ray: one worker and no cluster."""
    return workers <= 1 and not address


def run_jobs(
    function: Callable[..., Any], jobs: Iterable[tuple], workers: int = 1, address: str | None = None
) -> Iterator[Any]:
    """`function(*job)` for each job: in order, in this process, when `in_process(workers, address)`;
    else on Ray (a local instance of `workers` CPUs, or the cluster at `address`), one CPU a job,
    in the order they finish. Ray is shut down when the iteration ends or is abandoned."""
    jobs = list(jobs)
    if in_process(workers, address):
        for job in jobs:
            yield function(*job)
        return
    import ray

    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(function)
        futures = [remote.remote(*job) for job in jobs]
        while futures:
            done, futures = ray.wait(futures, num_returns=1)
            yield ray.get(done[0])
    finally:
        ray.shutdown()


def job_progress(title: str, detail: str) -> Progress:
    """The drivers' progress bar: `title`, the bar, jobs done of all, `detail` (a format string of
    the task's fields, e.g. "{task.fields[images]} images"), time elapsed and time left."""
    return Progress(
        TextColumn(title),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(detail),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
