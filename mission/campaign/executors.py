"""Running cases: a local process pool or a Dask cluster, the rows of cases.csv as they end;
workers that stop their flight (both sides) when the campaign stops or dies."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .case_flight import run_case
from .case_log import CaseLog, case_row, columns_of
from .cases import Case
from .progress import Progress
from .spec import CampaignError

_WORKER_STOPPING = threading.Event()
"""Set in a pool worker told to stop: the flight under way is unwound, then the worker exits
(a ProcessPoolExecutor worker would otherwise take the SystemExit as the task's result and go
on with the next queued case)."""
PARENT_GONE_EXIT_S = 30.0
"""A worker whose campaign died exits after this long even if its flight did not unwind."""


def _worker_terminate(signum: int, frame: object) -> None:
    _WORKER_STOPPING.set()
    raise SystemExit(128 + signum)


def _worker_init(parent: int) -> None:
    """In a pool worker: SIGTERM unwinds the flight (both processes stopped) and ends the
    worker; if the campaign process dies (SIGKILL), the worker does the same to itself instead
    of lingering or flying the cases queued to it."""
    signal.signal(signal.SIGTERM, _worker_terminate)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(PARENT_GONE_EXIT_S)
        os._exit(128 + signal.SIGTERM)

    threading.Thread(target=watch, daemon=True).start()


def warm_up(base: Path, laws: Iterable[str]) -> None:
    """In the campaign's process, before its pool forks: the modules a case's flight imports
    and each law's control kernels loaded (numba), which every worker then has from its start
    (each paid 1-4 s on its first case, in parallel with the others on a shared machine)."""
    import mission.fly.pipe_flight  # noqa: F401 - imported for the workers
    import mission.fly.tlog  # noqa: F401
    import plant_bridge.cli  # noqa: F401
    import plant_bridge.jsbsim_aircraft  # noqa: F401
    from companion.controller_config import load_controller
    from companion.core import FlightController

    from ..scenario import load_scenario

    config = load_controller(load_scenario(base).controller_file)
    for law in sorted(set(laws)):
        FlightController(config.with_law(law))


def _pool_case(*args: Any) -> dict[str, Any]:
    """``run_case`` in a pool worker: a worker told to stop exits once its flight is stopped."""
    if _WORKER_STOPPING.is_set():
        os._exit(128 + signal.SIGTERM)
    try:
        return run_case(*args)
    except BaseException:
        if _WORKER_STOPPING.is_set():
            os._exit(128 + signal.SIGTERM)
        raise


@dataclass
class CaseRunner:
    """Runs cases of one base scenario into ``out_dir`` (local pool, or Dask if ``scheduler``),
    skipping those already in cases.csv; ``run`` returns {case_id: row} of the cases asked."""

    base: Path
    out_dir: Path
    axes: tuple[str, ...]
    metrics: tuple[str, ...]
    workers: int = 2
    scheduler: str | None = None
    fault_entry: int = 0
    echo: bool = True
    transport: str = "pipe"
    flights_run: int = 0
    _client: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise CampaignError(f"--workers must be >= 1, got {self.workers}")

    def connect(self) -> None:
        """Reach the Dask scheduler (if any) before anything is written."""
        if self.scheduler is None or self._client is not None:
            return
        try:
            from dask.distributed import Client
        except ImportError:
            raise CampaignError("--scheduler needs dask.distributed: pip install "
                                "'dask[distributed]'") from None
        try:
            self._client = Client(self.scheduler, timeout="5s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CampaignError(f"cannot reach the Dask scheduler at {self.scheduler}: "
                                f"{reason}") from None

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, cases: Sequence[Case]) -> dict[str, dict[str, str]]:
        self.connect()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        log = CaseLog(self.out_dir / "cases.csv", columns_of(self.axes, self.metrics))
        try:
            todo = list({c.case_id: c for c in cases if c.case_id not in log.rows}.values())
            unique = len({c.case_id for c in cases})  # two draws may make one case
            progress = Progress(unique, unique - len(todo), self.workers)
            if todo:
                for case, outcome in self._execute(todo):
                    log.append(case_row(case, self.axes, self.metrics, outcome))
                    self.flights_run += 1
                    if self.echo:
                        progress.update(f"{case.case_id} {case.law} {outcome['status'][:60]}")
            if self.echo:
                progress.close()
            return {c.case_id: log.rows[c.case_id] for c in cases}
        finally:
            log.close()

    def _execute(self, todo: Sequence[Case]) -> Iterable[tuple[Case, dict[str, Any]]]:
        args = [(str(self.base), c, str(self.out_dir / c.case_id), self.fault_entry,
                 self.transport) for c in todo]
        if self._client is not None:
            from dask.distributed import as_completed

            futures = {self._client.submit(run_case, *a, pure=False, key=f"case-{a[1].case_id}"):
                       a[1] for a in args}
            try:
                for fut in as_completed(futures, loop=self._client.loop):
                    yield futures[fut], fut.result()
            finally:
                for fut in futures:
                    fut.cancel()
            return
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if multiprocessing.get_start_method() == "fork":
            warm_up(self.base, (c.law for c in todo))
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(todo)),
                                   initializer=_worker_init, initargs=(os.getpid(),))
        clean = False
        try:
            pending = {pool.submit(_pool_case, *a): a[1] for a in args}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: pending[f].index):
                    yield pending.pop(fut), fut.result()
            clean = True
        finally:
            if not clean:  # interrupted: each worker stops its flight (SIGTERM), then ends
                for proc in list(getattr(pool, "_processes", {}).values()):
                    if proc.is_alive():
                        os.kill(proc.pid, signal.SIGTERM)
            pool.shutdown(wait=True, cancel_futures=True)


