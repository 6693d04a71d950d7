"""The shared transition core: seeding, time limit, per-sub-env reset."""

import pytest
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


def _vmas_rng() -> list:
    from vmas.simulator.environment.environment import Environment

    return list(Environment.vmas_random_state)


def _set_vmas_rng(state: list) -> None:
    from vmas.simulator.environment.environment import Environment

    Environment.vmas_random_state[:] = list(state)


def _state(b) -> list[torch.Tensor]:
    return [v.clone() for _, v in b._state_tensors()]


@pytest.mark.parametrize("scenario", [
    "navigation", "sampling", "flocking", "reverse_transport", "joint_passage",
    "mpe/simple_spread"])
def test_batched_reset_done_equals_one_at_a_time_on_a_fixed_seed(scenario):
    """One VMAS reset call for any number of finished sub-envs. Running sub-envs: bit-equal
    to ``reset_at`` one env at a time, and to a twin never reset, now and in the steps after
    (the scenario's per-env buffers kept); finished ones: bit-equal to a full reset drawn
    from the same VMAS RNG state.

    joint_passage: VMAS's ``reset_at(i)`` also re-derives the rod (``joint agent_0
    agent_1``) of every *running* sub-env from its agents, moving it by ~1e-4; the batched
    reset leaves running sub-envs untouched, so there it is compared with the twin only.
    """
    batches = [VmasBatch(VmasConfig(scenario=scenario, max_steps=50), num_envs=4)
               for _ in range(4)]
    done = torch.tensor([True, False, True, False])
    keep = ~done
    rng0 = _vmas_rng()
    for b in batches:  # the same trajectory in all four (VMAS's RNG rewound each time)
        _set_vmas_rng(rng0)
        b.reset(seed=5)
        for t in range(3):
            b.step(_actions(b, t) * 0.5)
    rng = _vmas_rng()
    batched, single, full, twin = batches
    calls = []
    scen = batched.env.scenario
    original = scen.reset_world_at
    scen.reset_world_at = lambda env_index=None: (calls.append(env_index), original(env_index))
    _set_vmas_rng(rng)
    obs_b = batched.reset_done(done)
    scen.reset_world_at = original
    assert calls == [None]  # one vectorised VMAS reset, not one per finished sub-env
    _set_vmas_rng(rng)
    obs_s = single.reset_done_one_at_a_time(done)
    _set_vmas_rng(rng)
    full.env.reset(return_observations=False)
    obs_f, obs_t = full.observe(), twin.observe()
    assert torch.equal(obs_b[done], obs_f[done])
    assert torch.equal(obs_b[keep], obs_t[keep])
    for x, y in zip(_state(batched), _state(twin), strict=True):
        assert torch.equal(x[keep], y[keep])
    if scenario != "joint_passage":
        assert torch.equal(obs_b[keep], obs_s[keep])
        for x, y in zip(_state(batched), _state(single), strict=True):
            assert torch.equal(x[keep], y[keep])
    assert batched.t.tolist() == single.t.tolist() == [0, 3, 0, 3]
    assert batched.env.steps.tolist() == single.env.steps.tolist() == [0, 3, 0, 3]
    for t in range(3, 6):  # the running sub-envs go on exactly as if nothing was reset
        ob, rb, tb, ub = batched.step(_actions(batched, t) * 0.5)
        ot, rt, tt, ut = twin.step(_actions(twin, t) * 0.5)
        assert torch.equal(ob[keep], ot[keep]) and torch.equal(rb[keep], rt[keep])
        assert torch.equal(tb[keep], tt[keep]) and torch.equal(ub[keep], ut[keep])
