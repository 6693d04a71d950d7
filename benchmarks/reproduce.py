"""The paper's experiments (section 5) at a chosen budget: Tables 1-3 and Figures 3-4.

    OMP_NUM_THREADS=1 python benchmarks/reproduce.py --steps 48000 --table3-steps 24000
    OMP_NUM_THREADS=1 python benchmarks/reproduce.py --report-only   # tables from what finished

Every run goes through the path users take: ``rllib train -f configs/<scenario>_<variant>.yaml``
in a subprocess, with ``--num-samples <seeds>`` (seeds 0 .. S-1, one Tune experiment per
scenario x variant), ``--stop`` at the budget and ``--set`` for the overrides below; Tune
writes ``<results>/table1/<scenario>_<variant>/<trial>/progress.csv``.

- Resumable: an experiment whose trials all reached the budget is skipped; an unfinished one
  is continued with ``rllib train --resume`` (from each trial's last checkpoint, every
  ``--checkpoint-freq`` iterations); one that never got going is started again.
- Partial results are usable: ``--report-only`` (and the end of every sweep) writes the
  tables and figures from the trials on disk, listing how many seeds each cell has.

Outputs (``--docs``, default ``docs/reproduce``): ``tables.md`` (Table 1: final extrinsic
return, team sum and per-agent mean, mean +- std over seeds; Table 2: mean intrinsic reward
per agent-step, CoHet_team vs CoHet_self: the term added to the reward (comparable to the
paper's Table 2), |difference|, and the raw r_int; Table 3: CoHet_team on navigation with
1..16 agents) and PNGs: ``<scenario>_team_return.png`` (all variants, mean +- std over
seeds) and the Figure-4 pair ``figure4_dynamics_loss.png`` / ``figure4_intrinsic_reward.png``
(joint passage). A *final* value is the mean over the last three iterations that have one.

Budget: ``--steps`` env steps per run = iterations x ``--batch`` (the paper: 1000 x 60000).
The full-scale command (GPU machine or cluster) is in docs/results.md; ``--dry-run`` checks
that every configuration of a sweep builds and runs one iteration.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rllib_cohet.progress import RunsProgress  # noqa: E402
from rllib_cohet.runs import (  # noqa: E402
    AGENT_RETURN,
    DYNAMICS_LOSS,
    INTRINSIC_REWARD,
    INTRINSIC_REWARD_ADDED,
    ITERATION,
    TEAM_RETURN,
    Run,
    find_runs,
)

SCENARIOS = ("flocking", "navigation", "reverse_transport", "sampling", "joint_passage",
             "simple_spread")
#: variant -> suffix of its configs/<scenario>_<suffix>.yaml (the paper's column order).
VARIANTS = {"ippo": "ippo", "hetgppo": "hetgppo", "cohet_team": "team", "cohet_self": "self"}
TABLE3_AGENTS = (1, 2, 3, 4, 8, 16)
#: One JSON line per sweep start or resume (date, commit, command), for the tables' caption.
SWEEP_LOG = "sweep_log.jsonl"
#: The paper's Table 1 (mean episodic reward after 2e5 env steps), for the ordering checks.
PAPER_TABLE1 = {
    "flocking": {"ippo": -0.73, "hetgppo": -0.49, "cohet_team": 0.41, "cohet_self": 0.28},
    "navigation": {"ippo": 2.93, "hetgppo": 0.75, "cohet_team": 1.97, "cohet_self": 1.80},
    "reverse_transport": {"ippo": 7.92, "hetgppo": 0.96, "cohet_team": 5.27,
                          "cohet_self": 5.13},
    "sampling": {"ippo": 26.13, "hetgppo": 17.81, "cohet_team": 34.86, "cohet_self": 31.75},
    "simple_spread": {"ippo": -528.98, "hetgppo": -701.15, "cohet_team": -477.73,
                      "cohet_self": -390.18},
    "joint_passage": {"ippo": -112.47, "hetgppo": -55.10, "cohet_team": -2.73,
                      "cohet_self": -9.11},
}
@dataclass
class Job:
    """One Tune experiment: a config file, its seeds and where its trials go."""

    name: str
    config: str
    storage: Path
    overrides: list[str]
    iterations: int

    @property
    def folder(self) -> Path:
        return self.storage / Path(self.config).stem

    def state(self, seeds: int) -> str:
        """``done`` (every seed reached the budget), ``resume`` or ``new``."""
        if not self.folder.is_dir():
            return "new"
        try:
            runs = find_runs([self.folder])
        except FileNotFoundError:
            runs = []
        if len(runs) >= seeds and all(r.iterations >= self.iterations for r in runs):
            return "done"
        return "resume" if (self.folder / "tuner.pkl").is_file() else "new"


def plan(args: argparse.Namespace) -> list[Job]:
    """The sweep's experiments: Table 1 (scenario x variant) and Table 3 (agent counts)."""
    common = [f"config.lr={args.lr}", f"config.train_batch_size_per_learner={args.batch}",
              f"config.minibatch_size={args.minibatch}", f"config.num_epochs={args.epochs}",
              "runner.seed=0", *args.set]
    iters = math.ceil(args.steps / args.batch)
    jobs = [
        Job(f"{s}_{suffix}", f"configs/{s}_{suffix}.yaml", args.results / "table1", common, iters)
        for s in args.scenarios for v, suffix in VARIANTS.items() if v in args.variants
    ]
    if args.table3_steps > 0:
        iters3 = math.ceil(args.table3_steps / args.batch)
        jobs += [
            Job(f"navigation_team n={n}", "configs/navigation_team.yaml",
                args.results / "table3" / f"n{n}", [*common, f"environment.scenario_kwargs.n_agents={n}"],
                iters3)
            for n in args.table3_agents
        ]
    return jobs


