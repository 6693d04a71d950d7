"""Stage 2: validated :class:`~rllib_cohet.experiment.Experiment` -> ``PPOConfig``.

:func:`build_config` imports RLlib (it does not start Ray) and calls
:func:`rllib_cohet.config.build_ppo_config` with the experiment's settings. Its errors (an
unknown variant, policy or model key, a setting the variant does not use; the scenario, its
kwargs and heterogeneity, checked by building it once) and ``PPOConfig.validate()``'s come
back as :class:`ExperimentError` s prefixed with the file.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rllib_cohet.experiment.errors import ExperimentError
from rllib_cohet.experiment.settings import Experiment

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig


def build_config(exp: Experiment) -> PPOConfig:
    """Builds and validates the ``PPOConfig`` of ``exp`` (imports RLlib; Ray is not started).

    Raises:
        ExperimentError: Any bad setting, prefixed with the file.
    """
    from rllib_cohet.config import build_ppo_config

    try:
        config = build_ppo_config(exp.settings)  # builds the scenario once: kwargs, traits
        config.validate()
    except ExperimentError as e:
        raise ExperimentError(f"{exp.source}: {e}") from None
    except (ValueError, TypeError, KeyError) as e:
        message = " ".join(str(e).split())  # RLlib's messages span lines
        if "total_train_batch_size" in message:
            message += _batch_hint(exp)
        raise ExperimentError(f"{exp.source}: {message}") from None
    return config


def _batch_hint(exp: Experiment) -> str:
    """What to change when RLlib cannot sample the train batch in whole env steps."""
    runner = exp.settings.runner
    step = runner.num_envs_per_env_runner * max(1, runner.num_env_runners)
    return (
        f" (Here rollout_fragment_length is derived: make config.train_batch_size_per_learner "
        f"a multiple of runner.num_envs_per_env_runner x max(1, runner.num_env_runners) "
        f"= {step}.)"
    )
