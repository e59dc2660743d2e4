"""Running a study's tasks: in-process, on a local process pool, or on a Dask cluster.

All three share one code path: tasks are grouped in chunks, each chunk is handed to
:func:`frictionlab.study.runner.run_chunk` (which may use the batch simulator for the whole
chunk), and finished chunks stream back in completion order to be stored at once. A chunk whose
worker dies is recorded as failed rows with the error — never dropped.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from frictionlab.study.errors import SchedulerUnreachable
from frictionlab.study.spec import StudySpec
from frictionlab.study.tasks import Task

_log = logging.getLogger(__name__)

ChunkRunner = Callable[[StudySpec, Sequence[Task]], list[dict[str, Any]]]


@dataclass(frozen=True)
class ChunkResult:
    """Rows of one finished chunk."""

    rows: list[dict[str, Any]]


def chunked(tasks: Sequence[Task], size: int) -> list[list[Task]]:
    """Split ``tasks`` into chunks of at most ``size`` tasks, keeping one controller per chunk.

    Keeping a chunk to one controller and design point lets the runner simulate it as one batch.
    """
    if size < 1:
        raise ValueError(f"chunk size must be >= 1; got {size}")
    chunks: list[list[Task]] = []
    for task in tasks:
        key = (task.controller, tuple(sorted(task.design.items())))
        if chunks and len(chunks[-1]) < size:
            last = chunks[-1][0]
            if (last.controller, tuple(sorted(last.design.items()))) == key:
                chunks[-1].append(task)
                continue
        chunks.append([task])
    return chunks


def failed_rows(tasks: Sequence[Task], error: BaseException) -> list[dict[str, Any]]:
    """Rows recording that ``tasks`` failed with ``error``."""
    from frictionlab.study.runner import base_row

    message = f"{type(error).__name__}: {error}"
    return [{**base_row(t), "status": "failed", "error": message} for t in tasks]


def default_chunk_size(n_tasks: int, workers: int) -> int:
    """About eight chunks per worker: enough to balance load, few enough to amortise overhead."""
    return max(1, min(64, n_tasks // max(1, 8 * workers)))


def run_serial(
    spec: StudySpec, chunks: Sequence[Sequence[Task]], runner: ChunkRunner
) -> Iterator[ChunkResult]:
    """Run chunks one after another in this process."""
    for chunk in chunks:
        try:
            rows = runner(spec, chunk)
        except Exception as exc:  # a chunk-level failure is data, not a crash of the study
            _log.exception("chunk of %d tasks failed", len(chunk))
            rows = failed_rows(chunk, exc)
        yield ChunkResult(rows)


def run_local_pool(
    spec: StudySpec, chunks: Sequence[Sequence[Task]], runner: ChunkRunner, workers: int
) -> Iterator[ChunkResult]:
    """Run chunks on a local process pool of ``workers`` processes."""
    # 'fork' starts workers in milliseconds; the parent holds no threads of its own here.
    context = multiprocessing.get_context("fork" if os.name == "posix" else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures: dict[Future, Sequence[Task]] = {pool.submit(runner, spec, c): c for c in chunks}
        for future in as_completed(futures):
            yield _collect(future, futures[future])


def connect_dask(address: str, *, timeout_s: float = 10.0) -> Any:
    """Connect to an existing Dask scheduler, or raise :class:`SchedulerUnreachable`."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise SchedulerUnreachable(
            address,
            timeout_s,
            "dask.distributed is not installed (pip install 'frictionlab[study]')",
        ) from exc
    _probe(address, timeout_s)
    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachable(address, timeout_s, str(exc)) from exc


def _probe(address: str, timeout_s: float) -> None:
    """Fail at once on a refused TCP connection (the Dask client would retry until its timeout)."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls") or parts.hostname is None:
        return  # inproc:// and other transports: let the client decide
    try:
        with socket.create_connection((parts.hostname, parts.port or 8786), timeout=timeout_s):
            pass
    except OSError as exc:
        raise SchedulerUnreachable(address, timeout_s, str(exc)) from exc


def run_dask(
    spec: StudySpec, chunks: Sequence[Sequence[Task]], runner: ChunkRunner, client: Any
) -> Iterator[ChunkResult]:
    """Run chunks on a Dask cluster through ``client`` (a ``distributed.Client``)."""
    from distributed import as_completed as dask_as_completed

    spec_future = client.scatter(spec, broadcast=True)
    futures = {client.submit(runner, spec_future, list(c), pure=False): c for c in chunks}
    for future in dask_as_completed(list(futures)):
        yield _collect(future, futures[future])


def _collect(future: Any, chunk: Sequence[Task]) -> ChunkResult:
    try:
        return ChunkResult(future.result())
    except Exception as exc:  # worker died or the chunk raised: record, never drop
        _log.error("chunk of %d tasks failed: %s", len(chunk), exc)
        return ChunkResult(failed_rows(chunk, exc))


@dataclass(frozen=True)
class Progress:
    """Counts reported after every finished chunk."""

    done: int
    failed: int
    remaining: int
    elapsed_s: float


def execute(
    spec: StudySpec,
    tasks: Sequence[Task],
    *,
    runner: ChunkRunner,
    workers: int = 1,
    scheduler: str | None = None,
    client: Any = None,
    chunk_size: int | None = None,
    scheduler_timeout_s: float = 10.0,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    on_progress: Callable[[Progress], None] | None = None,
) -> Progress:
    """Run ``tasks`` and hand each finished chunk's rows to ``on_rows`` as it completes.

    Parameters
    ----------
    workers : int
        Local processes (1 runs in this process). Ignored with a Dask scheduler/client.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``).
    client : distributed.Client, optional
        An already connected client (e.g. of a ``LocalCluster``); takes precedence.
    scheduler_timeout_s : float
        How long to wait for ``scheduler`` to answer before :class:`SchedulerUnreachable`.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    start = time.perf_counter()
    n_parallel = workers
    own_client = None
    if client is None and scheduler is not None:
        client = own_client = connect_dask(scheduler, timeout_s=scheduler_timeout_s)
    if client is not None:
        n_parallel = max(1, len(client.scheduler_info().get("workers", {})))
    size = chunk_size or default_chunk_size(len(tasks), n_parallel)
    chunks = chunked(tasks, size)
    if client is not None:
        stream = run_dask(spec, chunks, runner, client)
    elif workers == 1:
        stream = run_serial(spec, chunks, runner)
    else:
        stream = run_local_pool(spec, chunks, runner, workers)
    done = failed = 0
    try:
        for result in stream:
            failed += sum(1 for r in result.rows if r.get("status") != "ok")
            done += len(result.rows)
            if on_rows is not None:
                on_rows(result.rows)
            if on_progress is not None:
                on_progress(Progress(done, failed, len(tasks) - done, time.perf_counter() - start))
    finally:
        if own_client is not None:
            own_client.close()
    return Progress(done, failed, len(tasks) - done, time.perf_counter() - start)
