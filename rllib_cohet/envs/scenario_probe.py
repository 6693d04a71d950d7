"""What a scenario is, found by building it once: its agents, spaces and observation layout.

The number of agents and the spaces come from the scenario itself, not from a table: the
scenario is built once, on CPU, with one sub-env (:func:`probe_scenario`). The same build
checks the observation layout instead of assuming it. HetGPPO's node features drop the
agent's own absolute position and velocity (x_i = trim(o_i), Algorithm 1, line 5); all six
paper scenarios put them first in ``o``, but a scenario need not. Over a reset and
:data:`PROBE_STEPS` random steps, ``o[..., :P+V]`` is compared with the simulator's
``agent.state.pos, agent.state.vel`` (appended noise-free to every observation):

- they match everywhere: ``state_prefix=True``, those dims are dropped from x_i;
- they do not (other content, or observation noise): ``state_prefix=False``, the whole ``o``
  is x_i;
- ``o`` is *only* ``[p, v]``: nothing would be left, so the whole ``o`` is x_i.

The run's log says which (``logging`` warning where the whole observation is kept). The
relative edge features e_ij always use the appended noise-free p, v, so they do not depend
on this check.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass

import torch

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig

logger = logging.getLogger(__name__)

#: Random steps after the reset over which the layout is checked (our choice: enough for
#: every agent to have moved, cheap for a 20-agent scenario).
PROBE_STEPS = 5
#: Tolerances of "the observation starts with the state" (VMAS copies the state: exact up
#: to float32 rounding).
PREFIX_RTOL, PREFIX_ATOL = 1e-5, 1e-6


@dataclass(frozen=True)
class ScenarioInfo:
    """One scenario with one configuration, as built.

    Attributes:
        scenario: The ``env:`` name.
        n_agents: Number of agents.
        agent_names: VMAS's names of the agents, in order (agent_k is the k-th).
        layout: The observation layout, ``state_prefix`` checked.
        act_dim: Size of every agent's action.
        prefix_match: Whether ``o[..., :P+V] == [p, v]`` held at every probed step.
        prefix_error: Largest ``|o[..., :P+V] - [p, v]|`` seen (``inf`` if ``D < P+V``).
    """

    scenario: str
    n_agents: int
    agent_names: tuple[str, ...]
    layout: ObsLayout
    act_dim: int
    prefix_match: bool
    prefix_error: float

    @property
    def layout_note(self) -> str:
        """One line for the run's log: what the node features are, and why."""
        d, k = self.layout.obs_dim, self.layout.pos_dim + self.layout.vel_dim
        where = f"Scenario {self.scenario!r} (observation of {d} values)"
        if self.layout.state_prefix:
            return f"{where} starts with each agent's position and velocity: node features " \
                   f"are the other {d - k}."
        if self.prefix_match:
            return f"{where} is only each agent's position and velocity: kept whole as node " \
                   f"features (dropping them would leave none)."
        return f"{where} does not start with each agent's position and velocity (largest " \
               f"difference {self.prefix_error:.3g}): the whole observation is the node features."


def starts_with_state(
    o: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor
) -> tuple[bool, float]:
    """Whether ``o[..., :P+V] == [pos, vel]`` everywhere: ``[..., D], [..., P], [..., V]``.

    Returns:
        ``(match, largest absolute difference)``; ``(False, inf)`` when ``D < P + V``.
    """
    state = torch.cat([pos, vel], dim=-1)
    if o.shape[:-1] != state.shape[:-1]:
        raise ValueError(f"o {tuple(o.shape)} and pos/vel {tuple(state.shape)} differ in batch.")
    if o.shape[-1] < state.shape[-1]:
        return False, float("inf")
    head = o[..., : state.shape[-1]]
    error = float((head - state).abs().max()) if head.numel() else 0.0
    return bool(torch.allclose(head, state, rtol=PREFIX_RTOL, atol=PREFIX_ATOL)), error


_CACHE: dict[str, ScenarioInfo] = {}


def probe_scenario(config: VmasConfig) -> ScenarioInfo:
    """Builds ``config``'s scenario once (CPU, one sub-env, seed 0) and describes it.

    Cached per scenario, kwargs and heterogeneity within a process. Errors of the scenario
    (unknown kwargs, traits that do not apply, agents that differ in spaces) surface here,
    when the run is built.
    """
    key = json.dumps([config.scenario, config.scenario_kwargs, config.heterogeneity],
                     sort_keys=True, default=repr)
    if key not in _CACHE:
        _CACHE[key] = _probe(config)
    return _CACHE[key]


def _probe(config: VmasConfig) -> ScenarioInfo:
    probe_config = dataclasses.replace(config, device="cpu", seed=0,
                                       max_steps=PROBE_STEPS + 1)
    batch = VmasBatch(probe_config, num_envs=1)
    layout = batch.layout
    g = torch.Generator().manual_seed(0)
    low = torch.as_tensor(batch.action_space.low)
    high = torch.as_tensor(batch.action_space.high)
    seen = [batch.observe()]  # make_env has reset it, seeded
    for _ in range(PROBE_STEPS):
        u = torch.rand(1, batch.n_agents, batch.act_dim, generator=g)
        seen.append(batch.step(low + u * (high - low))[0])
    obs = torch.stack(seen)  # [T, 1, n, D + P + V]
    match, error = starts_with_state(
        layout.scenario_obs(obs), layout.position(obs), layout.velocity(obs)
    )
    state_prefix = match and layout.obs_dim > layout.pos_dim + layout.vel_dim
    info = ScenarioInfo(
        scenario=config.scenario,
        n_agents=batch.n_agents,
        agent_names=tuple(a.name for a in batch.agents),
        layout=dataclasses.replace(layout, state_prefix=state_prefix),
        act_dim=batch.act_dim,
        prefix_match=match,
        prefix_error=error,
    )
    log = logger.info if state_prefix else logger.warning
    log(info.layout_note)
    return info
