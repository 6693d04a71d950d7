"""The paper's experiments (section 5), CoHet as its authors ran it, at a stated budget.

    OMP_NUM_THREADS=1 python benchmarks/reproduce.py --jobs 2            # the campaign
    OMP_NUM_THREADS=1 python benchmarks/reproduce.py --report-only       # docs/results.md

What it runs, in this order per scenario (``--scenarios``, in the order given):

1. **Table 1**: IPPO, HetGPPO, CoHet_team, CoHet_self on seeds 0 .. ``--seeds`` - 1 (seed by
   seed, so a campaign cut off has even cells), CoHet at the profile's own beta (reference:
   the authors', 20 in percent mode; reverse transport 100, plain);
2. **beta search** (``tune_experiments/beta_search.py``, a Ray Tune grid): CoHet_team and
   CoHet_self, ``intrinsic.beta_mode: percent`` over ``--search-percent`` (5 20 50) and
   ``plain`` over ``--search-plain`` (0.1 1), on seeds ``--search-seeds`` (100 101, not
   the reported ones), ``--search-steps`` env steps per trial. One job per (mode, beta),
   its seeds one after another, so that a scenario as slow as reverse transport's (about
   25 minutes a trial here) still fits a session a job at a time. The pick per scenario and
   variant is the (beta, mode) with the best mean final agent return, once every beta has
   its rows;
3. **Table 1 at the searched beta**: CoHet again, same seeds, where the search picked
   another (beta, mode) than the authors'.

and at the end **Table 3**: CoHet_team on navigation with ``--table3-agents`` agents,
``--table3-seeds`` seeds.

Every run is one ``rllib train -f configs/reference/<scenario>_<variant>.yaml`` in a
subprocess (``--profile project``: ``configs/``), one seed each, with ``--set`` overrides for
the budget: ``config.train_batch_size_per_learner=--batch`` and
``runner.num_envs_per_env_runner=--envs`` (6000 and 30: one whole 200-step episode per
sub-env per iteration, as the authors' 60000 over 300). The minibatch (4096) and the epochs
(40 or 45) stay the profile's, so every env step gets the authors' epochs and the authors'
number of gradient steps (epochs / minibatch); what changes is that the policy is updated
10x as often, on 10x smaller batches. ``--minibatch``, ``--epochs``, ``--lr`` and ``--set``
override more.

Resumable, from committed files: each finished run appends its row to
``--docs``/table1.csv (table3.csv, beta_search.csv) and writes ``curves/<key>.csv``; a run
with a row is done. A run cut off mid-way continues from its last checkpoint
(``--checkpoint-freq``) with ``rllib train --resume`` when its Tune folder under
``--results`` is still there, and starts again when it is not. ``--report-only`` (and the
end of every sweep) writes docs/results.md and the figures from the CSVs alone.

Stopping: SIGTERM or Ctrl-C stops the runs and exits (they resume from their checkpoints);
``touch <results>/STOP`` lets the running runs finish and starts no new ones (the next
sweep removes the file). ``--time-limit 2h40m`` (for a session or a machine lent for a
while) starts a job only when it is expected to end within the limit (a resume: the
iterations after its checkpoints), the next pending one
in the plan's order that does (``reproduce_schedule.py`` says how a job's seconds are
estimated from the committed rows), stops whatever still runs when the limit is reached,
and writes the report.

Running a finished job again from scratch: ``--forget KEY ... --why "..."`` removes its rows,
curve and Tune folder (a search: its trials), logs the keys and the reason (the report lists
them) and exits; the next sweep runs it, and so does one already running once one of its
jobs ends.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import json
import math
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from reproduce_records import (  # noqa: E402
    RunRecord,
    SearchRecord,
    append_records,
    env_steps,
    final_metrics,
    read_records,
    remove_rows,
    write_curve,
)

from reproduce_schedule import expected_seconds, format_duration, parse_duration  # noqa: E402

from rllib_cohet.progress import RunsProgress  # noqa: E402
from rllib_cohet.runs import ITERATION, find_runs  # noqa: E402

SCENARIOS = ("flocking", "navigation", "reverse_transport", "sampling", "joint_passage",
             "simple_spread")
#: variant -> suffix of its configs/<scenario>_<suffix>.yaml (the paper's column order).
VARIANTS = {"ippo": "ippo", "hetgppo": "hetgppo", "cohet_team": "team", "cohet_self": "self"}
COHET = ("cohet_team", "cohet_self")
PROFILES = {"reference": "configs/reference", "project": "configs"}


@functools.cache
def profile_beta(config: str) -> tuple[float, str]:
    """(beta, beta_mode) of a CoHet experiment file: the profile's own (reference: the
    authors'; 20 percent, reverse transport 100 plain)."""
    from rllib_cohet.experiment import load_experiment

    intrinsic = load_experiment(ROOT / config).settings.intrinsic
    return float(intrinsic.beta), str(intrinsic.beta_mode)
