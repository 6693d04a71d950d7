"""Every key an experiment file may hold, what each accepts, and the legacy keys we refuse.

The tables are the schema: a key that is not in one of them is an error (with the closest
valid key suggested), and a legacy RLlib key names its new-stack replacement. Values are
type-checked here; range checks that :func:`rllib_cohet.config.build_ppo_config` already
makes (beta, comm_radius, error, variant, scenario kwargs, ...) are left to it, so each rule
lives in one place. Pure Python: nothing here imports Ray or torch.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Spec:
    """What one key accepts.

    Attributes:
        kind: The accepted values in words, for error messages ("a number > 0").
        accepts: Whether a (parsed YAML) value is acceptable.
    """

    kind: str
    accepts: Callable[[Any], bool]


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and not math.isnan(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def number(lo: float | None = None, *, open_lo: bool = False, hi: float | None = None) -> Spec:
    """A number (int or float), optionally bounded: ``[lo, hi]`` or ``(lo, hi]``."""
    words = "a number"
    if lo is not None:
        words += f" {'>' if open_lo else '>='} {lo:g}"
    if hi is not None:
        words += f"{' and' if lo is not None else ''} <= {hi:g}"

    def accepts(v: Any) -> bool:
        if not _is_number(v):
            return False
        if lo is not None and (v <= lo if open_lo else v < lo):
            return False
        return hi is None or v <= hi

    return Spec(words, accepts)


def integer(lo: int) -> Spec:
    """An int ``>= lo``."""
    return Spec(f"an integer >= {lo}", lambda v: _is_int(v) and v >= lo)


def optional(spec: Spec) -> Spec:
    """``spec`` or null."""
    return Spec(f"{spec.kind} or null", lambda v: v is None or spec.accepts(v))


def choice(*values: str) -> Spec:
    """One of ``values``."""
    return Spec(f"one of {list(values)}", lambda v: v in values)


def _is_schedule(v: Any) -> bool:
    return (
        isinstance(v, list)
        and len(v) > 0
        and all(
            isinstance(p, list) and len(p) == 2 and _is_int(p[0]) and _is_number(p[1])
            for p in v
        )
    )


def number_or_schedule(base: Spec) -> Spec:
    """``base``, or an RLlib schedule ``[[timestep, value], ...]`` (starting at timestep 0)."""
    return Spec(
        f"{base.kind} or a schedule [[timestep, value], ...]",
        lambda v: base.accepts(v) or (_is_schedule(v) and v[0][0] == 0),
    )


BOOL = Spec("true or false", lambda v: isinstance(v, bool))
TEXT = Spec("a string", lambda v: isinstance(v, str) and v != "")
MAPPING = Spec("a mapping", lambda v: isinstance(v, dict))
PROBABILITY = number(0, hi=1)

#: Experiment keys (besides ``base``, see :mod:`rllib_cohet.experiment.yaml_io`).
EXPERIMENT_KEYS: dict[str, Spec] = {
    "env": TEXT,  # a VMAS scenario name or package.module:ClassName (checked at build)
    "run": TEXT,  # the algorithm; only PPO
    "stop": MAPPING,
    "config": MAPPING,
    "checkpoint_config": MAPPING,
    "cohet": MAPPING,  # this plugin's own settings, see PLUGIN_KEYS
}
REQUIRED_EXPERIMENT_KEYS = ("env", "run")
SUPPORTED_RUN = "PPO"

#: ``config:`` keys passed to ``PPOConfig.training(...)`` (defaults: ``PPO_DEFAULTS``).
TRAINING_KEYS: dict[str, Spec] = {
    "lr": number_or_schedule(number(0, open_lo=True)),
    "gamma": PROBABILITY,
    "lambda_": PROBABILITY,
    "clip_param": number(0, open_lo=True),
    "vf_clip_param": number(0, open_lo=True),
    "vf_loss_coeff": number(0),
    "entropy_coeff": number_or_schedule(number(0)),
    "use_kl_loss": BOOL,
    "kl_coeff": number(0),
    "kl_target": number(0, open_lo=True),
    "use_critic": BOOL,
    "use_gae": BOOL,
    "grad_clip": optional(number(0, open_lo=True)),
    "grad_clip_by": choice("value", "norm", "global_norm"),
    "train_batch_size_per_learner": integer(1),
    "minibatch_size": integer(1),
    "num_epochs": integer(1),
    "shuffle_batch_per_epoch": BOOL,
}

#: ``config:`` keys that are arguments of ``build_ppo_config`` itself (RLlib's names).
RUNNER_KEYS: dict[str, Spec] = {
    "num_env_runners": integer(0),
    "num_envs_per_env_runner": integer(1),
    "seed": optional(integer(0)),
    "num_gpus_per_learner": number(0),
    "num_learners": integer(0),  # data-parallel learners (0: one local learner)
    # 'module.ClassName' of an RLlibCallback subclass (imported by build_ppo_config)
    "callbacks": Spec("a dotted path 'module.ClassName'",
                      lambda v: isinstance(v, str) and "." in v.strip(".")),
}

#: ``config:`` keys passed to ``PPOConfig.fault_tolerance(...)`` (defaults:
#: ``FAULT_TOLERANCE_DEFAULTS``: restart crashed EnvRunners after 5 s).
FAULT_TOLERANCE_KEYS: dict[str, Spec] = {
    "restart_failed_env_runners": BOOL,
    "ignore_env_runner_failures": BOOL,
    "max_num_env_runner_restarts": integer(0),
    "delay_between_env_runner_restarts_s": number(0),
}

CONFIG_KEYS: dict[str, Spec] = {**TRAINING_KEYS, **RUNNER_KEYS, **FAULT_TOLERANCE_KEYS}

#: ``lambda`` is RLlib's own dict spelling (``PPOConfig.to_dict()``, the old tuned
#: examples); ``lambda_`` the ``training()`` argument. Both are accepted, not both at once.
ALIASES: dict[str, str] = {"lambda": "lambda_"}

#: Old-API-stack ``config:`` keys that the new stack ignores -> their new-stack key.
LEGACY_CONFIG_KEYS: dict[str, str] = {
    "num_sgd_iter": "config.num_epochs",
    "sgd_minibatch_size": "config.minibatch_size",
    "train_batch_size": "config.train_batch_size_per_learner (x max(1, num_learners) per "
    "iteration)",
    "num_workers": "config.num_env_runners",
    "num_rollout_workers": "config.num_env_runners",
    "num_envs_per_worker": "config.num_envs_per_env_runner",
    "num_gpus": "config.num_gpus_per_learner",
    "model": "cohet.model_config (the per-agent module's settings)",
    "lr_schedule": "config.lr: [[timestep, value], ...]",
    "entropy_coeff_schedule": "config.entropy_coeff: [[timestep, value], ...]",
    "vf_share_layers": "cohet.model_config (ippo_mlp: vf_share_layers; hetgppo and ippo: critic)",
    "sgd_stepsize": "config.lr",
    "recreate_failed_workers": "config.restart_failed_env_runners",
    "restart_failed_workers": "config.restart_failed_env_runners",
    "ignore_worker_failures": "config.ignore_env_runner_failures",
    "max_num_worker_restarts": "config.max_num_env_runner_restarts",
    "delay_between_worker_restarts_s": "config.delay_between_env_runner_restarts_s",
}

#: ``config:`` keys that are not old-API but are set elsewhere here -> why and what instead.
MANAGED_CONFIG_KEYS: dict[str, str] = {
    "env": "the scenario is the experiment's top-level env: key",
    "env_config": "environment settings go in the cohet: block "
    "(scenario_kwargs, heterogeneity, max_steps, device)",
    "rollout_fragment_length": "build_ppo_config derives it as train_batch_size_per_learner / "
    "(num_env_runners x num_envs_per_env_runner); set those instead",
    "framework": "this plugin is torch-only; remove it",
    "multiagent": "build_ppo_config maps every agent to its own module; remove it",
    "policies": "build_ppo_config maps every agent to its own module; remove it",
    "enable_rl_module_and_learner": "the new API stack is always on here; remove it",
    "enable_env_runner_and_connector_v2": "the new API stack is always on here; remove it",
    "_enable_new_api_stack": "the new API stack is always on here; remove it",
    "api_stack": "the new API stack is always on here; remove it",
    "learner_class": "the variant (cohet.variant) chooses the learner; remove it",
}

#: The plugin block ``cohet:``: what ``build_ppo_config`` takes beyond RLlib's keys.
PLUGIN_KEYS: dict[str, Spec] = {
    "variant": TEXT,  # hetgppo | ippo | ippo_mlp | cohet_team | cohet_self (checked later)
    "policy": optional(TEXT),  # the policy under a cohet_* variant
    # CoHet settings (cohet_* variants only; defaults and ranges: COHET_DEFAULTS)
    "beta": number(),
    "beta_mode": TEXT,  # plain | percent
    "error": TEXT,
    "dynamics_lr": number(),
    "dynamics_hidden": integer(1),
    "dynamics_epochs": optional(integer(1)),
    # [start, stop) inside the scenario observation (checked against its size at build time)
    "dynamics_loss_dims": optional(Spec(
        "a [start, stop) pair of integers",
        lambda v: isinstance(v, list) and len(v) == 2 and all(_is_int(d) for d in v))),
    # one communication radius: the GNN's and CoHet's neighbourhoods (DEFAULT_COMM_RADIUS)
    "comm_radius": optional(number()),
    # env_config (VmasConfig)
    "scenario_kwargs": MAPPING,
    "heterogeneity": Spec(
        "'preset', 'none' or a mapping {trait: value(s)}",
        lambda v: v in ("preset", "none") or isinstance(v, dict),
    ),
    "max_steps": integer(1),
    "device": TEXT,
    # modules and sampling
    "model_config": MAPPING,
    "env_runner": TEXT,  # batched | stock
}

#: Plugin keys that ``build_ppo_config`` takes inside ``cohet=``.
COHET_SETTING_KEYS = ("beta", "beta_mode", "error", "dynamics_lr", "dynamics_hidden",
                      "dynamics_epochs", "dynamics_loss_dims")
#: Plugin keys that go to ``env_config``.
ENV_CONFIG_KEYS = ("scenario_kwargs", "heterogeneity", "max_steps")

LEGACY_PLUGIN_KEYS: dict[str, str] = {
    "scenario": "the scenario is the experiment's top-level env: key",
    "radius": "cohet.comm_radius",
}

#: ``checkpoint_config:`` keys (``ray.tune.CheckpointConfig`` arguments).
CHECKPOINT_KEYS: dict[str, Spec] = {
    "checkpoint_frequency": integer(0),
    "checkpoint_at_end": BOOL,
    "num_to_keep": optional(integer(1)),
    "checkpoint_score_attribute": TEXT,
    "checkpoint_score_order": choice("max", "min"),
}

#: Keys of the old ``tune.run`` experiment spec -> where they live now.
LEGACY_EXPERIMENT_KEYS: dict[str, str] = {
    "checkpoint_freq": "checkpoint_config.checkpoint_frequency (or --checkpoint-freq)",
    "checkpoint_at_end": "checkpoint_config.checkpoint_at_end",
    "keep_checkpoints_num": "checkpoint_config.num_to_keep",
    "checkpoint_score_attr": "checkpoint_config.checkpoint_score_attribute",
    "local_dir": "--storage-path",
    "storage_path": "--storage-path",
    "num_samples": "--num-samples",
}

#: ``stop:`` criteria of the new stack's results (nested metrics use '/', as Tune flattens).
STOP_KEYS: tuple[str, ...] = (
    "training_iteration",
    "time_total_s",
    "num_env_steps_sampled_lifetime",
    "env_runners/num_env_steps_sampled_lifetime",
    "env_runners/num_episodes_lifetime",
    "env_runners/episode_return_mean",
    "env_runners/team_episode_return_mean",
    "env_runners/agent_mean_episode_return_mean",
)
#: Prefixes under which any (nested) metric is a valid stop criterion.
STOP_PREFIXES: tuple[str, ...] = ("env_runners/", "learners/")

LEGACY_STOP_KEYS: dict[str, str] = {
    "timesteps_total": "num_env_steps_sampled_lifetime",
    "episode_reward_mean": "env_runners/episode_return_mean (team return, summed over agents)",
    "episodes_total": "env_runners/num_episodes_lifetime",
    "time_total": "time_total_s",
}
