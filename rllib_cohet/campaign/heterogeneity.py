"""Heterogeneity's first result: HetGPPO, HomGPPO and CoHet_team compared
on final return, System Neural Diversity and return under observation noise on one agent.

    OMP_NUM_THREADS=1 python -m rllib_cohet.campaign.heterogeneity --jobs 2 --commit-records

For each scenario (navigation, sampling), variant and seed it trains the project profile's
``configs/<scenario>_<suffix>.yaml`` (``hetgppo``; ``homgppo``: the same network with
``policy.sharing: all``; ``team``: CoHet_team on HetGPPO) with one ``rllib train`` subprocess
at the stated budget, SND logged every iteration (``diversity.snd_interval=1``), then runs
``rllib evaluate <trial> --shift obs_noise=<std>@agent_0,...`` on its final checkpoint
(deterministic episodes, Gaussian noise of each std on ``agent_0``'s own observation ``o_i``)
and appends one row to ``docs/reproduce/heterogeneity.csv`` (:data:`COLUMNS`). A run with a
row is done; a trained trial is not trained again, an evaluated one not evaluated again, an
interrupted training resumes from Tune's state: the tool is resumable. The report section
(:func:`rllib_cohet.campaign.report._heterogeneity`) reads only the CSV.

*Final* values are the campaign's: the mean of the last 3 iterations with a value
(:meth:`rllib_cohet.runs.Run.final`), for the team and agent return and for SND (SND of the
iteration's first minibatch of states, :mod:`rllib_cohet.learners.diversity_metrics`).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from rllib_cohet.campaign.constants import ROOT

#: The scenarios of the result, in its order.
SCENARIOS = ("navigation", "sampling")
#: variant -> suffix of its configs/<scenario>_<suffix>.yaml.
VARIANTS = {"hetgppo": "hetgppo", "homgppo": "homgppo", "cohet_team": "team"}
#: The obs_noise stds on agent_0 (0: the unshifted evaluation, same episodes' seeds).
NOISE = (0.0, 0.1, 0.3, 1.0)
#: The agent whose observations are perturbed.
NOISY_AGENT = "agent_0"
#: The records file in ``--docs``.
CSV_NAME = "heterogeneity.csv"
#: The prefix of a noise level's column: ``eval_return_noise_<std>`` (team return, mean
#: over the evaluation episodes).
NOISE_PREFIX = "eval_return_noise_"
#: SND of a training iteration in Tune's result.json (flattened by rllib_cohet.runs).
SND = "diversity/snd"


def noise_column(std: float) -> str:
    """``eval_return_noise_0.1`` for 0.1."""
    return f"{NOISE_PREFIX}{std:g}"


#: The CSV's columns, one row per run.
COLUMNS = ("key", "scenario", "variant", "seed", "iterations", "env_steps", "team_return",
           "agent_return", "snd", "eval_episodes", "eval_snd",
           *(noise_column(s) for s in NOISE), "commit")


@dataclass(frozen=True)
class HetJob:
    """One run: a scenario, a variant and a seed at ``iterations`` x ``batch`` env steps."""

    scenario: str
    variant: str
    seed: int
    iterations: int
    batch: int
    envs: int

    @property
    def key(self) -> str:
        return f"{self.scenario}_{self.variant}_s{self.seed}"

    @property
    def config(self) -> str:
        return f"configs/{self.scenario}_{VARIANTS[self.variant]}.yaml"

    def storage(self, results: Path) -> Path:
        return results / self.key

    def train_command(self, results: Path, resume: bool) -> list[str]:
        """The ``rllib train`` subprocess (``resume``: continue Tune's saved state)."""
        cmd = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", str(ROOT / self.config),
               "--storage-path", str(self.storage(results))]
        if resume:
            return [*cmd, "--resume", "--num-cpus", "1"]
        sets = (f"config.train_batch_size_per_learner={self.batch}",
                f"runner.num_envs_per_env_runner={self.envs}", "diversity.snd_interval=1",
                f"runner.seed={self.seed}",
                f"checkpoint_config.checkpoint_frequency={self.iterations}")
        return [*cmd, "--stop", json.dumps({"training_iteration": self.iterations}),
                "--num-samples", "1", "--num-cpus", "1", *(x for s in sets for x in ("--set", s))]

    def evaluate_command(self, trial: Path, episodes: int, out: Path) -> list[str]:
        """The ``rllib evaluate --shift`` subprocess on the trial's final checkpoint."""
        values = ",".join(f"{s:g}@{NOISY_AGENT}" for s in NOISE)
        return [sys.executable, "-m", "rllib_cohet.cli", "evaluate", str(trial),
                "--episodes", str(episodes), "--shift", f"obs_noise={values}",
                "--shift-csv", str(out)]


def plan(iterations: int, batch: int, envs: int, seeds: int,
         scenarios: Sequence[str] = SCENARIOS) -> list[HetJob]:
    """Every run of ``scenarios``, one scenario after the other, seed by seed within it (so
    a partial result has whole scenarios, each cell's first seeds first)."""
    return [HetJob(s, v, seed, iterations, batch, envs)
            for s in scenarios for seed in range(seeds) for v in VARIANTS]


