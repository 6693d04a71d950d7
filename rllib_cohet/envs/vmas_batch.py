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


def _get(holder: Any, key: Any) -> Any:
    if isinstance(holder, dict):
        return holder.get(key)
    if isinstance(holder, list):
        return holder[key] if key < len(holder) else None
    return vars(holder).get(key)


def _resolve(root: Any, path: tuple[Any, ...]) -> Any:
    """The object at ``path`` below ``root`` (None if the path no longer leads anywhere)."""
    obj = root
    for key in path:
        obj = _get(obj, key) if isinstance(obj, dict | list) or hasattr(obj, "__dict__") \
            else None
        if obj is None:
            return None
    return obj


def _set(holder: Any, key: Any, value: torch.Tensor) -> None:
    if isinstance(holder, dict | list):
        holder[key] = value
    else:
        object.__setattr__(holder, key, value)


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
        """Resets the sub-envs where ``done`` ([N] bool, on VMAS's device) holds; returns all
        observations.

        VMAS 1.5.2 resets either every sub-env in one vectorised call or one index at a time
        (``reset_at``: one scenario call, and the host syncs of its spawning loops, per
        sub-env). Here it is always the vectorised call, followed by ``torch.where`` that
        gives the running sub-envs their state back on every per-sub-env tensor of the world
        and the scenario (:meth:`_state_tensors`): one VMAS call for any number of finished
        sub-envs, and no host sync of its own (``done`` never leaves the device).
        """
        root = self.env.scenario
        saved = [(path, value, value.clone()) for path, value in self._state_tensors()]
        steps = self.env.steps.clone()
        self.env.reset(return_observations=False)
        keep = ~done.to(torch.bool)
        for path, value, old in saved:
            holder = _resolve(root, path[:-1])  # found again: the reset may rebuild holders
            new = None if holder is None else _get(holder, path[-1])
            if not (isinstance(new, torch.Tensor) and new.shape == old.shape
                    and new.dtype == old.dtype):
                continue
            mixed = torch.where(keep.view(-1, *(1,) * (old.dim() - 1)), old, new)
            if new is value and all(st > 0 for st in value.stride()):
                value.copy_(mixed)  # reset in place (possibly shared): keep the object
            else:  # a new tensor, or an expanded view that cannot be written in place
                _set(holder, path[-1], mixed)
        self.env.steps = torch.where(keep, steps, self.env.steps)
        self.t = torch.where(keep, self.t, torch.zeros_like(self.t))
        return self.observe()

    def reset_done_one_at_a_time(self, done: torch.Tensor) -> torch.Tensor:
        """What :meth:`reset_done` replaces: one ``reset_at`` per finished sub-env (host
        syncs: the indices). Kept as the reference its tests compare against."""
        for i in done.nonzero().flatten().tolist():
            self.env.reset_at(i, return_observations=False)
        self.t[done] = 0
        return self.observe()

    def _state_tensors(self) -> list[tuple[tuple[Any, ...], torch.Tensor]]:
        """Every tensor with a leading sub-env axis reachable from the scenario and its world
        (entities, their states, actions, dynamics, sensors, the scenario's own buffers and
        distributions), as ``(path from the scenario, tensor)``; a path's keys are attribute
        names, dict keys or list indices. Found by walking ``__dict__`` of VMAS's, this
        package's and the scenario's own objects (and ``torch.distributions``)."""
        scenario = self.env.scenario
        own = {type(scenario).__module__.partition(".")[0], "vmas", "rllib_cohet"}
        n = self.num_envs
        found: list[tuple[tuple[Any, ...], torch.Tensor]] = []
        seen: set[int] = {id(self.env)}

        def visit(obj: Any, path: tuple[Any, ...]) -> None:
            if id(obj) in seen or len(path) > 8:
                return
            seen.add(id(obj))
            if isinstance(obj, dict):
                items = list(obj.items())
            elif isinstance(obj, list):
                items = list(enumerate(obj))
            elif (type(obj).__module__.partition(".")[0] in own
                  or isinstance(obj, torch.distributions.Distribution)) \
                    and hasattr(obj, "__dict__"):
                items = list(vars(obj).items())
            else:
                return
            for key, value in items:
                if isinstance(value, torch.Tensor):
                    if value.dim() >= 1 and value.shape[0] == n and not value.requires_grad:
                        found.append(((*path, key), value))
                elif isinstance(value, dict | list) or hasattr(value, "__dict__"):
                    visit(value, (*path, key))

        visit(scenario, ())
        return found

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
