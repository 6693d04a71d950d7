"""Training on tasks outside the paper: three VMAS scenarios, and a user's own class."""

import sys
from pathlib import Path

import numpy as np
import pytest

import rllib_cohet.ray_start
from rllib_cohet import cli
from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasMultiAgentEnv
from rllib_cohet.experiment import build_config, load_experiment

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"
TINY = {"train_batch_size_per_learner": 40, "minibatch_size": 40, "num_epochs": 1}
SMALL_NET = {"hidden": [16], "z_dim": 8, "h_dim": 8}


@pytest.mark.parametrize("variant", ["hetgppo", "cohet_team"])
@pytest.mark.parametrize(
    ("scenario", "n_agents", "state_prefix"),
    [("balance", 3, True), ("give_way", 2, False), ("transport", 4, True)],
)
def test_one_small_iteration_outside_the_paper(ray_session, scenario, n_agents, state_prefix,
                                                variant):
    config = build_ppo_config(
        scenario, variant, **{"max_steps": 10}, num_envs_per_env_runner=4,
        **TINY, model_config=SMALL_NET, seed=0,
        **({"dynamics_hidden": 16} if variant == "cohet_team" else {}),
    )
    algo = config.build_algo()
    result = algo.train()
    agents = [f"agent_{k}" for k in range(n_agents)]
    module = algo.learner_group._learner.module
    assert [module[a].layout.state_prefix for a in agents] == [state_prefix] * n_agents
    assert result["env_runners"]["num_env_steps_sampled_lifetime"] == 40
    learners = result["learners"]
    assert all(np.isfinite(learners[a]["policy_loss"]) for a in agents)
    if variant == "cohet_team":
        assert all(np.isfinite(learners[a]["intrinsic_reward_raw_mean"]) for a in agents)
    algo.stop()


@pytest.fixture
def in_examples(monkeypatch):
    """The README's working directory: docs/examples (sys.path restored afterwards)."""
    monkeypatch.chdir(EXAMPLES)
    monkeypatch.setattr(sys, "path", list(sys.path))


def test_the_readme_scenario_trains_from_its_yaml(ray_session, in_examples):
    """docs/examples/my_scenario.yaml, as the README runs it (one iteration here)."""
    exp = load_experiment("my_scenario.yaml")
    assert exp.scenario == "my_scenarios:MyScenario"
    algo = build_config(exp).build_algo()
    result = algo.train()
    env = algo.env_runner.env.batch
    assert [a.shape.radius for a in env.agents] == [0.04, 0.06, 0.08]  # its heterogeneity
    module = algo.learner_group._learner.module
    assert module["agent_0"].layout.state_prefix  # obs = [pos, vel, to_goal]: x_i = to_goal
    assert module["agent_0"].layout.feature_dim == 2
    assert np.isfinite(result["env_runners"]["team_episode_return_mean"])
    algo.stop()


def test_user_class_kwargs_are_read_from_its_source(in_examples):
    env = VmasMultiAgentEnv({"scenario": "my_scenarios:MyScenario",
                             "scenario_kwargs": {"n_agents": 2}})
    assert env.agents == ["agent_0", "agent_1"]
    with pytest.raises(ValueError, match=r"Unknown kwarg 'n_agent' for scenario "
                                         r"'my_scenarios:MyScenario'. Did you mean 'n_agents'"):
        VmasMultiAgentEnv({"scenario": "my_scenarios:MyScenario",
                           "scenario_kwargs": {"n_agent": 2}})


SETTABLE = '''
import torch
from vmas.simulator.core import Agent, Sphere, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import ScenarioUtils


class Settable(BaseScenario):
    """Takes its options in a loop: which it reads cannot be seen in its source."""

    n_agents = 2

    def make_world(self, batch_dim, device, **kwargs):
        for key in [k for k in kwargs if hasattr(self, k)]:
            setattr(self, key, kwargs.pop(key))
        ScenarioUtils.check_kwargs_consumed(kwargs)
        world = World(batch_dim, device)
        for i in range(self.n_agents):
            world.add_agent(Agent(name=f"a{i}", shape=Sphere(0.05)))
        return world

    def reset_world_at(self, env_index=None):
        for agent in self.world.agents:
            agent.set_pos(torch.zeros(2), batch_index=env_index)

    def observation(self, agent):
        return torch.cat([agent.state.pos, agent.state.vel], dim=-1)

    def reward(self, agent):
        return torch.zeros(self.world.batch_dim, device=self.world.device)
'''


