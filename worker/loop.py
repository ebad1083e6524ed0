"""The worker loop: one worker's main process, from claims to stored results.

A `Worker` prepares queued campaigns (worker.prepare: settings, then the cases in chunks),
claims runs with a lease (worker.queue), submits them to its executor (worker.executors: the
local process pool, or a Dask cluster) as the task `worker.task.execute_run`, heartbeats the
leases while they fly, and for each result writes the MCAP file (worker.files: tmp, fsync,
rename) BEFORE committing the row, which counts only if its attempt is still the current one
(a refused stale result has its file removed). Finished campaigns lose their orphan files.

Failures follow the failure policy of worker.states (`after_failure`); what the loop adds is
telling them apart. `RunFailed` -> failed at once with its reason; another exception ->
retried (an error); a dead pool child (`BrokenProcessPool`: the pool breaks entirely) -> the
pool is rebuilt and every run in flight re-queued, each charged a death; after a break with
several runs in flight the worker runs one at a time until those suspects have run alone, so
a poison case does not use up its bystanders' attempts. On Dask a dead Dask worker's tasks
are rescheduled by Dask; a task that Dask gives up on (`KilledWorker`) counts as one death of
its run. A run past `task_timeout_s` -> `timeout`: on Dask its task is cancelled; the local
pool has no per-task cancel, so its children are killed and the other runs re-queued
uncharged.

Run `Worker.run` in the main thread (the local pool's processes die with the thread that
started them: see `worker.executors.LocalExecutor`).
"""

import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from worker import queue
from worker.build import build_all
from worker.campaign import CampaignDefinition
from worker.executors import BROKEN, LOST, Executor, make_executor
from worker.faults import fault_point
from worker.files import mcap_relpath, sweep_orphan_files, write_atomic
from worker.heartbeat import Heartbeat
from worker.methods import RunFailed
from worker.prepare import load_definition, prepare_step, unprepared_campaigns
from worker.settings import CHUNK_CASES
from worker.states import RunStatus
from worker.task import execute_run

ProgressFn = Callable[[], None]


@dataclass
class InFlight:
    claim: queue.Claim
    started: float  # monotonic
    timeout_s: float


@dataclass
class WorkerStats:
    done: int = 0
    failed: int = 0
    refused: int = 0
    pool_breaks: int = 0
    timeouts: int = 0
    log: list[str] = field(default_factory=list)


_COMPILED_READY = False  # build_all has run in this process


