"""Stage 1: experiment YAML -> validated :class:`Experiment` (pure Python, instant).

:func:`load_experiment` checks the file shape, resolves ``base:`` includes, applies
``--set`` / ``--stop`` / ``--checkpoint-freq``, and checks every key against
:mod:`rllib_cohet.experiment.schema` (unknown keys with the closest valid key, legacy RLlib
keys with their new-stack name, types), and ``run: PPO``. Stage 2, the build, is
:mod:`rllib_cohet.experiment.build`. Every error is an :class:`ExperimentError` with a
one-line message naming the key. Nothing here imports Ray.
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rllib_cohet.experiment import schema
from rllib_cohet.experiment.errors import ExperimentError
from rllib_cohet.experiment.yaml_io import BASE_KEY, apply_override, read_yaml, resolve_base

_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass
class Experiment:
    """One validated experiment.

    Attributes:
        name: The experiment name (the file's top-level key); Tune's experiment folder.
        scenario: The VMAS scenario (``env:``).
        stop: Tune stop criteria (``stop:``), metric -> value.
        config: RLlib ``config:`` keys, validated (``lambda`` already renamed ``lambda_``).
        checkpoint: ``tune.CheckpointConfig`` arguments (``checkpoint_config:``).
        plugin: The ``cohet:`` block.
        source: The file it came from (for messages).
    """

    name: str
    scenario: str
    stop: dict[str, float] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    checkpoint: dict[str, Any] = field(default_factory=dict)
    plugin: dict[str, Any] = field(default_factory=dict)
    source: str = "<experiment>"

    @property
    def variant(self) -> str | None:
        """The variant named in the file (``None``: build_ppo_config's default)."""
        return self.plugin.get("variant")

    def build_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`~rllib_cohet.config.build_ppo_config`."""
        p, c = self.plugin, self.config
        kwargs: dict[str, Any] = {"scenario": self.scenario}
        for key in ("variant", "policy", "comm_radius", "model_config", "env_runner"):
            if key in p:
                kwargs[key] = p[key]
        if "device" in p:
            kwargs["vmas_device"] = p["device"]
        kwargs.update({k: c[k] for k in schema.RUNNER_KEYS if k in c})
        # build_ppo_config arguments that take a dict of the given keys (omitted when empty).
        grouped = (("cohet", p, schema.COHET_SETTING_KEYS),
                   ("env_config", p, schema.ENV_CONFIG_KEYS),
                   ("fault_tolerance", c, schema.FAULT_TOLERANCE_KEYS),
                   ("training", c, schema.TRAINING_KEYS))
        for argument, source, keys in grouped:
            values = {k: source[k] for k in keys if k in source}
            if values:
                kwargs[argument] = values
        return kwargs


def load_experiment(
    path: str | Path,
    overrides: list[str] | tuple[str, ...] = (),
    stop: str | None = None,
    checkpoint_freq: int | None = None,
) -> Experiment:
    """Reads, composes and validates one experiment file (stage 1: no Ray, no torch).

    Args:
        path: The YAML file (one top-level experiment name -> experiment body).
        overrides: ``--set key.path=value`` assignments, applied in order to the body.
        stop: ``--stop`` JSON; replaces the file's ``stop:`` whole.
        checkpoint_freq: ``--checkpoint-freq``; sets ``checkpoint_config.checkpoint_frequency``.

    Returns:
        The validated experiment.

    Raises:
        ExperimentError: Anything wrong, with a one-line message naming the key.
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or len(data) != 1:
        names = list(data) if isinstance(data, dict) else type(data).__name__
        body_keys = set(schema.EXPERIMENT_KEYS) | {BASE_KEY}
        hint = (
            "; this looks like an experiment body (a base: file): run a file that includes it"
            if isinstance(data, dict) and set(data) <= body_keys
            else ""
        )
        raise ExperimentError(
            f"{path}: expected one top-level experiment name mapping to its settings "
            f"(env, run, stop, config, ...), got {names}{hint}"
        )
    ((name, body),) = data.items()
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise ExperimentError(
            f"{path}: experiment name {name!r} must be letters, digits, '_', '-' or '.' "
            f"(it names the results folder)"
        )
    if not isinstance(body, dict):
        raise ExperimentError(f"{path}: experiment {name!r} must map to a mapping of settings")
    body = resolve_base(body, path)
    for assignment in overrides:
        apply_override(body, assignment)
    if stop is not None:
        body["stop"] = _parse_stop_json(stop)
    if checkpoint_freq is not None:
        body.setdefault("checkpoint_config", {})
        if isinstance(body["checkpoint_config"], dict):
            body["checkpoint_config"]["checkpoint_frequency"] = checkpoint_freq
    try:
        return _validate(name, body, str(path))
    except ExperimentError as e:
        raise ExperimentError(f"{path}: {e}") from None


def _parse_stop_json(text: str) -> dict[str, Any]:
    try:
        stop = json.loads(text)
    except json.JSONDecodeError as e:
        raise ExperimentError(f"--stop is not valid JSON ({e.msg}): {text!r}") from None
    if not isinstance(stop, dict):
        raise ExperimentError('--stop must be a JSON object like \'{"training_iteration": 2}\'')
    return stop


def _validate(name: str, body: dict[str, Any], source: str) -> Experiment:
    _check_keys(body, schema.EXPERIMENT_KEYS, "", schema.LEGACY_EXPERIMENT_KEYS,
                also_valid=(BASE_KEY,), legacy_what="a key of the old tune.run() experiment spec")
    for key in schema.REQUIRED_EXPERIMENT_KEYS:
        if key not in body:
            raise ExperimentError(f"experiment {name!r} has no {key}: key")
    if body["run"] != schema.SUPPORTED_RUN:
        raise ExperimentError(
            f"run: {body['run']!r} is not supported; this plugin runs PPO only (run: PPO)"
        )
    config = dict(body.get("config", {}))
    for old, new in schema.ALIASES.items():
        if old in config:
            if new in config:
                raise ExperimentError(
                    f"config.{old} and config.{new} are the same setting; give one"
                )
            config[new] = config.pop(old)
    _check_keys(config, schema.CONFIG_KEYS, "config.", schema.LEGACY_CONFIG_KEYS,
                schema.MANAGED_CONFIG_KEYS, also_valid=tuple(schema.ALIASES))
    if "callbacks" in config:
        _check_callbacks_module(config["callbacks"])
    checkpoint = dict(body.get("checkpoint_config", {}))
    _check_keys(checkpoint, schema.CHECKPOINT_KEYS, "checkpoint_config.")
    plugin = dict(body.get("cohet", {}))
    _check_keys(plugin, schema.PLUGIN_KEYS, "cohet.", schema.LEGACY_PLUGIN_KEYS)
    if "comm_radius" in plugin.get("model_config", {}):
        raise ExperimentError(
            "cohet.model_config.comm_radius: set cohet.comm_radius instead (one radius for "
            "the GNN and CoHet's neighbourhoods)"
        )
    stop = dict(body.get("stop", {}))
    _check_stop(stop)
    return Experiment(name, body["env"], stop, config, checkpoint, plugin, source)


def _check_keys(
    block: dict[str, Any],
    specs: dict[str, schema.Spec],
    prefix: str,
    legacy: dict[str, str] | None = None,
    managed: dict[str, str] | None = None,
    *,
    also_valid: tuple[str, ...] = (),
    legacy_what: str = "an old-API-stack key that RLlib's new stack ignores",
) -> None:
    """Checks every key of ``block`` against ``specs`` (names in messages: ``prefix + key``).

    Args:
        block: The mapping to check.
        specs: Its valid keys and what each accepts.
        prefix: The block's name in messages (``"config."``; ``""`` for the experiment).
        legacy: Old keys -> their replacement ("... is {legacy_what}; use ...").
        managed: Keys set elsewhere here -> why ("... is not set here: ...").
        also_valid: Further names to suggest for a typo (aliases, ``base``).
        legacy_what: How ``legacy`` keys are described.
    """
    for key, value in block.items():
        if not isinstance(key, str):
            raise ExperimentError(f"{prefix}{key!r}: keys must be strings")
        if key not in specs:
            if legacy and key in legacy:
                raise ExperimentError(f"{prefix}{key} is {legacy_what}; use {legacy[key]}")
            if managed and key in managed:
                raise ExperimentError(f"{prefix}{key} is not set here: {managed[key]}")
            valid = [*specs, *also_valid]
            match = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
            hint = f"did you mean {prefix}{match[0]}?" if match else f"valid keys: {sorted(valid)}"
            where = f"in {prefix.rstrip('.')}" if prefix else "in the experiment"
            raise ExperimentError(f"unknown key {prefix}{key} {where}; {hint}")
        spec = specs[key]
        if not spec.accepts(value):
            raise ExperimentError(
                f"{prefix}{key} must be {spec.kind}, got {value!r} ({type(value).__name__})"
            )


def _check_callbacks_module(path: str) -> None:
    """The module of ``config.callbacks`` can be found (found, not imported: Ray stays out)."""
    import importlib.util
    import os
    import sys

    module = path.rpartition(".")[0]
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())  # as import_callbacks does
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ExperimentError(f"config.callbacks {path!r}: cannot import {module!r} (no such "
                              f"module); put it in the current folder or on PYTHONPATH")


def _check_stop(stop: dict[str, Any]) -> None:
    for key, value in stop.items():
        if key in schema.LEGACY_STOP_KEYS:
            raise ExperimentError(
                f"stop.{key} is an old-API-stack metric the new stack does not report; "
                f"use stop.{schema.LEGACY_STOP_KEYS[key]}"
            )
        if key not in schema.STOP_KEYS and not (
            isinstance(key, str) and key.startswith(schema.STOP_PREFIXES)
        ):
            match = difflib.get_close_matches(str(key), schema.STOP_KEYS, n=1, cutoff=0.6)
            hint = f"did you mean stop.{match[0]}?" if match else (
                f"valid: {list(schema.STOP_KEYS)} or any env_runners/... or learners/... metric"
            )
            raise ExperimentError(f"unknown stop criterion stop.{key}; {hint}")
        if not schema.number(0).accepts(value):
            raise ExperimentError(f"stop.{key} must be a number >= 0, got {value!r}")
