"""PPO's adaptive KL coefficients survive a checkpoint: a resumed run keeps them."""

import torch

from rllib_cohet.config import build_ppo_config


def test_kl_coefficients_are_restored_with_the_learner(ray_session, tmp_path):
    # kl_target tiny: every update's KL is above 2 x target, so beta grows 1.5x per iteration
    config = build_ppo_config(
        "navigation", "hetgppo", max_steps=10, scenario_kwargs={"n_agents": 2},
        num_envs_per_env_runner=10, train_batch_size_per_learner=200, minibatch_size=100,
        num_epochs=2, use_kl_loss=True, kl_coeff=0.2, kl_target=1e-9, seed=0,
    )
    algo = config.build_algo()
    algo.train()
    algo.train()
    coeffs = algo.learner_group._learner.curr_kl_coeffs_per_module
    expected = torch.tensor(0.2) * 1.5 * 1.5  # float32, as RLlib multiplies
    assert {mid: float(c) for mid, c in coeffs.items()} == {
        "agent_0": float(expected), "agent_1": float(expected)}
    algo.save(str(tmp_path))
    algo.stop()
    restored = config.build_algo()
    restored.restore(str(tmp_path))
    learner = restored.learner_group._learner
    assert {mid: float(c) for mid, c in learner.curr_kl_coeffs_per_module.items()} == {
        "agent_0": float(expected), "agent_1": float(expected)}
    restored.train()  # the next update starts from the restored beta
    assert float(learner.curr_kl_coeffs_per_module["agent_0"]) == float(expected * 1.5)
    restored.stop()
