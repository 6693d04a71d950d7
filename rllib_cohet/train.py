"""``rllib train``: one validated experiment through Ray Tune.

Tune gives every run its outputs under ``<storage_path>/<experiment name>/<trial>/``:
``progress.csv``, ``result.json``, TensorBoard event files and ``checkpoint_*`` folders
(RLlib checkpoints; ``rllib evaluate`` takes one). One line per training iteration is
printed by :class:`IterationLine`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ray import tune

from rllib_cohet.experiment import Experiment
from rllib_cohet.progress import RunsProgress, train_progress
from rllib_cohet.runs import INTRINSIC_REWARD
from rllib_cohet.settings import ExperimentError

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune import ResultGrid

class IterationLine(tune.Callback):
    """Prints one line per trial result: iteration, env steps, returns, mean r_int, ETA.

    With a budget among the stop criteria (iterations, env steps, episodes, seconds) the
    iteration or env-step count shows ``i/N`` and the line ends with the ETA
    (:func:`rllib_cohet.progress.train_progress`), e.g.
    ``[run_1] iter   12/1000  env_steps     72000  ...  6.1s  ETA 1h41m``.

    Args:
        stop: The trials' Tune stop criteria.
    """

    def __init__(self, stop: dict[str, Any] | None = None) -> None:
        self.stop = dict(stop or {})

    def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict, **info):
        progress = train_progress(self.stop, result)
        runners = result.get("env_runners", {})
        team = runners.get("team_episode_return_mean", math.nan)
        agent = runners.get("agent_mean_episode_return_mean", math.nan)
        returns = (
            f"team_return {team:9.3f}  agent_return {agent:8.3f}"
            if team == team
            else "(no episode ended this iteration)"
        )
        r_int = [
            m[INTRINSIC_REWARD]
            for m in result.get("learners", {}).values()
            if isinstance(m, dict) and INTRINSIC_REWARD in m
        ]
        r_int_text = f"  r_int {sum(r_int) / len(r_int):8.4f}" if r_int else ""
        steps = int(runners.get("num_env_steps_sampled_lifetime", 0))
        others = "".join(f"  {label} {progress.done[label]:.0f}{progress.of(label)}"
                         for label in progress.totals if label not in ("iter", "env_steps"))
        eta = f"  {progress.eta()}" if progress.totals else ""
        print(
            f"[{trial}] iter {result.get('training_iteration', 0):4d}{progress.of('iter')}  "
            f"env_steps {steps:9d}{progress.of('env_steps')}  {returns}{r_int_text}  "
            f"{result.get('time_this_iter_s', 0.0):6.1f}s{others}{eta}",
            flush=True,
        )


class TrialsDone(tune.Callback):
    """Prints ``trials 3/12 done, ETA 41m05s`` each time a trial ends (finished or errored).

    Args:
        total: Trials in the experiment (a resumed one counts the trials it restores as
            finished already).
    """

    def __init__(self, total: int) -> None:
        self.total = total
        self.progress = RunsProgress(total, label="trials")

    def setup(self, **info) -> None:
        self.progress = RunsProgress(self.total, label="trials")  # the clock starts at fit()

    def on_trial_start(self, iteration: int, trials: list, trial: Any, **info) -> None:
        if self.progress.done_here == 0:  # a resumed experiment: its finished trials count
            self.progress.done = sum(t.status in ("TERMINATED", "ERROR") for t in trials)

    def _ended(self, trial: Any) -> None:
        print(f"[{trial}] ended: {self.progress.finished()}", flush=True)

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info) -> None:
        self._ended(trial)

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info) -> None:
        self._ended(trial)


def ppo_trainable() -> type:
    """RLlib's ``PPO`` Algorithm class, the trainable Tune is given.

    Tune is given the class, not the name ``"PPO"``: to look a name up, Tune imports every
    RLlib algorithm (``ray.rllib._register_all``), and importing DreamerV3 makes and resets a
    gymnasium CartPole, whose Box-precision and observation-space warnings then print at the
    start of every run as if they were about our environment.
    """
    from ray.rllib.algorithms.ppo import PPO

    return PPO


def param_space(config: PPOConfig, exp: Experiment, num_samples: int) -> dict[str, Any]:
    """The PPOConfig as Tune's param space; ``num_samples`` > 1 with a seed -> seeds s .. s+N-1.

    Tune's samples of a fixed config would be identical runs; repeating an experiment is
    meant to repeat it over seeds (the paper: 4 seeds), so a configured seed becomes a grid.
    """
    space = config.to_dict()
    seed = exp.settings.runner.seed
    if num_samples > 1 and seed is not None:
        space["seed"] = tune.grid_search([seed + k for k in range(num_samples)])
    return space


def experiment_dir(exp: Experiment, storage_path: str, *, resume: bool = False) -> Path:
    """``<storage_path>/<exp.name>``, absolute; with ``resume`` it must hold a Tune experiment.

    Needs no Ray, so ``--resume`` of a missing experiment fails before Ray starts.
    """
    path = Path(storage_path).expanduser().resolve() / exp.name
    if resume and not tune.Tuner.can_restore(str(path)):
        raise ExperimentError(
            f"--resume: no Tune experiment to resume at {path} (run it without --resume)"
        )
    return path


def run_experiment(
    exp: Experiment,
    config: PPOConfig,
    *,
    storage_path: str,
    num_samples: int = 1,
    resume: bool = False,
    verbose: int = 0,
) -> ResultGrid:
    """Runs (or resumes) ``exp`` with Tune; Ray must be initialised.

    Args:
        exp: The validated experiment (name, stop, checkpoint settings).
        config: Its built ``PPOConfig``.
        storage_path: Folder that holds ``<exp.name>/``.
        num_samples: Trials (seed replicates when ``runner.seed`` is set).
        resume: Restore the experiment in ``<storage_path>/<exp.name>`` (unfinished and
            errored trials continue from their last checkpoint, with the settings the
            experiment was started with; ``config``, ``num_samples`` and ``exp.stop`` are
            not applied).
        verbose: Tune's own console output (0: only :class:`IterationLine`; 1: status
            tables; 2: also each result).
    """
    exp_dir = experiment_dir(exp, storage_path, resume=resume)
    storage = str(exp_dir.parent)
    if resume:
        # The experiment continues exactly as it was started (Tune restores its param space,
        # stop criteria and checkpoint settings from <exp_dir>/tuner.pkl).
        tuner = tune.Tuner.restore(str(exp_dir), trainable=ppo_trainable(),
                                   resume_errored=True)
    else:
        space = param_space(config, exp, num_samples)
        seeded = num_samples > 1 and exp.settings.runner.seed is not None
        tuner = tune.Tuner(
            ppo_trainable(),
            param_space=space,
            tune_config=tune.TuneConfig(
                num_samples=1 if seeded else num_samples,
                trial_name_creator=lambda trial: f"{exp.name}_{trial.trial_id}",
                trial_dirname_creator=lambda trial: f"{exp.name}_{trial.trial_id}",
            ),
            run_config=tune.RunConfig(
                name=exp.name,
                storage_path=storage,
                stop=exp.stop or None,
                checkpoint_config=tune.CheckpointConfig(**exp.checkpoint),
                failure_config=tune.FailureConfig(
                    max_failures=exp.settings.fault_tolerance.max_trial_failures),
                callbacks=[IterationLine(exp.stop)],
                verbose=verbose,
            ),
        )
    return tuner.fit()