def test_kwargs_a_user_class_does_not_use_are_an_error_after_building(tmp_path, monkeypatch):
    """VMAS only warns about unused kwargs; here its own message is the error."""
    from rllib_cohet.envs.scenarios import valid_scenario_kwargs

    (tmp_path / "settable.py").write_text(SETTABLE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    assert valid_scenario_kwargs("settable:Settable") is None  # not readable from source
    env = VmasMultiAgentEnv({"scenario": "settable:Settable", "scenario_kwargs": {"n_agents": 3}})
    assert len(env.agents) == 3
    with pytest.raises(ValueError, match=r"^Scenario kwargs: \{'colour': 1\} passed but not "
                                         r"used by the scenario\.$"):
        VmasMultiAgentEnv({"scenario": "settable:Settable", "scenario_kwargs": {"colour": 1}})


NOT_A_SCENARIO = "class Plain:\n    pass\n"


@pytest.mark.parametrize(
    ("env", "expected"),
    [
        ("no_such_module:MyScenario", "module 'no_such_module' not found (looked in the working"),
        ("my_scenarios:MyScenari", "module 'my_scenarios' has no 'MyScenari'. Did you mean "
                                   "'MyScenario'?"),
        ("plain:Plain", "Plain is not a subclass of vmas.simulator.scenario.BaseScenario"),
        ("my_scenarios:", "write a class path as package.module:ClassName"),
    ],
)
def test_bad_class_paths_exit_2_before_ray(env, expected, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(EXAMPLES)
    monkeypatch.setattr(sys, "path", [*sys.path, str(tmp_path)])
    (tmp_path / "plain.py").write_text(NOT_A_SCENARIO)
    path = tmp_path / "bad.yaml"
    path.write_text(f"bad:\n  env: '{env}'\n  run: PPO\n")

    def ray_must_not_start(*args, **kwargs):
        raise AssertionError("Ray was started for a bad input")

    monkeypatch.setattr(rllib_cohet.ray_start, "init_ray", ray_must_not_start)
    assert cli.main(["train", "-f", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("rllib: error: ") and expected in err[-1], err[-1]


def test_traits_apply_to_any_scenario_whose_agents_carry_them(in_examples):
    env = VmasMultiAgentEnv({"scenario": "balance", "heterogeneity": {"mass": [1.0, 2.0, 3.0]}})
    assert [float(a.mass) for a in env.batch.agents] == [1.0, 2.0, 3.0]
    assert VmasMultiAgentEnv({"scenario": "balance"}).batch.traits == {}  # default: none
    with pytest.raises(ValueError, match=r"heterogeneity: Agent agent_0 has no lidar"):
        VmasMultiAgentEnv({"scenario": "my_scenarios:MyScenario",
                           "heterogeneity": {"lidar_range": 0.3}})
    with pytest.raises(ValueError, match=r"scenario 'balance' has no preset"):
        VmasMultiAgentEnv({"scenario": "balance", "heterogeneity": "preset"})


def test_the_docs_show_exactly_the_example_files():
    page = (EXAMPLES.parent / "environments.md").read_text()
    section = page.split("## Your own task", 1)[1].split("\n## ", 1)[0]
    for name, lang in (("my_scenarios.py", "python"), ("my_scenario.yaml", "yaml")):
        block = f"```{lang}\n{(EXAMPLES / name).read_text().rstrip()}\n```"
        assert block in section, f"docs/environments.md's {name} differs from docs/examples/{name}"
    readme = (EXAMPLES.parent.parent / "README.md").read_text()
    for text in (page, readme):
        assert "cd docs/examples && rllib train -f my_scenario.yaml" in text