TABLE3_AGENTS = (1, 2, 3, 4, 8, 16)
#: One JSON line per sweep start (date, commit, command), for the report's caption.
SWEEP_LOG = "sweep_log.jsonl"
TABLES = {"table1": "table1.csv", "table3": "table3.csv"}
SEARCH_CSV = "beta_search.csv"
#: A file of this name in ``--results`` makes a sweep end after the runs it has started.
STOP_FILE = "STOP"


@dataclass(frozen=True)
class Job:
    """One run (``table1`` / ``table3``: one seed) or one beta of a beta search
    (``search``: every search seed)."""

    kind: str
    key: str
    scenario: str
    variant: str
    config: str
    overrides: tuple[str, ...]
    iterations: int
    seed: int = 0
    beta_source: str = ""
    beta_mode: str = ""
    betas: tuple[float, ...] = ()
    n_agents: int | None = None  # Table 3: the agents it sets (else the scenario's own)

    def storage(self, results: Path) -> Path:
        return results / self.kind / self.key

    def state(self, results: Path) -> str:
        """``resume`` (Tune saved a state to continue from) or ``new``."""
        storage = self.storage(results)
        return "resume" if storage.is_dir() and any(storage.rglob("tuner.pkl")) else "new"

    def trials(self, search_seeds: int) -> int:
        """Its Tune trials, run one after another: betas x seeds (a search), else 1."""
        return len(self.betas) * search_seeds if self.kind == "search" else 1

    def iterations_saved(self, results: Path, checkpoint_freq: int) -> int:
        """The training iterations a resume of this job does not run again: per trial (a
        search's seeds), those up to its latest checkpoint, summed; 0 with no checkpoint.

        Tune numbers a trial's checkpoint folders ``checkpoint_000000``, ``..01``, ... in the
        order saved (the count goes on over resumes, and survives ``num_to_keep``), one every
        ``checkpoint_freq`` iterations and one at the end: the folder of index ``k`` holds
        iteration ``min((k + 1) * checkpoint_freq, iterations)``.
        """
        latest: dict[Path, int] = {}  # trial folder -> index of its latest checkpoint
        for c in self.storage(results).rglob("checkpoint_*"):
            index = c.name.removeprefix("checkpoint_")
            if c.is_dir() and index.isdigit():
                latest[c.parent] = max(latest.get(c.parent, 0), int(index))
        return sum(min((k + 1) * checkpoint_freq, self.iterations) for k in latest.values())


def search_key(scenario: str, variant: str, mode: str, beta: float) -> str:
    """The key of one beta search job: one beta of one mode, on every search seed (its
    folder under ``<results>/search``)."""
    return f"{scenario}_{variant}_{mode}_{beta:g}"


def _beta_text(beta: float, mode: str) -> str:
    return f"b{beta:g}{mode}"


