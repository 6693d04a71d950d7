"""The one place that wires RLlib: :class:`~rllib_cohet.settings.RunSettings` -> ``PPOConfig``.

Every entry point (tests, benchmarks, the CLI, Tune searches) builds its algorithm here.
The settings, their defaults and where each comes from are :mod:`rllib_cohet.settings`;
this module only chooses the parts a variant is made of (:data:`POLICIES`) and hands the
settings to RLlib's builder calls.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.learner.learner import Learner
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModule, MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

from rllib_cohet.envs.episode_callbacks import import_callbacks
from rllib_cohet.envs.scenario_probe import probe_scenario
from rllib_cohet.envs.vmas_batch import VmasConfig, agent_ids
from rllib_cohet.envs.vmas_env_runner import VmasEnvRunner
from rllib_cohet.envs.vmas_multi_agent_env import VmasMultiAgentEnv
from rllib_cohet.learners.cohet_learner import COHET_LEARNERS
from rllib_cohet.learners.diversity_metrics import move_diversity_to_top
from rllib_cohet.learners.fast_torch_learner import FastPPOTorchLearner
from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID, CoHetDynamicsModule
from rllib_cohet.rl_modules.hetgppo_agent_module import HetGPPOAgentModule, IPPOAgentModule
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule, IPPOMultiRLModule
from rllib_cohet.settings import (
    INTRINSIC_VARIANTS,
    DiversitySettings,
    ExperimentError,
    HetGPPOSettings,
    RunSettings,
)


@dataclass(frozen=True)
class PolicyParts:
    """The parts one policy is made of.

    Attributes:
        agent_module: Each agent's RLModule class (``None``: RLlib's default PPO module).
        multi_module: The MultiRLModule that runs the agents' forward passes.
        learner: The PPO learner class.
        model_keys: The ``model_config`` keys the agent module reads.
        joint: Whether one joint forward runs all agents (the modules get the agent order
            and the observation layout; their ``model_config`` is
            :class:`~rllib_cohet.settings.HetGPPOSettings`, checked with the run's settings:
            :data:`~rllib_cohet.settings.HETGPPO_POLICIES` names these policies).
        communicates: Whether the agents exchange messages (the modules get
            ``comm_radius``).
    """

    agent_module: type[RLModule] | None
    multi_module: type[MultiRLModule]
    learner: type[Learner]
    model_keys: tuple[str, ...]
    joint: bool
    communicates: bool


_HETGPPO_KEYS = tuple(HetGPPOSettings.specs())
_MLP_KEYS = tuple(f.name for f in dataclasses.fields(DefaultModelConfig))

#: The policies. "hetgppo": per-agent GNN policies (Eq. 1) run jointly, with aligned
#: minibatches; "ippo": the same per-agent network and joint forward with communication off
#: (h_i = psi_i(z_i); the CoHet authors' IPPO baseline: only communication differs);
#: "ippo_mlp": RLlib's default PPO module per agent (MLP policy and value nets on the agent's
#: whole observation), a sanity baseline.
POLICIES: dict[str, PolicyParts] = {
    "hetgppo": PolicyParts(HetGPPOAgentModule, HetGPPOMultiRLModule, HetGPPOLearner,
                           _HETGPPO_KEYS, joint=True, communicates=True),
    "ippo": PolicyParts(IPPOAgentModule, IPPOMultiRLModule, HetGPPOLearner, _HETGPPO_KEYS,
                        joint=True, communicates=False),
    "ippo_mlp": PolicyParts(None, MultiRLModule, FastPPOTorchLearner, _MLP_KEYS,
                            joint=False, communicates=False),
}

#: Every variant name: a policy alone, or a CoHet intrinsic reward on a policy.
VARIANTS: tuple[str, ...] = (*POLICIES, *INTRINSIC_VARIANTS)

ENV_RUNNERS = {"batched": VmasEnvRunner, "stock": MultiAgentEnvRunner}


def build_ppo_config(
    scenario: str | RunSettings | None = None, variant: str | None = None, **settings: Any
) -> PPOConfig:
    """The complete multi-agent ``PPOConfig`` of one run.

    Args:
        scenario: A VMAS scenario name, or the run's complete :class:`RunSettings`
            (default: ``EnvSettings.scenario``, navigation).
        variant: One of :data:`VARIANTS` (default: ``DEFAULT_VARIANT``, hetgppo).
        **settings: Any field of a settings section by name (``beta=0.1``,
            ``max_steps=50``, ``seed=0``, ``lr=1e-4``, ``model_config={...}``,
            ``policy="ippo"``); see :meth:`RunSettings.from_keywords`.

    Returns:
        The config; ``.build_algo()`` gives the algorithm.

    Raises:
        ExperimentError: A bad setting (a ``ValueError``), naming it and the fix.
    """
    run = (scenario if isinstance(scenario, RunSettings)
           else RunSettings.from_keywords(scenario, variant, **settings))
    parts = _parts(run)
    # The agents and the observation layout, from building the scenario once (cached).
    info = probe_scenario(VmasConfig.from_dict(run.environment.env_config()))
    agents, layout = agent_ids(info.n_agents), dataclasses.asdict(info.layout)
    module_specs = _module_specs(run, parts, agents, layout)
    multi_config: dict[str, Any] | None = {"agent_ids": list(agents)} if parts.joint else None
    share_groups = _share_groups(run, parts, agents)
    if share_groups:  # only then: an unshared run's config is as before
        multi_config["share_groups"] = share_groups
    ppo, runner = run.ppo, run.runner
    learner_config = {
        **(run.intrinsic.learner_config() if run.intrinsic else {}),
        # What the run is, readable from Tune's params.json (rllib_cohet.runs labels plots).
        "rllib_cohet": {"variant": run.variant, "policy": run.policy.name,
                        "evaluation": dataclasses.asdict(run.evaluation)},
    }
    if run.diversity.snd_interval > 0:  # only then: a run without it builds as before
        if not parts.joint:
            raise ExperimentError(
                f"diversity.snd_interval needs a joint policy (policy.name one of "
                f"{[n for n, p in POLICIES.items() if p.joint]}); {run.policy.name!r} has "
                f"none: set diversity.snd_interval to 0")
        learner_config[DiversitySettings.LEARNER_KEY] = dataclasses.asdict(run.diversity)
    total_batch = ppo.train_batch_size_per_learner * max(1, runner.num_learners)
    steps_per_runner = total_batch / max(1, runner.num_env_runners)
    fragment = max(1, math.ceil(steps_per_runner / runner.num_envs_per_env_runner))
    config = (
        PPOConfig()
        .environment(VmasMultiAgentEnv, env_config=run.environment.env_config(),
                     disable_env_checking=True)
        .env_runners(
            env_runner_cls=ENV_RUNNERS[runner.env_runner],
            num_env_runners=runner.num_env_runners,
            num_envs_per_env_runner=runner.num_envs_per_env_runner,
            num_gpus_per_env_runner=runner.num_gpus_per_env_runner,
            rollout_fragment_length=fragment,
        )
        .multi_agent(policies=list(agents), policy_mapping_fn=_agent_is_module)
        .rl_module(rl_module_spec=MultiRLModuleSpec(
            multi_rl_module_class=parts.multi_module, rl_module_specs=module_specs,
            model_config=multi_config))
        .training(**ppo.training())
        .learners(num_learners=runner.num_learners,
                  num_gpus_per_learner=runner.num_gpus_per_learner,
                  learner_class=COHET_LEARNERS[parts.learner] if run.intrinsic else parts.learner,
                  learner_config_dict=learner_config)
        .fault_tolerance(**run.fault_tolerance.env_runners())
        .debugging(seed=runner.seed)
    )
    if run.evaluation.enabled:
        config.evaluation(**evaluation_config(run))
    if runner.callbacks is not None:
        config.callbacks(import_callbacks(runner.callbacks)
                         if isinstance(runner.callbacks, str) else runner.callbacks)
    if run.diversity.snd_interval > 0:
        config.callbacks(on_train_result=move_diversity_to_top)
    return config


def evaluation_config(run: RunSettings) -> dict[str, Any]:
    """``PPOConfig.evaluation`` arguments of ``run.evaluation`` (evaluation on).

    One local evaluation EnvRunner (``evaluation_num_env_runners=0``: in the algorithm's
    process, no extra actor) of the training runner's class with one sub-env per episode, so
    an evaluation is one batched rollout of ``episodes`` episodes; ``explore=False`` for
    deterministic actions; its env seeded with :meth:`EvaluationSettings.env_seed`; episode
    metrics smoothed over exactly one evaluation's episodes.
    """
    ev = run.evaluation
    env_config = {**run.environment.env_config(),
                  "seed": ev.env_seed(run.environment.seed if run.environment.seed is not None
                                      else run.runner.seed)}
    return {
        "evaluation_interval": ev.interval,
        "evaluation_duration": ev.episodes,
        "evaluation_duration_unit": "episodes",
        "evaluation_num_env_runners": 0,
        "evaluation_config": {
            "explore": not ev.deterministic,
            "env_config": env_config,
            "num_envs_per_env_runner": ev.episodes,
            "metrics_num_episodes_for_smoothing": ev.episodes,
        },
    }


def _parts(run: RunSettings) -> PolicyParts:
    """The policy's parts; the variant, policy and model keys checked against them."""
    if run.variant not in VARIANTS:
        match = difflib.get_close_matches(run.variant, VARIANTS, n=1)
        hint = f"did you mean {match[0]!r}? " if match else ""
        raise ExperimentError(
            f"variant {run.variant!r} is not a variant; {hint}valid: {list(VARIANTS)}")
    if run.policy.name not in POLICIES:
        raise ExperimentError(
            f"policy.name {run.policy.name!r} is not a policy; valid: {list(POLICIES)}")
    parts = POLICIES[run.policy.name]
    if not (parts.communicates or run.intrinsic) and run.policy.comm_radius is not None:
        raise ExperimentError(f"policy.comm_radius has no effect with variant {run.variant!r} "
                              f"(its agents do not communicate); remove it")
    for key in run.policy.model_config:  # HetGPPO's: checked already (RunSettings.network)
        if key not in parts.model_keys:
            match = difflib.get_close_matches(key, parts.model_keys, n=1)
            hint = f"did you mean {match[0]!r}?" if match else f"valid: {list(parts.model_keys)}"
            raise ExperimentError(
                f"unknown key policy.model_config.{key} for the {run.policy.name} "
                f"module; {hint}")
    return parts


