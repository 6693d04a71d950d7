"""The shape of an experiment file around its settings sections, and the keys we refuse.

The settings sections (``environment:``, ``policy:``, ``intrinsic:``, ``runner:``,
``fault_tolerance:``, ``config:``) are the classes of :mod:`rllib_cohet.settings`, which
hold their keys, defaults and accepted values. Here: the experiment's own keys, Tune's
``checkpoint_config:`` and ``stop:``, legacy RLlib keys (each naming its new-stack
replacement), and the keys of this project's old file layout (:func:`old_layout_key`), each
refused with its new name.
Pure Python: nothing here imports Ray or torch.
"""

from __future__ import annotations

from rllib_cohet.settings import (
    BOOL,
    MAPPING,
    TEXT,
    EnvSettings,
    FaultToleranceSettings,
    IntrinsicSettings,
    PolicySettings,
    RunnerSettings,
    RunSettings,
    Spec,
    choice,
    integer,
    number,
    optional,
)

__all__ = ["Spec", "number"]

#: Experiment keys (besides ``base``, see :mod:`rllib_cohet.experiment.yaml_io`).
EXPERIMENT_KEYS: dict[str, Spec] = {
    "env": TEXT,  # a VMAS scenario name or package.module:ClassName (checked at build)
    "run": TEXT,  # the algorithm; only PPO
    "variant": TEXT,  # hetgppo | ippo | cohet_team | cohet_self (checked where it is built)
    "stop": MAPPING,
    "checkpoint_config": MAPPING,
    **{section.SECTION: MAPPING for section in RunSettings.SECTIONS.values()},
}
REQUIRED_EXPERIMENT_KEYS = ("env", "run")
SUPPORTED_RUN = "PPO"

#: The block older files of this project held the plugin's settings in.
OLD_PLUGIN_BLOCK = "cohet"


def old_layout_key(block: str, key: str) -> str | None:
    """Where a key of this project's old file layout lives now, ``None`` if it is not one.

    The old layout had the plugin's settings in a ``cohet:`` block (``cohet.beta`` is now
    ``intrinsic.beta``) and the runner's and fault tolerance's keys in ``config:``
    (``config.seed`` is now ``runner.seed``). Such a file is refused with the new key's name
    (:func:`rllib_cohet.experiment.loading.load_experiment`), not moved silently.
    """
    if block == OLD_PLUGIN_BLOCK:
        if key in ("variant", "policy"):
            return {"variant": "variant", "policy": "policy.name"}[key]
        for section in (EnvSettings, IntrinsicSettings, PolicySettings, RunnerSettings):
            if key in section.specs():
                return f"{section.SECTION}.{key}"
    if block == "config":
        for section in (RunnerSettings, FaultToleranceSettings):
            if key in section.specs():
                return f"{section.SECTION}.{key}"
    return None


#: ``lambda`` is RLlib's own dict spelling (``PPOConfig.to_dict()``, the old tuned
#: examples); ``lambda_`` the ``training()`` argument. Both are accepted, not both at once.
ALIASES: dict[str, str] = {"lambda": "lambda_"}

#: Old-API-stack ``config:`` keys that the new stack ignores -> their new-stack key.
LEGACY_CONFIG_KEYS: dict[str, str] = {
    "num_sgd_iter": "config.num_epochs",
    "sgd_minibatch_size": "config.minibatch_size",
    "train_batch_size": "config.train_batch_size_per_learner (one local learner: same number)",
    "num_workers": "runner.num_env_runners",
    "num_rollout_workers": "runner.num_env_runners",
    "num_envs_per_worker": "runner.num_envs_per_env_runner",
    "num_gpus": "runner.num_gpus_per_learner",
    "num_gpus_per_worker": "runner.num_gpus_per_env_runner",
    "model": "policy.model_config (the per-agent module's settings)",
    "lr_schedule": "config.lr: [[timestep, value], ...]",
    "entropy_coeff_schedule": "config.entropy_coeff: [[timestep, value], ...]",
    "vf_share_layers": "policy.model_config (ippo: vf_share_layers; hetgppo has its own critic)",
    "sgd_stepsize": "config.lr",
    "recreate_failed_workers": "fault_tolerance.restart_failed_env_runners",
    "restart_failed_workers": "fault_tolerance.restart_failed_env_runners",
    "ignore_worker_failures": "fault_tolerance.ignore_env_runner_failures",
    "max_num_worker_restarts": "fault_tolerance.max_num_env_runner_restarts",
    "delay_between_worker_restarts_s": "fault_tolerance.delay_between_env_runner_restarts_s",
}

#: ``config:`` keys that are not old-API but are set elsewhere here -> why and what instead.
MANAGED_CONFIG_KEYS: dict[str, str] = {
    "env": "the scenario is the experiment's top-level env: key",
    "env_config": "environment settings go in the environment: section "
    "(scenario_kwargs, heterogeneity, max_steps, device)",
    "rollout_fragment_length": "build_ppo_config derives it as train_batch_size_per_learner / "
    "(runner.num_env_runners x runner.num_envs_per_env_runner); set those instead",
    "framework": "this plugin is torch-only; remove it",
    "multiagent": "build_ppo_config maps every agent to its own module; remove it",
    "policies": "build_ppo_config maps every agent to its own module; remove it",
    "enable_rl_module_and_learner": "the new API stack is always on here; remove it",
    "enable_env_runner_and_connector_v2": "the new API stack is always on here; remove it",
    "_enable_new_api_stack": "the new API stack is always on here; remove it",
    "api_stack": "the new API stack is always on here; remove it",
    "learner_class": "the variant (variant:) chooses the learner; remove it",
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
