"""CoHet in the learner: the intrinsic reward reaches GAE, dynamics models, metrics, variants."""

import copy

import numpy as np
import pytest
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.core.columns import Columns
from ray.rllib.evaluation.postprocessing import Postprocessing

from rllib_cohet.config import build_ppo_config
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID

SMALL = {"train_batch_size_per_learner": 600, "minibatch_size": 200, "num_epochs": 2}
ENV = {"max_steps": 10}


def _algo(variant, policy=None, scenario="navigation", num_envs=30, **cohet):
    kwargs = {"policy": policy, **cohet} if variant.startswith("cohet") else {}
    return build_ppo_config(
        scenario, variant, **ENV, num_envs_per_env_runner=num_envs,
        **SMALL, seed=0, **kwargs,
    ).build_algo()


def _learner_batch(algo, episodes):
    learner = algo.learner_group._learner
    return learner._learner_connector(
        rl_module=learner.module, batch={}, episodes=copy.deepcopy(episodes),
        shared_data={}, metrics=None,
    )


def test_intrinsic_reward_reaches_value_targets_and_beta_zero_is_hetgppo(ray_session):
    plain = _algo("hetgppo")
    zero = _algo("cohet_team", beta=0.0)
    strong = _algo("cohet_team", beta=5.0)
    weights = plain.learner_group._learner.module.get_state()
    for algo in (zero, strong):  # same policy weights everywhere
        algo.learner_group._learner.module.set_state(weights)
    episodes = plain.env_runner.sample(num_timesteps=300, explore=True)
    ref, b0, b5 = (_learner_batch(a, episodes) for a in (plain, zero, strong))
    for aid in ("agent_0", "agent_3"):
        vt = Postprocessing.VALUE_TARGETS
        assert torch.equal(torch.as_tensor(b0[aid][vt]), torch.as_tensor(ref[aid][vt]))
        assert torch.equal(b0[aid][Columns.REWARDS], ref[aid][Columns.REWARDS])
        assert not torch.allclose(torch.as_tensor(b5[aid][vt]), torch.as_tensor(ref[aid][vt]))
        # beta * r_int <= 0 is added on real steps only, never on PPO's bootstrap step
        real = ref[aid][Columns.LOSS_MASK].bool()
        added = b5[aid][Columns.REWARDS] - ref[aid][Columns.REWARDS]
        assert (added[real] < 0).any() and (added[real] <= 0).all()
        assert torch.equal(added[~real], torch.zeros_like(added[~real]))
    # the dynamics models get their own (aligned) train batch
    mask = Columns.LOSS_MASK
    assert b5[DYNAMICS_MODULE_ID][mask].shape == ref["agent_0"][mask].shape
    for a in (plain, zero, strong):
        a.stop()


def test_dynamics_loss_falls_and_metrics_are_reported(ray_session):
    algo = _algo("cohet_team")
    results = [algo.train() for _ in range(4)]
    losses = [r["learners"]["agent_1"]["dynamics_loss"] for r in results]
    assert losses[-1] < 0.8 * losses[0]
    learner = results[-1]["learners"]["agent_1"]
    for key in ("intrinsic_reward_raw_mean", "intrinsic_reward_added_mean",
                "extrinsic_reward_mean", "dynamics_loss"):
        assert np.isfinite(learner[key])
    assert learner["intrinsic_reward_raw_mean"] < 0
    assert learner["intrinsic_reward_added_mean"] == pytest.approx(
        0.05 * learner["intrinsic_reward_raw_mean"], rel=1e-5)
    # the reported episode return stays extrinsic: it matches the summed env rewards
    runners = results[-1]["env_runners"]
    assert runners["team_episode_return_mean"] == pytest.approx(runners["episode_return_mean"])
    assert runners["episode_return_mean"] > -5  # an r_int-polluted return would be << -5
    algo.stop()