def chosen_beta(searched: list[SearchRecord], scenario: str,
                variant: str) -> tuple[float, str] | None:
    """The (beta, mode) with the best mean final agent return over its seeds (None: no data).

    Trials without a finite return are left out; a (beta, mode) with none is not eligible.
    """
    scores: dict[tuple[float, str], list[float]] = {}
    for r in searched:
        if r.scenario == scenario and r.variant == variant and r.agent_return == r.agent_return:
            scores.setdefault((r.beta, r.beta_mode), []).append(r.agent_return)
    if not scores:
        return None
    return max(scores, key=lambda k: (sum(scores[k]) / len(scores[k]), k))


def searched_cells(searched: list[SearchRecord]) -> set[tuple[str, str, str, float]]:
    """(scenario, variant, mode, beta) of every search job that has rows (done: a job writes
    the rows of all its seeds at once, when every trial has finished)."""
    return {(r.scenario, r.variant, r.beta_mode, r.beta) for r in searched}


def plan(args: argparse.Namespace) -> list[Job]:
    """Every job of the campaign, done or not, in the order they run.

    Searched-beta Table 1 runs appear once every mode's search of their scenario and variant
    has rows in beta_search.csv.
    """
    folder = PROFILES[args.profile]
    common = [f"config.train_batch_size_per_learner={args.batch}",
              f"runner.num_envs_per_env_runner={args.envs}"]
    for key, value in (("minibatch_size", args.minibatch), ("num_epochs", args.epochs),
                       ("lr", args.lr)):
        if value is not None:
            common.append(f"config.{key}={value}")
    common += args.set
    iters = math.ceil(args.steps / args.batch)
    searched = read_records(args.docs / SEARCH_CSV, SearchRecord)
    done_searches = searched_cells(searched)
    grid = [(m, b) for m, betas in (("percent", args.search_percent),
                                    ("plain", args.search_plain)) for b in betas]
    jobs: list[Job] = []
    for s in args.scenarios:
        for seed in range(args.seeds):  # seed-major: a cut-off campaign has even cells
            for v in args.variants:
                source = "authors" if v in COHET else ""
                jobs.append(Job("table1", f"{s}_{v}_s{seed}", s, v,
                                f"{folder}/{s}_{VARIANTS[v]}.yaml", tuple(common), iters,
                                seed=seed, beta_source=source))
        if args.search_steps > 0:
            for v in (v for v in COHET if v in args.variants):
                for mode, beta in grid:  # one job per beta: a session-sized piece
                    jobs.append(Job("search", search_key(s, v, mode, beta), s, v,
                                    f"{folder}/{s}_{VARIANTS[v]}.yaml", tuple(common),
                                    math.ceil(args.search_steps / args.batch),
                                    seed=args.search_seeds[0], beta_mode=mode, betas=(beta,)))
        for v in (v for v in COHET if v in args.variants):
            if any((s, v, m, b) not in done_searches for m, b in grid):
                continue  # the pick waits for every beta of the search
            pick = chosen_beta(searched, s, v)
            if pick is None or pick == profile_beta(f"{folder}/{s}_{VARIANTS[v]}.yaml"):
                continue
            beta, mode = pick
            extra = (f"intrinsic.beta={beta:g}", f"intrinsic.beta_mode={mode}")
            for seed in range(args.seeds):
                jobs.append(Job("table1", f"{s}_{v}_{_beta_text(beta, mode)}_s{seed}", s, v,
                                f"{folder}/{s}_{VARIANTS[v]}.yaml", (*common, *extra), iters,
                                seed=seed, beta_source="searched"))
    if args.table3_steps > 0:
        iters3 = math.ceil(args.table3_steps / args.batch)
        for n in args.table3_agents:
            for seed in range(args.table3_seeds):
                jobs.append(Job("table3", f"navigation_cohet_team_n{n}_s{seed}", "navigation",
                                "cohet_team", f"{folder}/navigation_team.yaml",
                                (*common, f"environment.scenario_kwargs.n_agents={n}"),
                                iters3, seed=seed, beta_source="authors", n_agents=n))
    return jobs


