"""Every experiment YAML in configs/ loads, validates and builds; the schema matches RLlib."""

from __future__ import annotations

import inspect
import itertools
import re
from pathlib import Path

import pytest

from rllib_cohet.experiment import build_config, load_experiment, schema
from rllib_cohet.experiment.yaml_io import apply_override, parse_yaml
from rllib_cohet.settings import ExperimentError

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
SCENARIO_OF_FILE = {
    "flocking": "flocking",
    "navigation": "navigation",
    "reverse_transport": "reverse_transport",
    "sampling": "sampling",
    "joint_passage": "joint_passage",
    "simple_spread": "mpe/simple_spread",
}
VARIANT_OF_FILE = {"team": "cohet_team", "self": "cohet_self", "hetgppo": "hetgppo", "ippo": "ippo"}
#: Experiment files beyond the scenario x variant grid: name -> what they build.
EXTRA_FILES = {"navigation_homgppo.yaml": "hetgppo with policy.sharing: all (HomGPPO)",
               "sampling_homgppo.yaml": "hetgppo with policy.sharing: all (HomGPPO)"}
EXPERIMENT_FILES = sorted(p for p in CONFIGS.glob("*.yaml")
                          if p.stem != "smoke" and p.name not in EXTRA_FILES)
#: The reference profile (the authors' settings), version 2: one folder, its bases in
#: reference/base/; version 1 (kept to trace older results) in reference/v1/.
REFERENCE_FILES = sorted(CONFIGS.glob("reference/*.yaml"))
REFERENCE_V1_FILES = sorted(CONFIGS.glob("reference/v1/*.yaml"))


def test_every_scenario_and_variant_has_a_config():
    expected = {f"{s}_{v}.yaml" for s, v in itertools.product(SCENARIO_OF_FILE, VARIANT_OF_FILE)}
    assert {p.name for p in EXPERIMENT_FILES} == expected
    assert (CONFIGS / "sampling_team.yaml").is_file()
    assert {p.name for p in REFERENCE_FILES} == expected
    assert {p.name for p in REFERENCE_V1_FILES} == expected
    every_yaml = {p.relative_to(CONFIGS) for p in CONFIGS.rglob("*.y*ml")}
    bases = {p for p in every_yaml if p.parts[-2:-1] == ("base",)}
    assert every_yaml - bases == {*(p.relative_to(CONFIGS) for p in EXPERIMENT_FILES),
                                  *(p.relative_to(CONFIGS) for p in REFERENCE_FILES),
                                  *(p.relative_to(CONFIGS) for p in REFERENCE_V1_FILES),
                                  Path("smoke.yaml"), *map(Path, EXTRA_FILES)}
    # (no experiment file goes untested)


def test_homgppo_config_shares_every_agents_parameters():
    exp = load_experiment(CONFIGS / "navigation_homgppo.yaml")
    assert (exp.name, exp.scenario, exp.variant) == ("navigation_homgppo", "navigation",
                                                     "hetgppo")
    config = build_config(exp)
    agents = [mid for mid in config.rl_module_spec.rl_module_specs if mid.startswith("agent_")]
    assert config.rl_module_spec.model_config == {"agent_ids": agents,
                                                  "share_groups": [agents]}


def scenario_of(path: Path) -> str:
    return SCENARIO_OF_FILE[path.stem.rsplit("_", 1)[0]]


