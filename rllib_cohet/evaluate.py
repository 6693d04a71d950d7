"""``rllib evaluate``: deterministic rollouts of a trained checkpoint; returns per agent and team.

The algorithm is restored with ``Algorithm.from_checkpoint`` (its stored config: scenario,
heterogeneity, episode length, variant) and sampled with its own local EnvRunner, actions
from ``forward_inference`` (``explore=False``: the policy's mean action). Returns are the
extrinsic rewards summed over each episode (CoHet's intrinsic reward never reaches the
EnvRunner), reported as mean +- std (population std) over the episodes.

Checkpoints are pickles: restore only checkpoints from trusted sources.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rllib_cohet.settings import ExperimentError

if TYPE_CHECKING:
    from ray.rllib.algorithms.algorithm import Algorithm

#: The file that marks an RLlib checkpoint folder.
CHECKPOINT_MARKER = "rllib_checkpoint.json"


@dataclass
class Evaluation:
    """Episode returns of a deterministic evaluation.

    Attributes:
        checkpoint: The checkpoint folder evaluated.
        scenario: The scenario it was trained (and evaluated) on.
        agent_returns: ``{agent_id: [return of episode 0, ...]}``.
    """

    checkpoint: Path
    scenario: str
    agent_returns: dict[str, list[float]]

    @property
    def team_returns(self) -> np.ndarray:
        """Per-episode team return: the sum over agents (RLlib's ``episode_return``)."""
        return np.sum([r for r in self.agent_returns.values()], axis=0)

    def report(self) -> str:
        """The evaluation as a small table: agents, team (sum) and agent mean."""
        n_eps = len(self.team_returns)
        rows = [(aid, np.asarray(r)) for aid, r in self.agent_returns.items()]
        rows.append(("team (sum)", self.team_returns))
        rows.append(("agent mean", self.team_returns / len(self.agent_returns)))
        lines = [
            f"evaluate {self.checkpoint}",
            f"scenario {self.scenario}, {n_eps} episodes, deterministic (explore=False)",
        ]
        lines += [f"  {name:<12s} return {r.mean():10.4f} +- {r.std():.4f}" for name, r in rows]
        return "\n".join(lines)


def find_checkpoint(path: str | Path) -> Path:
    """``path`` itself if it is a checkpoint, else the newest checkpoint below it.

    A trial or experiment folder works too (``results/smoke``): the most recently written
    ``checkpoint_*`` below it is taken.
    """
    path = Path(path).expanduser().resolve()
    if (path / CHECKPOINT_MARKER).is_file():
        return path
    if not path.exists():
        raise ExperimentError(f"evaluate: {path} does not exist")
    found = [p.parent for p in path.rglob(CHECKPOINT_MARKER)]
    if not found:
        raise ExperimentError(f"evaluate: no RLlib checkpoint ({CHECKPOINT_MARKER}) in {path}")
    return max(found, key=lambda p: (p / CHECKPOINT_MARKER).stat().st_mtime)


def evaluate(checkpoint: str | Path, episodes: int = 10) -> Evaluation:
    """Restores ``checkpoint`` and runs ``episodes`` deterministic episodes (Ray initialised).

    The EnvRunner steps all its sub-envs together, so it may finish more episodes than
    asked for; the first ``episodes`` of them are reported.
    """
    path = find_checkpoint(checkpoint)
    algo = restore_for_rollouts(path)
    try:
        runner = algo.env_runner
        done: list = []
        while len(done) < episodes:
            done += runner.sample(num_episodes=episodes - len(done), explore=False)
        done = done[:episodes]
        agent_ids = sorted(done[0].agent_episodes)
        returns = {
            aid: [float(ep.agent_episodes[aid].get_return()) for ep in done] for aid in agent_ids
        }
        return Evaluation(path, algo.config.env_config.get("scenario", "?"), returns)
    finally:
        algo.stop()


def restore_for_rollouts(path: Path, num_envs: int | None = None) -> Algorithm:
    """``Algorithm.from_checkpoint`` with the stored config changed to ``num_env_runners=0``.

    A run trained with remote EnvRunners has a local EnvRunner without an env; evaluating
    needs none of the remote ones, only a local runner that samples. The stored config is
    read from the checkpoint's constructor arguments (the file ``from_checkpoint`` reads).

    Args:
        path: The checkpoint folder.
        num_envs: Sub-envs of the local runner (default: as trained).
    """
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.rllib.algorithms.algorithm_config import AlgorithmConfig

    with open(path / Algorithm.CLASS_AND_CTOR_ARGS_FILE_NAME, "rb") as f:
        args, kwargs = pickle.load(f)["ctor_args_and_kwargs"]
    config = kwargs.get("config", args[0] if args else None)
    runners = {"num_env_runners": 0}
    if num_envs is not None:
        runners["num_envs_per_env_runner"] = num_envs
    if isinstance(config, AlgorithmConfig):
        config = config.copy(copy_frozen=False).env_runners(**runners)
        cpu = on_this_machine(config.to_dict())
        if cpu:
            config.environment(env_config=cpu["env_config"]).learners(
                num_gpus_per_learner=0).env_runners(num_gpus_per_env_runner=0)
    elif isinstance(config, dict):
        config = {**config, **runners, **on_this_machine(config)}
    else:
        return Algorithm.from_checkpoint(str(path))
    return Algorithm.from_checkpoint(str(path), config=config)


def on_this_machine(config: dict) -> dict:
    """The stored settings a CUDA-trained run needs changed on a machine without CUDA.

    ``environment.device`` (``env_config["device"]``) becomes ``cpu`` and the GPU shares
    (``num_gpus_per_learner``, ``num_gpus_per_env_runner``) 0, said on one stderr line;
    ``{}`` where nothing needs changing (this machine has CUDA, or the run used none).
    """
    import sys

    import torch

    if torch.cuda.is_available():
        return {}
    env_config = dict(config.get("env_config") or {})
    trained = {"environment.device": env_config.get("device", "cpu"),
               "runner.num_gpus_per_learner": config.get("num_gpus_per_learner", 0),
               "runner.num_gpus_per_env_runner": config.get("num_gpus_per_env_runner", 0)}
    changed = {k: v for k, v in trained.items()
               if (k == "environment.device" and str(v) != "cpu")
               or (k != "environment.device" and v)}
    if not changed:
        return {}
    now = ", ".join(f"{k}={'cpu' if k == 'environment.device' else 0}" for k in changed)
    was = ", ".join(f"{k}={v}" for k, v in changed.items())
    print(f"rllib: note: this machine has no CUDA device; restoring with {now} (trained "
          f"with {was})", file=sys.stderr, flush=True)
    if "environment.device" in changed:
        env_config["device"] = "cpu"
    return {"env_config": env_config, "num_gpus_per_learner": 0, "num_gpus_per_env_runner": 0}