def done_keys(args: argparse.Namespace) -> set[str]:
    """Keys of the jobs with committed results (rows in the CSVs)."""
    keys = {r.key for name in TABLES.values()
            for r in read_records(args.docs / name, RunRecord)}
    searched = read_records(args.docs / SEARCH_CSV, SearchRecord)
    keys |= {search_key(*cell) for cell in searched_cells(searched)}
    return keys


def forget(args: argparse.Namespace, keys: list[str], why: str) -> None:
    """Makes the done jobs ``keys`` pending again, to run from scratch: removes their rows
    (table1.csv, table3.csv; a search's trials from beta_search.csv), their curves and their
    Tune folders, and logs the keys and ``why`` in sweep_log.jsonl (the report lists them).

    A search's searched-beta Table 1 runs stay: forget them too if its new pick may differ.
    Exits naming the keys, having changed nothing, if one is not in the plan or has no row
    (not done: a sweep may be running it). A running sweep reads the CSVs again whenever a
    job ends and runs the forgotten jobs then, unless it finished them itself (the next
    sweep does).
    """
    jobs = {j.key: j for j in plan(args)}
    unknown = [k for k in keys if k not in jobs]
    if unknown:
        sys.exit(f"--forget: {', '.join(unknown)}: not a job of this plan (keys look like "
                 f"{next(iter(jobs), '?')}; give the sweep's --scenarios, --seeds, --steps)")
    done = done_keys(args)
    pending = [k for k in keys if k not in done]
    if pending:
        sys.exit(f"--forget: {', '.join(pending)}: no row yet (not done, or a sweep is running "
                 f"it); nothing forgotten")
    for key in keys:
        job = jobs[key]
        if job.kind == "search":
            cell = (job.scenario, job.variant, job.beta_mode, *job.betas)
            rows = remove_rows(args.docs / SEARCH_CSV, lambda r, c=cell: (
                r["scenario"], r["variant"], r["beta_mode"], float(r["beta"])) == c)
        else:
            rows = remove_rows(args.docs / TABLES[job.kind], lambda r, k=key: r["key"] == k)
            (args.docs / "curves" / f"{key}.csv").unlink(missing_ok=True)
        shutil.rmtree(job.storage(args.results), ignore_errors=True)
        print(f"  forgot {key}: {rows} row(s), its curve and its Tune folder", flush=True)
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="minutes")
    with (args.docs / SWEEP_LOG).open("a") as f:
        f.write(json.dumps({"date": now, "commit": _git_commit(), "forgot": keys,
                            "why": why}) + "\n")


def command(job: Job, args: argparse.Namespace, state: str) -> list[str]:
    """The subprocess that runs ``job`` (``state``: ``new`` or ``resume``)."""
    storage = str(job.storage(args.results))
    config = str(ROOT / job.config)
    ray_flags = (["--ray-address", args.ray_address] if args.ray_address
                 else ["--num-cpus", str(args.cpus_per_job)])
    sets = [x for o in (*job.overrides, f"runner.seed={job.seed}",
                        f"checkpoint_config.checkpoint_frequency={args.checkpoint_freq}")
            for x in ("--set", o)]
    if job.kind == "search":
        cmd = [sys.executable, str(ROOT / "tune_experiments" / "beta_search.py"),
               "--config", config, "--betas", *(f"{b:g}" for b in job.betas),
               "--seeds", str(len(args.search_seeds)), "--iterations", str(job.iterations),
               "--storage-path", storage, "--name", job.key, *ray_flags,
               *sets, "--set", f"intrinsic.beta_mode={job.beta_mode}"]
        return [*cmd, "--resume"] if state == "resume" else cmd
    cmd = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", config,
           "--storage-path", storage]
    if state == "resume":
        return [*cmd, "--resume", *ray_flags]
    return [*cmd, "--stop", json.dumps({ITERATION: job.iterations}), "--num-samples", "1",
            *ray_flags, *sets]


