"""The process pools `doe run` runs its packs on: joblib's loky pool, or a Dask cluster.

Both run the same function (``doe.run.worker.run_pack``) through ``joblib.Parallel``; the
study folder is the only channel between the workers and `doe run`, so for a cluster it must
live on a filesystem every worker sees. Dask is an optional extra (``navdoe[dask]``).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass

from joblib import cpu_count, parallel_config

from navdoe.errors import InputError

BACKENDS = ("loky", "dask")


@dataclass(frozen=True)
class PoolSpec:
    """Which pool, how many workers (None: every worker of the Dask cluster), which scheduler."""

    backend: str
    workers: int | None
    scheduler: str | None

    def describe(self) -> str:
        where = (f"the Dask cluster at {self.scheduler}" if self.scheduler
                 else "a local Dask cluster" if self.backend == "dask" else "a loky pool")
        count = "all workers" if self.workers is None else f"{self.workers} worker(s)"
        return f"{count} of {where}"


def pool_spec(backend: str, jobs: int | None, scheduler: str | None) -> PoolSpec:
    """Check the pool flags (InputError naming the flag) before anything is written."""
    if backend not in BACKENDS:
        raise InputError("--backend", None, f"one of {', '.join(BACKENDS)} (got {backend!r})")
    if jobs is not None and jobs < 1:
        raise InputError("--jobs", None, f"a positive number of worker processes (got {jobs})")
    if scheduler is not None and backend != "dask":
        raise InputError("--scheduler", None, "only with --backend dask (a Dask scheduler "
                         "address such as tcp://HOST:8786)")
    if backend == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError("--backend", "dask", "Dask installed for this backend: "
                             "pip install 'navdoe[dask]' (or use --backend loky)") from None
    workers = jobs if jobs is not None else None if scheduler else cpu_count()
    return PoolSpec(backend, workers, scheduler)


@contextmanager
def open_pool(spec: PoolSpec) -> Iterator[int]:
    """Make ``joblib.Parallel`` run on the pool; yield its ``n_jobs``. One thread per worker."""
    if spec.backend == "loky":
        with parallel_config(backend="loky", inner_max_num_threads=1):
            yield spec.workers or cpu_count()
        return
    from distributed import Client, LocalCluster

    with ExitStack() as stack:
        if spec.scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=spec.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, silence_logs=logging.ERROR))
            address = cluster.scheduler_address
        else:
            address = spec.scheduler
        try:
            stack.enter_context(Client(address, timeout=30))
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError("--scheduler", None, f"a reachable Dask scheduler such as "
                             f"tcp://HOST:8786 (got {address!r}: {err})") from None
        stack.enter_context(parallel_config(backend="dask"))
        yield spec.workers or -1
