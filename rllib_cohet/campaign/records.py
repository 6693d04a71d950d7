"""The campaign's records: one CSV row per finished run, and its learning curve.

``rllib reproduce`` writes them into ``--docs`` (default ``docs/reproduce``), which
is committed: the rows are the results, and a run with a row is done, so a fresh checkout
resumes the campaign where the committed rows stop (the Tune folders under ``results/``
are not committed).

- ``table1.csv`` / ``table3.csv``: :class:`RunRecord`, one row per run;
- ``beta_search.csv``: :class:`SearchRecord`, one row per search trial;

every row with the version of the profile that produced it (``profile``: ``reference-v2``,
``reference-v1``, ``project``; a file written before that column reads as ``reference-v1``,
:data:`~rllib_cohet.campaign.profiles.UNLABELLED`, and is rewritten with it filled when a
row is appended);
- ``curves/<key>.csv``: per training iteration, the run's env steps, returns, raw and added
  r_int and dynamics loss (what Figures 3 and 4 are drawn from);
- ``marl_eval/<key>.json``: the run's held-out evaluations and absolute metric, where it
  was trained with evaluation on (:mod:`rllib_cohet.campaign.marl_eval`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rllib_cohet.campaign.constants import SEARCH_CSV, TABLES
from rllib_cohet.campaign.git import git_commit
from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.marl_eval import keep_run_file
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.profiles import UNLABELLED
from rllib_cohet.runs import (
    AGENT_RETURN,
    DYNAMICS_LOSS,
    ENV_STEPS,
    INTRINSIC_REWARD,
    INTRINSIC_REWARD_ADDED,
    ITERATION,
    TEAM_RETURN,
    Run,
    find_runs,
)

#: curve column -> the Run metric it holds.
CURVE_COLUMNS = {
    "iteration": ITERATION,
    "env_steps": ENV_STEPS,
    "team_return": TEAM_RETURN,
    "agent_return": AGENT_RETURN,
    "r_int_raw": INTRINSIC_REWARD,
    "r_int_added": INTRINSIC_REWARD_ADDED,
    "dynamics_loss": DYNAMICS_LOSS,
}


@dataclass(frozen=True)
class RunRecord:
    """One finished run (a row of table1.csv / table3.csv); returns and r_int are *final*.

    ``beta`` / ``beta_mode`` are what the run used (empty for IPPO and HetGPPO);
    ``wall_s`` is Tune's ``time_total_s`` (training seconds, over all resumes);
    ``beta_source`` says where the beta came from: ``authors`` (the reference profile's
    own) or ``searched`` (the beta search's pick); ``profile`` is the version of the profile
    whose experiment file it ran (:mod:`rllib_cohet.campaign.profiles`).
    """

    key: str
    table: str
    scenario: str
    variant: str
    n_agents: int
    beta: str
    beta_mode: str
    beta_source: str
    seed: int
    iterations: int
    env_steps: int
    agent_return: float
    team_return: float
    r_int_raw: float
    r_int_added: float
    dynamics_loss: float
    wall_s: float
    commit: str
    profile: str = UNLABELLED


@dataclass(frozen=True)
class SearchRecord:
    """One trial of a beta search (a row of beta_search.csv); returns and r_int are final."""

    scenario: str
    variant: str
    beta_mode: str
    beta: float
    seed: int
    iterations: int
    env_steps: int
    agent_return: float
    team_return: float
    r_int_raw: float
    r_int_added: float
    commit: str
    profile: str = UNLABELLED


def final_metrics(run: Run) -> dict[str, float]:
    """The final values of a run (:meth:`Run.final`: mean of the last 3 with a value)."""
    return {"agent_return": run.final(AGENT_RETURN), "team_return": run.final(TEAM_RETURN),
            "r_int_raw": run.final(INTRINSIC_REWARD),
            "r_int_added": run.final(INTRINSIC_REWARD_ADDED),
            "dynamics_loss": run.final(DYNAMICS_LOSS)}


def env_steps(run: Run) -> int:
    """Env steps sampled by the run's last iteration (0 if none)."""
    steps = run.metric(ENV_STEPS)
    steps = steps[~np.isnan(steps)]
    return int(steps[-1]) if len(steps) else 0


def _cast(field: dataclasses.Field, text: str):
    if field.type in ("int", int):
        return int(float(text))
    if field.type in ("float", float):
        return float(text) if text not in ("", "nan") else math.nan
    return text


def read_records(path: Path, cls: type) -> list:
    """The rows of ``path`` as ``cls`` records ([] if the file does not exist); a column the
    file lacks takes the field's default (``profile``: ``reference-v1``).

    Raises:
        ValueError: the file lacks a column that has no default (names it).
    """
    if not path.is_file():
        return []
    fields = dataclasses.fields(cls)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        lacking = [fl.name for fl in fields if fl.name not in header
                   and fl.default is dataclasses.MISSING]
        if lacking:
            raise ValueError(f"{path}: no column {', '.join(lacking)} (a {cls.__name__} needs "
                             f"every one of {', '.join(fl.name for fl in fields)})")
        return [cls(**{fl.name: _cast(fl, row[fl.name]) for fl in fields if fl.name in row})
                for row in reader]


def _header(path: Path) -> list[str]:
    with path.open(newline="") as f:
        return next(csv.reader(f), [])


def write_records(path: Path, records: list) -> None:
    """Writes ``records`` as the whole of ``path`` (header first), replacing it in one
    ``os.replace``. Floats are written as ``csv`` writes them (``repr``: exact)."""
    fields = [f.name for f in dataclasses.fields(records[0])]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(dataclasses.asdict(r) for r in records)
    os.replace(tmp, path)


def append_records(path: Path, records: list) -> None:
    """Appends ``records`` to ``path`` (with the header first if the file is new). A file
    with other columns (one written before ``profile`` existed) is first rewritten with
    this record's columns, its rows read with :func:`read_records`."""
    if not records:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = [f.name for f in dataclasses.fields(records[0])]
    if path.is_file() and _header(path) != fields:
        write_records(path, read_records(path, type(records[0])))
    new = not path.is_file()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        if new:
            writer.writeheader()
        writer.writerows(dataclasses.asdict(r) for r in records)


def remove_rows(path: Path, drop) -> int:
    """Removes the rows of the CSV ``path`` for which ``drop(row)`` is true (``row``: a dict of
    strings); returns how many. The other lines are kept as written; the file is replaced in
    one ``os.replace``, so a reader sees the old file or the new one."""
    if not path.is_file():
        return 0
    header, *lines = path.read_text().splitlines(keepends=True)
    names = next(csv.reader([header]))
    kept = [line for line in lines
            if not drop(dict(zip(names, next(csv.reader([line])), strict=False)))]
    if len(kept) == len(lines):
        return 0
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(header + "".join(kept))
    os.replace(tmp, path)
    return len(lines) - len(kept)


def write_curve(run: Run, path: Path) -> None:
    """The run's per-iteration metrics (:data:`CURVE_COLUMNS`) as a CSV."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = {name: run.metric(metric) for name, metric in CURVE_COLUMNS.items()}
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(list(columns))
        for row in zip(*columns.values(), strict=True):
            writer.writerow([f"{v:.6g}" if v == v else "" for v in row])


def read_curve(path: Path) -> dict[str, np.ndarray]:
    """A curve CSV back as ``{column: values}`` (NaN where empty)."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return {name: np.array([float(r[name]) if r[name] else math.nan for r in rows])
            for name in CURVE_COLUMNS}