def test_dynamics_models_are_checkpointed_and_never_on_env_runners(ray_session, tmp_path):
    algo = _algo("cohet_self")
    algo.train()
    assert DYNAMICS_MODULE_ID not in algo.env_runner.module
    assert DYNAMICS_MODULE_ID in algo.learner_group._learner.module
    algo.save_to_path(str(tmp_path))
    restored = Algorithm.from_checkpoint(str(tmp_path))
    a = algo.learner_group._learner.module[DYNAMICS_MODULE_ID].state_dict()
    b = restored.learner_group._learner.module[DYNAMICS_MODULE_ID].state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert DYNAMICS_MODULE_ID not in restored.env_runner.module
    algo.stop()
    restored.stop()


@pytest.mark.parametrize(
    ("variant", "policy"),
    [("cohet_team", "hetgppo"), ("cohet_self", "hetgppo"), ("cohet_team", "ippo_mlp"),
     ("cohet_self", "ippo_mlp"), ("cohet_team", "ippo")],
)
def test_trains_two_iterations_on_sampling(ray_session, variant, policy):
    # 60 sub-envs: one 10-step episode each per iteration. VMAS's sampling scenario spends
    # seconds in every batched reset (it normalises its density on a grid), so one reset per
    # iteration instead of two.
    algo = _algo(variant, policy, scenario="sampling", num_envs=60)
    results = [algo.train() for _ in range(2)]
    algo.stop()
    assert results[-1]["env_runners"]["num_env_steps_sampled_lifetime"] == 1200
    for k in range(3):
        learner = results[-1]["learners"][f"agent_{k}"]
        assert np.isfinite(learner["policy_loss"]) and np.isfinite(learner["dynamics_loss"])


def test_one_agent_team_has_no_neighbours_so_no_intrinsic_reward(ray_session):
    """The paper's Table 3 starts at 1 agent: CoHet_team gives r_int = 0, CoHet_self does not."""
    r_int = {}
    for variant in ("cohet_team", "cohet_self"):
        algo = build_ppo_config(
            "navigation", variant, **{**ENV, "scenario_kwargs": {"n_agents": 1}},
            num_envs_per_env_runner=30, **SMALL, seed=0,
        ).build_algo()
        result = algo.train()
        algo.stop()
        assert "agent_1" not in result["learners"]
        r_int[variant] = result["learners"]["agent_0"]["intrinsic_reward_raw_mean"]
    assert r_int["cohet_team"] == 0.0
    assert r_int["cohet_self"] < 0.0


def test_bad_cohet_settings_are_clear_errors():
    with pytest.raises(ValueError, match="intrinsic.beta must be a number >= 0, got -1"):
        build_ppo_config("navigation", "cohet_team", beta=-1)
    with pytest.raises(ValueError, match="unknown setting 'bta'; did you mean 'beta'"):
        build_ppo_config("navigation", "cohet_team", bta=1)
    with pytest.raises(ValueError, match="intrinsic.beta only applies to the CoHet variants"):
        build_ppo_config("navigation", "hetgppo", beta=1)


@pytest.mark.parametrize(("dynamics_epochs", "passes"), [(1, 1), (None, 3)])
def test_dynamics_models_train_for_dynamics_epochs_passes(ray_session, dynamics_epochs, passes):
    algo = build_ppo_config(
        "navigation", "cohet_team", **ENV, num_envs_per_env_runner=30,
        **{**SMALL, "num_epochs": 3}, seed=0, dynamics_epochs=dynamics_epochs,
    ).build_algo()
    learner = algo.learner_group._learner
    rows = {"dynamics": 0, "policy": 0}
    compute_losses = learner.compute_losses

    def counting(*, fwd_out, batch):
        rows["policy"] += len(batch["agent_0"][Columns.OBS])
        if DYNAMICS_MODULE_ID in fwd_out:
            rows["dynamics"] += len(batch[DYNAMICS_MODULE_ID][Columns.LOSS_MASK])
        return compute_losses(fwd_out=fwd_out, batch=batch)

    learner.compute_losses = counting
    algo.train()
    algo.stop()
    batch_rows = rows["policy"] / 3  # PPO: 3 epochs over the batch (+ bootstrap rows)
    if passes == 3:  # every minibatch
        assert rows["dynamics"] == rows["policy"]
    else:  # one pass: the minibatches until the data has been seen once
        assert batch_rows <= rows["dynamics"] < batch_rows + SMALL["minibatch_size"]


