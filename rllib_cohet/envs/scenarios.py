"""The six VMAS scenarios of the paper, and validation of their keyword arguments.

VMAS itself only *warns* about scenario kwargs it did not use, so a misspelt kwarg silently
runs the default scenario. Here the valid kwargs are read from the scenario's own
``make_world`` source (every VMAS scenario reads its options with ``kwargs.pop("name", ...)``
or ``kwargs.get``), and anything else is an error that lists what is valid.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import inspect
import re
from typing import Any

from vmas.simulator.scenario import BaseScenario

#: Scenario name (as used in our configs) -> module holding VMAS's ``Scenario`` class.
SCENARIOS: dict[str, str] = {
    "flocking": "vmas.scenarios.flocking",
    "navigation": "vmas.scenarios.navigation",
    "reverse_transport": "vmas.scenarios.reverse_transport",
    "sampling": "vmas.scenarios.sampling",
    "joint_passage": "vmas.scenarios.joint_passage",
    "mpe/simple_spread": "vmas.scenarios.mpe.simple_spread",
}

#: Agents each scenario has by default in VMAS 1.5.2 (``joint_passage`` always has two);
#: checked against the real scenarios in the tests.
DEFAULT_N_AGENTS: dict[str, int] = {
    "flocking": 4,
    "navigation": 4,
    "reverse_transport": 4,
    "sampling": 3,
    "joint_passage": 2,
    "mpe/simple_spread": 3,
}

_KWARG_RE = re.compile(r"kwargs\.(?:pop|get)\(\s*[\"'](\w+)[\"']")


def _closest(name: str, valid: list[str]) -> str:
    match = difflib.get_close_matches(name, valid, n=1)
    return f" Did you mean {match[0]!r}?" if match else ""


def scenario_class(name: str) -> type[BaseScenario]:
    """Returns VMAS's scenario class for ``name``; unknown names list the valid ones."""
    if name not in SCENARIOS:
        raise ValueError(
            f"Unknown scenario {name!r}.{_closest(name, list(SCENARIOS))} "
            f"Valid scenarios: {sorted(SCENARIOS)}."
        )
    return importlib.import_module(SCENARIOS[name]).Scenario


@functools.cache
def valid_scenario_kwargs(name: str) -> tuple[str, ...]:
    """The keyword arguments scenario ``name`` reads in its ``make_world``, sorted."""
    source = inspect.getsource(scenario_class(name).make_world)
    return tuple(sorted(set(_KWARG_RE.findall(source))))


def check_scenario_kwargs(name: str, scenario_kwargs: dict[str, Any]) -> None:
    """Raises ValueError for any kwarg scenario ``name`` does not read."""
    valid = valid_scenario_kwargs(name)
    for key in scenario_kwargs:
        if key not in valid:
            raise ValueError(
                f"Unknown kwarg {key!r} for scenario {name!r}.{_closest(key, list(valid))} "
                f"Valid kwargs: {list(valid)}."
            )


def num_agents(name: str, scenario_kwargs: dict[str, Any]) -> int:
    """How many agents scenario ``name`` builds with ``scenario_kwargs`` (without building it)."""
    scenario_class(name)
    return int(scenario_kwargs.get("n_agents", DEFAULT_N_AGENTS[name]))
