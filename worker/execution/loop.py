"""The worker loop: one worker's main process, from claims to stored results.

A `Worker` prepares queued campaigns (worker.execution.prepare: settings, then the cases in chunks),
claims runs with a lease (worker.store.queue), submits them to its executor
(worker.execution.executors: the
local process pool, or a Dask cluster) as the task `worker.execution.task.execute_run`, heartbeats
the
leases while they fly, and for each result writes the MCAP file (worker.store.files: tmp, fsync,
rename) BEFORE committing the row, which counts only if its attempt is still the current one
(a refused stale result has its file removed). Finished campaigns lose their orphan files.

Failures follow the failure policy of worker.store.states (`after_failure`); what the loop adds is
telling them apart. `RunFailed` -> failed at once with its reason; another exception ->
retried (an error); a dead pool child (`BrokenProcessPool`: the pool breaks entirely) -> the
pool is rebuilt and every run in flight re-queued, each charged a death; after a break with
several runs in flight the worker runs one at a time until those suspects have run alone, so
a poison case does not use up its bystanders' attempts. On Dask a dead Dask worker's tasks
are rescheduled by Dask; a task that Dask gives up on (`KilledWorker`) counts as one death of
its run. A run past `task_timeout_s` -> `timeout`: on Dask its task is cancelled; the local
pool has no per-task cancel, so its children are killed and the other runs re-queued
uncharged.

The database may go away (restarted, locked by another process): every transaction goes
through `Worker.db` (worker.store.outage), which waits it out, so a result computed meanwhile
is committed once the database is back, not flown again. The disk may fill: before it claims
runs or samples a chunk of cases the worker checks the free space of the data directory and
the SQLite file (worker.store.space) and pauses below the threshold, its status saying so; a
write that fails anyway for a full disk (ENOSPC, SQLite's "database or disk is full") sends
that run back to the queue as an error with the reason (no partial file: the MCAP write is
atomic), pauses the claims for `DISK_FULL_PAUSE_S`, and the worker goes on.

Run `Worker.run` in the main thread (the local pool's processes die with the thread that
started them: see `worker.execution.executors.LocalExecutor`).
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

from worker.campaign import CampaignDefinition
from worker.execution.build import PITCH_METHODS, build_all, build_libraries, missing_for
from worker.execution.executors import (
    BROKEN,
    EXECUTOR_GIVE_UP_S,
    GONE,
    LOST,
    SCHEDULER_LOST_S,
    Executor,
    make_executor,
)
from worker.execution.faults import fault_point
from worker.execution.heartbeat import Heartbeat
from worker.execution.methods import RunFailed
from worker.execution.prepare import (
    load_definition,
    nominal_case,
    prepare_step,
    unprepared_campaigns,
)
from worker.execution.task import execute_run
from worker.settings import CHUNK_CASES
from worker.store import queue
from worker.store.files import mcap_relpath, sweep_orphan_files, write_atomic
from worker.store.outage import GIVE_UP_S, MAX_WAIT_S, Retrier, describe, is_disk_full, is_outage
from worker.store.space import SpaceCheck, is_disk_full_error, store_dirs
from worker.store.states import RunStatus

ProgressFn = Callable[[], None]
DISK_FULL_PAUSE_S = 5.0  # no claims for this long after a write failed for a full disk [s]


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
        db_outage_give_up_s: float = GIVE_UP_S,
        db_retry_max_s: float = MAX_WAIT_S,
        space: SpaceCheck | None = None,
        dask_scheduler_lost_s: float = SCHEDULER_LOST_S,
        dask_give_up_s: float = EXECUTOR_GIVE_UP_S,
    ) -> None:
        self.engine = engine
        self.data_dir = Path(data_dir)
        self.executor: Executor = make_executor(
            executor, workers, dask_scheduler_lost_s, dask_give_up_s
        )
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
        self._gone = 0  # runs handed back since the executor's scheduler went away
        self._stop = False
        # every transaction of this process goes through `db` (worker.store.outage)
        self.db = Retrier(
            self._log, db_outage_give_up_s, db_retry_max_s, stopping=lambda: self._stop
        )
        self._heartbeat = Heartbeat(engine, self.owner, self._log, self.db)
        self._status: str | None = None
        self._status_stored = False
        self.space = space or SpaceCheck()
        self._space_dirs = store_dirs(self.data_dir, engine.url.render_as_string())
        self._pause: str | None = None  # why no work is taken ("paused: ..."), None: working
        self._pause_logged: str | None = None
        self._full_until, self._full_reason = -1.0, ""  # after a write failed, disk full

    def report_status(self, text: str, log: bool = True) -> None:
        """What this worker is doing, e.g. "idle", "sampling campaign 3: 200 of 1000 cases",
        "preparing compiled code (3 of 7): pc_predict": stored with its heartbeat (the API's
        /healthz and the dashboard show it) and logged when it changes."""
        if text == self._status and self._status_stored:
            return
        changed = text != self._status
        if changed and log:
            self._log(f"status: {text}")
        self._status = text
        try:
            self._heartbeat.status(text)
            self._status_stored = True
        except sa.exc.SQLAlchemyError as exc:  # the status is a report, never a failure
            self._status_stored = False  # stored on the next report, once the database is back
            if is_outage(exc):
                self.db.failed(exc)
            elif changed:  # once, not at every report of the same status
                self._log(f"status not stored: {describe(exc)}")

    # -- lifecycle
    def stop(self) -> None:
        self._stop = True

    def prepare_compiled_code(self) -> None:
        """Build the compiled libraries the methods need (once per process; seconds when
        cached), reporting each one."""
        global _COMPILED_READY
        if _COMPILED_READY:
            return

        build_all(self._build_progress)
        _COMPILED_READY = True

    def _build_progress(self, k: int, n: int, b: Any) -> None:
        self.report_status(f"preparing compiled code ({k} of {n}): {b.name}")

    def _definition(self, campaign_id: int) -> CampaignDefinition:
        if campaign_id not in self._definitions:
            d = self.db.call(load_definition, self.engine, campaign_id)
            self._prepare_definition_code(d)
            self._definitions[campaign_id] = d
        return self._definitions[campaign_id]

    def _prepare_definition_code(self, d: CampaignDefinition) -> None:
        """Build what the campaign's definition flies beyond `ascent build`'s libraries (a
        constant-aero vehicle: `build.missing_constant_aero`, once per machine; the
        pitch-steered model if it flies PEG), reporting each library."""
        case = nominal_case(d)
        if case is not None:
            pitch = any(m in PITCH_METHODS for m in d.methods)
            build_libraries(missing_for(case, pitch=pitch), self._build_progress)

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
                why = self.executor.lost()
                if why:
                    self._reconnect(why)
                    continue
                if self._gone and self.executor.slots > 0:  # the scheduler back within lost_s
                    self._log(
                        f"the executor's scheduler was away briefly: {self._gone} run(s) in "
                        "flight back to the queue; the client reconnected by itself: resuming"
                    )
                    self._gone = 0
                room = self._room()
                if not room:
                    preparing = False
                elif preparing or now >= next_prepare:  # at most every poll_s when idle
                    preparing = self._prepare(campaign_id)
                    next_prepare = now + self.poll_s
                cap = (1 if self._isolate > 0 else self.executor.slots) - len(self._inflight)
                if cap > 0 and room:
                    self._claim(cap, campaign_id)
                if not self._inflight:
                    if preparing:
                        continue
                    if (
                        once
                        and room
                        and self.db.call(queue.pending_count, self.engine, campaign_id) == 0
                    ):
                        preparing = self._prepare(campaign_id)  # a last look, ungated
                        if not preparing:
                            break
                        continue
                    self.report_status(self._pause or "idle")
                    time.sleep(self.poll_s)
                    continue
                if not preparing:
                    self.report_status(self._pause or "flying runs")
                done, _ = wait(list(self._inflight), timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in done:
                    if fut in self._inflight:
                        self._collect(fut)
                        if on_progress:
                            self.db.call(on_progress)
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
        for cid in self.db.call(unprepared_campaigns, self.engine, campaign_id):
            try:
                did = self.db.call(prepare_step, self.engine, cid, self.chunk_cases)
            except sa.exc.OperationalError as exc:
                if not is_disk_full(exc):
                    raise
                self._disk_full(f"sampling campaign {cid}: {describe(exc)}")
                return False
            if did is not None:
                self.report_status(did)
                return True
        return False

    def _claim(self, cap: int, campaign_id: int | None) -> None:
        try:
            claims = self.db.call(
                queue.claim_runs, self.engine, self.owner, cap, self.lease_s, campaign_id
            )
        except sa.exc.OperationalError as exc:
            if not is_disk_full(exc):
                raise
            self._disk_full(f"claiming runs: {describe(exc)}")
            return
        for c in claims:
            self._submit(c)

    # -- disk space
    def _room(self) -> bool:
        """True if the disks have room for new work; else the worker is paused, its status
        saying why (worker.store.space), until they have."""
        short = self.space.shortage(self._space_dirs)
        if short is None and time.monotonic() < self._full_until:
            short = self._full_reason
        pause = None if short is None else f"paused: {short}; resumes by itself when there is room"
        if pause is None and self._pause is not None:
            self._log("disk space is back: resuming")
        self._pause = pause
        if pause is not None:  # logged when it starts, stored as the figures change
            self.report_status(pause, log=self._pause_logged is None)
        self._pause_logged = pause
        return pause is None

    def _disk_full(self, what: str) -> None:
        """A write failed for a full disk: no new work for DISK_FULL_PAUSE_S."""
        self._log(f"disk full: {what}")
        self._full_until = time.monotonic() + DISK_FULL_PAUSE_S
        self._full_reason = f"a write failed for a full disk ({what})"

    def _complete(self) -> None:
        for cid in self.db.call(queue.complete_campaigns, self.engine):
            paths = self.db.call(queue.mcap_paths, self.engine, cid)
            sweep_orphan_files(self.data_dir, cid, paths)

    def _shutdown(self) -> None:
        kept, why = 0, ""
        for item in list(self._inflight.values()):
            try:  # no retries: the process is stopping
                queue.release(self.engine, item.claim, self.owner)
            except sa.exc.SQLAlchemyError as exc:
                if not is_outage(exc):
                    raise
                kept, why = kept + 1, describe(exc)
        if kept:
            self._log(
                f"{kept} run(s) in flight not given back (database unreachable: {why}): "
                f"another worker takes them once their leases expire ({self.lease_s:g} s)"
            )
        self._inflight.clear()
        self.executor.close()

    def _maintain(self) -> None:
        """Renew this worker's leases, take back lost workers' runs, complete campaigns; a
        full disk skips it this time (tried again at the next maintenance)."""
        try:
            self._maintain_once()
        except sa.exc.OperationalError as exc:
            if not is_disk_full(exc):
                raise
            self._disk_full(f"renewing leases: {describe(exc)}")

    def _maintain_once(self) -> None:
        # our leases first: after an outage longer than a lease, requeue_lost must not take
        # back the runs this worker is still flying
        claims = [i.claim for i in self._inflight.values()]
        held = self.db.call(queue.heartbeat, self.engine, self.owner, claims, self.lease_s)
        lost = [i.claim.run_id for i in self._inflight.values() if i.claim.run_id not in held]
        if lost:
            self._log(f"lease lost on run(s) {lost}: their results will be refused")
        n = self.db.call(queue.requeue_lost, self.engine)
        if n:
            self._log(f"re-queued {n} run(s) of lost workers")
        self._complete()

    def _submit(self, c: queue.Claim) -> None:
        d = self._definition(c.campaign_id)
        key = (c.campaign_id, c.case_index)
        if key not in self._cases:
            self._cases[key] = self.db.call(
                queue.case_json, self.engine, c.campaign_id, c.case_index
            )
        meta = {
            "campaign_id": str(c.campaign_id),
            "case_index": str(c.case_index),
            "attempt": str(c.attempt),
        }
        settings = d.run_settings_json(c.method)
        args = (execute_run, c.method, self._cases[key], settings, meta, (d.seed, c.case_index))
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
            if kind == GONE:  # the executor lost its scheduler: not the run's fault
                self.db.call(queue.release, self.engine, c, self.owner)
                self._gone += 1
                return
            self._isolate = max(0, self._isolate - 1)
            if isinstance(exc, RunFailed):
                wall = time.monotonic() - item.started
                if self.db.call(
                    queue.finish_failed,
                    self.engine,
                    c,
                    self.owner,
                    exc.reason,
                    wall_time_s=wall,
                    details=exc.details,
                ):
                    self.stats.failed += 1
                return
            d = self._definition(c.campaign_id)
            status = self.db.call(
                queue.retry_or_fail,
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
        try:
            write_atomic(path, out["mcap"])
        except OSError as exc:
            if not is_disk_full_error(exc):
                raise
            self._result_lost_to_full_disk(c, f"cannot write {rel}: {exc.strerror}")
            return
        fault_point("after_mcap")
        values = dict(out["summary"]) | {
            "wall_time_s": out["wall_time_s"],
            "mcap_path": rel,
            "details": out["details"],
        }
        fault_point("before_commit")
        try:
            committed = self.db.call(queue.finish_done, self.engine, c, self.owner, values)
        except sa.exc.OperationalError as exc:
            if not is_disk_full(exc):
                raise
            path.unlink(missing_ok=True)
            self._result_lost_to_full_disk(c, f"the database: {describe(exc)}")
            return
        if committed:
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

    def _result_lost_to_full_disk(self, c: queue.Claim, what: str) -> None:
        """A result that could not be stored for a full disk: the run goes back to the queue
        as an error (worker.store.states.after_failure), with the reason; claims pause."""
        reason = f"disk full: {what}"
        self._disk_full(f"run {c.run_id} (case {c.case_index}, {c.method}): {what}")
        d = self._definition(c.campaign_id)
        try:
            status = self.db.call(
                queue.retry_or_fail, self.engine, c, self.owner, reason, d.max_attempts, False
            )
        except sa.exc.OperationalError as exc:
            if not is_disk_full(exc):
                raise
            return  # not recorded either: its lease expires and it is claimed again
        if status == RunStatus.FAILED:
            self.stats.failed += 1

    def _reconnect(self, why: str) -> None:
        """The executor lost its scheduler: the runs in flight back to the queue, then
        reconnect (with backoff; ExecutorLost after the give-up time)."""
        items = list(self._inflight.values())
        self._inflight.clear()
        for item in items:
            self.db.call(queue.release, self.engine, item.claim, self.owner)
        n, self._gone = len(items) + self._gone, 0
        self._log(f"{why}: {n} run(s) in flight back to the queue; reconnecting")
        self.report_status(f"reconnecting: {why}")
        self.executor.reconnect(lambda: self._stop)
        if not self._stop:
            self._log("reconnected to the executor's scheduler: resuming")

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
                self.db.call(queue.release, self.engine, c, self.owner)  # a timeout's bystander
            else:
                status = self.db.call(
                    queue.retry_or_fail,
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
        self.db.call(
            queue.finish_failed,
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