def command(job: Job, args: argparse.Namespace, state: str) -> list[str]:
    cmd = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(ROOT / job.config),
           "--storage-path", str(job.storage)]
    if state == "resume":
        return [*cmd, "--resume", *_ray_flags(args)]
    cmd += ["--stop", json.dumps({ITERATION: job.iterations}), "--num-samples", str(args.seeds),
            "--checkpoint-freq", str(args.checkpoint_freq), *_ray_flags(args)]
    for o in job.overrides:
        cmd += ["--set", o]
    return cmd


def _ray_flags(args: argparse.Namespace) -> list[str]:
    if args.ray_address:
        return ["--ray-address", args.ray_address]
    return ["--num-cpus", str(args.cpus_per_job)]


def build_all(jobs: list[Job]) -> list[str]:
    """Builds every job's ``PPOConfig`` in-process (validation only); returns the failures."""
    from rllib_cohet.experiment import ExperimentError, build_config, load_experiment

    failed = []
    for job in jobs:
        try:
            config = build_config(load_experiment(ROOT / job.config, job.overrides))
            print(f"  built {job.name}: batch {config.train_batch_size_per_learner}, "
                  f"minibatch {config.minibatch_size}, {config.num_epochs} epochs, "
                  f"{len(config.policies)} agents", flush=True)
        except ExperimentError as e:
            print(f"  FAILED {job.name}: {e}", flush=True)
            failed.append(job.name)
    return failed


def sweep(jobs: list[Job], args: argparse.Namespace) -> None:
    """Runs the unfinished jobs, ``--jobs`` at a time; logs in ``<results>/logs/``."""
    logs = args.results / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    todo = []
    progress = RunsProgress(len(jobs), label="runs")
    for job in jobs:
        state = job.state(args.seeds)
        if state == "done":
            progress.done += 1
            print(f"  skip {job.name}: all {args.seeds} seeds finished", flush=True)
            continue
        if state == "new" and job.folder.exists():
            shutil.rmtree(job.folder)  # started, but Tune never saved a resumable state
        todo.append((job, state))
    start = time.perf_counter()
    running: list[tuple[Job, subprocess.Popen, float]] = []
    progress.start_s = time.monotonic()
    while todo or running:
        while todo and len(running) < args.jobs:
            job, state = todo.pop(0)
            log = (logs / f"{job.name.replace(' ', '_').replace('=', '')}.log").open("a")
            print(f"  start {job.name} ({state}, {job.iterations} iterations x {args.seeds} "
                  f"seeds)", flush=True)
            proc = subprocess.Popen(command(job, args, state), cwd=ROOT, stdout=log,
                                    stderr=subprocess.STDOUT)
            running.append((job, proc, time.perf_counter()))
        time.sleep(2)
        for entry in list(running):
            job, proc, t0 = entry
            if proc.poll() is None:
                continue
            running.remove(entry)
            status = "ok" if proc.returncode == 0 else f"FAILED (exit {proc.returncode})"
            print(f"  {job.name}: {status} in {time.perf_counter() - t0:.0f} s "
                  f"(sweep {time.perf_counter() - start:.0f} s); {progress.finished()}",
                  flush=True)


