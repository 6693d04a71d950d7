"""One batched VMAS env as stacked tensors: the transition code both env paths share.

:class:`VmasBatch` steps ``num_envs`` sub-envs of one scenario at once and speaks in tensors
with an agent axis (``[N, n, ...]``), adds the time limit VMAS lacks, and resets finished
sub-envs without touching the others. The RLlib :class:`~rllib_cohet.envs.VmasMultiAgentEnv`
(stock path, ``num_envs=1``) and the batched :class:`~rllib_cohet.envs.VmasEnvRunner`
(fast path) both sit on it, so they cannot disagree about a transition.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import vmas

from rllib_cohet.envs.heterogeneity import apply_traits, resolve_traits
from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.envs.scenarios import check_scenario_kwargs, scenario_to_build
from rllib_cohet.settings import EnvSettings


class VmasConfig(EnvSettings):
    """What defines a VMAS env: :class:`~rllib_cohet.settings.EnvSettings` (the ``env_config``
    keys of our RLlib env, with their defaults), checked against the scenario."""

    @classmethod
    def from_dict(cls, config: dict[str, Any]) -> VmasConfig:
        """Builds a config from an ``env_config`` dict, rejecting unknown keys and kwargs."""
        cfg = cls.from_env_config(config)
        check_scenario_kwargs(cfg.scenario, cfg.scenario_kwargs)
        return cfg


def _raise_unused_kwargs(caught: list[warnings.WarningMessage]) -> None:
    """VMAS's warning about scenario kwargs it did not use, as an error; others re-issued."""
    for w in caught:
        message = str(w.message)
        if "passed but not used by the scenario" in message:
            raise ValueError(message.split(" This will turn")[0])
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _check_alike(scenario: str, what: str, agents: list, spaces: list) -> None:
    """All agents' spaces are vectors of one size (and actions of one range), or an error.

    VMAS builds its spaces with the ``gym`` package (not ``gymnasium``): a Box is recognised
    by its bounds.
    """
    for agent, space in zip(agents, spaces, strict=True):
        if not (hasattr(space, "low") and space.shape is not None and len(space.shape) == 1):
            raise ValueError(
                f"Scenario {scenario!r}: agent {agent.name} has a {what} space {space}; this "
                f"plugin needs flat vector (Box) {what}s."
            )

    def kind(space) -> str:  # what must agree: the size (and an action's range)
        if what == "observation":
            return str(space.shape)
        return f"{space.shape} in [{space.low.tolist()}, {space.high.tolist()}]"

    kinds: dict[str, list[str]] = {}
    for agent, space in zip(agents, spaces, strict=True):
        kinds.setdefault(kind(space), []).append(agent.name)
    if len(kinds) > 1:
        groups = "; ".join(f"{names} {k}" for k, names in kinds.items())
        raise ValueError(
            f"Scenario {scenario!r}: agents differ in {what}: {groups}. One joint "
            f"module runs all agents on stacked tensors, so every agent needs the same "
            f"{what} {'size' if what == 'observation' else 'size and range'}; this scenario "
            f"cannot run here."
        )


def agent_ids(n_agents: int) -> list[str]:
    """RLlib agent ids ``agent_0 .. agent_{n-1}`` (VMAS's own order)."""
    return [f"agent_{k}" for k in range(n_agents)]