#: What a run executes or reads (the package, the configs, the scripts and the install); a
#: change elsewhere (README, docs/, where the campaign writes its records) does not alter it.
RUN_INPUTS = ("rllib_cohet", "configs", "benchmarks", "tune_experiments", "pyproject.toml")


def _git_commit(root: Path = ROOT) -> str:
    """HEAD's short hash, ``-dirty`` when a tracked file of :data:`RUN_INPUTS` differs from
    it (the run's code is then not that commit's)."""
    def git(*a: str) -> str:
        return subprocess.run(["git", *a], cwd=root, capture_output=True, text=True).stdout
    commit = git("rev-parse", "--short", "HEAD").strip() or "unknown"
    changed = git("status", "--porcelain", "--untracked-files=no", "--", *RUN_INPUTS)
    return commit + ("-dirty" if changed else "")


def record(job: Job, args: argparse.Namespace, wall_s: float,
           commit: str | None = None) -> str | None:
    """Writes the finished ``job``'s rows (and curves); returns why not, if it did not finish.

    ``commit``: the code the run's (last) subprocess started from (default: the current one).
    """
    storage = job.storage(args.results)
    try:
        runs = find_runs([storage])
    except FileNotFoundError as e:
        return str(e)
    short = [r for r in runs if r.iterations < job.iterations]
    if short or not runs:
        return (f"{len(short)} of {len(runs)} trial(s) stopped before {job.iterations} "
                f"iterations (see {storage})")
    commit = commit or _git_commit()
    if job.kind == "search":
        rows = [SearchRecord(
            scenario=job.scenario, variant=job.variant, beta_mode=job.beta_mode,
            beta=float(r.cohet.get("beta", math.nan)), seed=int(r.seed or 0),
            iterations=r.iterations, env_steps=env_steps(r), commit=commit,
            **{k: v for k, v in final_metrics(r).items() if k != "dynamics_loss"})
            for r in runs]
        append_records(args.docs / SEARCH_CSV, sorted(rows, key=lambda r: (r.beta, r.seed)))
        return None
    (run,) = runs
    cohet = run.cohet
    append_records(args.docs / TABLES[job.kind], [RunRecord(
        key=job.key, table=job.kind, scenario=job.scenario, variant=job.variant,
        n_agents=run.n_agents,
        beta=f"{float(cohet['beta']):g}" if "beta" in cohet else "",
        beta_mode=str(cohet.get("beta_mode", "")) if cohet else "",
        beta_source=job.beta_source, seed=job.seed, iterations=run.iterations,
        env_steps=env_steps(run), wall_s=round(training_seconds(run, wall_s), 1), commit=commit,
        **final_metrics(run))])
    write_curve(run, args.docs / "curves" / f"{job.key}.csv")
    return None


def training_seconds(run, wall_s: float) -> float:
    """Tune's ``time_total_s`` of the run's last iteration (its training time, summed over
    resumes), else ``wall_s`` (the subprocess's wall seconds)."""
    total = run.metric("time_total_s")
    total = total[total == total]
    return float(total[-1]) if len(total) else wall_s


def build_all(jobs: list[Job]) -> list[str]:
    """Builds every job's ``PPOConfig`` in-process (validation only); returns the failures."""
    from rllib_cohet.experiment import ExperimentError, build_config, load_experiment

    failed = []
    for job in jobs:
        overrides = [*job.overrides, f"runner.seed={job.seed}"]
        if job.kind == "search":
            overrides += [f"intrinsic.beta={job.betas[0]:g}",
                          f"intrinsic.beta_mode={job.beta_mode}"]
        try:
            config = build_config(load_experiment(ROOT / job.config, overrides))
            print(f"  built {job.key}: batch {config.train_batch_size_per_learner}, "
                  f"minibatch {config.minibatch_size}, {config.num_epochs} epochs, "
                  f"{len(config.policies)} agents", flush=True)
        except ExperimentError as e:
            print(f"  FAILED {job.key}: {e}", flush=True)
            failed.append(job.key)
    return failed