def _mean_std(values: list[float], expected: int) -> str:
    """``mean ± std`` (sample std) of the finite values; ``(n=k)`` when fewer than expected."""
    values = [v for v in values if v == v]
    if not values:
        return "n/a"
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    seeds = "" if len(values) >= expected else f" (n={len(values)})"
    return f"{statistics.mean(values):.3f} ± {std:.3f}{seeds}"


def _git_commit() -> str:
    def git(*a: str) -> str:
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout
    commit = git("rev-parse", "--short", "HEAD").strip() or "unknown"
    return commit + ("-dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def _variant_runs(runs: list[Run], scenario: str, variant: str) -> list[Run]:
    return [r for r in runs if r.scenario.endswith(scenario) and r.variant == variant]


#: What the paper's Table 2 is comparable to (the caption under our Table 2).
TABLE2_NOTE = (
    "Per agent-step, final. *added* is the term that was added to the reward (beta x r_int "
    "with `intrinsic.beta_mode: plain`, the percent-scaled r_int with `percent`); *raw* is r_int "
    "itself (Eq. 6, or its self variant), which does not depend on beta or the mode. The "
    "paper's Table 2 is comparable to the *added* columns: the authors' public code logs the "
    "episode mean of the scaled term, with beta 20 in percent mode (so 'added' is at most 20% "
    "of the largest |r_ext| of the agent's episode). Numbers from runs with another beta or "
    "mode differ from the paper's by that choice alone. |difference| is between the two "
    "*added* means."
)


def _settings(runs: list[Run]) -> str:
    """The distinct ``beta`` / ``beta_mode`` of CoHet runs, e.g. ``beta 0.05 plain``."""
    found = sorted({(float(r.cohet.get("beta", math.nan)), str(r.cohet.get("beta_mode", "plain")))
                    for r in runs if r.variant.startswith("cohet") and r.cohet})
    return ", ".join(f"beta {b:g} {m}" for b, m in found) or "unknown"


def table2(args: argparse.Namespace, t1: list[Run], iters: int) -> list[str]:
    """Table 2's lines: added and raw r_int of CoHet_team and CoHet_self per scenario."""
    variants = ("cohet_team", "cohet_self")
    lines = ["", "## Table 2: mean intrinsic reward per agent (final)", "", TABLE2_NOTE,
             f"These runs: {_settings(t1)}.", "",
             "| scenario | cohet_team added | cohet_self added | abs. difference (added) | "
             "cohet_team raw r_int | cohet_self raw r_int |", "|---|---|---|---|---|---|"]
    for s in args.scenarios:
        done = {v: [r for r in _variant_runs(t1, s, v) if r.iterations >= iters]
                for v in variants}
        added = {v: [r.final(INTRINSIC_REWARD_ADDED) for r in done[v]] for v in variants}
        raw = {v: [r.final(INTRINSIC_REWARD) for r in done[v]] for v in variants}
        finite = {v: [y for y in x if y == y] for v, x in added.items()}
        means = {v: statistics.mean(x) for v, x in finite.items() if x}
        diff = (f"{abs(means['cohet_team'] - means['cohet_self']):.4f}"
                if len(means) == 2 else "n/a")
        cells = [*(_mean_std(added[v], args.seeds) for v in variants), diff,
                 *(_mean_std(raw[v], args.seeds) for v in variants)]
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return lines


def report(args: argparse.Namespace, jobs: list[Job]) -> Path:
    """Writes tables.md and the PNGs from the trials on disk; returns tables.md's path."""
    from rllib_cohet.plots import plot_metric

    docs = args.docs
    docs.mkdir(parents=True, exist_ok=True)
    t1_dir, t3_dir = args.results / "table1", args.results / "table3"
    t1 = find_runs([t1_dir]) if t1_dir.is_dir() and any(t1_dir.rglob("progress.csv")) else []
    t3 = find_runs([t3_dir]) if t3_dir.is_dir() and any(t3_dir.rglob("progress.csv")) else []
    iters = math.ceil(args.steps / args.batch)
    log = args.results / SWEEP_LOG
    starts = [json.loads(line) for line in log.read_text().splitlines()] if log.is_file() else []
    ran = "; ".join(f"started {s['date']} at commit {s['commit']}: `{s['command']}`"
                    for s in starts) or "no sweep log"
    caption = (
        f"Budget: {iters} iterations x {args.batch} env steps = {iters * args.batch:,} env steps "
        f"per run (the paper: 1000 x 60,000 = 60M); seeds 0..{args.seeds - 1}; lr {args.lr}, "
        f"minibatch {args.minibatch}, {args.epochs} epochs. Sweep: {ran}. Tables written "
        f"{datetime.date.today().isoformat()} at commit {_git_commit()} by "
        f"`{' '.join(_argv())}`. Final = mean of the last 3 iterations with a value; mean ± "
        f"std over seeds (n = seeds where fewer than {args.seeds} finished)."
    )
    lines = ["# Reproduction tables (written by benchmarks/reproduce.py)", "", caption, "",
             "## Table 1: final extrinsic episode return", "",
             "Team = sum over agents (RLlib's episode return); agent = team / number of agents.",
             "", "| scenario | " + " | ".join(f"{v} team | {v} agent" for v in VARIANTS) + " |",
             "|---|" + "---|---|" * len(VARIANTS)]
    for s in args.scenarios:
        cells = []
        for v in VARIANTS:
            rs = [r for r in _variant_runs(t1, s, v) if r.iterations >= iters]
            cells += [_mean_std([r.final(TEAM_RETURN) for r in rs], args.seeds),
                      _mean_std([r.final(AGENT_RETURN) for r in rs], args.seeds)]
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    lines += ["", "### Ordering against the paper's Table 1", "",
              "By mean agent return over seeds (`>`: above). The paper's claims: both CoHet "
              "variants above HetGPPO in all six scenarios; IPPO ahead on navigation and "
              "reverse transport.", "",
              "| scenario | ours, best to worst | paper, best to worst | team > hetgppo | "
              "self > hetgppo | best of ours |", "|---|---|---|---|---|---|"]
    for s in args.scenarios:
        ours = {v: [x for r in _variant_runs(t1, s, v) if r.iterations >= iters
                    for x in [r.final(AGENT_RETURN)] if x == x] for v in VARIANTS}
        means = {v: statistics.mean(x) for v, x in ours.items() if x}
        if len(means) < len(VARIANTS):
            lines.append(f"| {s} | (incomplete) | | | | |")
            continue
        rank = " > ".join(sorted(means, key=means.get, reverse=True))
        paper = PAPER_TABLE1[s]
        paper_rank = " > ".join(sorted(paper, key=paper.get, reverse=True))
        yes = {True: "yes", False: "no"}
        lines.append(f"| {s} | {rank} | {paper_rank} | "
                     f"{yes[means['cohet_team'] > means['hetgppo']]} | "
                     f"{yes[means['cohet_self'] > means['hetgppo']]} | "
                     f"{max(means, key=means.get)} |")
    lines += table2(args, t1, iters)
    iters3 = math.ceil(args.table3_steps / args.batch)
    if iters3:
        lines += ["", f"## Table 3: CoHet_team on navigation, 1-16 agents ({iters3} iterations "
                  f"x {args.batch} = {iters3 * args.batch:,} env steps per run)", "",
                  "| agents | team return | agent return | mean raw r_int |", "|---|---|---|---|"]
    for n in args.table3_agents if iters3 else ():
        rs = [r for r in t3 if r.n_agents == n and r.iterations >= iters3]
        cells = [_mean_std([r.final(m) for r in rs], args.seeds)
                 for m in (TEAM_RETURN, AGENT_RETURN, INTRINSIC_REWARD)]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    figures = []
    for s in args.scenarios:
        rs = [r for r in t1 if r.scenario.endswith(s)]
        path = plot_metric(rs, TEAM_RETURN, docs / f"{s}_team_return.png", mean_over_seeds=True,
                           title=f"{s}: extrinsic team return (mean ± std over seeds)")
        figures += [path] if path else []
    jp = [r for r in t1 if r.scenario == "joint_passage" and r.variant.startswith("cohet")]
    for metric, stem in ((DYNAMICS_LOSS, "dynamics_loss"), (INTRINSIC_REWARD, "intrinsic_reward")):
        path = plot_metric(jp, metric, docs / f"figure4_{stem}.png", x=ITERATION,
                           mean_over_seeds=True, title=f"joint_passage: {stem.replace('_', ' ')}")
        figures += [path] if path else []
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    out = docs / "tables.md"
    out.write_text("\n".join(lines) + "\n")
    return out


def _argv() -> list[str]:
    return ["python", "benchmarks/reproduce.py", *sys.argv[1:]]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=48000, help="env steps per run (Table 1)")
    parser.add_argument("--table3-steps", type=int, default=24000,
                        help="env steps per Table-3 run (0: skip Table 3)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 per experiment")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--table3-agents", nargs="+", type=int, default=list(TABLE3_AGENTS))
    parser.add_argument("--batch", type=int, default=6000, help="env steps per iteration")
    parser.add_argument("--minibatch", type=int, default=1000)
    parser.add_argument("--epochs", type=int, default=10)
    parser.add_argument("--lr", type=float, default=3e-4,
                        help="default 3e-4: the paper's 5e-5 barely moves in a small budget")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="more rllib train --set overrides, e.g. runner.num_env_runners=4")
    parser.add_argument("--checkpoint-freq", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=1, help="experiments at a time")
    parser.add_argument("--cpus-per-job", type=int, default=1)
    parser.add_argument("--ray-address", help="run every experiment on this Ray cluster")
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "reproduce")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs" / "reproduce")
    parser.add_argument("--report-only", action="store_true", help="only write the tables")
    parser.add_argument("--dry-run", action="store_true",
                        help="one iteration of one seed per experiment, in a temp folder")
    parser.add_argument("--build-only", action="store_true",
                        help="only build (validate) every experiment's config, then exit")
    args = parser.parse_args(argv)
    args.results = args.results.resolve()
    return args