class VmasBatch:
    """``num_envs`` VMAS sub-envs stepped together, with tensors ``[N, n, ...]``.

    Observations follow :class:`~rllib_cohet.envs.obs_layout.ObsLayout`: the scenario's
    observation, then noise-free position and velocity. Every agent must have the same
    observation size and action space (one joint module runs all agents on stacked tensors);
    scenarios whose agents differ are refused with an error naming the agents. Whether the
    scenario's observation starts with the agent's state is not checked here (that takes
    steps): :func:`~rllib_cohet.envs.scenario_probe.probe_scenario` does it once per run, so
    ``layout.state_prefix`` keeps its default.
    """

    def __init__(self, config: VmasConfig, num_envs: int) -> None:
        self.config = config
        self.num_envs = num_envs
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            self.env = vmas.make_env(
                scenario_to_build(config.scenario, config.vmas_semantics),
                num_envs=num_envs,
                device=config.device,
                continuous_actions=True,
                terminated_truncated=True,
                seed=config.seed,
                **config.scenario_kwargs,
            )
        _raise_unused_kwargs(caught)
        self.agents = self.env.agents
        self.n_agents = len(self.agents)
        self.agent_ids = agent_ids(self.n_agents)
        try:
            self.traits = resolve_traits(config.scenario, config.heterogeneity, self.n_agents)
            apply_traits(self.agents, self.traits)
        except ValueError as e:
            raise ValueError(f"heterogeneity: {e}") from None

        obs_spaces, act_spaces = self.env.observation_space.spaces, self.env.action_space.spaces
        _check_alike(config.scenario, "observation", self.agents, obs_spaces)
        _check_alike(config.scenario, "action", self.agents, act_spaces)
        self.layout = ObsLayout(obs_dim=obs_spaces[0].shape[0])
        act = act_spaces[0]
        self.act_dim = act.shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.layout.size,), np.float32)
        self.action_space = gym.spaces.Box(
            np.asarray(act.low, np.float32), np.asarray(act.high, np.float32), dtype=np.float32
        )
        self.t = torch.zeros(num_envs, dtype=torch.long, device=self.env.device)

    # ---------------------------------------------------------------- observations

    def observe(self) -> torch.Tensor:
        """Current observations of all sub-envs and agents, ``[N, n, D + P + V]``."""
        o = self.env.get_from_scenario(
            get_observations=True, get_rewards=False, get_infos=False, get_dones=False
        )[0]
        return self._assemble(o)

    def _assemble(self, o: list[torch.Tensor]) -> torch.Tensor:
        p = torch.stack([a.state.pos for a in self.agents], dim=1)
        v = torch.stack([a.state.vel for a in self.agents], dim=1)
        return torch.cat([torch.stack(o, dim=1), p, v], dim=-1).float()

    # ---------------------------------------------------------------- transitions

    def reset(self, seed: int | None = None) -> torch.Tensor:
        """Resets every sub-env (seeding first if ``seed`` is given); returns observations."""
        if seed is not None:
            self.env.seed(seed)
        self.env.reset(return_observations=False)
        self.t.zero_()
        return self.observe()

    def reset_done(self, done: torch.Tensor) -> torch.Tensor:
        """Resets the sub-envs where ``done`` ([N] bool) holds; returns all observations.

        VMAS resets either all sub-envs in one batched call or one index at a time, so
        when all are done (the usual case: every episode is truncated at ``max_steps``) it
        takes the batched call, else one ``reset_at`` per finished sub-env.
        """
        if bool(done.all()):
            self.env.reset(return_observations=False)
            self.t.zero_()
        else:
            for i in done.nonzero().flatten().tolist():
                self.env.reset_at(i, return_observations=False)
            self.t[done] = 0
        return self.observe()

    def step(
        self, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Steps all sub-envs with ``actions`` ``[N, n, A]`` (as applied to the env).

        Returns:
            ``(obs [N, n, D+P+V], rewards [N, n], terminated [N], truncated [N])``;
            ``obs`` is the terminal observation where an episode ended. Truncation
            (time limit) is only reported where the episode did not terminate.
        """
        actions = actions.to(self.env.device)
        o, rewards, terminated, _, _ = self.env.step(list(actions.unbind(dim=1)))
        self.t += 1
        terminated = terminated.reshape(self.num_envs)
        truncated = (self.t >= self.config.max_steps) & ~terminated
        # Some scenarios (e.g. wheel) give each reward as [N, 1] rather than [N].
        rewards = torch.stack([r.reshape(self.num_envs) for r in rewards], dim=1)
        return self._assemble(o), rewards.float(), terminated, truncated
