"""Where episodes run: in this process, in a local process pool, or on a Ray cluster.

Every backend runs :func:`simulate_one` and yields its outcomes in completion order. Workers
return the encoded Parquet bytes rather than writing files, so that only the driver touches the
data set (no shared file system needed on a Ray cluster, one writer for the metadata).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.data.format import encode_episode, to_jsonable

EpisodeFn = Callable[[Any, int], Any]


def simulate_one(episode_fn: EpisodeFn, config: Any, index: int) -> dict[str, Any]:
    """Run and encode one episode; an unstable one becomes a 'discarded' outcome.

    Returns
    -------
    dict
        ``{"index", "ok": True, "parquet": bytes, "n_frames", "meta"}`` or
        ``{"index", "ok": False, "reason"}``. Errors other than SimulationError propagate:
        they are bugs, not physics, and must not be silently dropped.
    """
    n_nodes = config.cable.n_nodes
    try:
        result = episode_fn(config, index)
    except SimulationError as exc:
        return {"index": index, "ok": False, "reason": f"SimulationError: {exc}"}
    try:
        result.validate(n_nodes)
    except ValueError as exc:
        return {"index": index, "ok": False, "reason": f"invalid data: {exc}"}
    return {
        "index": index,
        "ok": True,
        "parquet": encode_episode(result.arrays, n_nodes, index),
        "n_frames": int(len(result.arrays["time"])),
        "meta": to_jsonable(result.meta),
    }


def _in_flight(workers: int) -> int:
    # Enough queued work to keep every worker busy, few enough that finished-but-unwritten
    # episodes do not pile up in memory (each is a few MB of Parquet).
    return 2 * workers


def run_inline(episode_fn: EpisodeFn, config: Any, todo: Iterable[int]) -> Iterator[dict]:
    """Run episodes one after the other in this process."""
    for index in todo:
        yield simulate_one(episode_fn, config, index)


def mp_context() -> multiprocessing.context.BaseContext:
    """The start method every cablefx process pool uses: forkserver, else spawn; never fork.

    Returns
    -------
    multiprocessing.context.BaseContext
    """
    # Never fork: the parent may hold threads (tqdm, Ray, MuJoCo's GL) that fork would copy in a
    # broken state. forkserver is cheaper than spawn where it exists (POSIX).
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _top_up(
    queue: Iterator[int], pending: set | list, limit: int, submit: Callable[[int], Any]
) -> bool:
    """Submit episode indices from ``queue`` into ``pending`` until ``limit`` are in flight.

    ``submit(index)`` returns the task's handle (a Future, a Ray reference). Returns False once
    ``queue`` is used up, else True. The pool and the Ray executor share it so that both bound
    their work in flight the same way.
    """
    add = pending.add if isinstance(pending, set) else pending.append
    while len(pending) < limit:
        index = next(queue, None)
        if index is None:
            return False
        add(submit(index))
    return True


def run_process_pool(
    episode_fn: EpisodeFn, config: Any, todo: Iterable[int], workers: int
) -> Iterator[dict]:
    """Run episodes over ``workers`` local processes."""
    pending: set[Future] = set()
    queue = iter(todo)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp_context())
    submit = functools.partial(pool.submit, simulate_one, episode_fn, config)
    try:
        more = True
        while True:
            if more:
                more = _top_up(queue, pending, _in_flight(workers), submit)
            if not pending:
                break
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                try:
                    res = fut.result()
                except BrokenProcessPool as exc:
                    raise SimulationError(
                        "a worker process died (crash or out of memory); finished episodes are "
                        "kept, re-run the same command to resume"
                    ) from exc
                yield res
    finally:
        for fut in pending:
            fut.cancel()
        pool.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ConfigError(
            "--ray needs Ray, which is not installed: pip install 'cablefx[ray]'"
        ) from exc
    return ray


def run_ray(
    episode_fn: EpisodeFn,
    config: Any,
    todo: Iterable[int],
    address: str,
    workers: int | None,
) -> Iterator[dict]:
    """Run episodes as Ray tasks.

    Parameters
    ----------
    address : str
        Passed to ``ray.init(address=...)``: ``"local"`` starts a private local instance (with
        ``workers`` CPUs), ``"auto"`` or ``"HOST:PORT"``/``"ray://HOST:PORT"`` joins a cluster.
        cablefx must be installed on every node.
    workers : int, optional
        Tasks in flight are bounded by twice this (default: the cluster's CPU count).
    """
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"address": address, "include_dashboard": False}
        if address == "local":
            kwargs["num_cpus"] = workers or os.cpu_count() or 1
        try:
            ray.init(**kwargs)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise ConfigError(f"cannot connect to Ray at {address!r}: {exc}") from exc
        started = True
    try:
        n_cpus = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        task = ray.remote(num_cpus=1)(simulate_one)
        fn_ref, cfg_ref = ray.put(episode_fn), ray.put(config)
        submit = functools.partial(task.remote, fn_ref, cfg_ref)
        queue, pending = iter(todo), []
        more = True
        while True:
            if more:
                more = _top_up(queue, pending, _in_flight(n_cpus), submit)
            if not pending:
                break
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    # Unwrap so callers see the worker's own exception type.
                    cause = exc.as_instanceof_cause()
                    raise cause from None
    finally:
        if started:
            ray.shutdown()
        else:
            for ref in pending:
                ray.cancel(ref)