def test_predicting_only_neighbour_pairs_equals_all_pairs_where_it_is_read():
    import gymnasium as gym

    from rllib_cohet.rl_modules.dynamics_module import CoHetDynamicsModule

    torch.manual_seed(0)
    module = CoHetDynamicsModule(
        observation_space=gym.spaces.Box(-1, 1, (10,)), action_space=gym.spaces.Box(-1, 1, (2,)),
        model_config={"agent_ids": ["agent_0", "agent_1", "agent_2"], "hidden": 128,
                      "obs_layout": {"obs_dim": 6}, "loss_dims": None},
    )
    x = torch.randn(5, 3, 8)  # D = 10 - 4 = 6, A = 2
    pairs = torch.rand(5, 3, 3) < 0.5
    full = module.predict_all(x)
    sparse = module.predict_pairs(x, pairs)
    torch.testing.assert_close(sparse[pairs], full[pairs])
    assert torch.equal(sparse[~pairs], torch.zeros_like(sparse[~pairs]))
    # predictions[b, j, i] = f_j(o_i, a_i): predictor j's own MLP on target i's input
    torch.testing.assert_close(full[2, 1, 0], module.f[1](x[2, 0]))


# ---------------------------------------------------------------- beta_mode and loss dims


def _fragments(episodes, aid="agent_0"):
    """Expected segment id per train-batch row: each chunk's steps plus its bootstrap step."""
    lengths = [len(e.agent_episodes[aid]) + 1 for e in episodes]
    return torch.repeat_interleave(torch.arange(len(lengths)), torch.tensor(lengths))


def test_rows_follow_the_episodes_and_fragment_ids_find_them(ray_session):
    from rllib_cohet.connectors.cohet_intrinsic_reward import fragment_ids

    algo = _algo("hetgppo")
    # 450 steps over 30 sub-envs of 10-step episodes: finished episodes and open chunks
    episodes = algo.env_runner.sample(num_timesteps=450, explore=True)
    assert {len(e) for e in episodes} == {5, 10}
    copies = copy.deepcopy(episodes)
    learner = algo.learner_group._learner
    batch = learner._learner_connector(rl_module=learner.module, batch={}, episodes=copies,
                                       shared_data={}, metrics=None)
    algo.stop()
    expected = _fragments(episodes)
    for aid in ("agent_0", "agent_3"):
        b = batch[aid]
        assert torch.equal(fragment_ids(copies, aid, b[Columns.LOSS_MASK]), expected)
        # row order: segment e holds episode e's rewards, then its bootstrap row
        for e, episode in enumerate(episodes):
            rows = b[Columns.REWARDS][expected == e].numpy()
            np.testing.assert_array_equal(rows[:-1], episode.agent_episodes[aid].get_rewards())
            assert not bool(b[Columns.LOSS_MASK][expected == e][-1])
    with pytest.raises(RuntimeError, match="bootstrap rows"):
        fragment_ids(copies, "agent_0", batch["agent_0"][Columns.LOSS_MASK].roll(1))


def test_percent_mode_caps_each_fragment_at_beta_percent_of_its_largest_r_ext(ray_session):
    plain = _algo("hetgppo")
    pct = _algo("cohet_team", beta=20.0, beta_mode="percent")
    pct.learner_group._learner.module.set_state(plain.learner_group._learner.module.get_state())
    episodes = plain.env_runner.sample(num_timesteps=450, explore=True)
    ref, out = _learner_batch(plain, episodes), _learner_batch(pct, episodes)
    segment = _fragments(episodes)
    checked = 0
    for aid in ("agent_0", "agent_1", "agent_2", "agent_3"):
        r_ext = ref[aid][Columns.REWARDS]
        added = out[aid][Columns.REWARDS] - r_ext
        real = ref[aid][Columns.LOSS_MASK].bool()
        assert torch.equal(added[~real], torch.zeros_like(added[~real]))
        assert (added[real] <= 0).all() and (added[real] < 0).any()
        for s in range(len(episodes)):
            rows = segment == s
            m_ext, m_added = r_ext[rows].abs().max(), added[rows].abs().max()
            if m_added > 0:  # an agent without neighbours all fragment long gets 0
                assert float(m_added) == pytest.approx(0.2 * float(m_ext), rel=1e-4, abs=1e-7)
                checked += 1
    assert checked > 50
    for a in (plain, pct):
        a.stop()


