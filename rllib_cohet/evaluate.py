"""``rllib evaluate``: deterministic rollouts of a trained checkpoint; returns per agent and team;
with ``--out``, runs' held-out evaluations and absolute metric as marl-eval JSON.

The algorithm is restored with ``Algorithm.from_checkpoint`` (its stored config: scenario,
heterogeneity, episode length, variant) and sampled with its own local EnvRunner, actions
from ``forward_inference`` (``explore=False``: the policy's mean action). Returns are the
extrinsic rewards summed over each episode (CoHet's intrinsic reward never reaches the
EnvRunner), reported as mean +- std (population std) over the episodes.

marl-eval results (:func:`write_results`): the evaluations logged during training
(``evaluation/env_runners/episode_returns`` of each evaluated iteration in ``result.json``,
see :class:`~rllib_cohet.settings.EvaluationSettings`) become ``step_<k>``; the absolute
metric (Gorsane et al., NeurIPS 2022) is ``absolute_episodes`` deterministic episodes of the
best checkpoint by mean evaluation return, in one batched rollout on the evaluation seed
(``absolute_metrics``); the final checkpoint's go to a companion file ``<out>_final.json``.

Checkpoints are pickles: restore only checkpoints from trusted sources.
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rllib_cohet.evaluation.marl_eval_layout import EvalRun, EvalStep, seed_key, write_marl_eval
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
    needs none of the remote ones, only a local runner that samples (and no evaluation
    runner: ``evaluation_interval`` is turned off). The stored config is read from the
    checkpoint's constructor arguments (the file ``from_checkpoint`` reads).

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
    if num_envs is not None:  # no train batch is sampled: no fragment length to match
        runners.update(num_envs_per_env_runner=num_envs, rollout_fragment_length="auto")
    if isinstance(config, AlgorithmConfig):
        config = config.copy(copy_frozen=False).env_runners(**runners)
        config.evaluation_interval = None
        if env_config is not None:
            config.environment(env_config=env_config(dict(config.env_config)))
        cpu = on_this_machine(config.to_dict())
        if cpu:
            config.environment(env_config=cpu["env_config"]).learners(
                num_gpus_per_learner=0).env_runners(num_gpus_per_env_runner=0)
    elif isinstance(config, dict):
        config = {**config, **runners, "evaluation_interval": None}
        if env_config is not None:
            config["env_config"] = env_config(dict(config.get("env_config") or {}))
        config = {**config, **on_this_machine(config)}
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


# ---------------------------------------------------------------- marl-eval results

#: marl-eval's env name of every run here.
MARL_EVAL_ENV = "vmas"
#: The metric written: the episode's team return (extrinsic rewards summed over agents,
#: RLlib's ``episode_return``), one value per evaluation episode.
RETURN_METRIC = "return"
#: The file ``rllib train`` writes in each trial folder with ``evaluation.write_json: true``.
TRIAL_RESULTS_FILE = "marl_eval.json"


@dataclass(frozen=True)
class TrialEvaluations:
    """What training logged about one trial's evaluations, read from its folder.

    Attributes:
        path: The trial folder.
        task: The scenario.
        algorithm: The variant (or the ``--name`` given).
        seed: The training seed (``config.seed``), else the trial folder's name.
        settings: The trial's ``evaluation:`` settings (``EvaluationSettings``).
        env_config: The evaluation env's ``env_config`` (its seed: the evaluation seed).
        steps: ``(training_iteration, env steps sampled, per-episode team returns)`` of each
            evaluation, in order.
        checkpoints: Checkpoint folder -> the training iteration it was saved at.
    """

    path: Path
    task: str
    algorithm: str
    seed: int | str
    settings: object
    env_config: dict
    steps: tuple[tuple[int, int, tuple[float, ...]], ...]
    checkpoints: dict[Path, int]

    def best_checkpoint(self) -> Path:
        """The checkpoint with the highest mean evaluation return at its iteration (the
        later of equals); the final checkpoint when none was saved at an evaluation."""
        mean = {it: float(np.mean(r)) for it, _, r in self.steps}
        scored = [(mean[it], it, p) for p, it in self.checkpoints.items() if it in mean]
        return max(scored)[2] if scored else self.final_checkpoint()

    def final_checkpoint(self) -> Path:
        """The checkpoint of the last iteration saved."""
        return max(self.checkpoints.items(), key=lambda kv: (kv[1], kv[0].name))[0]


def read_trial_evaluations(trial: Path, name: str | None = None) -> TrialEvaluations:
    """One trial's evaluations from ``result.json`` and ``params.json`` (no Ray).

    Raises:
        ExperimentError: The trial has no evaluation results or no checkpoint.
    """
    from rllib_cohet.envs.vmas_env_runner import EPISODE_RETURNS
    from rllib_cohet.settings import EvaluationSettings

    params = json.loads((trial / "params.json").read_text())
    info = (params.get("learner_config_dict") or {}).get("rllib_cohet") or {}
    rows: dict[int, dict] = {}  # a resumed trial's redone iteration: its later row
    for line in (trial / "result.json").read_text().splitlines():
        if line.strip():
            row = json.loads(line)
            rows[int(row.get("training_iteration", 0))] = row
    # RLlib carries the last evaluation's results into the iterations after it that do not
    # evaluate (the same episode returns again): only iterations k * interval evaluated
    interval = int((info.get("evaluation") or {}).get("interval") or 1)
    steps = tuple(
        (it, int(row.get("num_env_steps_sampled_lifetime", 0)),
         tuple(float(v) for v in row["evaluation"]["env_runners"][EPISODE_RETURNS]))
        for it, row in sorted(rows.items())
        if it % interval == 0
        and EPISODE_RETURNS in ((row.get("evaluation") or {}).get("env_runners") or {}))
    if "evaluation" not in info or not steps:
        raise ExperimentError(
            f"evaluate: {trial / 'result.json'} has no evaluation results "
            f"(evaluation/env_runners/{EPISODE_RETURNS}); train with evaluation.interval >= 1")
    checkpoints = {}
    for p in trial.glob("checkpoint_*"):
        state = p / "rllib_checkpoint.json"
        iteration = _checkpoint_iteration(p)
        if state.is_file() and iteration is not None:
            checkpoints[p] = iteration
    if not checkpoints:
        raise ExperimentError(f"evaluate: no checkpoint in {trial} for the absolute metric; "
                              "train with checkpoint_config.checkpoint_at_end: true")
    seed = params.get("seed")
    return TrialEvaluations(
        path=trial, task=(params.get("env_config") or {}).get("scenario", "?"),
        algorithm=name or info.get("variant", "?"),
        seed=seed if isinstance(seed, int) else trial.name,
        settings=EvaluationSettings(**info["evaluation"]),
        env_config=dict((params.get("evaluation_config") or {}).get("env_config")
                        or params.get("env_config") or {}),
        steps=steps, checkpoints=checkpoints)


def _checkpoint_iteration(checkpoint: Path) -> int | None:
    """The training iteration ``checkpoint`` was saved at (its ``algorithm_state.pkl``'s
    ``training_iteration``; a pickle: trusted checkpoints only)."""
    state = checkpoint / "algorithm_state.pkl"
    if not state.is_file():
        return None
    with open(state, "rb") as f:
        iteration = pickle.load(f).get("training_iteration")
    return int(iteration) if iteration is not None else None


def absolute_returns(checkpoint: Path, episodes: int, env_config: dict,
                     deterministic: bool = True) -> list[float]:
    """Per-episode team returns of ``episodes`` episodes of ``checkpoint`` (Ray initialised).

    One batched rollout: a local EnvRunner with one sub-env per episode on the evaluation
    env (``env_config``: its seed), actions deterministic unless ``deterministic`` is false.
    """
    from rllib_cohet.envs.vmas_env_runner import EPISODE_RETURNS

    algo = restore_for_rollouts(checkpoint, num_envs=episodes,
                                env_config=lambda _stored: env_config)
    try:
        runner = algo.env_runner
        runner.sample(num_episodes=episodes, explore=not deterministic)
        return [float(v) for v in runner.metrics.peek(EPISODE_RETURNS)]
    finally:
        algo.stop()


@dataclass(frozen=True)
class RunResults:
    """A trial's marl-eval entries and which checkpoints gave the absolute metrics.

    Attributes:
        best: The run with ``absolute_metrics`` from the best checkpoint (by evaluation
            return): the absolute metric of Gorsane et al. (2022).
        final: The same run with ``absolute_metrics`` from the final checkpoint.
        best_checkpoint, final_checkpoint: The checkpoints evaluated.
    """

    best: EvalRun
    final: EvalRun
    best_checkpoint: Path
    final_checkpoint: Path


def trial_results(trial: TrialEvaluations) -> RunResults:
    """The absolute metrics of ``trial`` (best and final checkpoint; once if the same) with
    ``settings.absolute`` episodes, and its evaluations, as marl-eval runs."""
    ev = trial.settings
    best, final = trial.best_checkpoint(), trial.final_checkpoint()
    absolute = {p: absolute_returns(p, ev.absolute, trial.env_config, ev.deterministic)
                for p in dict.fromkeys((best, final))}
    steps = [EvalStep(count, {RETURN_METRIC: list(r)}) for _, count, r in trial.steps]

    def run(checkpoint: Path) -> EvalRun:
        return EvalRun(MARL_EVAL_ENV, trial.task, trial.algorithm, trial.seed, steps,
                       {RETURN_METRIC: absolute[checkpoint]})

    return RunResults(run(best), run(final), best, final)


def final_path(out: Path) -> Path:
    """The companion file of ``out`` with the final checkpoint's absolute metrics."""
    return out.with_name(f"{out.stem}_final{out.suffix}")


