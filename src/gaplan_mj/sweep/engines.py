"""Where trials run: a local process pool (the default, nothing to start) or Ray.

One trial per process at a time: MuJoCo and the GA are single-threaded, so N workers
use N cores. Both engines yield lines as trials finish, in whatever order that is; the
lines themselves depend only on the trials (`gaplan_mj.sweep.trial`), so pool and Ray
give the same ones.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Protocol

from .spec import Case, Setting, Trial
from .trial import TrialOptions, run_trial


class Engine(Protocol):
    """Runs trials and yields their lines as they finish; ``close`` stops what is left."""

    name: str
    workers: int

    def run(self, trials: Sequence[Trial], opts: TrialOptions) -> Iterator[dict]: ...

    def close(self) -> None: ...


#: a worker is one core: BLAS and OpenMP pools are sized when numpy loads, before any
#: initializer runs, so the children are started with these in their environment
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _worker_init() -> None:
    # Ctrl-C is the parent's to handle: it keeps the finished lines and stops the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _call(args: tuple[Trial, TrialOptions]) -> dict:
    return run_trial(*args)


class PoolEngine:
    """A `multiprocessing` pool of ``workers`` processes, started with ``spawn`` (the
    same on Linux and macOS, and no parent threads or MuJoCo state carried over)."""

    name = "pool"

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self._pool = None

    def run(self, trials: Sequence[Trial], opts: TrialOptions) -> Iterator[dict]:
        if not trials:
            return
        saved = {k: os.environ.get(k) for k in ONE_THREAD}
        os.environ.update({k: os.environ.get(k) or v for k, v in ONE_THREAD.items()})
        try:
            self._pool = mp.get_context("spawn").Pool(min(self.workers, len(trials)), initializer=_worker_init)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        yield from self._pool.imap_unordered(_call, [(t, opts) for t in trials], chunksize=1)
        self._pool.close()
        self._pool.join()
        self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


class RayEngine:
    """Ray tasks of one CPU each. ``address``: ``auto`` starts a local Ray of ``workers``
    CPUs (default: all); anything else is a running cluster's address (``ray://host:10001``
    or ``host:6379``). Every node needs gaplan_mj installed."""

    name = "ray"

    def __init__(self, address: str, workers: int | None = None):
        try:
            import ray
        except ImportError:
            from ..exceptions import ConfigError

            raise ConfigError("--ray: Ray is not installed; pip install -e \".[ray]\" (or pip install 'ray[default]')") from None
        self._ray = ray
        kw = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address == "auto":
            kw["num_cpus"] = workers or os.cpu_count() or 1
        else:
            kw["address"] = address
        if not ray.is_initialized():
            ray.init(**kw)
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._pending: list = []

    def run(self, trials: Sequence[Trial], opts: TrialOptions) -> Iterator[dict]:
        ray = self._ray
        task = ray.remote(num_cpus=1, max_retries=0)(run_trial)
        self._pending = [task.remote(t, opts) for t in trials]
        while self._pending:
            done, self._pending = ray.wait(self._pending, num_returns=1)
            yield ray.get(done[0])

    def close(self) -> None:
        for ref in self._pending:
            self._ray.cancel(ref, force=True)
        self._pending = []
        self._ray.shutdown()


def run_all(runs: Sequence[tuple[Path, Sequence[str]]], workers: int = 2, opts: TrialOptions = TrialOptions(reference=False)) -> list[dict]:
    """Each ``(scenario file, overrides)`` as a trial (the scenario's own seed unless an
    override sets one) on a pool of ``workers``: their lines in the order given. For the
    bench scripts, which keep tables of their own."""
    trials = [Trial(Case(Path(p).stem, Path(p).resolve()), Setting(f"run {k}", tuple(ov)), None) for k, (p, ov) in enumerate(runs)]
    got = {ln["trial"]["id"]: ln for ln in PoolEngine(workers).run(trials, opts)}
    bad = [ln for ln in got.values() if ln.get("status") in ("error", "bad_input")]
    if bad:
        raise RuntimeError(f"{bad[0]['trial']['id']}: {bad[0].get('error')}")
    return [got[t.id] for t in trials]
