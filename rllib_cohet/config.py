"""The one place that wires RLlib: scenario + variant -> a complete ``PPOConfig``.

Every entry point (tests, benchmarks, the CLI, Tune searches) builds its algorithm here.

PPO defaults and where they come from (the paper gives none; the authors' reference setup,
DESIGN.md section 4, does):

=========================  =========  ========================================================
setting                    default    source
=========================  =========  ========================================================
``gamma``                  0.99       reference code
``lambda_``                0.9        reference code
``clip_param``             0.2        reference code
``lr``                     5e-5       reference code
``vf_clip_param``          inf        our choice: VMAS returns are not normalised
``use_kl_loss``            False      reference code (plain clipped PPO)
``entropy_coeff``          0.0        RLlib default
advantage standardisation  per agent  reference code; RLlib's GAE standardises per module
episode length             200        the paper (``max_steps``)
=========================  =========  ========================================================

The batch sizes default to a laptop-sized run; the paper used 60000 env steps per
iteration (``train_batch_size``), minibatch 4096 and 40-45 epochs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.learner.learner import Learner
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModule, MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

from rllib_cohet.envs.episode_callbacks import import_callbacks
from rllib_cohet.envs.scenario_probe import probe_scenario
from rllib_cohet.envs.scenarios import check_scenario_kwargs
from rllib_cohet.envs.vmas_batch import VmasConfig, agent_ids
from rllib_cohet.envs.vmas_env_runner import VmasEnvRunner
from rllib_cohet.envs.vmas_multi_agent_env import VmasMultiAgentEnv
from rllib_cohet.intrinsic import BETA_MODES
from rllib_cohet.learners.cohet_learner import COHET_LEARNERS
from rllib_cohet.learners.fast_torch_learner import FastPPOTorchLearner
from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID, CoHetDynamicsModule
from rllib_cohet.rl_modules.hetgppo_agent_module import (
    HetGPPOAgentModule,
    IPPOAgentModule,
    check_model_config,
)
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule, IPPOMultiRLModule


@dataclass(frozen=True)
class Variant:
    """The parts one policy variant is made of.

    Attributes:
        agent_module: Each agent's RLModule class (``None``: RLlib's default PPO module).
        multi_module: The MultiRLModule that runs the agents' forward passes.
        learner: The PPO learner class.
        communicates: Whether the agents exchange messages (gets ``comm_radius``).
    """

    agent_module: type[RLModule] | None
    multi_module: type[MultiRLModule]
    learner: type[Learner]
    communicates: bool


#: The policies. "hetgppo": per-agent GNN policies (Eq. 1) run jointly, with aligned
#: minibatches; "ippo": the same per-agent network and joint forward with communication off
#: (h_i = psi_i(z_i); the CoHet authors' IPPO baseline: same sizes, node features and critic
#: option, so only communication differs); "ippo_mlp": RLlib's default PPO module per agent
#: (MLP policy and value nets on the agent's whole observation), a sanity baseline.
POLICIES: dict[str, Variant] = {
    "hetgppo": Variant(HetGPPOAgentModule, HetGPPOMultiRLModule, HetGPPOLearner, True),
    "ippo": Variant(IPPOAgentModule, IPPOMultiRLModule, HetGPPOLearner, False),
    "ippo_mlp": Variant(None, MultiRLModule, FastPPOTorchLearner, False),
}

#: CoHet's intrinsic rewards, each combined with a policy (``policy=``, default "hetgppo"):
#: variant name -> the ``variant`` argument of :func:`rllib_cohet.intrinsic.intrinsic_reward`.
INTRINSIC: dict[str, str] = {"cohet_team": "team", "cohet_self": "self"}

#: Every variant name: a policy alone, or a CoHet intrinsic reward on a policy.
VARIANTS: tuple[str, ...] = (*POLICIES, *INTRINSIC)

#: CoHet settings (``cohet=`` overrides): beta, the weight of r_int (the paper gives no
#: value; it is what the Tune searches are for; 0.05 is our choice: untrained dynamics models
#: give r_int of about -0.3 to -1.5 per step, so beta * r_int starts near the size of
#: navigation's shaped per-step reward); error "l2" (the paper's norm) or "mse" (the
#: reference code); comm_radius None = the GNN's; the dynamics models' learning rate (1e-3)
#: and hidden size (128), both from the reference code; dynamics_epochs, the dynamics models'
#: passes over each update's data (our choice: 1; None = PPO's num_epochs, which made a
#: 4-agent iteration about 20% slower; the paper only says "continually trained");
#: beta_mode "plain" (r_ext + beta * r_int, the paper's Algorithm 1) or "percent" (the
#: authors' code: r_int rescaled per episode fragment and agent so that its largest magnitude
#: is beta percent of the largest |r_ext|, :func:`rllib_cohet.intrinsic.percent_scaled`);
#: dynamics_loss_dims None (the dynamics models' MSE over every scenario-observation dim) or
#: [start, stop) (only those dims, as the authors' navigation and reverse transport scripts
#: with [0, 6]; r_int still compares the whole observation).
COHET_DEFAULTS: dict[str, Any] = {
    "beta": 0.05,
    "beta_mode": "plain",
    "error": "l2",
    "comm_radius": None,
    "dynamics_lr": 1e-3,
    "dynamics_hidden": 128,
    "dynamics_epochs": 1,
    "dynamics_loss_dims": None,
}

#: Communication radius of the GNN (and of CoHet's neighbourhoods) per paper scenario. Our
#: choice: the paper gives none. VMAS worlds span about [-1, 1]^2; joint_passage's two agents
#: are linked by a 0.5 rod, so a radius above that keeps them always in contact. Any other
#: scenario gets :data:`FALLBACK_COMM_RADIUS`; set ``comm_radius`` to suit its scale.
DEFAULT_COMM_RADIUS: dict[str, float] = {
    "flocking": 0.45,
    "navigation": 0.45,
    "reverse_transport": 0.45,
    "sampling": 0.45,
    "joint_passage": 0.6,
    "mpe/simple_spread": 0.45,
}
FALLBACK_COMM_RADIUS = 0.45

ENV_RUNNERS = {"batched": VmasEnvRunner, "stock": MultiAgentEnvRunner}

#: RLlib fault-tolerance settings (``PPOConfig.fault_tolerance``) of every run. A crashed
#: remote EnvRunner is recreated and gets the current weights; RLlib's own restart delay is
#: 60 s, ours is 5 s (a runner's state is only its module's weights and its env).
FAULT_TOLERANCE_DEFAULTS: dict[str, Any] = {
    "restart_failed_env_runners": True,
    "ignore_env_runner_failures": False,
    "max_num_env_runner_restarts": 1000,
    "delay_between_env_runner_restarts_s": 5.0,
}

PPO_DEFAULTS: dict[str, Any] = {
    "gamma": 0.99,
    "lambda_": 0.9,
    "clip_param": 0.2,
    "lr": 5e-5,
    "vf_clip_param": math.inf,
    "use_kl_loss": False,
    "entropy_coeff": 0.0,
    "train_batch_size_per_learner": 6000,
    "minibatch_size": 1000,
    "num_epochs": 10,
}


def build_ppo_config(
    scenario: str = "navigation",
    variant: str = "hetgppo",
    *,
    env_config: dict[str, Any] | None = None,
    env_runner: str = "batched",
    num_env_runners: int = 0,
    num_envs_per_env_runner: int = 60,
    model_config: dict[str, Any] | None = None,
    training: dict[str, Any] | None = None,
    seed: int | None = None,
    comm_radius: float | None = None,
    vmas_device: str | None = None,
    num_gpus_per_learner: float = 0,
    num_learners: int = 0,
    policy: str | None = None,
    cohet: dict[str, Any] | None = None,
    fault_tolerance: dict[str, Any] | None = None,
    callbacks: str | type | None = None,
) -> PPOConfig:
    """Builds the complete multi-agent ``PPOConfig`` for ``scenario`` and ``variant``.

    Args:
        scenario: A VMAS scenario name (see :data:`rllib_cohet.envs.SCENARIOS`) or
            ``package.module:ClassName`` (a user's BaseScenario). It is built once here (CPU,
            one sub-env) for its agents, spaces and observation layout
            (:func:`~rllib_cohet.envs.scenario_probe.probe_scenario`).
        variant: One of :data:`VARIANTS`: a policy ("hetgppo", "ippo", "ippo_mlp") or a CoHet
            intrinsic reward ("cohet_team", "cohet_self") on top of ``policy``.
        env_config: Further :class:`~rllib_cohet.envs.VmasConfig` keys (``scenario_kwargs``,
            ``heterogeneity``, ``max_steps``, ``device``, ``seed``).
        env_runner: ``"batched"`` (:class:`~rllib_cohet.envs.VmasEnvRunner`, the fast path)
            or ``"stock"`` (RLlib's ``MultiAgentEnvRunner`` over one VMAS env per copy).
        num_env_runners: Remote EnvRunners (0: sample in the driver).
        num_envs_per_env_runner: VMAS sub-envs per EnvRunner.
        model_config: Passed to every agent's RLModule (hetgppo, ippo: the keys of
            :data:`~rllib_cohet.rl_modules.HETGPPO_DEFAULTS`; ippo_mlp: RLlib's
            ``DefaultModelConfig``).
        training: Overrides of :data:`PPO_DEFAULTS` (any ``PPOConfig.training`` argument).
        seed: RLlib's seed (envs, modules, sampling).
        comm_radius: Communication radius of the GNN (default: :data:`DEFAULT_COMM_RADIUS`).
        vmas_device: Torch device VMAS simulates on (``"cpu"``, ``"cuda"``); overrides
            ``env_config["device"]``.
        num_gpus_per_learner: GPUs for each Learner (e.g. 1 on a CUDA machine).
        num_learners: Remote Learners training data-parallel (0: one local Learner). Each
            gets ``train_batch_size_per_learner`` env steps of whole episodes per iteration
            and the gradients are averaged before every optimizer step
            (:mod:`rllib_cohet.learners.gradient_all_reduce`).
        policy: The policy under a CoHet variant (default "hetgppo").
        cohet: Overrides of :data:`COHET_DEFAULTS` (CoHet variants only).
        fault_tolerance: Overrides of :data:`FAULT_TOLERANCE_DEFAULTS`.
        callbacks: The user's ``RLlibCallback`` subclass, or its dotted path
            (``"my_module.MyCallbacks"``, :func:`~rllib_cohet.envs.episode_callbacks.
            import_callbacks`); both env runners call its episode callbacks.

    Returns:
        The config; ``.build_algo()`` gives the algorithm.
    """
    if variant not in VARIANTS:
        raise ValueError(f"Unknown variant {variant!r}; valid variants: {sorted(VARIANTS)}.")
    if variant in POLICIES:
        if policy not in (None, variant):
            raise ValueError(f"variant {variant!r} is a policy itself; do not pass policy=.")
        if cohet is not None:
            raise ValueError(f"cohet= settings need a CoHet variant {sorted(INTRINSIC)}.")
        policy = variant
    policy = policy or "hetgppo"
    if policy not in POLICIES:
        raise ValueError(f"Unknown policy {policy!r}; valid policies: {sorted(POLICIES)}.")
    if env_runner not in ENV_RUNNERS:
        raise ValueError(f"Unknown env_runner {env_runner!r}; valid: {sorted(ENV_RUNNERS)}.")
    env_config = {"scenario": scenario, **(env_config or {})}
    if vmas_device is not None:
        env_config["device"] = vmas_device
    vmas_config = VmasConfig.from_dict(env_config)
    check_scenario_kwargs(scenario, vmas_config.scenario_kwargs)
    info = probe_scenario(vmas_config)
    ids = agent_ids(info.n_agents)
    parts = POLICIES[policy]
    model_config = dict(model_config or {})
    if "comm_radius" in model_config:
        raise ValueError("Set the communication radius with comm_radius=, not in model_config.")
    if "state_prefix" in model_config:
        raise ValueError("model_config state_prefix is found from the scenario; remove it.")
    if parts.agent_module is not None and issubclass(parts.agent_module, HetGPPOAgentModule):
        check_model_config(model_config)  # hetgppo and the fair ippo: HETGPPO_DEFAULTS keys
        model_config["state_prefix"] = info.layout.state_prefix  # checked, not assumed
    default_radius = DEFAULT_COMM_RADIUS.get(scenario, FALLBACK_COMM_RADIUS)
    radius = default_radius if comm_radius is None else comm_radius
    if not radius > 0:
        raise ValueError(f"comm_radius must be > 0, got {radius!r}.")
    if parts.communicates:
        model_config["comm_radius"] = float(radius)  # the GNN's; CoHet's default too
    module_specs = {
        aid: RLModuleSpec(module_class=parts.agent_module, model_config=model_config)
        for aid in ids
    }
    unknown = sorted(set(fault_tolerance or {}) - set(FAULT_TOLERANCE_DEFAULTS))
    if unknown:
        raise ValueError(f"Unknown fault_tolerance keys {unknown}; valid: "
                         f"{sorted(FAULT_TOLERANCE_DEFAULTS)}.")
    training = {**PPO_DEFAULTS, **(training or {})}
    learner = parts.learner
    if variant in INTRINSIC:
        settings = _cohet_settings(cohet, variant, radius, vmas_config)
        module_specs[DYNAMICS_MODULE_ID] = RLModuleSpec(
            module_class=CoHetDynamicsModule,
            learner_only=True,
            model_config={"agent_ids": ids, "hidden": settings["dynamics_hidden"],
                          "loss_dims": settings["dynamics_loss_dims"]},
        )
        training["learner_config_dict"] = {"cohet": settings}
        learner = COHET_LEARNERS[learner]
    # What the run is, readable from Tune's params.json (rllib_cohet.runs labels plots by it).
    learner_config = {
        **training.pop("learner_config_dict", {}),
        "rllib_cohet": {"variant": variant, "policy": policy},
    }
    if isinstance(callbacks, str):
        callbacks = import_callbacks(callbacks)
    if not (isinstance(num_learners, int) and not isinstance(num_learners, bool)
            and num_learners >= 0):
        raise ValueError(f"num_learners must be an integer >= 0, got {num_learners!r}.")
    total_batch = training["train_batch_size_per_learner"] * max(1, num_learners)
    steps_per_runner = total_batch / max(1, num_env_runners)
    fragment = max(1, math.ceil(steps_per_runner / num_envs_per_env_runner))
    config = (
        PPOConfig()
        .environment(VmasMultiAgentEnv, env_config=env_config, disable_env_checking=True)
        .env_runners(
            env_runner_cls=ENV_RUNNERS[env_runner],
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            rollout_fragment_length=fragment,
        )
        .multi_agent(policies=list(ids), policy_mapping_fn=_agent_is_module)  # ordered: same init
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(
                multi_rl_module_class=parts.multi_module, rl_module_specs=module_specs
            )
        )
        .training(**training)
        .learners(num_learners=num_learners, num_gpus_per_learner=num_gpus_per_learner,
                  learner_class=learner, learner_config_dict=learner_config)
        .fault_tolerance(**{**FAULT_TOLERANCE_DEFAULTS, **(fault_tolerance or {})})
        .debugging(seed=seed)
    )
    return config.callbacks(callbacks) if callbacks is not None else config


def _cohet_settings(cohet: dict[str, Any] | None, variant: str, radius: float,
                    vmas_config: VmasConfig) -> dict[str, Any]:
    """Validated CoHet settings: :data:`COHET_DEFAULTS` with ``cohet`` overrides.

    A ``dynamics_loss_dims`` slice is checked against the scenario observation's size, read
    from a one-sub-env VMAS instance on the CPU (built only when a slice is given).
    """
    unknown = sorted(set(cohet or {}) - set(COHET_DEFAULTS))
    if unknown:
        raise ValueError(f"Unknown cohet settings {unknown}; valid: {sorted(COHET_DEFAULTS)}.")
    settings = {**COHET_DEFAULTS, **(cohet or {}), "variant": INTRINSIC[variant]}
    if not settings["beta"] >= 0:
        raise ValueError(f"cohet beta must be >= 0, got {settings['beta']!r}.")
    if settings["beta_mode"] not in BETA_MODES:
        raise ValueError(f"cohet beta_mode must be one of {list(BETA_MODES)}, got "
                         f"{settings['beta_mode']!r}.")
    if settings["error"] not in ("l2", "mse"):
        raise ValueError(f"cohet error must be 'l2' or 'mse', got {settings['error']!r}.")
    if settings["comm_radius"] is None:
        settings["comm_radius"] = float(radius)  # the GNN's radius
    if not settings["comm_radius"] > 0:
        raise ValueError(f"cohet comm_radius must be > 0, got {settings['comm_radius']!r}.")
    epochs = settings["dynamics_epochs"]
    if epochs is not None and not (isinstance(epochs, int) and epochs >= 1):
        raise ValueError(f"cohet dynamics_epochs must be an int >= 1 or None, got {epochs!r}.")
    if not settings["dynamics_lr"] > 0:
        raise ValueError(f"cohet dynamics_lr must be > 0, got {settings['dynamics_lr']!r}.")
    if settings["dynamics_loss_dims"] is not None:
        settings["dynamics_loss_dims"] = _check_loss_dims(settings["dynamics_loss_dims"],
                                                          vmas_config)
    return settings


def _check_loss_dims(dims: Any, vmas_config: VmasConfig) -> list[int]:
    """``[start, stop)`` with ``0 <= start < stop <= D`` (the scenario observation's size)."""
    is_int = [isinstance(d, int) and not isinstance(d, bool) for d in
              (dims if isinstance(dims, list | tuple) else ())]
    if len(is_int) != 2 or not all(is_int):
        raise ValueError(f"cohet dynamics_loss_dims must be null or a [start, stop) pair of "
                         f"integers, got {dims!r}.")
    obs_dim = probe_scenario(vmas_config).layout.obs_dim  # built once per run (cached)
    start, stop = dims
    if not 0 <= start < stop <= obs_dim:
        raise ValueError(
            f"cohet dynamics_loss_dims {list(dims)} is outside the {vmas_config.scenario} "
            f"observation ({obs_dim} dims); give [start, stop) with 0 <= start < stop <= "
            f"{obs_dim}.")
    return [start, stop]


def _agent_is_module(agent_id: str, *args: Any, **kwargs: Any) -> str:
    """One module per agent: agent ``agent_k`` is trained by module ``agent_k``."""
    return agent_id
