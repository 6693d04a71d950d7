"""Loading an experiment file: YAML -> validated :class:`Experiment` -> ``PPOConfig``.

Stage 1, :func:`load_experiment` (pure Python, instant): checks the file shape, resolves
``base:`` includes, applies ``--set`` / ``--stop`` / ``--checkpoint-freq``, and checks every
key against :mod:`rllib_cohet.experiment.schema` (unknown keys with the closest valid key,
legacy RLlib keys and keys of this project's old layout with their new name, types), and
``run: PPO``. Stage 2, :func:`build_config`, imports RLlib (it does not start Ray) and calls
:func:`rllib_cohet.config.build_ppo_config`. Every error is an :class:`ExperimentError` with
a one-line message naming the key (stage 2's prefixed with the file).
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import rllib_cohet.experiment.schema as schema
from rllib_cohet.experiment.yaml_io import BASE_KEY, apply_override, read_yaml, resolve_base
from rllib_cohet.settings import ExperimentError, PPOSettings, RunSettings, check_keys

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig

_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class Experiment:
    """One validated experiment.

    Attributes:
        name: The experiment name (the file's top-level key); Tune's experiment folder.
        settings: Every setting of the run (:class:`~rllib_cohet.settings.RunSettings`).
        stop: Tune stop criteria (``stop:``), metric -> value.
        checkpoint: ``tune.CheckpointConfig`` arguments (``checkpoint_config:``).
        source: The file it came from (for messages).
    """

    name: str
    settings: RunSettings
    stop: dict[str, float] = field(default_factory=dict)
    checkpoint: dict[str, Any] = field(default_factory=dict)
    source: str = "<experiment>"

    @property
    def scenario(self) -> str:
        """The VMAS scenario (``env:``)."""
        return self.settings.scenario

    @property
    def variant(self) -> str:
        """The variant (``variant:``)."""
        return self.settings.variant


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
    if data is None:
        raise ExperimentError(f"{path}: the file is empty; an experiment file holds one "
                              f"experiment name mapping to its settings (env, run, ...)")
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
    body = resolve_base(refuse_old_layout(body, path), path, prepare=refuse_old_layout)
    for assignment in overrides:
        apply_override(body, assignment)
    refuse_old_layout(body, "--set")  # the file's own keys are checked above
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


def refuse_old_layout(body: dict[str, Any], origin: Path | str) -> dict[str, Any]:
    """``body`` unchanged, unless it has a key of this project's old layout (``cohet.beta``,
    ``config.seed``; :func:`.schema.old_layout_key`).

    Raises:
        ExperimentError: The first such key, naming where it lives now.
    """
    old = body.get(schema.OLD_PLUGIN_BLOCK)
    config = body.get("config")
    keys = [(schema.OLD_PLUGIN_BLOCK, k) for k in old] if isinstance(old, dict) else []
    keys += [("config", k) for k in config] if isinstance(config, dict) else []
    for block, key in keys:
        new = schema.old_layout_key(block, key)
        if new is not None:
            raise ExperimentError(f"{origin}: {block}.{key} is this project's old layout; "
                                  f"use {new}")
    if schema.OLD_PLUGIN_BLOCK in body:
        raise ExperimentError(
            f"{origin}: {schema.OLD_PLUGIN_BLOCK}: is this project's old layout; its keys are "
            f"now variant: and the sections {[s.SECTION for s in RunSettings.SECTIONS.values()]}")
    return body


def _validate(name: str, body: dict[str, Any], source: str) -> Experiment:
    check_keys(body, schema.EXPERIMENT_KEYS, "", schema.LEGACY_EXPERIMENT_KEYS,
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
    check_keys(config, PPOSettings.specs(), "config.", schema.LEGACY_CONFIG_KEYS,
               schema.MANAGED_CONFIG_KEYS, also_valid=tuple(schema.ALIASES))
    checkpoint = dict(body.get("checkpoint_config", {}))
    check_keys(checkpoint, schema.CHECKPOINT_KEYS, "checkpoint_config.")
    stop = dict(body.get("stop", {}))
    _check_stop(stop)
    sections = {kw: body.get(section.SECTION) for kw, section in RunSettings.SECTIONS.items()}
    settings = RunSettings.create(body["env"], body.get("variant"), **{**sections, "ppo": config})
    return Experiment(name, settings, stop, checkpoint, source)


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


def build_config(exp: Experiment) -> PPOConfig:
    """Builds and validates the ``PPOConfig`` of ``exp`` (imports RLlib; Ray is not started).

    Raises:
        ExperimentError: Any bad setting, prefixed with the file.
    """
    from rllib_cohet.config import build_ppo_config

    try:
        config = build_ppo_config(exp.settings)  # builds the scenario once: kwargs, traits
        config.validate()
    except ExperimentError as e:
        raise ExperimentError(f"{exp.source}: {e}") from None
    except (ValueError, TypeError, KeyError) as e:
        message = " ".join(str(e).split())  # RLlib's messages span lines
        if "total_train_batch_size" in message:
            message += _batch_hint(exp)
        raise ExperimentError(f"{exp.source}: {message}") from None
    return config


def _batch_hint(exp: Experiment) -> str:
    """What to change when RLlib cannot sample the train batch in whole env steps."""
    runner = exp.settings.runner
    step = runner.num_envs_per_env_runner * max(1, runner.num_env_runners)
    return (
        f" (Here rollout_fragment_length is derived: make config.train_batch_size_per_learner "
        f"a multiple of runner.num_envs_per_env_runner x max(1, runner.num_env_runners) "
        f"= {step}.)"
    )