class Worker:
    """One worker's main process: claims, executor, leases, results. `run()` until stopped.

    `executor`: "local" (a process pool of `workers` processes) or "dask://HOST:PORT" (that
    scheduler's cluster; `workers` then caps the runs in flight, default its threads)."""

    def __init__(
        self,
        engine: Engine,
        data_dir: Path,
        workers: int | None = None,
        lease_s: float = 60.0,
        poll_s: float = 0.5,
        log: Callable[[str], None] | None = None,
        executor: str = "local",
        chunk_cases: int = CHUNK_CASES,
    ) -> None:
        self.engine = engine
        self.data_dir = Path(data_dir)
        self.executor: Executor = make_executor(executor, workers)
        self.lease_s = lease_s
        self.poll_s = poll_s
        self.chunk_cases = chunk_cases  # cases sampled per preparation step
        self.owner = queue.new_owner()
        self.stats = WorkerStats()
        self._log = log or (lambda msg: print(f"ascent worker: {msg}", file=sys.stderr))
        self._inflight: dict[Future[dict[str, Any]], InFlight] = {}
        self._definitions: dict[int, CampaignDefinition] = {}
        self._cases: dict[tuple[int, int], dict[str, Any]] = {}
        self._isolate = 0  # runs to fly one at a time after a pool break
        self._stop = False
        self._heartbeat = Heartbeat(engine, self.owner, self._log)
        self._status: str | None = None

    def report_status(self, text: str) -> None:
        """What this worker is doing, e.g. "idle", "sampling campaign 3: 200 of 1000 cases",
        "preparing compiled code (3 of 7): pc_predict": stored with its heartbeat (the API's
        /healthz and the dashboard show it) and logged when it changes."""
        if text == self._status:
            return
        self._status = text
        self._log(f"status: {text}")
        try:
            self._heartbeat.status(text)
        except sa.exc.SQLAlchemyError as exc:  # the status is a report, never a failure
            self._log(f"status not stored: {type(exc).__name__}")

    # -- lifecycle
    def stop(self) -> None:
        self._stop = True

    def prepare_compiled_code(self) -> None:
        """Build the compiled libraries the methods need (once per process; seconds when
        cached), reporting each one."""
        global _COMPILED_READY
        if _COMPILED_READY:
            return

        def progress(k: int, n: int, b: Any) -> None:
            self.report_status(f"preparing compiled code ({k} of {n}): {b.name}")

        build_all(progress)
        _COMPILED_READY = True

    def _definition(self, campaign_id: int) -> CampaignDefinition:
        if campaign_id not in self._definitions:
            self._definitions[campaign_id] = load_definition(self.engine, campaign_id)
        return self._definitions[campaign_id]

    def run(
        self,
        campaign_id: int | None = None,
        once: bool = True,
        on_progress: ProgressFn | None = None,
    ) -> WorkerStats:
        """Process queued runs (of `campaign_id`, or of any campaign) until stopped; with
        `once`, return when no run is queued or running any more (and every campaign's cases
        exist)."""
        self._heartbeat.start()
        next_maint = next_prepare = 0.0
        preparing = False
        try:
            self.prepare_compiled_code()  # before the pool forks: children load, never compile
            self.report_status(f"starting the {self.executor.name} executor")
            self.executor.start()  # processes up (and warm) before claims
            while not self._stop:
                now = time.monotonic()
                if now >= next_maint:
                    self._maintain()
                    next_maint = now + min(self.lease_s / 3.0, 5.0)
                if preparing or now >= next_prepare:  # at most every poll_s when idle
                    preparing = self._prepare(campaign_id)
                    next_prepare = now + self.poll_s
                cap = (1 if self._isolate > 0 else self.executor.slots) - len(self._inflight)
                if cap > 0:
                    for c in queue.claim_runs(
                        self.engine, self.owner, cap, self.lease_s, campaign_id
                    ):
                        self._submit(c)
                if not self._inflight:
                    if preparing:
                        continue
                    if once and queue.pending_count(self.engine, campaign_id) == 0:
                        preparing = self._prepare(campaign_id)  # a last look, ungated
                        if not preparing:
                            break
                        continue
                    self.report_status("idle")
                    time.sleep(self.poll_s)
                    continue
                if not preparing:
                    self.report_status("flying runs")
                done, _ = wait(list(self._inflight), timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in done:
                    if fut in self._inflight:
                        self._collect(fut)
                        if on_progress:
                            on_progress()
                self._check_timeouts()
                if self.executor.stalled():
                    self._log("a pool process died unnoticed by the pool: restarting it")
                    self._handle_break(None)
        finally:
            self._shutdown()
            self._heartbeat.stop()
        self._complete()
        return self.stats

    def _prepare(self, campaign_id: int | None) -> bool:
        """One preparation step (settings, or a chunk of cases) of the oldest campaign whose
        cases are not all sampled; False when there is none."""
        for cid in unprepared_campaigns(self.engine, campaign_id):
            did = prepare_step(self.engine, cid, self.chunk_cases)
            if did is not None:
                self.report_status(did)
                return True
        return False

    def _complete(self) -> None:
        for cid in queue.complete_campaigns(self.engine):
            sweep_orphan_files(self.data_dir, cid, queue.mcap_paths(self.engine, cid))

    def _shutdown(self) -> None:
        for item in list(self._inflight.values()):
            queue.release(self.engine, item.claim, self.owner)
        self._inflight.clear()
        self.executor.close()

    def _maintain(self) -> None:
        n = queue.requeue_lost(self.engine)
        if n:
            self._log(f"re-queued {n} run(s) of lost workers")
        claims = [i.claim for i in self._inflight.values()]
        held = queue.heartbeat(self.engine, self.owner, claims, self.lease_s)
        lost = [i.claim.run_id for i in self._inflight.values() if i.claim.run_id not in held]
        if lost:
            self._log(f"lease lost on run(s) {lost}: their results will be refused")
        self._complete()

    def _submit(self, c: queue.Claim) -> None:
        d = self._definition(c.campaign_id)
        key = (c.campaign_id, c.case_index)
        if key not in self._cases:
            self._cases[key] = queue.case_json(self.engine, c.campaign_id, c.case_index)
        meta = {
            "campaign_id": str(c.campaign_id),
            "case_index": str(c.case_index),
            "attempt": str(c.attempt),
        }
        args = (execute_run, c.method, self._cases[key], d.settings.model_dump(mode="json"), meta)
        run_key = f"run-{c.run_id}-attempt-{c.attempt}"
        try:
            fut = self.executor.submit(*args, key=run_key)
        except Exception as exc:
            if self.executor.failure_kind(exc) != BROKEN:
                raise
            # the pool broke before this run started: the runs in flight are charged, this
            # one goes to the new pool at the same attempt (a release would use up an attempt)
            self._handle_break(None)
            fut = self.executor.submit(*args, key=run_key)
        self._inflight[fut] = InFlight(c, time.monotonic(), d.task_timeout_s)

    # -- results
    def _collect(self, fut: Future[dict[str, Any]]) -> None:
        item = self._inflight[fut]
        c = item.claim
        try:
            out = fut.result()
        except Exception as exc:  # noqa: BLE001 - any error of a method is recorded, not raised
            kind = self.executor.failure_kind(exc)
            if kind == BROKEN:
                self._handle_break(None)
                return
            del self._inflight[fut]
            self._isolate = max(0, self._isolate - 1)
            if isinstance(exc, RunFailed):
                wall = time.monotonic() - item.started
                if queue.finish_failed(self.engine, c, self.owner, exc.reason, wall_time_s=wall):
                    self.stats.failed += 1
                return
            d = self._definition(c.campaign_id)
            status = queue.retry_or_fail(
                self.engine,
                c,
                self.owner,
                f"{type(exc).__name__}: {exc}",
                d.max_attempts,
                died=kind == LOST,
            )
            if status == RunStatus.FAILED:
                self.stats.failed += 1
            return
        del self._inflight[fut]
        self._isolate = max(0, self._isolate - 1)
        self._save(c, out)

    def _save(self, c: queue.Claim, out: dict[str, Any]) -> None:
        """MCAP file first (atomic), then the row; a refused (stale) result loses its file."""
        fault_point("after_solve")
        rel = mcap_relpath(c.campaign_id, c.case_index, c.method, c.attempt)
        path = self.data_dir / rel
        write_atomic(path, out["mcap"])
        fault_point("after_mcap")
        values = dict(out["summary"]) | {
            "wall_time_s": out["wall_time_s"],
            "mcap_path": rel,
            "details": out["details"],
        }
        fault_point("before_commit")
        if queue.finish_done(self.engine, c, self.owner, values):
            fault_point("after_commit")
            self.stats.done += 1
            for a in range(1, c.attempt):  # files of earlier, superseded attempts
                old = self.data_dir / mcap_relpath(c.campaign_id, c.case_index, c.method, a)
                old.unlink(missing_ok=True)
        else:
            path.unlink(missing_ok=True)
            self.stats.refused += 1
            self._log(
                f"stale result refused: run {c.run_id} (case {c.case_index}, "
                f"{c.method}) attempt {c.attempt} is no longer current"
            )

    def _handle_break(self, timed_out: set[Future[dict[str, Any]]] | None) -> None:
        """The pool broke (a child died, or we killed it for a timeout): rebuild, re-queue."""
        self.stats.pool_breaks += 1
        items = dict(self._inflight)
        self._inflight.clear()
        self.executor.restart()
        suspects = 0
        for fut, item in items.items():
            c = item.claim
            d = self._definition(c.campaign_id)
            if timed_out is not None and fut in timed_out:
                self._mark_timeout(item)
            elif timed_out is not None:
                queue.release(self.engine, c, self.owner)  # a bystander of the timeout kill
            else:
                status = queue.retry_or_fail(
                    self.engine,
                    c,
                    self.owner,
                    "a pool process died (BrokenProcessPool)",
                    d.max_attempts,
                    died=True,
                )
                suspects += 1
                if status == RunStatus.FAILED:
                    self.stats.failed += 1
        if timed_out is None:
            self._log(
                f"pool process died with {len(items)} run(s) in flight: re-queued; pool rebuilt"
            )
        if suspects > 1:
            self._isolate = max(self._isolate, suspects)

    def _mark_timeout(self, item: InFlight) -> None:
        reason = (
            f"timeout: still running after {item.timeout_s:g} s (task_timeout_s); "
            f"its task was stopped ({self.executor.name} executor)"
        )
        queue.finish_failed(
            self.engine,
            item.claim,
            self.owner,
            reason,
            RunStatus.TIMEOUT,
            wall_time_s=time.monotonic() - item.started,
        )
        self.stats.timeouts += 1

    def _check_timeouts(self) -> None:
        now = time.monotonic()
        late = {
            f for f, i in self._inflight.items() if now - i.started > i.timeout_s and not f.done()
        }
        if not late:
            return
        ids = sorted(self._inflight[f].claim.run_id for f in late)
        if self.executor.cancel_kills_all:
            self._log(f"run(s) {ids} exceeded task_timeout_s: killing the pool")
            self._handle_break(late)
            return
        self._log(f"run(s) {ids} exceeded task_timeout_s: cancelling")
        for fut in late:
            item = self._inflight.pop(fut)
            self.executor.cancel(fut)
            self._mark_timeout(item)