def main() -> None:
    args = parse_args()
    if args.dry_run:
        args.results = args.results.parent / (args.results.name + "_dry_run")
        shutil.rmtree(args.results, ignore_errors=True)
        args.steps, args.table3_steps, args.seeds = args.batch, 0, 1
    jobs = plan(args)
    if args.build_only:
        failed = build_all(jobs)
        print(f"built {len(jobs) - len(failed)} of {len(jobs)} configs")
        sys.exit(1 if failed else 0)
    if not args.report_only:
        print(f"{len(jobs)} experiments x {args.seeds} seeds -> {args.results}", flush=True)
        args.results.mkdir(parents=True, exist_ok=True)
        with (args.results / SWEEP_LOG).open("a") as f:
            f.write(json.dumps({"date": datetime.datetime.now().isoformat(timespec="minutes"),
                                "commit": _git_commit(), "command": " ".join(_argv())}) + "\n")
        sweep(jobs, args)
    if args.dry_run:
        failed = [j.name for j in jobs if j.state(1) != "done"]
        print("dry run: " + (f"FAILED {failed}" if failed else f"all {len(jobs)} ran 1 iteration"))
        sys.exit(1 if failed else 0)
    print(f"wrote {report(args, jobs)}")


if __name__ == "__main__":
    main()
