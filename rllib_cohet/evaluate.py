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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rllib_cohet.experiment import ExperimentError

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
        snd: System Neural Diversity on the episodes' states (:func:`team_snd`; ``nan``
            for a module without the joint HetGPPO forward).
    """

    checkpoint: Path
    scenario: str
    agent_returns: dict[str, list[float]]
    snd: float = float("nan")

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
        lines.append(f"  SND (System Neural Diversity) {self.snd:.4f}")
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
        snd, _ = team_snd(runner.module, done)
        return Evaluation(path, algo.config.env_config.get("scenario", "?"), returns, snd)
    finally:
        algo.stop()


def stored_config(path: Path) -> Any:
    """The config a checkpoint was built with (its constructor arguments, the file
    ``from_checkpoint`` reads; imports RLlib, does not start Ray)."""
    from ray.rllib.algorithms.algorithm import Algorithm

    with open(path / Algorithm.CLASS_AND_CTOR_ARGS_FILE_NAME, "rb") as f:
        args, kwargs = pickle.load(f)["ctor_args_and_kwargs"]
    return kwargs.get("config", args[0] if args else None)


def restore_for_rollouts(path: Path, num_envs: int | None = None,
                         env_config: Callable[[dict], dict] | None = None) -> Algorithm:
    """``Algorithm.from_checkpoint`` with the stored config changed to ``num_env_runners=0``.

    A run trained with remote EnvRunners has a local EnvRunner without an env; evaluating
    needs none of the remote ones, only a local runner that samples. The stored config is
    read from the checkpoint's constructor arguments (the file ``from_checkpoint`` reads).

    Args:
        path: The checkpoint folder.
        num_envs: Sub-envs of the local runner (default: as trained).
        env_config: Maps the stored ``env_config`` to the one to evaluate on (default: as
            trained; ``rllib evaluate --shift`` changes scenario kwargs).
    """
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.rllib.algorithms.algorithm_config import AlgorithmConfig

    config = stored_config(path)
    runners = {"num_env_runners": 0}
    if num_envs is not None:
        runners["num_envs_per_env_runner"] = num_envs
    if isinstance(config, AlgorithmConfig):
        config = config.copy(copy_frozen=False).env_runners(**runners)
        if env_config is not None:
            config.environment(env_config=env_config(dict(config.env_config)))
    elif isinstance(config, dict):
        config = {**config, **runners}
        if env_config is not None:
            config["env_config"] = env_config(dict(config.get("env_config") or {}))
    else:
        return Algorithm.from_checkpoint(str(path))
    return Algorithm.from_checkpoint(str(path), config=config)


def team_snd(module: Any, episodes: list, max_states: int = 512) -> tuple[float, list]:
    """SND of a HetGPPO/IPPO team on the states of ``episodes`` (``nan`` for other modules).

    The states are the episodes' observations (every agent's, aligned by timestep), at
    most ``max_states`` of them evenly spaced; the samples follow the swap rule of
    :func:`rllib_cohet.diversity.hetgppo_action_samples`.

    Returns:
        ``(SND, per-pair matrix as nested lists)``.
    """
    import torch

    from rllib_cohet.diversity import hetgppo_action_samples, snd_matrix
    from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule

    if not isinstance(module, HetGPPOMultiRLModule) or not episodes:
        return float("nan"), []
    ids = module.agent_ids
    obs = np.concatenate([
        np.stack([np.asarray(ep.agent_episodes[aid].get_observations())[:-1] for aid in ids],
                 axis=1) for ep in episodes])
    if len(obs) > max_states:
        obs = obs[np.linspace(0, len(obs) - 1, max_states).astype(int)]
    device = next(module[ids[0]].parameters()).device
    with torch.no_grad():
        x = torch.as_tensor(obs, dtype=torch.float32, device=device)
        matrix = snd_matrix(*hetgppo_action_samples(module, x))
    n = len(ids)
    snd = float(matrix[torch.triu_indices(n, n, 1).unbind(0)].mean()) if n > 1 else 0.0
    return snd, matrix.cpu().tolist()
