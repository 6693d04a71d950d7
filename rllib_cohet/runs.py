"""Finished or running Tune trials read back from disk: their metrics per training iteration.

A *run* is one Tune trial folder, ``<storage>/<experiment>/<trial>/``. Its metrics are
read from ``result.json`` (one JSON result per iteration; nested names flattened with ``/``,
e.g. ``env_runners/team_episode_return_mean``), and scenario, variant and seed from
``params.json`` (the ``PPOConfig`` as a dict). Not from ``progress.csv``: Tune fixes that
file's columns at the first iteration, and RLlib reports episode metrics only once an
episode has ended, so with 200-step episodes (100 steps per sub-env per iteration) the
returns never reach progress.csv. ``progress.csv`` is the fallback for a folder without
``result.json``. Nothing here imports Ray, so reading and plotting results is fast and works
on any machine that has the files.

The metrics this package logs (README "Metrics"):

- ``env_runners/team_episode_return_mean``: extrinsic episode return summed over agents;
- ``env_runners/agent_mean_episode_return_mean``: the same divided by the number of agents;
- ``learners/<agent>/intrinsic_reward_raw_mean``: mean raw r_int per step (CoHet variants);
- ``learners/<agent>/intrinsic_reward_added_mean``: mean per step of the term added to the
  reward (beta * r_int, or the percent-scaled r_int);
- ``learners/<agent>/dynamics_loss``: the dynamics model f_i's loss (CoHet variants).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TEAM_RETURN = "env_runners/team_episode_return_mean"
AGENT_RETURN = "env_runners/agent_mean_episode_return_mean"
#: The iterations a *final* value averages (:meth:`Run.final`): the last 3 with a value.
FINAL_ITERATIONS = 3
ENV_STEPS = "num_env_steps_sampled_lifetime"
ITERATION = "training_iteration"
#: Per-agent learner metrics, averaged over agents by :meth:`Run.agent_mean`.
INTRINSIC_REWARD = "intrinsic_reward_raw_mean"  # raw r_int
INTRINSIC_REWARD_ADDED = "intrinsic_reward_added_mean"  # the term added to the reward
DYNAMICS_LOSS = "dynamics_loss"
AGENT_METRICS = (INTRINSIC_REWARD, INTRINSIC_REWARD_ADDED, DYNAMICS_LOSS)


@dataclass
class Run:
    """One trial's progress.

    Attributes:
        path: The trial folder.
        experiment: Its experiment's name (the parent folder).
        scenario: ``env_config["scenario"]``.
        variant: hetgppo | ippo | ippo_mlp | cohet_team | cohet_self (``learner_config_dict``).
        seed: ``config.seed`` (``None`` if unset).
        n_agents: Number of agent policies.
        cohet: The CoHet settings (``learner_config_dict["cohet"]``; empty for HetGPPO/IPPO).
        columns: ``{metric name: values per iteration}`` (NaN where a row has none).
    """

    path: Path
    experiment: str
    scenario: str
    variant: str
    seed: int | None
    n_agents: int
    columns: dict[str, np.ndarray] = field(repr=False)
    cohet: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``variant seed s`` (the legend entry of one line)."""
        return self.variant if self.seed is None else f"{self.variant} seed {self.seed}"

    @property
    def iterations(self) -> int:
        """Completed training iterations."""
        it = self.columns.get(ITERATION)
        return 0 if it is None or len(it) == 0 else int(np.nanmax(it))

    def metric(self, name: str) -> np.ndarray:
        """A column by name; an agent-mean for the names in :data:`AGENT_METRICS`.

        Missing metrics are all NaN (e.g. the intrinsic reward of a HetGPPO run).
        """
        if name in AGENT_METRICS:
            return self.agent_mean(name)
        return self.columns.get(name, np.full(self.rows, math.nan))

    @property
    def rows(self) -> int:
        """Rows read: one per reported training iteration."""
        return len(next(iter(self.columns.values()), ()))

    def agent_mean(self, name: str) -> np.ndarray:
        """``learners/<agent>/<name>`` averaged over the agents that log it (NaN if none)."""
        cols = [v for k, v in self.columns.items()
                if k.startswith("learners/") and k.endswith(f"/{name}")
                and k.count("/") == 2 and "__all_modules__" not in k]
        if not cols:
            return np.full(self.rows, math.nan)
        with warnings.catch_warnings():  # all-NaN rows: NaN, without "Mean of empty slice"
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmean(np.vstack(cols), axis=0)

    def final(self, name: str, last: int = FINAL_ITERATIONS) -> float:
        """Mean of the last ``last`` non-NaN values of ``metric(name)`` (NaN if none).

        Returns are NaN in iterations where no episode ended; averaging the last few finite
        values evens out the iteration-to-iteration noise of a final figure.
        """
        values = self.metric(name)
        values = values[~np.isnan(values)]
        return float(values[-last:].mean()) if len(values) else math.nan


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def _flatten(result: dict, prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a nested result, keys joined with ``/`` (``config`` left out)."""
    flat: dict[str, float] = {}
    for key, value in result.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            if name != "config":
                flat.update(_flatten(value, f"{name}/"))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            flat[name] = float(value)
    return flat


def _without_redone_iterations(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Keeps the last row of each training iteration.

    A resumed trial (``rllib train --resume``) redoes the iterations since the checkpoint it
    restarts from, and Tune appends their results to the same files: such an iteration has
    two rows, and the later one is the one the continued run builds on.
    """
    iterations = columns.get(ITERATION)
    if iterations is None:
        return columns
    last = {float(it): row for row, it in enumerate(iterations) if it == it}
    keep = sorted(set(last.values()) | {r for r, it in enumerate(iterations) if it != it})
    if len(keep) == len(iterations):
        return columns
    return {name: values[keep] for name, values in columns.items()}


def columns_from_result_json(text: str) -> dict[str, np.ndarray]:
    """Tune's ``result.json`` text (one JSON result per line) -> columns (NaN where absent).

    One row per training iteration (a resumed trial's redone iterations: the later row).
    """
    rows = [_flatten(json.loads(line)) for line in text.splitlines() if line.strip()]
    names = sorted({k for row in rows for k in row})
    columns = {n: np.array([row.get(n, math.nan) for row in rows]) for n in names}
    return _without_redone_iterations(columns)


def _columns_from_progress_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    names = list(rows[0]) if rows else []
    columns = {n: np.array([_float(r.get(n) or "") for r in rows]) for n in names}
    return _without_redone_iterations(columns)


def run_from_record(path: str | Path, columns: dict[str, np.ndarray], params: dict) -> Run:
    """A :class:`Run` from its columns and its config dict (``params.json``)."""
    path = Path(path)
    learner_config = params.get("learner_config_dict") or {}
    run_info = learner_config.get("rllib_cohet", {})
    return Run(
        path=path,
        experiment=path.parent.name,
        scenario=(params.get("env_config") or {}).get("scenario", "?"),
        variant=run_info.get("variant", "?"),
        seed=params.get("seed"),
        n_agents=len(params.get("policies") or {}),
        columns=columns,
        cohet=dict(learner_config.get("cohet") or {}),
    )


def read_run(trial_dir: str | Path) -> Run:
    """Reads one trial folder (``result.json``, else ``progress.csv``; ``params.json``).

    Raises:
        FileNotFoundError: ``trial_dir`` has neither ``result.json`` nor ``progress.csv``.
    """
    trial_dir = Path(trial_dir)
    result_json, progress = trial_dir / "result.json", trial_dir / "progress.csv"
    if result_json.is_file():
        columns = columns_from_result_json(result_json.read_text())
    elif progress.is_file():
        columns = _columns_from_progress_csv(progress)
    else:
        raise FileNotFoundError(f"{trial_dir} has no result.json or progress.csv "
                                f"(not a Tune trial folder)")
    params_file = trial_dir / "params.json"
    params = json.loads(params_file.read_text()) if params_file.is_file() else {}
    return run_from_record(trial_dir, columns, params)


def _is_trial(folder: Path) -> bool:
    """A trial folder: results of its own (not Tune's driver_artifacts copy)."""
    return "driver_artifacts" not in folder.parts and (
        (folder / "result.json").is_file() or (folder / "progress.csv").is_file())


def find_runs(paths: Iterable[str | Path]) -> list[Run]:
    """Every trial folder at or below ``paths`` (sorted by scenario, variant, seed, path).

    Raises:
        FileNotFoundError: A path does not exist, or holds no trial at all.
    """
    runs = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"{p} does not exist")
        if _is_trial(p):
            found = [p]
        else:
            found = sorted({f.parent for pattern in ("result.json", "progress.csv")
                            for f in p.rglob(pattern) if _is_trial(f.parent)})
        if not found:
            raise FileNotFoundError(f"no Tune trial (result.json / progress.csv) at or below {p}")
        runs += [read_run(f) for f in found]
    return sorted(runs, key=lambda r: (r.scenario, r.variant, r.seed or 0, str(r.path)))
