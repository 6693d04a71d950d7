"""VMAS joint passage with its collision penalty computed for all entity pairs at once.

VMAS's joint passage (``vmas.scenarios.joint_passage``, VMAS 1.5) gives ``collision_reward``
(the reference profile: -0.06) for every pair closer than ``min_collision_distance``: each of
the two agents and the package's mass against each colliding passage box and each of the 4
walls, and the rod against each box. It asks ``World.get_distance`` once per pair, a dozen
small tensor ops each time: with 13 boxes that is 64 calls per step, about 40% of the
scenario's step at 30 sub-envs (the reward alone was 12.6 of 33 CPU seconds of one
6000-step sample, cProfile).

:class:`JointPassageScenario` is that scenario with the same reward, computed by the same
VMAS geometry functions (``_get_closest_point_box``, ``_get_closest_point_line``,
``_get_closest_line_box``) called once per kind of pair on entities stacked along new
dimensions, instead of once per pair. Every entry is the same elementwise arithmetic, so
the distances are VMAS's bit for bit; the penalty is VMAS's too: VMAS adds
``collision_reward`` once per colliding pair to a zeroed tensor, so a sub-env with ``k``
collisions holds ``k`` sequential float32 additions of it, which a table built once with
the same additions gives exactly. ``tests/test_joint_passage_scenario.py`` checks rewards,
observations and the collision term ``torch.equal`` to VMAS's own scenario over many steps
with collisions. Everything else (the shaping terms, the physics, observations) is VMAS's
own code: ``reward`` calls VMAS's with the colliding passages and the walls hidden, then adds
the penalty. :func:`~rllib_cohet.envs.scenarios.scenario_to_build` builds it whenever
``env: joint_passage``.
"""

from __future__ import annotations

import torch
from vmas.scenarios.joint_passage import Scenario
from vmas.simulator.core import Agent
from vmas.simulator.physics import (
    _get_closest_line_box,
    _get_closest_point_box,
    _get_closest_point_line,
)
from vmas.simulator.utils import LINE_MIN_DIST


class JointPassageScenario(Scenario):
    """VMAS's joint passage; the collision penalty of :meth:`reward` without a loop over pairs."""

    def reward(self, agent: Agent) -> torch.Tensor:
        """VMAS's joint passage reward (shared by both agents, computed for the first)."""
        if agent != self.world.agents[0]:
            return self.rew
        passages, walls = self.passages, self.walls
        # VMAS's own reward with nothing to collide with: every term but the penalty.
        self.passages, self.walls = [p for p in passages if not p.collide], []
        try:
            super().reward(agent)
        finally:
            self.passages, self.walls = passages, walls
        self.collision_rew.copy_(self._penalty_of(self.collision_counts(), self._most_pairs()))
        self.rew = self.pos_rew + self.rot_rew + self.collision_rew + self.energy_rew
        return self.rew

    def collision_counts(self) -> torch.Tensor:
        """``[B]`` how many pairs are closer than ``min_collision_distance`` in each sub-env.

        The pairs of VMAS's reward: every sphere (the agents, and the mass with
        ``asym_package``) with every colliding passage box and every wall, and the rod (the
        joint's line) with every colliding box.
        """
        world, near = self.world, self.min_collision_distance
        spheres = self.world.agents + ([self.mass] if self.asym_package else [])
        boxes = [p for p in self.passages if p.collide]
        count = torch.zeros(world.batch_dim, dtype=torch.long, device=world.device)
        s_pos = torch.stack([s.state.pos for s in spheres], 1)  # [B, S, 2]
        radius = torch.tensor([s.shape.radius for s in spheres], device=world.device)
        if boxes:
            # is_overlapping's threshold, radius + LINE_MIN_DIST, summed as Python floats
            touch = torch.tensor([s.shape.radius + LINE_MIN_DIST for s in spheres],
                                 device=world.device)
            count += (_sphere_box_distance(s_pos, radius, touch, boxes) <= near).sum((1, 2))
            count += (_box_line_distance(boxes, self.joint.landmark) <= near).sum(1)
        if self.walls:
            walls = (_sphere_line_distance(s_pos, radius, self.walls) <= near).sum((1, 2))
            count += self.wall_contact_repeats() * walls
        return count

    def wall_contact_repeats(self) -> int:
        """How many times one sphere-wall contact is counted: once in VMAS 1.5 (under
        ``vmas_semantics: "1.2"`` once per passage box, see
        :class:`~rllib_cohet.envs.vmas_semantics.JointPassage12`)."""
        return 1

    def _most_pairs(self) -> int:
        """How many pairs :meth:`collision_counts` looks at (the largest count)."""
        spheres = len(self.world.agents) + int(self.asym_package)
        boxes = sum(p.collide for p in self.passages)
        return spheres * (boxes + self.wall_contact_repeats() * len(self.walls)) + boxes

    def _penalty_of(self, count: torch.Tensor, size: int) -> torch.Tensor:
        """``count`` sequential float32 additions of ``collision_reward`` to 0, per sub-env."""
        table = getattr(self, "_penalty_table", None)
        if table is None or table.numel() <= size or self._penalty_value != self.collision_reward:
            sums = [torch.zeros((), device=self.world.device)]
            for _ in range(size):
                sums.append(sums[-1] + self.collision_reward)
            self._penalty_table, self._penalty_value = torch.stack(sums), self.collision_reward
        return self._penalty_table[count]


