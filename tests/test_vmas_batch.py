"""The shared transition core: seeding, time limit, per-sub-env reset."""

import torch

from rllib_cohet.envs import ObsLayout, VmasBatch, VmasConfig


def _batch(num_envs=4, **kw):
    return VmasBatch(VmasConfig(scenario="navigation", **kw), num_envs=num_envs)


def _actions(b, t):
    g = torch.Generator().manual_seed(t)
    return torch.rand(b.num_envs, b.n_agents, 2, generator=g) * 2 - 1


def test_same_seed_same_initial_states_and_transitions():
    runs = []
    for _ in range(2):
        b = _batch()
        obs = [b.reset(seed=7)]
        for t in range(5):
            o, r, *_ = b.step(_actions(b, t))
            obs.append(o)
            obs.append(r)
        runs.append(obs)
    for x, y in zip(*runs, strict=True):
        assert torch.equal(x, y)
    other = _batch().reset(seed=8)
    assert not torch.equal(runs[0][0], other)


def test_truncation_at_max_steps():
    b = _batch(max_steps=3)
    b.reset(seed=0)
    for t in range(3):
        _, _, terminated, truncated = b.step(_actions(b, t))
    assert truncated.all() and not terminated.any()


def test_reset_done_resets_only_finished_sub_envs():
    b = _batch()
    b.reset(seed=0)
    for t in range(3):
        before, *_ = b.step(_actions(b, t))
    done = torch.tensor([False, True, False, True])
    after = b.reset_done(done)
    assert torch.equal(after[~done], before[~done])
    assert not torch.equal(after[done], before[done])
    assert b.t.tolist() == [3, 0, 3, 0]
    assert b.env.steps.tolist() == [3, 0, 3, 0]


def test_observation_layout_is_named():
    b = _batch()
    obs = b.reset(seed=0)
    layout = b.layout
    assert layout == ObsLayout(obs_dim=18)
    assert obs.shape == (4, 4, layout.size)
    pos = torch.stack([a.state.pos for a in b.agents], dim=1)
    assert torch.equal(layout.position(obs), pos)
    assert layout.features(obs).shape[-1] == layout.feature_dim == 14
    # the features are the scenario observation without its absolute pos/vel
    assert torch.equal(layout.features(obs), layout.scenario_obs(obs)[..., 4:])