def check_results_out(out: str | Path) -> Path:
    """``--out`` checked before anything runs: a ``.json`` file in an existing folder."""
    out = Path(out)
    if out.suffix != ".json":
        raise ExperimentError(f"--out {out}: the results file must end in .json "
                              "(marl-eval's JSON layout)")
    if not out.parent.resolve().is_dir():
        raise ExperimentError(f"--out {out}: folder {out.parent} does not exist")
    if out.is_dir():
        raise ExperimentError(f"--out {out} is a folder; give a .json file")
    return out


def collect_trials(paths: Sequence[str | Path],
                   names: Sequence[str] = ()) -> list[TrialEvaluations]:
    """Every trial at or below ``paths`` with its evaluations (no Ray); ``names[k]`` (when
    given, one per path) replaces the variant as the algorithm of the trials below
    ``paths[k]``.

    Raises:
        ExperimentError: A path with no trial, a trial without evaluations or checkpoints,
            a ``--name`` count that is not one per path, or two trials with the same
            (task, algorithm, seed).
    """
    from rllib_cohet.runs import find_runs

    if names and len(names) != len(paths):
        raise ExperimentError(f"--name given {len(names)} time(s) for {len(paths)} run "
                              "path(s); give one --name per path, or none")
    trials = []
    for k, path in enumerate(paths):
        try:
            runs = find_runs([path])
        except FileNotFoundError as e:
            raise ExperimentError(f"evaluate: {e}") from None
        trials += [read_trial_evaluations(r.path, names[k] if names else None) for r in runs]
    seen: dict[tuple, Path] = {}
    for t in trials:
        key = (t.task, t.algorithm, seed_key(t.seed))
        if key in seen:
            raise ExperimentError(
                f"evaluate: {seen[key]} and {t.path} are both {'/'.join(key)}; give them "
                "their own --name (one per path)")
        seen[key] = t.path
    return trials


def write_results(trials: Sequence[TrialEvaluations], out: str | Path) -> list[RunResults]:
    """Computes every trial's absolute metrics (Ray initialised) and writes ``out`` (the best
    checkpoints' absolute metrics) and ``<out>_final.json`` (the final checkpoints')."""
    out = Path(out)
    results = [trial_results(t) for t in trials]
    write_marl_eval([r.best for r in results], out)
    write_marl_eval([r.final for r in results], final_path(out))
    return results


def summary(result: RunResults) -> str:
    """One line per run: evaluations logged and both absolute metrics (mean +- std)."""
    def stats(run: EvalRun) -> str:
        r = np.asarray(run.absolute[RETURN_METRIC])
        return f"{r.mean():.4f} +- {r.std():.4f} ({len(r)} episodes)"

    b = result.best
    return (f"{b.env}/{b.task}/{b.algorithm}/{b.seed_key}: {len(b.steps)} evaluation(s); "
            f"absolute metric (best, {result.best_checkpoint.name}) return {stats(b)}; "
            f"final ({result.final_checkpoint.name}) {stats(result.final)}")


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
