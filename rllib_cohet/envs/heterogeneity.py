"""Per-agent physical traits: how agents of one scenario are made to differ.

The paper evaluates agents that differ in size, speed and observation (lidar) range, yet in
five of the six stock VMAS scenarios all agents are identical (only ``joint_passage`` has
kwargs for asymmetry). Traits are set on the VMAS agents after the world is built and before
the first episode starts:

========================  ================================================================
trait                     what it sets on each VMAS agent
========================  ================================================================
``radius``                the agent's sphere radius (size: collisions, lidar visibility)
``mass``                  ``agent.mass`` (inertia: how much a force accelerates it)
``max_speed``             ``agent.max_speed`` (velocity cap applied by the physics)
``u_multiplier``          ``agent.action.u_multiplier`` (force per unit action: its "strength")
``lidar_range``           the range of every :class:`~vmas.simulator.sensors.Lidar` it carries
========================  ================================================================

A traits spec maps a trait name to one value per agent (a list of ``n_agents`` values), or to
a single number for all agents. :data:`PRESETS` holds the heterogeneous default of each
paper scenario, the one place presets live; configs name a preset instead of copying values.
Any other scenario (every other VMAS scenario, a user's class) runs its stock agents by
default; a traits spec works on it wherever its agents carry the trait (a ``lidar_range`` on
an agent without a lidar, or a ``radius`` on an agent that is not a sphere, is an error
naming the agent).
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any

from vmas.simulator.core import Agent, Sphere
from vmas.simulator.sensors import Lidar

TRAITS: tuple[str, ...] = ("radius", "mass", "max_speed", "u_multiplier", "lidar_range")

#: Heterogeneous default per scenario, as repeating patterns over agents (agent k takes
#: element k % len(pattern)) so the same preset serves 2 or 16 agents. Values are chosen
#: around each scenario's own defaults (noted per line); they are our choice: the paper
#: names the kinds of heterogeneity but gives no values.
PRESETS: dict[str, dict[str, tuple[float, ...]]] = {
    # default radius 0.05, lidar 0.2: different sizes and strengths
    "flocking": {"radius": (0.04, 0.05, 0.06, 0.07), "u_multiplier": (1.2, 1.0, 0.9, 0.8)},
    # default radius 0.1: small agents are fast, large ones slow
    "navigation": {
        "radius": (0.06, 0.08, 0.1, 0.12),
        "u_multiplier": (1.3, 1.1, 0.9, 0.7),
        "max_speed": (1.2, 1.0, 0.8, 0.6),
    },
    # default mass 1, u_multiplier 0.5: different masses and pushing strengths
    "reverse_transport": {"mass": (1.0, 1.5, 2.0, 2.5), "u_multiplier": (0.6, 0.5, 0.45, 0.4)},
    # default lidar 0.2 (the paper: "LIDARs with varying ranges")
    "sampling": {"lidar_range": (0.1, 0.2, 0.35)},
    # heterogeneous through its own kwargs already (asym_package=True: a mass on one side
    # of the linkage; max_speed_1 caps one agent); no extra traits.
    "joint_passage": {},
    # default size 0.15, no speed cap: different sizes and strengths
    "mpe/simple_spread": {"radius": (0.1, 0.15, 0.2), "u_multiplier": (1.2, 1.0, 0.8)},
}


def resolve_traits(
    scenario: str, heterogeneity: str | dict[str, Any] | None, n_agents: int
) -> dict[str, list[float]]:
    """Turns a heterogeneity setting into one value per agent for each trait.

    Args:
        scenario: Scenario name (``env:``).
        heterogeneity: ``"preset"`` (the scenario's entry in :data:`PRESETS`), ``"none"``
            (the stock agents), ``None`` (the default: ``"preset"`` where the scenario has
            one, else ``"none"``), or a traits spec ``{trait: value or [value per agent]}``.
        n_agents: Number of agents in the scenario.

    Returns:
        ``{trait: [v_0, ..., v_{n-1}]}`` for the traits that are set.
    """
    if heterogeneity is None:
        heterogeneity = "preset" if scenario in PRESETS else "none"
    if heterogeneity == "none":
        return {}
    if heterogeneity == "preset":
        if scenario not in PRESETS:
            raise ValueError(
                f"heterogeneity 'preset': scenario {scenario!r} has no preset (presets exist "
                f"for {sorted(PRESETS)}); use 'none' or a traits dict {{trait: values}}."
            )
        return {
            t: [float(p[k % len(p)]) for k in range(n_agents)]
            for t, p in PRESETS[scenario].items()
        }
    if not isinstance(heterogeneity, dict):
        raise ValueError(
            f"heterogeneity must be 'preset', 'none' or a dict {{trait: values}}, "
            f"got {heterogeneity!r}."
        )
    resolved = {}
    for trait, values in heterogeneity.items():
        if trait not in TRAITS:
            match = difflib.get_close_matches(trait, TRAITS, n=1)
            hint = f" Did you mean {match[0]!r}?" if match else ""
            raise ValueError(f"Unknown trait {trait!r}.{hint} Valid traits: {list(TRAITS)}.")
        if not isinstance(values, Sequence):
            values = [values] * n_agents
        if len(values) != n_agents:
            raise ValueError(
                f"Trait {trait!r} has {len(values)} values but the scenario has {n_agents} "
                f"agents: give one value per agent or a single number."
            )
        if any(float(v) <= 0 for v in values):
            raise ValueError(f"Trait {trait!r} values must be > 0, got {list(values)}.")
        resolved[trait] = [float(v) for v in values]
    return resolved


def apply_traits(agents: Sequence[Agent], traits: dict[str, list[float]]) -> None:
    """Sets resolved ``traits`` (see :func:`resolve_traits`) on the VMAS ``agents`` in place."""
    for trait, values in traits.items():
        for agent, value in zip(agents, values, strict=True):
            _SETTERS[trait](agent, value)


def agent_traits(agent: Agent) -> dict[str, float | None]:
    """The current trait values of one VMAS agent (for tests and for logging)."""
    lidars = [s for s in agent.sensors if isinstance(s, Lidar)]
    return {
        "radius": getattr(agent.shape, "radius", None),
        "mass": float(agent.mass),
        "max_speed": agent.max_speed,
        "u_multiplier": agent.action.u_multiplier,
        "lidar_range": lidars[0]._max_range if lidars else None,
    }


def _set_radius(agent: Agent, value: float) -> None:
    if not isinstance(agent.shape, Sphere):
        raise ValueError(
            f"Agent {agent.name} is a {type(agent.shape).__name__}, not a sphere: radius does "
            f"not apply to it."
        )
    agent._shape = Sphere(radius=value)


def _set_mass(agent: Agent, value: float) -> None:
    agent.mass = value


def _set_max_speed(agent: Agent, value: float) -> None:
    agent._max_speed = value


def _set_u_multiplier(agent: Agent, value: float) -> None:
    agent.action._u_multiplier = value
    agent.action._u_multiplier_tensor = None  # VMAS caches it lazily


def _set_lidar_range(agent: Agent, value: float) -> None:
    lidars = [s for s in agent.sensors if isinstance(s, Lidar)]
    if not lidars:
        raise ValueError(f"Agent {agent.name} has no lidar: lidar_range does not apply here.")
    for lidar in lidars:
        lidar._max_range = value


_SETTERS = {
    "radius": _set_radius,
    "mass": _set_mass,
    "max_speed": _set_max_speed,
    "u_multiplier": _set_u_multiplier,
    "lidar_range": _set_lidar_range,
}
