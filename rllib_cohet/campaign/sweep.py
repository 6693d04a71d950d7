"""A sweep: runs the plan's pending jobs, ``--jobs`` at a time, until none is left.

The plan is read again whenever a job ends (a finished search adds its scenario's
searched-beta runs; a ``--forget`` makes jobs pending again). Logs in
``<results>/logs/<key>.log``. Stopping: SIGTERM / SIGINT stop the runs and exit (they resume
from their checkpoints); ``<results>/STOP`` lets the running runs finish and starts no new
ones (the next sweep removes it). With ``--time-limit``, a free slot takes the first
pending job expected to end within the limit (:func:`schedule.job_seconds`; a job nothing
is known of, when no run has finished at all); when none fits and none runs, or when the
limit is reached (its runs stopped, to resume from their checkpoints), the sweep ends.
With ``--commit-records``, each job that writes its rows commits ``--docs``.
"""

from __future__ import annotations

import datetime
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from rllib_cohet.campaign.constants import ROOT, STOP_FILE
from rllib_cohet.campaign.git import commit_records, git_commit
from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.launch import command
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.plan import finished_rows, pending
from rllib_cohet.campaign.records import record
from rllib_cohet.campaign.schedule import format_duration, job_seconds
from rllib_cohet.progress import RunsProgress


@dataclass
class _Running:
    job: Job
    proc: subprocess.Popen
    started: float
    commit: str


def commit_now(options: CampaignOptions, message: str, *, report: bool = False) -> None:
    """With ``--commit-records``: commits ``--docs`` (and ``--results-md`` with ``report``),
    printing the commit, or why git refused (the sweep goes on)."""
    if not options.commit_records:
        return
    paths = [options.docs, *([options.results_md] if report else [])]
    try:
        commit = commit_records(paths, message)
    except RuntimeError as e:
        print(f"  {e}", flush=True)
        return
    if commit:
        print(f"  committed {commit}: {message}", flush=True)