def read_rows(path: Path) -> list[dict[str, str]]:
    """The CSV's rows ([] without the file)."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _append(path: Path, row: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.is_file()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        writer.writerow(row)


def _run(cmd: list[str], log: Path) -> int:
    with log.open("a") as f:
        f.write(f"$ {' '.join(cmd)}\n")
        f.flush()
        return subprocess.run(cmd, cwd=ROOT, stdout=f, stderr=f).returncode


def _finished_trial(job: HetJob, results: Path):
    """The job's trial (a :class:`rllib_cohet.runs.Run`) if it has all its iterations."""
    from rllib_cohet.runs import find_runs

    storage = job.storage(results)
    if not storage.is_dir():
        return None
    try:
        runs = find_runs([storage])
    except FileNotFoundError:
        return None
    done = [r for r in runs if r.iterations >= job.iterations]
    return done[0] if done else None


def row_of(job: HetJob, run, shift_rows: Sequence[dict[str, str]], commit: str) -> dict:
    """The CSV row of a trained and evaluated run."""
    from rllib_cohet.campaign.records import env_steps
    from rllib_cohet.runs import AGENT_RETURN, TEAM_RETURN

    by_std = {float(r["x"]): r for r in shift_rows}
    zero = by_std.get(0.0, {})
    return {"key": job.key, "scenario": job.scenario, "variant": job.variant,
            "seed": job.seed, "iterations": run.iterations, "env_steps": env_steps(run),
            "team_return": run.final(TEAM_RETURN), "agent_return": run.final(AGENT_RETURN),
            "snd": run.final(SND), "eval_episodes": zero.get("episodes", ""),
            "eval_snd": zero.get("snd", ""),
            **{noise_column(s): by_std[s]["team_return_mean"] if s in by_std else ""
               for s in NOISE}, "commit": commit}


def do_job(job: HetJob, results: Path, episodes: int) -> tuple[str, object, list] | str:
    """Trains (unless trained) and evaluates (unless evaluated) ``job``; returns (key, run,
    shift rows), or why it failed."""
    from rllib_cohet.shift import read_csv

    storage = job.storage(results)
    storage.mkdir(parents=True, exist_ok=True)
    log = results / f"{job.key}.log"
    run = _finished_trial(job, results)
    if run is None:
        resume = any(storage.rglob("tuner.pkl"))
        if _run(job.train_command(results, resume), log):
            return f"{job.key}: rllib train failed (see {log})"
        run = _finished_trial(job, results)
        if run is None:
            return f"{job.key}: the trial stopped before {job.iterations} iterations ({log})"
    out = storage / "shift.csv"
    if not out.is_file() or len(read_csv(out)) < len(NOISE):
        if _run(job.evaluate_command(run.path, episodes, out), log):
            return f"{job.key}: rllib evaluate failed (see {log})"
    return job.key, run, read_csv(out)


def _cell(values: Sequence[float]) -> str:
    """``mean [95% t interval]`` over seeds (``n/a`` without a finite value)."""
    from rllib_cohet.campaign.statistics import mean_interval

    x = [v for v in values if v == v]
    return str(mean_interval(x)) if x else "n/a"


def _floats(rows: Sequence[dict[str, str]], column: str) -> list[float]:
    return [float(r[column]) if r.get(column, "") not in ("", "nan") else float("nan")
            for r in rows]


def _missing_line(rows: Sequence[dict[str, str]], iterations: int) -> list[str]:
    """The runs of the default plan (3 seeds) without a row, if any."""
    have = {r["key"] for r in rows}
    missing = [j.key for j in plan(iterations, 0, 0, 3) if j.key not in have]
    if not missing:
        return []
    return [f"- Not run yet: {len(missing)} of 18 runs ({', '.join(missing)}); the command "
            "below resumes them."]


