"""Where a sweep's runs go: local processes, a Dask cluster or a Ray cluster.

Each is a `concurrent.futures.Executor`: a local process pool; a Dask
``distributed`` client's own executor; and [`RayExecutor`][], a small adapter that
submits each call as a Ray task and hands back the task's future. Dask and Ray are
optional extras (``pip install 'hybridnn[dask]'``, ``'hybridnn[ray]'``).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from hybridnn.exceptions import ConfigurationError

#: The engines a sweep can use.
ENGINES = ("local", "dask", "ray")


def _worker_init() -> None:  # pragma: no cover - runs in the workers
    """Workers leave SIGINT to the main process, end quietly on SIGTERM, die with it (Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, if forked
    warnings.simplefilter("ignore")  # the main process has said it once
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError):
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PDEATHSIG


@contextlib.contextmanager
def local_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A process pool whose workers stop with it, at once, however it is left.

    Workers ignore SIGINT (the main process decides) and get SIGTERM if the main process
    dies; leaving the block cancels what has not started and terminates the workers, so
    an interruption returns within seconds and leaves no orphan.
    """
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
    try:
        yield pool
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
        children = multiprocessing.active_children()
        for child in children:
            child.terminate()
        for child in children:
            child.join(timeout=5)


class RayExecutor(Executor):
    """Ray tasks behind the ``concurrent.futures`` interface.

    Args:
        address: A Ray cluster's address (``"auto"``, ``"ray://host:10001"``); None
            starts a local Ray with ``num_cpus`` workers.
        num_cpus: CPUs of a local Ray (None: all of them).
    """

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        import ray

        self._ray = ray
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address is None:
                kwargs["num_cpus"] = num_cpus
            ray.init(address=address, **kwargs)
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` as a Ray task; its future."""
        if fn not in self._remote:
            self._remote[fn] = self._ray.remote(fn)
        future: Future[Any] = self._remote[fn].remote(*args, **kwargs).future()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Disconnect from Ray (a local Ray stops)."""
        self._ray.shutdown()


def make_executor(engine: str, address: str | None, workers: int) -> Executor | None:
    """The executor of an engine; None for ``"local"`` (the sweep's own process pool).

    Raises:
        ConfigurationError: for an unknown engine, or one whose extra is not installed.
    """
    if engine not in ENGINES:
        raise ConfigurationError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}")
    if engine == "local":
        return None
    try:
        if engine == "dask":
            from distributed import Client

            client = (
                Client(address)
                if address
                else Client(n_workers=workers, threads_per_worker=1, processes=True)
            )
            return client.get_executor()
        return RayExecutor(address, workers if address is None else None)
    except ImportError as exc:
        raise ConfigurationError(
            f"engine {engine!r} needs its extra: pip install 'hybridnn[{engine}]' ({exc})"
        ) from exc
