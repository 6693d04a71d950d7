"""The RLlib private attributes ``rllib_cohet.rllib_compat`` reads still exist (RLlib 2.61).

If an RLlib upgrade renames one, these fail here, naming the attribute, instead of deep
inside a training run.
"""

from __future__ import annotations

import numpy as np
from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator

from rllib_cohet import rllib_compat
from rllib_cohet.config import build_ppo_config


def _batch(rows: int = 12) -> MultiAgentBatch:
    data = {"obs": np.arange(rows, dtype=np.float32)}
    return MultiAgentBatch({"agent_0": SampleBatch(data), "agent_1": SampleBatch(data)}, rows)


def test_cyclic_iterator_args_and_batch():
    batch = _batch()
    it = MiniBatchCyclicIterator(batch, num_epochs=2, minibatch_size=4,
                                 shuffle_batch_per_epoch=False)
    args = rllib_compat.cyclic_iterator_args(it)
    assert args.batch is batch and args.minibatch_size == 4
    assert args.num_total_minibatches == 6  # 2 epochs x 12 rows / 4
    assert rllib_compat.iterator_batch(it) is batch


def test_config_connectors_learner_connector_and_module_spec():
    config = build_ppo_config("navigation", "cohet_team", max_steps=5, seed=0,
                              num_envs_per_env_runner=2, train_batch_size_per_learner=10,
                              minibatch_size=10, num_epochs=1)
    assert rllib_compat.custom_env_connectors(config) == (None, None)
    custom = config.copy(copy_frozen=False).env_runners(
        env_to_module_connector=lambda env, spaces, device: [])
    assert rllib_compat.custom_env_connectors(custom)[0] is not None
    runner = config.env_runner_cls(config=config)
    spec = config.get_multi_rl_module_spec(spaces=runner.get_spaces(), inference_only=False)
    learner = config.learner_class(config=config, module_spec=spec)
    assert rllib_compat.learner_module_spec(learner) is spec
    learner.build()
    pipeline = rllib_compat.learner_connector(learner)
    names = [type(piece).__name__ for piece in pipeline.connectors]
    assert names.index("NumpyToTensor") < names.index("CoHetIntrinsicReward") < names.index(
        "GeneralAdvantageEstimation")


def test_learner_params_optimizers_and_optimizer_step():
    config = build_ppo_config("navigation", "hetgppo", max_steps=5, seed=0,
                              num_envs_per_env_runner=2, train_batch_size_per_learner=10,
                              minibatch_size=10, num_epochs=1)
    runner = config.env_runner_cls(config=config)
    (callbacks,) = rllib_compat.env_runner_callbacks(runner)  # RLlib's default, no user's
    assert type(callbacks).__name__ == "RLlibCallback"
    spec = config.get_multi_rl_module_spec(spaces=runner.get_spaces(), inference_only=False)
    learner = config.learner_class(config=config, module_spec=spec)
    learner.build()
    params = rllib_compat.learner_params(learner)
    agents = [mid for mid in learner.module.keys()]
    assert len(params) == sum(len(list(learner.module[m].parameters())) for m in agents)
    assert all(p.requires_grad for p in params.values())
    assert sorted(rllib_compat.learner_optimizer_names(learner)) == sorted(agents)
    assert rllib_compat.plain_optimizer_step(learner)


def test_episode_custom_data_and_clock():
    from ray.rllib.env.multi_agent_episode import MultiAgentEpisode
    from ray.rllib.env.single_agent_episode import SingleAgentEpisode

    for episode in (MultiAgentEpisode(), SingleAgentEpisode()):
        # the attributes exist before we set them (setting would create a renamed one)
        assert hasattr(episode, "_start_time") and hasattr(episode, "_last_step_time")
        rllib_compat.set_episode_clock(episode, 12.5)
        assert episode._start_time == episode._last_step_time == 12.5
    episode, data = MultiAgentEpisode(), {"k": 1}
    assert hasattr(episode, "_custom_data")
    rllib_compat.set_custom_data(episode, data)
    assert episode.custom_data is data
