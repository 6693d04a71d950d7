"""Which scenario ``env:`` names, and validation of its keyword arguments.

``env:`` is either one of VMAS's own scenarios (:data:`SCENARIOS`, read from the lists VMAS
exposes: ``vmas.scenarios``, ``vmas.mpe_scenarios`` under ``mpe/`` and
``vmas.debug_scenarios`` under ``debug/``), or ``package.module:ClassName``, a
:class:`~vmas.simulator.scenario.BaseScenario` subclass importable from the working
directory or ``PYTHONPATH`` (see :func:`scenario_class`).

VMAS itself only *warns* about scenario kwargs it did not use, so a misspelt kwarg silently
runs the default scenario. Here the valid kwargs are read from the scenario class's own
source (every VMAS scenario reads its options with ``kwargs.pop("name", ...)`` or
``kwargs.get``, in ``make_world`` or a helper it calls), and anything else is an error that
lists what is valid. A user class whose kwargs cannot be read that way is checked after it
is built once instead: VMAS's own "passed but not used by the scenario" warning becomes an
error (:class:`~rllib_cohet.envs.vmas_batch.VmasBatch`).
"""

from __future__ import annotations

import difflib
import functools
import importlib
import inspect
import re
from typing import Any

import vmas
from vmas.simulator.scenario import BaseScenario

from rllib_cohet.envs.joint_passage_scenario import JointPassageScenario
from rllib_cohet.envs.vmas_semantics import scenario_1_2
from rllib_cohet.user_folder import put_user_folder_on_path

#: Every scenario VMAS ships, by VMAS's own lists (MPE under ``mpe/``, debug under ``debug/``).
SCENARIOS: tuple[str, ...] = (
    *vmas.scenarios,
    *(f"mpe/{name}" for name in vmas.mpe_scenarios),
    *(f"debug/{name}" for name in vmas.debug_scenarios),
)

#: ``env:`` values with this separator name a user's class: ``package.module:ClassName``.
CLASS_SEPARATOR = ":"


def _closest(name: str, valid: list[str]) -> str:
    match = difflib.get_close_matches(name, valid, n=1)
    return f" Did you mean {match[0]!r}?" if match else ""


def is_user_scenario(name: str) -> bool:
    """Whether ``name`` is a ``package.module:ClassName`` path (not a VMAS scenario name)."""
    return CLASS_SEPARATOR in name


def scenario_class(name: str) -> type[BaseScenario]:
    """The scenario class ``name`` stands for.

    Args:
        name: A VMAS scenario (one of :data:`SCENARIOS`) or ``package.module:ClassName``.
            The working directory is importable
            (:func:`~rllib_cohet.user_folder.put_user_folder_on_path`; Ray workers inherit
            the driver's ``sys.path``).

    Raises:
        ValueError: An unknown VMAS name (with the closest match), or an import path whose
            module is not found, has no such class, or whose class is not a BaseScenario.
    """
    if is_user_scenario(name):
        return _user_class(name)
    if name not in SCENARIOS:
        raise ValueError(
            f"Unknown scenario {name!r}.{_closest(name, list(SCENARIOS))} "
            f"Valid scenarios: {sorted(SCENARIOS)}, or package.module:ClassName for your own."
        )
    return importlib.import_module("vmas.scenarios." + name.replace("/", ".")).Scenario


#: VMAS scenarios this package builds as its own subclass that computes the same numbers
#: (rewards, observations: ``torch.equal``, tested) in less time; ``env:`` keeps VMAS's name.
SAME_BUT_FASTER: dict[str, type[BaseScenario]] = {"joint_passage": JointPassageScenario}


def scenario_to_build(name: str, vmas_semantics: str = "1.5") -> BaseScenario:
    """A new instance of the scenario ``name`` stands for (what VMAS's ``make_env`` gets).

    :func:`scenario_class`'s class, or its stand-in in :data:`SAME_BUT_FASTER`; under
    ``vmas_semantics="1.2"`` the VMAS 1.2.x version of it
    (:func:`~rllib_cohet.envs.vmas_semantics.scenario_1_2`).
    """
    if vmas_semantics == "1.2":
        return scenario_1_2(name)
    return SAME_BUT_FASTER.get(name, scenario_class(name))()


def _user_class(path: str) -> type[BaseScenario]:
    module_name, _, class_name = path.partition(CLASS_SEPARATOR)
    if not (module_name and class_name.isidentifier()):
        raise ValueError(f"Scenario {path!r}: write a class path as package.module:ClassName.")
    cwd = put_user_folder_on_path()
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name and module_name.startswith(e.name):
            raise ValueError(
                f"Scenario {path!r}: module {module_name!r} not found (looked in the working "
                f"directory {cwd} and PYTHONPATH)."
            ) from None
        raise ValueError(f"Scenario {path!r}: importing {module_name!r} failed: {e}.") from None
    except Exception as e:  # the user's module raised while importing
        raise ValueError(
            f"Scenario {path!r}: importing {module_name!r} failed: {type(e).__name__}: {e}."
        ) from None
    cls = getattr(module, class_name, None)
    if cls is None:
        found = [k for k, v in vars(module).items()
                 if isinstance(v, type) and issubclass(v, BaseScenario) and v is not BaseScenario]
        hint = _closest(class_name, found) or (f" It defines {sorted(found)}." if found else "")
        raise ValueError(f"Scenario {path!r}: module {module_name!r} has no {class_name!r}.{hint}")
    if not (isinstance(cls, type) and issubclass(cls, BaseScenario)):
        raise ValueError(
            f"Scenario {path!r}: {class_name} is not a subclass of "
            f"vmas.simulator.scenario.BaseScenario."
        )
    return cls


@functools.cache
def valid_scenario_kwargs(name: str) -> tuple[str, ...] | None:
    """The keyword arguments scenario ``name`` reads, sorted; ``None`` if they cannot be read.

    They are the named parameters of ``make_world`` and every ``kwargs.pop("k", ...)``,
    ``kwargs.get("k", ...)`` or ``kwargs["k"]`` in the class's source (and its bases'). A user
    class whose ``make_world`` takes ``**kwargs`` but whose source is not available, or in
    which no read is found, gives ``None``: checked after building instead.
    """
    cls = scenario_class(name)
    params = list(inspect.signature(cls.make_world).parameters.values())[3:]  # self, batch, dev
    named = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    var_kw = next((p.name for p in params if p.kind is p.VAR_KEYWORD), None)
    if var_kw is None:
        return tuple(sorted(named))
    try:
        source = "\n".join(
            inspect.getsource(c) for c in cls.__mro__ if c not in (BaseScenario, object)
        )
    except (OSError, TypeError):
        return None
    kw = "|".join(sorted({"kwargs", var_kw}))
    reads = re.findall(
        rf"\b(?:{kw})(?:\.(?:pop|get)\(\s*|\[\s*)[\"'](\w+)[\"']", source
    )
    if not reads and is_user_scenario(name):
        return None
    return tuple(sorted(named | set(reads)))


def check_scenario_kwargs(name: str, scenario_kwargs: dict[str, Any]) -> None:
    """Raises ValueError for any kwarg scenario ``name`` does not read (when that is known)."""
    valid = valid_scenario_kwargs(name)
    if valid is None:
        return  # checked once the scenario is built (VmasBatch)
    for key in scenario_kwargs:
        if key not in valid:
            raise ValueError(
                f"Unknown kwarg {key!r} for scenario {name!r}.{_closest(key, list(valid))} "
                f"Valid kwargs: {list(valid)}."
            )