def test_percent_metrics_log_raw_and_added_terms(ray_session):
    algo = _algo("cohet_team", beta=20.0, beta_mode="percent")
    learner = algo.train()["learners"]["agent_0"]
    algo.stop()
    raw, added = learner["intrinsic_reward_raw_mean"], learner["intrinsic_reward_added_mean"]
    assert raw < 0 and added < 0 and added != pytest.approx(20.0 * raw)
    assert "intrinsic_reward_mean" not in learner  # one name per value
    assert "weighted_intrinsic_reward_mean" not in learner
    assert np.isfinite(learner["extrinsic_reward_mean"])


def test_dynamics_loss_dims_restrict_the_loss_not_the_reward(ray_session):
    import gymnasium as gym
    from ray.rllib.utils.metrics.metrics_logger import MetricsLogger

    from rllib_cohet.rl_modules.dynamics_module import (
        DYN_INPUT,
        DYN_PRED,
        DYN_TARGET,
        CoHetDynamicsModule,
    )

    torch.manual_seed(0)
    module = CoHetDynamicsModule(
        observation_space=gym.spaces.Box(-1, 1, (14,)), action_space=gym.spaces.Box(-1, 1, (2,)),
        model_config={"agent_ids": ["agent_0", "agent_1"], "loss_dims": [0, 6], "hidden": 128,
                      "obs_layout": {"obs_dim": 10}},
    )
    batch = {DYN_INPUT: torch.randn(5, 2, 12), DYN_TARGET: torch.randn(5, 2, 10),
             Columns.LOSS_MASK: torch.tensor([True, True, False, True, True])}
    pred = module.forward_train(batch)[DYN_PRED].detach().requires_grad_()
    learner = type("L", (), {"metrics": MetricsLogger()})()
    loss = module.compute_self_supervised_loss(
        learner=learner, module_id=DYNAMICS_MODULE_ID, config=None, batch=batch,
        fwd_out={DYN_PRED: pred})
    (grad,) = torch.autograd.grad(loss, pred)
    assert torch.equal(grad[..., 6:], torch.zeros_like(grad[..., 6:]))
    assert (grad[[0, 1, 3, 4], :, :6] != 0).all() and (grad[2] == 0).all()
    by_hand = (pred - batch[DYN_TARGET])[[0, 1, 3, 4], :, :6].square().mean(dim=(0, 2)).sum()
    torch.testing.assert_close(loss, by_hand)
    # the reward still compares all dims: same models, same r_int with and without the slice
    full = _algo("cohet_team", beta=5.0)
    sliced = _algo("cohet_team", beta=5.0, dynamics_loss_dims=[0, 6])
    sliced.learner_group._learner.module.set_state(full.learner_group._learner.module.get_state())
    episodes = full.env_runner.sample(num_timesteps=300, explore=True)
    a, b = _learner_batch(full, episodes), _learner_batch(sliced, episodes)
    assert torch.equal(a["agent_1"][Columns.REWARDS], b["agent_1"][Columns.REWARDS])
    assert sliced.learner_group._learner.module[DYNAMICS_MODULE_ID].loss_dims == slice(0, 6)
    for algo in (full, sliced):
        algo.stop()


def test_bad_beta_mode_and_loss_dims_are_clear_errors():
    with pytest.raises(ValueError, match=r"beta_mode must be one of \['plain', 'percent'\]"):
        build_ppo_config("navigation", "cohet_team", beta_mode="pct")
    with pytest.raises(ValueError, match="beta must be a number >= 0"):
        build_ppo_config("navigation", "cohet_team", beta_mode="percent", beta=-20)
    outside = r"dynamics_loss_dims \[0, 99\] is outside the navigation observation \(18 dims\)"
    with pytest.raises(ValueError, match=outside):
        build_ppo_config("navigation", "cohet_team", dynamics_loss_dims=[0, 99])
    with pytest.raises(ValueError, match=r"\[start, stop\) pair of integers or null, got \[6\]"):
        build_ppo_config("navigation", "cohet_team", dynamics_loss_dims=[6])