def training_seconds(run: Run, wall_s: float) -> float:
    """Tune's ``time_total_s`` of the run's last iteration (its training time, summed over
    resumes), else ``wall_s`` (the subprocess's wall seconds)."""
    total = run.metric("time_total_s")
    total = total[total == total]
    return float(total[-1]) if len(total) else wall_s


def _search_rows(job: Job, runs: list[Run], commit: str, version: str) -> list[SearchRecord]:
    rows = [SearchRecord(
        scenario=job.scenario, variant=job.variant, beta_mode=job.beta_mode,
        beta=float(r.cohet.get("beta", math.nan)), seed=int(r.seed or 0),
        iterations=r.iterations, env_steps=env_steps(r), commit=commit, profile=version,
        **{k: v for k, v in final_metrics(r).items() if k != "dynamics_loss"})
        for r in runs]
    return sorted(rows, key=lambda r: (r.beta, r.seed))


def _run_row(job: Job, run: Run, wall_s: float, commit: str, version: str) -> RunRecord:
    cohet = run.cohet
    return RunRecord(
        key=job.key, table=job.kind, scenario=job.scenario, variant=job.variant,
        n_agents=run.n_agents,
        beta=f"{float(cohet['beta']):g}" if "beta" in cohet else "",
        beta_mode=str(cohet.get("beta_mode", "")) if cohet else "",
        beta_source=job.beta_source, seed=job.seed, iterations=run.iterations,
        env_steps=env_steps(run), wall_s=round(training_seconds(run, wall_s), 1), commit=commit,
        profile=version, **final_metrics(run))


def record(job: Job, options: CampaignOptions, wall_s: float,
           commit: str | None = None) -> str | None:
    """Writes the finished ``job``'s rows (and curves); returns why not, if it did not finish.

    ``commit``: the code the run's (last) subprocess started from (default: the current one).
    """
    storage = job.storage(options.results)
    try:
        runs = find_runs([storage])
    except FileNotFoundError as e:
        return str(e)
    short = [r for r in runs if r.iterations < job.iterations]
    if short or not runs:
        return (f"{len(short)} of {len(runs)} trial(s) stopped before {job.iterations} "
                f"iterations (see {storage})")
    commit = commit or git_commit()
    if job.kind == "search":
        append_records(options.docs / SEARCH_CSV,
                       _search_rows(job, runs, commit, options.spec.version))
        return None
    (run,) = runs
    append_records(options.docs / TABLES[job.kind],
                   [_run_row(job, run, wall_s, commit, options.spec.version)])
    write_curve(run, options.docs / "curves" / f"{job.key}.csv")
    keep_run_file(job, run.path, options.docs)  # its held-out evaluations, if it has them
    return None