def _pending(args: argparse.Namespace, skip: set[str]) -> tuple[list[Job], int]:
    """The jobs still to run (not done, not in ``skip``), and how many jobs there are."""
    jobs, done = plan(args), done_keys(args)
    return [j for j in jobs if j.key not in done and j.key not in skip], len(jobs)


def job_seconds(job: Job, args: argparse.Namespace, rows: list[RunRecord]) -> float | None:
    """The seconds ``job`` is expected to take, from the finished runs' ``rows``
    (:func:`reproduce_schedule.expected_seconds`), less the iterations its checkpoints
    under ``--results`` hold (a resume starts from them: :meth:`Job.iterations_saved`);
    None when no row tells."""
    left = (job.iterations * job.trials(len(args.search_seeds))
            - job.iterations_saved(args.results, args.checkpoint_freq))
    return expected_seconds(rows, scenario=job.scenario, variant=job.variant,
                            iterations=max(left, 0), n_agents=job.n_agents)


def finished_rows(args: argparse.Namespace) -> list[RunRecord]:
    """Every row of table1.csv and table3.csv, in the order written."""
    return [r for name in TABLES.values() for r in read_records(args.docs / name, RunRecord)]


def sweep(args: argparse.Namespace) -> list[str]:
    """Runs the pending jobs, ``--jobs`` at a time; returns the keys of the failed ones.

    The plan is read again whenever a job ends (a finished search adds its scenario's
    searched-beta runs). Logs in ``<results>/logs/<key>.log``. With ``--time-limit``, a
    free slot takes the first pending job expected to end within the limit (a job nothing
    is known of, when no run has finished at all); when none fits and none runs, or when
    the limit is reached (its runs stopped, to resume from their checkpoints), it returns.
    """
    logs = args.results / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    todo, total = _pending(args, set())
    progress = RunsProgress(total, label="jobs", done=total - len(todo))
    print(f"{progress.done} of {total} jobs already done ({args.docs})", flush=True)
    running: dict[str, tuple[Job, subprocess.Popen, float, str]] = {}
    failed: list[str] = []
    finished: set[str] = set()
    stop_file = args.results / STOP_FILE
    if stop_file.exists():
        stop_file.unlink()
        print(f"  removed {stop_file} (left by the sweep before)", flush=True)

    def terminate(signum: int, frame) -> None:
        """SIGTERM / SIGINT: stop the runs (they resume from their checkpoints), then exit."""
        for _, proc, _, _ in running.values():
            proc.terminate()
        for _, proc, _, _ in running.values():
            proc.wait()
        sys.exit(f"stopped by signal {signum}: {len(running)} run(s) will resume from their "
                 f"last checkpoint")

    signal.signal(signal.SIGTERM, terminate)
    signal.signal(signal.SIGINT, terminate)
    deadline = None if args.time_limit is None else time.monotonic() + args.time_limit
    if deadline is not None:
        end = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(
            seconds=args.time_limit)
        print(f"time limit {format_duration(args.time_limit)}: a job starts only if it is "
              f"expected to end by {end:%H:%M} UTC", flush=True)
    told: set[str] = set()

    def next_job() -> Job | None:
        """Takes the job a free slot runs next out of ``todo`` (None: none fits)."""
        if deadline is None:
            return todo.pop(0) if todo else None
        rows, left = finished_rows(args), deadline - time.monotonic()
        for i, job in enumerate(todo):
            seconds = job_seconds(job, args, rows)
            if seconds is None or seconds <= left:
                return todo.pop(i)
            if i == 0 and job.key not in told:
                told.add(job.key)
                print(f"  {job.key}: about {format_duration(seconds)}, "
                      f"{format_duration(left)} left: not started; trying the jobs after it",
                      flush=True)
        return None

    while todo or running:
        if deadline is not None and time.monotonic() >= deadline:
            print(f"  time limit reached: stopping {len(running)} run(s) (they resume from "
                  f"their last checkpoint while their Tune folders are there)", flush=True)
            for _, proc, _, _ in running.values():
                proc.terminate()
            for _, proc, _, _ in running.values():
                proc.wait()
            break
        if todo and stop_file.exists():
            print(f"  {stop_file} exists: no new jobs; waiting for {len(running)} to end",
                  flush=True)
            todo = []
        while todo and len(running) < args.jobs:
            job = next_job()
            if job is None:
                break
            state = job.state(args.results)
            if state == "new" and job.storage(args.results).exists():
                shutil.rmtree(job.storage(args.results))  # never saved a resumable state
            log = (logs / f"{job.key}.log").open("a")
            what = (f"betas {' '.join(f'{b:g}' for b in job.betas)} {job.beta_mode}, "
                    f"seeds {' '.join(map(str, args.search_seeds))}"
                    if job.kind == "search" else f"seed {job.seed}")
            told_state = state
            if state == "resume":
                saved = job.iterations_saved(args.results, args.checkpoint_freq)
                total = job.iterations * job.trials(len(args.search_seeds))
                told_state = f"resume, {saved} of {total} iterations saved"
            print(f"  start {job.kind} {job.key} ({told_state}; {job.iterations} iterations; "
                  f"{what})", flush=True)
            proc = subprocess.Popen(command(job, args, state), cwd=ROOT, stdout=log,
                                    stderr=subprocess.STDOUT)
            running[job.key] = (job, proc, time.perf_counter(), _git_commit())
        if todo and not running:  # (with a time limit) nothing fits in the time left
            print(f"  {len(todo)} pending job(s), none expected to end within the time "
                  f"limit: ending", flush=True)
            break
        time.sleep(args.poll_s)
        for key, (job, proc, t0, commit) in list(running.items()):
            if proc.poll() is None:
                continue
            del running[key]
            wall = time.perf_counter() - t0
            why = record(job, args, wall, commit)  # a run that reached its budget counts,
            if why and proc.returncode:  # whatever the exit code (e.g. a finished run resumed)
                why = f"exit {proc.returncode}, see {logs / (key + '.log')}; {why}"
            if why:
                failed.append(key)
                print(f"  {key}: FAILED ({why}) after {wall:.0f} s", flush=True)
            else:
                finished.add(key)
                print(f"  {key}: done in {wall:.0f} s; {progress.finished()}", flush=True)
            if not stop_file.exists():
                todo, total = _pending(args, set(failed) | set(running) | finished)
                progress.total = total
    return failed


