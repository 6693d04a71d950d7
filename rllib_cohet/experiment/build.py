"""Stage 2: validated :class:`~rllib_cohet.experiment.Experiment` -> ``PPOConfig``.

:func:`build_config` imports RLlib (it does not start Ray) and calls
:func:`rllib_cohet.config.build_ppo_config`, whose own ``ValueError`` s (unknown scenario,
variant or policy, beta < 0, comm_radius <= 0, scenario kwargs, HetGPPO model keys, ...) come
back as :class:`ExperimentError` s prefixed with the file, plus the checks it does not make:
a setting the chosen variant would not use, IPPO model keys, and ``PPOConfig.validate()``.
The scenario (``env:``, its kwargs and the heterogeneity spec) is checked by building it once
inside ``build_ppo_config``.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
from typing import TYPE_CHECKING, Any

from rllib_cohet.experiment import schema
from rllib_cohet.experiment.errors import ExperimentError
from rllib_cohet.experiment.settings import Experiment

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig


def build_config(exp: Experiment) -> PPOConfig:
    """Builds and validates the ``PPOConfig`` of ``exp`` (imports RLlib; Ray is not started).

    Raises:
        ExperimentError: ``build_ppo_config``'s own ``ValueError`` s (prefixed with the file)
            and the checks below.
    """
    from rllib_cohet import config as wiring

    try:
        _check_variant(exp, wiring)
        config = wiring.build_ppo_config(**exp.build_kwargs())
        _check_env_and_model(exp, config)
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
    from rllib_cohet.config import build_ppo_config

    defaults = inspect.signature(build_ppo_config).parameters
    envs = exp.config.get("num_envs_per_env_runner", defaults["num_envs_per_env_runner"].default)
    runners = exp.config.get("num_env_runners", defaults["num_env_runners"].default)
    step = envs * max(1, runners)
    return (
        f" (Here rollout_fragment_length is derived: make config.train_batch_size_per_learner "
        f"a multiple of num_envs_per_env_runner x max(1, num_env_runners) = {step}.)"
    )


def _check_variant(exp: Experiment, wiring: Any) -> None:
    """A known variant, and no plugin setting the variant would not use."""
    default = inspect.signature(wiring.build_ppo_config).parameters["variant"].default
    variant = exp.variant or default
    if variant not in wiring.VARIANTS:
        match = difflib.get_close_matches(variant, wiring.VARIANTS, n=1)
        hint = f"did you mean {match[0]!r}? " if match else ""
        raise ExperimentError(
            f"cohet.variant {variant!r} is not a variant; {hint}valid: {list(wiring.VARIANTS)}"
        )
    if variant in wiring.INTRINSIC:
        return
    given = [k for k in (*schema.COHET_SETTING_KEYS, "policy") if k in exp.plugin]
    if given:
        raise ExperimentError(
            f"cohet.{given[0]} only applies to the CoHet variants "
            f"{list(wiring.INTRINSIC)}, not to variant {variant!r}; remove it"
        )
    if not wiring.POLICIES[variant].communicates and exp.plugin.get("comm_radius") is not None:
        raise ExperimentError(
            f"cohet.comm_radius has no effect with variant {variant!r} (its agents do not "
            f"communicate); remove it"
        )


def _check_env_and_model(exp: Experiment, config: PPOConfig) -> None:
    """What build_ppo_config leaves to env construction or to RLlib's module."""
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    default_module = config.get_default_rl_module_spec().module_class
    specs = config.rl_module_spec.rl_module_specs.values()
    if any(s.module_class is default_module for s in specs):  # RLlib's own PPO module (ippo)
        valid = [f.name for f in dataclasses.fields(DefaultModelConfig)]
        for key in exp.plugin.get("model_config", {}):
            if key not in valid:
                match = difflib.get_close_matches(key, valid, n=1)
                hint = f"did you mean {match[0]!r}?" if match else f"valid: {valid}"
                raise ExperimentError(
                    f"unknown key cohet.model_config.{key} for RLlib's default PPO module "
                    f"(DefaultModelConfig); {hint}"
                )