def report_lines(rows: Sequence[dict[str, str]], rel: str = "reproduce") -> list[str]:
    """The results.md section of the CSV's rows: per scenario and variant, the final team
    return, the final SND, the evaluation's team return at each noise level and its drop
    from noise 0 to the largest (paired by seed), each as mean [95% t interval] over seeds."""
    if not rows:
        return []
    levels = sorted({float(c[len(NOISE_PREFIX):]) for c in rows[0] if c.startswith(NOISE_PREFIX)})
    top = levels[-1] if levels else 0.0
    iterations = sorted({int(r["iterations"]) for r in rows})
    steps = sorted({int(r["env_steps"]) for r in rows})
    seeds = sorted({int(r["seed"]) for r in rows})
    episodes = sorted({r["eval_episodes"] for r in rows})
    L = ["", "## Heterogeneity: HetGPPO, HomGPPO and CoHet_team", "",
         "How different the learned agents are, whether unshared parameters matter, and how "
         "the team copes when one agent's observations are noisy. Project profile "
         "(`configs/<scenario>_hetgppo.yaml`, `_homgppo.yaml`: the same network with "
         "`policy.sharing: all`, `_team.yaml`: CoHet_team on HetGPPO), "
         f"{'/'.join(map(str, iterations))} iterations, "
         f"{'/'.join(f'{s:,}' for s in steps)} env steps per run (the campaign's per-run "
         "budget is 204,000: this is less), seeds "
         f"{', '.join(map(str, seeds))}; {len(rows)} runs in "
         f"[`{rel}/{CSV_NAME}`]({rel}/{CSV_NAME}).", "",
         "- *Final return*: the team's extrinsic episode return, mean of the last 3 "
         "iterations (as Table 1's final). *SND*: System Neural Diversity "
         "(`rllib_cohet/diversity.py`) of the iteration's first minibatch of states, "
         "logged every iteration (`diversity.snd_interval=1`), final as the return.",
         f"- *noise s*: `rllib evaluate <trial> --episodes {'/'.join(episodes)} --shift "
         f"obs_noise={','.join(f'{s:g}@{NOISY_AGENT}' for s in levels)}` on the final "
         f"checkpoint: the team return (deterministic actions, mean over the episodes) with "
         f"N(0, s^2) noise on {NOISY_AGENT}'s own observation; every level restores the "
         "checkpoint afresh, so each sees the same episodes' initial states. "
         f"*drop*: noise {top:g} minus noise 0, paired by seed.",
         "- Each cell: mean [95% Student's t interval] over the seeds (with 3 seeds the "
         "half-width is 2.48 standard deviations).",
         *_missing_line(rows, iterations[-1]), "",
         "Commands:", "", "```bash",
         "OMP_NUM_THREADS=1 python -m rllib_cohet.campaign.heterogeneity --jobs 2 "
         f"--iterations {iterations[-1]} --commit-records",
         "OMP_NUM_THREADS=1 rllib reproduce --report-only", "```", "",
         "| scenario | variant | final team return | final SND | "
         + " | ".join(f"noise {s:g}" for s in levels) + f" | drop at {top:g} | seeds |",
         "|---|---|---|---|" + "---|" * len(levels) + "---|---|"]
    for scenario in [*SCENARIOS, *sorted({r["scenario"] for r in rows} - set(SCENARIOS))]:
        for variant in [*VARIANTS, *sorted({r["variant"] for r in rows} - set(VARIANTS))]:
            cell = [r for r in rows if (r["scenario"], r["variant"]) == (scenario, variant)]
            if not cell:
                continue
            noisy = [_cell(_floats(cell, noise_column(s))) for s in levels]
            drop = [a - b for a, b in zip(_floats(cell, noise_column(top)),
                                          _floats(cell, noise_column(0.0)), strict=True)]
            L.append(f"| {scenario} | {variant} | {_cell(_floats(cell, 'team_return'))} | "
                     f"{_cell(_floats(cell, 'snd'))} | " + " | ".join(noisy)
                     + f" | {_cell(drop)} | {len(cell)} |")
    return L


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m rllib_cohet.campaign.heterogeneity",
        description="HetGPPO, HomGPPO and CoHet_team on navigation and sampling: final "
                    "return, SND, return under obs_noise on agent_0 (resumable).")
    p.add_argument("--iterations", type=int, default=4,
                   help="training iterations per run (default 4: 4 x 6000 = 24,000 env steps)")
    p.add_argument("--batch", type=int, default=6000, help="env steps per iteration")
    p.add_argument("--envs", type=int, default=30, help="sub-envs (30: one 200-step episode "
                   "each per iteration)")
    p.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS),
                   help="in the order run (default: navigation sampling)")
    p.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1 (default 3)")
    p.add_argument("--episodes", type=int, default=30, help="evaluation episodes per noise "
                   "level (default 30)")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time")
    p.add_argument("--results", type=Path, default=ROOT / "results" / "heterogeneity",
                   help="Tune folders, logs and the evaluations' CSVs (not committed)")
    p.add_argument("--docs", type=Path, default=ROOT / "docs" / "reproduce")
    p.add_argument("--commit-records", action="store_true",
                   help="git commit the CSV each time a run writes its row")
    args = p.parse_args(argv)
    from rllib_cohet.campaign.git import commit_records, git_commit

    path = args.docs / CSV_NAME
    done = {r["key"] for r in read_rows(path)}
    jobs = [j for j in plan(args.iterations, args.batch, args.envs, args.seeds,
                             args.scenarios)
            if j.key not in done]
    print(f"{len(done)} runs recorded, {len(jobs)} to go", flush=True)
    lock, failed, start = threading.Lock(), [], time.time()
    commit = git_commit()  # the code the runs start from (records commits do not change it)

    def one(job: HetJob) -> None:
        got = do_job(job, args.results, args.episodes)
        with lock:
            if isinstance(got, str):
                failed.append(got)
                print(f"FAILED {got}", flush=True)
                return
            _append(path, row_of(job, got[1], got[2], commit))
            print(f"recorded {job.key} ({time.time() - start:.0f} s)", flush=True)
            if args.commit_records:
                commit_records([path], f"heterogeneity: {job.key} recorded")

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        list(pool.map(one, jobs))
    print(f"done in {time.time() - start:.0f} s; {len(failed)} failed", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