@pytest.mark.parametrize("path", EXPERIMENT_FILES, ids=lambda p: p.stem)
def test_config_builds_what_its_name_says(path: Path):
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import (
        DefaultPPOTorchRLModule,
    )
    from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner

    from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner
    from rllib_cohet.rl_modules import HetGPPOAgentModule, IPPOAgentModule
    from rllib_cohet.settings import IntrinsicSettings, PolicySettings, PPOSettings

    ppo, radius = PPOSettings.defaults(), PolicySettings().radius(scenario_of(path))

    scenario_part, variant_part = path.stem.rsplit("_", 1)
    scenario, variant = SCENARIO_OF_FILE[scenario_part], VARIANT_OF_FILE[variant_part]
    exp = load_experiment(path)
    assert (exp.name, exp.scenario, exp.variant) == (path.stem, scenario, variant)
    assert exp.stop == {"training_iteration": 1000}  # from base/defaults.yaml
    assert exp.checkpoint == {"checkpoint_frequency": 50, "checkpoint_at_end": True,
                              "num_to_keep": 3}

    config = build_config(exp)
    assert config.env_config["scenario"] == scenario
    assert config.seed == 0
    assert config.lambda_ == ppo["lambda_"] and config.lr == ppo["lr"]
    assert config.train_batch_size_per_learner == ppo["train_batch_size_per_learner"]
    specs = config.rl_module_spec.rl_module_specs
    cohet = config.learner_config_dict.get("cohet")
    if variant.startswith("cohet_"):
        assert cohet["variant"] == variant.removeprefix("cohet_")
        assert IntrinsicSettings.from_learner_config(config) == exp.settings.intrinsic
        assert cohet["beta"] == IntrinsicSettings.defaults()["beta"]
        assert cohet["comm_radius"] == radius
        assert "cohet_dynamics" in specs
    else:
        assert cohet is None and "cohet_dynamics" not in specs
    agents = [s for mid, s in specs.items() if mid.startswith("agent_")]
    if variant == "ippo_mlp":
        assert issubclass(config.learner_class, PPOTorchLearner)
        assert all(s.module_class is DefaultPPOTorchRLModule for s in agents)  # RLlib's MLP
    elif variant == "ippo":  # the HetGPPO network with communication off
        assert config.learner_class is HetGPPOLearner
        assert all(s.module_class is IPPOAgentModule for s in agents)
        assert all("comm_radius" not in (s.model_config or {}) for s in agents)
    else:
        assert all(s.module_class is HetGPPOAgentModule for s in agents)
        assert all(s.model_config["comm_radius"] == radius for s in agents)


#: The authors' settings per scenario (docs/reference_profile.md): comm radius, epochs,
#: kl_coeff, entropy_coeff, grad_clip, activation, (beta, beta_mode), version 2's.
REFERENCE = {
    "flocking": (0.75, 45, 0.0, 0.0, 40, "tanh", (20, "percent")),
    "navigation": (0.75, 40, 0.01, 0.01, None, "relu", (20, "percent")),
    "reverse_transport": (0.65, 40, 0.01, 0.01, None, "relu", (30, "plain")),
    "sampling": (0.5, 45, 0.01, 0.0, 40, "tanh", (20, "percent")),
    "joint_passage": (0.75, 40, 0.01, 0.0, 40, "tanh", (2, "plain")),
    "mpe/simple_spread": (0.45, 40, 0.01, 0.01, None, "relu", (20, "percent")),
}
#: Where version 1 differs: reverse transport from the authors' oldest script, joint
#: passage's earlier beta.
REFERENCE_V1 = {
    **REFERENCE,
    "reverse_transport": (0.75, 40, 0.01, 0.01, None, "relu", (100, "plain")),
    "joint_passage": (0.75, 40, 0.01, 0.0, 40, "tanh", (20, "percent")),
}
#: Version 2's scenarios under VMAS 1.2.x's semantics (environment.vmas_semantics).
UNDER_VMAS_1_2 = {"joint_passage", "reverse_transport", "mpe/simple_spread"}


@pytest.mark.parametrize("path", REFERENCE_FILES + REFERENCE_V1_FILES,
                         ids=lambda p: "/".join(p.parts[-2:]))
def test_reference_config_sets_the_authors_values(path: Path):
    import math

    v1 = path.parent.name == "v1"
    scenario_part, variant_part = path.stem.rsplit("_", 1)
    scenario, variant = SCENARIO_OF_FILE[scenario_part], VARIANT_OF_FILE[variant_part]
    exp = load_experiment(path)
    name = f"reference_{path.stem}" if v1 else f"reference_v2_{path.stem}"
    assert (exp.name, exp.scenario, exp.variant) == (name, scenario, variant)
    config = build_config(exp)
    radius, epochs, kl, entropy, clip, activation, (beta, mode) = (
        REFERENCE_V1 if v1 else REFERENCE)[scenario]
    assert (config.lr, config.gamma, config.lambda_, config.clip_param) == (5e-5, 0.99, 0.9, 0.2)
    assert math.isinf(config.vf_clip_param) and config.vf_loss_coeff == 1.0
    assert (config.train_batch_size_per_learner, config.minibatch_size) == (60000, 4096)
    assert (config.num_epochs, config.kl_coeff, config.entropy_coeff) == (epochs, kl, entropy)
    assert config.use_kl_loss is (kl > 0) and config.grad_clip == clip
    assert config.env_config["heterogeneity"] == "none"
    semantics = "1.2" if scenario in UNDER_VMAS_1_2 and not v1 else "1.5"
    assert config.env_config.get("vmas_semantics", "1.5") == semantics
    if scenario == "reverse_transport":
        kwargs = config.env_config["scenario_kwargs"]
        assert (kwargs["n_agents"], kwargs["package_mass"]) == ((8, 10) if v1 else (3, 1))
    specs = config.rl_module_spec.rl_module_specs
    for mid, spec in specs.items():
        if mid.startswith("agent_"):
            assert spec.model_config["critic"] == "separate"
            assert spec.model_config["node_velocity"] and spec.model_config["edge_distance"]
            assert spec.model_config["activation"] == activation
            assert spec.model_config.get("comm_radius", radius) == radius
    cohet = config.learner_config_dict.get("cohet")
    if variant.startswith("cohet_"):
        assert cohet["comm_radius"] == radius and cohet["error"] == "mse"
        assert (cohet["beta"], cohet["beta_mode"]) == (beta, mode)
        old_dims = v1 and scenario in ("navigation", "reverse_transport")
        assert cohet["dynamics_loss_dims"] == ([0, 6] if old_dims else None)
        # v2: about one dynamics step per 200 env steps, the authors' one per episode
        assert cohet["dynamics_epochs"] == (1 if v1 else 20)
        steps_per_env_step = cohet["dynamics_epochs"] / config.minibatch_size
        assert v1 or 1 / 210 < steps_per_env_step < 1 / 195