def _same(values: list, what: str) -> float:
    if any(v != values[0] for v in values):
        raise ValueError(f"joint passage: the {what} differ ({values}); VMAS makes them equal")
    return values[0]


def _sphere_box_distance(
    s_pos: torch.Tensor, radius: torch.Tensor, touch: torch.Tensor, boxes: list
) -> torch.Tensor:
    """``[B, S, K]`` VMAS's ``World.get_distance(sphere, box)`` for every pair (-1: overlap)."""
    b, s, k = s_pos.shape[0], s_pos.shape[1], len(boxes)
    box_pos = torch.stack([x.state.pos for x in boxes], 1)[:, None].expand(b, s, k, 2)
    box_rot = torch.stack([x.state.rot for x in boxes], 1)[:, None].expand(b, s, k, 1)
    width = _same([x.shape.width for x in boxes], "box widths")
    length = _same([x.shape.length for x in boxes], "box lengths")
    full = (b, s, k)
    width = torch.tensor(width, dtype=torch.float32, device=s_pos.device).expand(full)
    length = torch.tensor(length, dtype=torch.float32, device=s_pos.device).expand(full)
    point = s_pos[:, :, None].expand(b, s, k, 2)
    closest = _get_closest_point_box(box_pos, box_rot, width, length, point)
    to_closest = torch.linalg.vector_norm(point - closest, dim=-1)
    r = radius[None, :, None]
    dist = (to_closest - LINE_MIN_DIST) - r
    # World.is_overlapping(sphere, box): the centre inside the box, or touching it.
    inside = torch.linalg.vector_norm(point - box_pos, dim=-1) < torch.linalg.vector_norm(
        box_pos - closest, dim=-1
    )
    touching = to_closest < touch[None, :, None]
    return torch.where(inside + touching, -1.0, dist)


def _sphere_line_distance(
    s_pos: torch.Tensor, radius: torch.Tensor, lines: list
) -> torch.Tensor:
    """``[B, S, L]`` VMAS's ``World.get_distance(sphere, line)`` for every pair."""
    b, s, n = s_pos.shape[0], s_pos.shape[1], len(lines)
    line_pos = torch.stack([x.state.pos for x in lines], 1)[:, None].expand(b, s, n, 2)
    line_rot = torch.stack([x.state.rot for x in lines], 1)[:, None].expand(b, s, n, 1)
    length = _same([x.shape.length for x in lines], "wall lengths")
    point = s_pos[:, :, None].expand(b, s, n, 2)
    closest = _get_closest_point_line(line_pos, line_rot, length, point)
    return (torch.linalg.vector_norm(point - closest, dim=-1) - LINE_MIN_DIST) - radius[
        None, :, None
    ]


def _box_line_distance(boxes: list, line) -> torch.Tensor:
    """``[B, K]`` VMAS's ``World.get_distance(box, line)`` for every box."""
    box_pos = torch.stack([x.state.pos for x in boxes], 1)
    b, k = box_pos.shape[:2]
    box_rot = torch.stack([x.state.rot for x in boxes], 1)
    device = box_pos.device

    def full(value: float) -> torch.Tensor:
        return torch.tensor(value, dtype=torch.float32, device=device).expand(b, k)

    point_box, point_line = _get_closest_line_box(
        box_pos, box_rot,
        full(_same([x.shape.width for x in boxes], "box widths")),
        full(_same([x.shape.length for x in boxes], "box lengths")),
        line.state.pos[:, None].expand(b, k, 2), line.state.rot[:, None].expand(b, k, 1),
        full(line.shape.length),
    )
    return torch.linalg.vector_norm(point_box - point_line, dim=-1) - LINE_MIN_DIST
