"""``environment.vmas_semantics: "1.2"``: three scenarios as VMAS 1.2.x computed them.

The CoHet authors ran VMAS 1.2.11 / 1.2.12; this project runs VMAS 1.5.2, whose versions of
three of the paper's scenarios give different numbers for the same actions. Under
``vmas_semantics: "1.2"`` (:class:`~rllib_cohet.settings.EnvSettings`) the env is built from
the classes below: VMAS 1.5.2's scenario with only that difference put back.

============================  ============================================================
scenario                      what VMAS 1.2.x did (and 1.5.2 does not)
============================  ============================================================
``joint_passage``             the wall-collision term sits inside the loop over *every*
                              passage box (14 with the default sizes, the open ones too),
                              so one sphere touching one wall costs
                              ``n_boxes * collision_reward`` per step, not
                              ``collision_reward`` (VMAS fixed it in PR #168)
``reverse_transport``         ``package_mass`` is read but ignored: the package weighs 50;
                              the world has the defaults ``substeps=1``,
                              ``collision_force=100`` (1.5.2: the kwarg, 5 and 500)
``mpe/simple_spread``         each agent's reward is the landmark term once (minus the
                              minimum agent distance to each landmark, summed) minus 1 per
                              other agent it overlaps; from 1.2.13 every agent gets the sum
                              of those per-agent rewards, i.e. about n_agents x as much
============================  ============================================================

Everything else (observations, resets, the other reward terms) is VMAS 1.5.2's own code.
Not reproduced: VMAS 1.2.11's simple_spread also placed the agents and landmarks of every
sub-env at one shared random layout per reset (1.5.2 draws one per sub-env), and VMAS's
physics engine itself changed between the versions.
"""

from __future__ import annotations

import torch
from vmas.scenarios import reverse_transport
from vmas.scenarios.mpe import simple_spread
from vmas.simulator.core import Agent, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import COLLISION_FORCE

from rllib_cohet.envs.joint_passage_scenario import JointPassageScenario
from rllib_cohet.settings import VMAS_1_2_SCENARIOS, ExperimentError

#: VMAS 1.2.x's reverse-transport package mass, whatever ``package_mass`` says.
PACKAGE_MASS_1_2: float = 50.0
#: VMAS 1.2.x's reverse-transport world: ``World``'s defaults (``substeps``, collision force).
SUBSTEPS_1_2: int = 1
COLLISION_FORCE_1_2: float = float(COLLISION_FORCE)


class JointPassage12(JointPassageScenario):
    """Joint passage with VMAS 1.2.x's collision term: each sphere-wall contact counted once
    per passage box (``len(self.passages)``, open boxes included)."""

    def wall_contact_repeats(self) -> int:
        return len(self.passages)


class ReverseTransport12(reverse_transport.Scenario):
    """Reverse transport with VMAS 1.2.x's package mass (50) and world (1 substep,
    collision force 100)."""

    def make_world(self, batch_dim: int, device: torch.device, **kwargs) -> World:
        world = super().make_world(batch_dim, device, **kwargs)
        self.package.mass = PACKAGE_MASS_1_2
        # World has no setters for these; its constructor stores exactly these three.
        world._substeps = SUBSTEPS_1_2
        world._sub_dt = world._dt / SUBSTEPS_1_2
        world._collision_force = COLLISION_FORCE_1_2
        return world


class SimpleSpread12(simple_spread.Scenario):
    """MPE simple spread with VMAS 1.2.11's per-agent reward.

    ``r_i = -sum_l min_j |p_j - p_l| - #{j != i : agent j overlaps agent i}`` (the overlap
    term only for an agent that collides). Both parts are computed once per step, for the
    first agent, on stacked tensors.
    """

    def reward(self, agent: Agent) -> torch.Tensor:
        agents = self.world.agents
        if agent is agents[0]:
            pos = torch.stack([a.state.pos for a in agents], 1)  # [B, n, 2]
            marks = torch.stack([m.state.pos for m in self.world.landmarks], 1)  # [B, L, 2]
            closest = torch.linalg.vector_norm(pos[:, :, None] - marks[:, None], dim=-1).min(1)[0]
            self.landmark_rew = -closest.sum(-1)  # [B]
            radius = torch.tensor([a.shape.radius for a in agents], device=pos.device)
            # World.get_distance(a_j, a_i) for spheres: (|p_j - p_i| - r_j) - r_i; [B, j, i]
            gap = (torch.linalg.vector_norm(pos[:, :, None] - pos[:, None], dim=-1)
                   - radius[:, None]) - radius[None, :]
            others = ~torch.eye(len(agents), dtype=torch.bool, device=pos.device)
            self.overlaps = ((gap < 0) & others).sum(1)  # [B, i]
        if not agent.collide:
            return self.landmark_rew
        return self.landmark_rew - self.overlaps[:, agents.index(agent)]


#: Scenario -> its VMAS 1.2.x class (``vmas_semantics: "1.2"``).
SCENARIOS_1_2: dict[str, type[BaseScenario]] = {
    "joint_passage": JointPassage12,
    "reverse_transport": ReverseTransport12,
    "mpe/simple_spread": SimpleSpread12,
}
assert tuple(SCENARIOS_1_2) == VMAS_1_2_SCENARIOS


def scenario_1_2(name: str) -> BaseScenario:
    """A new instance of scenario ``name`` as VMAS 1.2.x computed it.

    Raises:
        ExperimentError: ``name`` is not one of :data:`SCENARIOS_1_2`.
    """
    if name not in SCENARIOS_1_2:
        raise ExperimentError(
            f"environment.vmas_semantics '1.2' is defined for {list(SCENARIOS_1_2)} only, "
            f"not {name!r}; use '1.5' (the default) for it")
    return SCENARIOS_1_2[name]()