class Sweep:
    """One sweep over ``options``' plan; :meth:`run` returns the keys of the failed jobs."""

    def __init__(self, options: CampaignOptions) -> None:
        self.options = options
        self.logs = options.results / "logs"
        self.stop_file = options.results / STOP_FILE
        self.running: dict[str, _Running] = {}
        self.failed: list[str] = []
        self.finished: set[str] = set()
        self.told: set[str] = set()
        self.todo, total = pending(options, set())
        self.progress = RunsProgress(total, label="jobs", done=total - len(self.todo))
        self.deadline = (None if options.time_limit is None
                         else time.monotonic() + options.time_limit)

    def run(self) -> list[str]:
        """Runs the pending jobs; returns the keys of those that failed."""
        self._begin()
        while self.todo or self.running:
            if self.deadline is not None and time.monotonic() >= self.deadline:
                print(f"  time limit reached: stopping {len(self.running)} run(s) (they "
                      f"resume from their last checkpoint while their Tune folders are there)",
                      flush=True)
                self._stop_all()
                break
            if self.todo and self.stop_file.exists():
                print(f"  {self.stop_file} exists: no new jobs; waiting for "
                      f"{len(self.running)} to end", flush=True)
                self.todo = []
            self._fill_slots()
            if self.todo and not self.running:  # (with a time limit) nothing fits
                print(f"  {len(self.todo)} pending job(s), none expected to end within the "
                      f"time limit: ending", flush=True)
                break
            time.sleep(self.options.poll_s)
            self._reap()
        return self.failed

    def _begin(self) -> None:
        """Logs folder, the last sweep's STOP file, signal handlers, the time limit's line."""
        self.logs.mkdir(parents=True, exist_ok=True)
        print(f"{self.progress.done} of {self.progress.total} jobs already done "
              f"({self.options.docs})", flush=True)
        if self.stop_file.exists():
            self.stop_file.unlink()
            print(f"  removed {self.stop_file} (left by the sweep before)", flush=True)
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        if self.deadline is not None:
            end = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(
                seconds=self.options.time_limit)
            print(f"time limit {format_duration(self.options.time_limit)}: a job starts only "
                  f"if it is expected to end by {end:%H:%M} UTC", flush=True)

    def _on_signal(self, signum: int, frame) -> None:
        """SIGTERM / SIGINT: stop the runs (they resume from their checkpoints), then exit."""
        self._stop_all()
        sys.exit(f"stopped by signal {signum}: {len(self.running)} run(s) will resume from "
                 f"their last checkpoint")

    def _stop_all(self) -> None:
        for r in self.running.values():
            r.proc.terminate()
        for r in self.running.values():
            r.proc.wait()

    def _next_job(self) -> Job | None:
        """Takes the job a free slot runs next out of ``todo`` (None: none fits)."""
        if self.deadline is None:
            return self.todo.pop(0) if self.todo else None
        rows, left = finished_rows(self.options), self.deadline - time.monotonic()
        for i, job in enumerate(self.todo):
            seconds = job_seconds(job, self.options, rows)
            if seconds is None or seconds <= left:
                return self.todo.pop(i)
            if i == 0 and job.key not in self.told:
                self.told.add(job.key)
                print(f"  {job.key}: about {format_duration(seconds)}, "
                      f"{format_duration(left)} left: not started; trying the jobs after it",
                      flush=True)
        return None

    def _fill_slots(self) -> None:
        while self.todo and len(self.running) < self.options.jobs:
            job = self._next_job()
            if job is None:
                return
            self._start(job)

    def _start(self, job: Job) -> None:
        options = self.options
        state = job.state(options.results)
        if state == "new" and job.storage(options.results).exists():
            shutil.rmtree(job.storage(options.results))  # never saved a resumable state
        what = (f"betas {' '.join(f'{b:g}' for b in job.betas)} {job.beta_mode}, "
                f"seeds {' '.join(map(str, options.search_seeds))}"
                if job.kind == "search" else f"seed {job.seed}")
        told_state = state
        if state == "resume":
            saved = job.iterations_saved(options.results, options.checkpoint_freq)
            total = job.iterations * job.trials(len(options.search_seeds))
            told_state = f"resume, {saved} of {total} iterations saved"
        print(f"  start {job.kind} {job.key} ({told_state}; {job.iterations} iterations; "
              f"{what})", flush=True)
        log = (self.logs / f"{job.key}.log").open("a")
        proc = subprocess.Popen(command(job, options, state), cwd=ROOT, stdout=log,
                                stderr=subprocess.STDOUT)
        self.running[job.key] = _Running(job, proc, time.perf_counter(), git_commit())

    def _reap(self) -> None:
        """Records the runs that ended; reads the plan again when one did."""
        for key, r in list(self.running.items()):
            if r.proc.poll() is None:
                continue
            del self.running[key]
            wall = time.perf_counter() - r.started
            # a run that reached its budget counts, whatever the exit code (e.g. a finished
            # run resumed)
            why = record(r.job, self.options, wall, r.commit)
            if why and r.proc.returncode:
                why = f"exit {r.proc.returncode}, see {self.logs / (key + '.log')}; {why}"
            if why:
                self.failed.append(key)
                print(f"  {key}: FAILED ({why}) after {wall:.0f} s", flush=True)
            else:
                self.finished.add(key)
                print(f"  {key}: done in {wall:.0f} s; {self.progress.finished()}", flush=True)
                commit_now(self.options, f"campaign: {key} done ({self.progress.done} of "
                           f"{self.progress.total} jobs)")
            if not self.stop_file.exists():
                self.todo, total = pending(
                    self.options, set(self.failed) | set(self.running) | self.finished)
                self.progress.total = total


def sweep(options: CampaignOptions) -> list[str]:
    """Runs the pending jobs, ``--jobs`` at a time; returns the keys of the failed ones."""
    return Sweep(options).run()