def _share_groups(run: RunSettings, parts: PolicyParts, agents: list[str]) -> list[list[str]]:
    """``policy.sharing``/``policy.groups`` as groups of agent ids ([]: no sharing)."""
    policy = run.policy
    if policy.sharing == "none" and not policy.groups:
        return []
    if not parts.joint:
        joint = [name for name, p in POLICIES.items() if p.joint]
        raise ExperimentError(
            f"policy.sharing/policy.groups need a joint policy (policy.name one of {joint}); "
            f"{policy.name!r} has none: remove them")
    return policy.share_groups(list(agents))


def _module_specs(run: RunSettings, parts: PolicyParts, agents: list[str],
                  layout: dict[str, Any]) -> dict[str, RLModuleSpec]:
    """One module per agent, and CoHet's learner-only dynamics models."""
    model_config = dict(run.policy.model_config)
    if parts.joint:
        model_config["obs_layout"] = layout
    if parts.communicates:  # the GNN's radius (CoHet's neighbourhoods' too)
        model_config["comm_radius"] = run.policy.radius(run.scenario)
    specs = {aid: RLModuleSpec(module_class=parts.agent_module, model_config=model_config)
             for aid in agents}
    if run.intrinsic:
        specs[DYNAMICS_MODULE_ID] = RLModuleSpec(
            module_class=CoHetDynamicsModule, learner_only=True,
            model_config={"agent_ids": list(agents), "hidden": run.intrinsic.dynamics_hidden,
                          "obs_layout": layout,
                          "loss_dims": _loss_dims(run, layout["obs_dim"])})
    return specs


def _loss_dims(run: RunSettings, obs_dim: int) -> list[int] | None:
    """``intrinsic.dynamics_loss_dims``, checked against the scenario observation's size D."""
    dims = run.intrinsic.dynamics_loss_dims
    if dims is not None and not 0 <= dims[0] < dims[1] <= obs_dim:
        raise ExperimentError(
            f"intrinsic.dynamics_loss_dims {list(dims)} is outside the {run.scenario} "
            f"observation ({obs_dim} dims); give [start, stop) with 0 <= start < stop <= "
            f"{obs_dim}.")
    return dims


def _agent_is_module(agent_id: str, *args: Any, **kwargs: Any) -> str:
    """One module per agent: agent ``agent_k`` is trained by module ``agent_k``."""
    return agent_id
