"""SND in the training results every ``diversity.snd_interval`` iterations (real RLlib runs)."""

from __future__ import annotations

import json

import pytest
import torch

from rllib_cohet.config import build_ppo_config
from rllib_cohet.settings import ExperimentError

TINY = {"max_steps": 25, "num_envs_per_env_runner": 4, "train_batch_size_per_learner": 100,
        "minibatch_size": 100, "num_epochs": 1, "scenario_kwargs": {"n_agents": 3},
        "model_config": {"hidden": [16], "z_dim": 8, "h_dim": 8}, "seed": 0}


def test_snd_every_interval_iterations(ray_session):
    algo = build_ppo_config("navigation", "hetgppo", snd_interval=2, **TINY).build_algo()
    results = [algo.train() for _ in range(3)]
    algo.stop()
    assert [("diversity" in r) for r in results] == [True, False, True]
    assert all("diversity" not in r["learners"] for r in results)
    for r in (results[0], results[2]):
        snd, matrix = r["diversity"]["snd"], torch.tensor(r["diversity"]["matrix"])
        assert matrix.shape == (3, 3)
        assert torch.equal(matrix, matrix.T) and torch.all(matrix.diagonal() == 0)
        assert snd > 0  # three independently initialised policies
        assert snd == pytest.approx(float(matrix[torch.triu_indices(3, 3, 1).unbind(0)].mean()))
        json.dumps(r["diversity"])  # what Tune writes to result.json


def test_snd_of_shared_parameters_is_zero(ray_session):
    algo = build_ppo_config("navigation", "ippo", snd_interval=1, sharing="all",
                            **TINY).build_algo()
    result = algo.train()
    algo.stop()
    assert result["diversity"]["snd"] == 0.0
    assert result["diversity"]["matrix"] == [[0.0] * 3] * 3


def test_diversity_off_by_default_and_refused_without_a_joint_policy():
    config = build_ppo_config("navigation", "hetgppo", **TINY)
    assert "diversity" not in config.learner_config_dict
    with pytest.raises(ExperimentError, match="diversity.snd_interval needs a joint policy"):
        build_ppo_config("navigation", "ippo_mlp", snd_interval=1, max_steps=25)
    with pytest.raises(ExperimentError, match="diversity.snd_interval must be an integer >= 0"):
        build_ppo_config("navigation", "hetgppo", snd_interval=-1)