def test_reference_values_name_their_source():
    """Every line of the reference profile that sets a value says where it comes from."""
    for path in sorted((CONFIGS / "reference").rglob("*.yaml")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            key, colon, value = line.partition(":")
            sets_value = colon and value.strip() and not line.lstrip().startswith("#")
            if sets_value and key.strip() not in ("base", "env") and not key[0].isalpha():
                assert "#" in value, f"{path.name}:{number} has no source comment: {line!r}"


def test_smoke_config_trains_one_iteration(ray_session):
    exp = load_experiment(CONFIGS / "smoke.yaml")
    assert exp.stop == {"training_iteration": 2}  # the file's stop replaces the base's
    assert exp.settings.runner.seed == 0  # ... while sections merge with it
    config = build_config(exp)
    assert config.train_batch_size_per_learner == 200 and config.num_epochs == 1
    algo = config.build_algo()
    try:
        result = algo.train()
    finally:
        algo.stop()
    assert result["training_iteration"] == 1
    assert result["env_runners"]["num_env_steps_sampled_lifetime"] == 200
    assert result["env_runners"]["num_episodes"] == 4  # 4 sub-envs x 50-step episodes
    assert "intrinsic_reward_raw_mean" in result["learners"]["agent_0"]  # cohet_team


# ---------------------------------------------------------------- schema vs RLlib


def test_settings_keys_are_real_new_stack_arguments():
    from ray import tune
    from ray.rllib.algorithms.ppo import PPOConfig

    from rllib_cohet.settings import FaultToleranceSettings, PPOSettings

    training = set(inspect.signature(PPOConfig.training).parameters)
    training |= set(inspect.signature(PPOConfig.__mro__[1].training).parameters)
    assert set(PPOSettings.specs()) <= training
    # every fault_tolerance key but Tune's max_trial_failures (FailureConfig) goes to RLlib
    rllib_keys = set(FaultToleranceSettings().env_runners())
    assert rllib_keys == set(FaultToleranceSettings.specs()) - {"max_trial_failures"}
    assert rllib_keys <= set(inspect.signature(PPOConfig.fault_tolerance).parameters)
    assert "max_failures" in inspect.signature(tune.FailureConfig).parameters
    assert set(schema.CHECKPOINT_KEYS) <= set(inspect.signature(tune.CheckpointConfig).parameters)
    for legacy in (schema.LEGACY_CONFIG_KEYS, schema.MANAGED_CONFIG_KEYS):
        assert not set(legacy) & set(PPOSettings.specs())


def test_every_setting_has_one_owner_a_default_and_a_source():
    import dataclasses

    from rllib_cohet.settings import RunSettings

    owners: dict[str, str] = {}
    for name, section in RunSettings.SECTIONS.items():
        for f in dataclasses.fields(section):
            if "accepts" in f.metadata:
                assert f.metadata["source"], f"{name}.{f.name} says nowhere where it comes from"
                assert f.name not in owners, f"{f.name} is in {owners.get(f.name)} and {name}"
                owners[f.name] = name
        defaults = section.defaults()
        assert all(section.specs()[k].accepts(v) or v is None for k, v in defaults.items())


@pytest.mark.parametrize(("body", "shown"), [
    ("  cohet: {beta: 0.2}\n", "cohet.beta is this project's old layout; use intrinsic.beta"),
    ("  cohet: {variant: cohet_self}\n", "cohet.variant is this project's old layout; use variant"),
    ("  cohet: {policy: ippo}\n", "cohet.policy is this project's old layout; use policy.name"),
    ("  cohet: {max_steps: 50}\n", "use environment.max_steps"),
    ("  cohet: {model_config: {z_dim: 8}}\n", "use policy.model_config"),
    ("  cohet: {}\n", "cohet: is this project's old layout; its keys are now variant: and"),
    ("  config: {seed: 3}\n", "config.seed is this project's old layout; use runner.seed"),
    ("  config: {restart_failed_env_runners: false}\n",
     "use fault_tolerance.restart_failed_env_runners"),
])
def test_old_layout_is_refused_naming_the_new_key(tmp_path: Path, body: str, shown: str):
    old = tmp_path / "old.yaml"
    old.write_text("old:\n  env: sampling\n  run: PPO\n" + body)
    with pytest.raises(ExperimentError, match=f"^{re.escape(str(old))}: .*{re.escape(shown)}"):
        load_experiment(old)


def test_old_layout_is_refused_in_a_base_and_in_set(tmp_path: Path):
    (tmp_path / "b.yaml").write_text("run: PPO\nconfig: {num_envs_per_env_runner: 4}\n")
    (tmp_path / "e.yaml").write_text("e:\n  base: b.yaml\n  env: sampling\n")
    with pytest.raises(ExperimentError, match=f"^{tmp_path / 'b.yaml'}: config."
                       "num_envs_per_env_runner is this project's old layout; use runner."):
        load_experiment(tmp_path / "e.yaml")
    (tmp_path / "b.yaml").write_text("run: PPO\n")
    with pytest.raises(ExperimentError, match="^--set: cohet.dynamics_lr is this project's old "
                       "layout; use intrinsic.dynamics_lr$"):
        load_experiment(tmp_path / "e.yaml", ["cohet.dynamics_lr=0.01"])
    exp = load_experiment(tmp_path / "e.yaml", ["variant=cohet_team", "intrinsic.dynamics_lr=0.01"])
    assert exp.settings.intrinsic.dynamics_lr == 0.01


def test_empty_file_says_it_is_empty(tmp_path: Path):
    (tmp_path / "e.yaml").write_text("# nothing yet\n")
    with pytest.raises(ExperimentError, match="the file is empty"):
        load_experiment(tmp_path / "e.yaml")


# ---------------------------------------------------------------- YAML details


def test_yaml_reads_exponent_floats_and_refuses_duplicate_keys():
    assert parse_yaml("lr: 1e-4", "t") == {"lr": 1e-4}
    assert parse_yaml("x: 5E3\ny: .inf\nz: 3", "t") == {"x": 5000.0, "y": float("inf"), "z": 3}
    with pytest.raises(ExperimentError, match="key 'lr' is given twice"):
        parse_yaml("lr: 1\nlr: 2", "t")


def test_base_include_merges_and_refuses_cycles(tmp_path: Path):
    (tmp_path / "b.yaml").write_text(
        "run: PPO\nstop: {training_iteration: 9, time_total_s: 60}\n"
        "config: {lr: 1.0e-3, gamma: 0.9}\nvariant: cohet_self\n"
    )
    (tmp_path / "e.yaml").write_text(
        "e:\n  base: b.yaml\n  env: sampling\n  stop: {training_iteration: 2}\n"
        "  config: {gamma: 0.5}\n"
    )
    exp = load_experiment(tmp_path / "e.yaml", ["config.lr=2e-4", "intrinsic.beta=0.2"])
    assert exp.stop == {"training_iteration": 2}
    assert (exp.settings.ppo.lr, exp.settings.ppo.gamma) == (2e-4, 0.5)
    assert (exp.variant, exp.settings.intrinsic.beta) == ("cohet_self", 0.2)
    (tmp_path / "c.yaml").write_text("base: d.yaml\n")
    (tmp_path / "d.yaml").write_text("base: c.yaml\n")
    (tmp_path / "f.yaml").write_text("f:\n  base: c.yaml\n  env: sampling\n")
    with pytest.raises(ExperimentError, match="includes itself"):
        load_experiment(tmp_path / "f.yaml")


def test_set_parses_yaml_values_into_nested_keys():
    body: dict = {"config": {"lr": 1.0}}
    apply_override(body, "config.lr=1e-4")
    apply_override(body, "policy.model_config.hidden=[64, 64]")
    apply_override(body, "policy.name=null")
    assert body == {"config": {"lr": 1e-4},
                    "policy": {"model_config": {"hidden": [64, 64]}, "name": None}}