def _argv() -> list[str]:
    return ["python", "benchmarks/reproduce.py", *sys.argv[1:]]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", choices=sorted(PROFILES), default="reference",
                   help="reference: configs/reference (the authors' settings; default); "
                        "project: configs/")
    p.add_argument("--steps", type=int, default=204000,
                   help="env steps per Table-1 run (default 204000 = 34 x 6000, 1/294 of the "
                        "paper's 6e7)")
    p.add_argument("--seeds", type=int, default=4, help="Table 1 seeds 0 .. N-1 (default 4)")
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--batch", type=int, default=6000, help="env steps per iteration")
    p.add_argument("--envs", type=int, default=30,
                   help="sub-envs (default 30: 6000 / 30 = one 200-step episode each)")
    p.add_argument("--minibatch", type=int, help="default: the profile's (reference: 4096)")
    p.add_argument("--epochs", type=int, help="default: the profile's (reference: 40 or 45)")
    p.add_argument("--lr", type=float, help="default: the profile's (reference: 5e-5)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="more rllib train --set overrides, e.g. environment.device=cuda")
    p.add_argument("--search-steps", type=int, default=60000,
                   help="env steps per beta-search trial (0: no search)")
    p.add_argument("--search-seeds", type=int, nargs="+", default=[100, 101],
                   help="consecutive seeds of the search (default 100 101)")
    p.add_argument("--search-percent", type=float, nargs="*", default=[5.0, 20.0, 50.0])
    p.add_argument("--search-plain", type=float, nargs="*", default=[0.1, 1.0])
    p.add_argument("--table3-steps", type=int, default=204000,
                   help="env steps per Table-3 run (0: skip Table 3)")
    p.add_argument("--table3-seeds", type=int, default=2)
    p.add_argument("--table3-agents", nargs="+", type=int, default=list(TABLE3_AGENTS))
    p.add_argument("--checkpoint-freq", type=int, default=5)
    p.add_argument("--jobs", type=int, default=1, help="runs at a time")
    p.add_argument("--cpus-per-job", type=int, default=1)
    p.add_argument("--time-limit", metavar="DURATION",
                   help="e.g. 2h40m: start only jobs expected to end within it, stop the "
                        "rest when it is reached, then write the report")
    p.add_argument("--ray-address", help="run every job on this Ray cluster")
    p.add_argument("--results", type=Path, default=ROOT / "results" / "reproduce_reference",
                   help="Tune folders and logs (not committed)")
    p.add_argument("--docs", type=Path, default=ROOT / "docs" / "reproduce",
                   help="the CSVs, curves and figures (committed)")
    p.add_argument("--results-md", type=Path, default=ROOT / "docs" / "results.md")
    p.add_argument("--poll-s", type=float, default=5.0, help=argparse.SUPPRESS)
    p.add_argument("--report-only", action="store_true", help="only write docs/results.md")
    p.add_argument("--forget", nargs="+", metavar="KEY", default=[],
                   help="make these done jobs pending again (rows, curves and Tune folders "
                        "removed; the next sweep, or the running one, runs them from scratch), "
                        "then exit; needs --why")
    p.add_argument("--why", help="the reason for --forget, kept in sweep_log.jsonl and the "
                                 "report")
    p.add_argument("--dry-run", action="store_true",
                   help="one iteration of each kind of job, in temp folders")
    p.add_argument("--build-only", action="store_true",
                   help="only build (validate) every job's config, then exit")
    args = p.parse_args(argv)
    seeds = args.search_seeds
    if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        p.error(f"--search-seeds must be consecutive (the search runs seed .. seed+N-1), "
                f"got {seeds}")
    if args.forget and not args.why:
        p.error("--forget needs --why \"...\" (the reason goes into the report)")
    if args.batch % args.envs:
        p.error(f"--batch {args.batch} is not a multiple of --envs {args.envs}")
    if args.time_limit is not None:
        try:
            args.time_limit = parse_duration(args.time_limit)
        except ValueError as e:
            p.error(f"--time-limit: {e}")
    args.results = args.results.resolve()
    return args


def main() -> None:
    args = parse_args()
    if args.dry_run:
        args.results = args.results.parent / (args.results.name + "_dry_run")
        args.docs = args.results / "docs"
        shutil.rmtree(args.results, ignore_errors=True)
        args.steps = args.search_steps = args.table3_steps = args.batch
        args.seeds, args.table3_seeds, args.table3_agents = 1, 1, [2]
        args.search_percent, args.search_plain = args.search_percent[:1], args.search_plain[:1]
    if args.forget:
        forget(args, args.forget, args.why)
        return
    if args.build_only:
        jobs = plan(args)
        failed = build_all(jobs)
        print(f"built {len(jobs) - len(failed)} of {len(jobs)} configs")
        sys.exit(1 if failed else 0)
    if not args.report_only:
        args.results.mkdir(parents=True, exist_ok=True)
        args.docs.mkdir(parents=True, exist_ok=True)
        now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="minutes")
        with (args.docs / SWEEP_LOG).open("a") as f:
            f.write(json.dumps({"date": now, "commit": _git_commit(),
                                "command": " ".join(_argv())}) + "\n")
        failed = sweep(args)
        if args.dry_run:
            print("dry run: " + (f"FAILED {failed}" if failed else "every job ran"))
            sys.exit(1 if failed else 0)
        if failed:
            print(f"{len(failed)} job(s) failed: {' '.join(failed)}", flush=True)
    from reproduce_report import write_report

    print(f"wrote {write_report(args)}")


if __name__ == "__main__":
    main()
