"""A task of your own: each agent is drawn to its own goal (a VMAS BaseScenario subclass)."""

import torch
from vmas.simulator.core import Agent, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario


class MyScenario(BaseScenario):
    def make_world(self, batch_dim: int, device: torch.device, **kwargs) -> World:
        n_agents = kwargs.pop("n_agents", 3)
        world = World(batch_dim, device)
        for i in range(n_agents):
            agent = Agent(name=f"agent_{i}", shape=Sphere(0.05))
            agent.goal = Landmark(name=f"goal_{i}", collide=False)
            world.add_agent(agent)
            world.add_landmark(agent.goal)
        return world

    def reset_world_at(self, env_index: int | None = None) -> None:
        for entity in self.world.agents + self.world.landmarks:
            pos = 2 * torch.rand(self.world.batch_dim, 2, device=self.world.device) - 1
            entity.set_pos(pos if env_index is None else pos[env_index], batch_index=env_index)

    def observation(self, agent: Agent) -> torch.Tensor:
        to_goal = agent.goal.state.pos - agent.state.pos
        return torch.cat([agent.state.pos, agent.state.vel, to_goal], dim=-1)

    def reward(self, agent: Agent) -> torch.Tensor:
        return -torch.linalg.vector_norm(agent.goal.state.pos - agent.state.pos, dim=-1)
