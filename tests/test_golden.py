"""The built PPOConfig of every experiment file equals the recorded one, key by key.

``tests/golden/configs.json`` was written by ``tests/golden/record.py`` from the code
before the settings redesign (and re-recorded from main whenever other work changed what a
file builds). Every key must be equal, except the keys the redesign adds on purpose
(:data:`ADDED`): the agent order and observation layout, which modules now get from the
config instead of parsing agent names and vector lengths; the layout holds what was a key of
its own (:data:`MOVED`, compared by value).
"""

from __future__ import annotations

import json
import re
from typing import Any

from golden.record import GOLDEN, record

#: Keys only the new config has, and why.
ADDED = {
    r"_rl_module_spec\.model_config(\.agent_ids)?": "agent order for the joint forward",
    r"_rl_module_spec\.(rl_module_specs|module_specs)\.\w+\.model_config\.obs_layout(\..+)?":
        "the env's observation layout",
}


#: Keys of the recorded config now found under another key (same value).
MOVED = {
    r"(_rl_module_spec\.(?:rl_module_specs|module_specs)\.\w+\.model_config)\.state_prefix":
        r"\1.obs_layout.state_prefix",
}


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts as ``{"a.b.c": leaf}`` (lists are leaves)."""
    if isinstance(value, dict) and value:
        out = {}
        for key, sub in value.items():
            out.update(flatten(sub, f"{prefix}.{key}" if prefix else key))
        return out
    return {prefix: value}


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Every key whose value differs, is missing, or is new without being in :data:`ADDED`."""
    old_flat, new_flat = flatten(old), flatten(new)
    out = []
    for key in sorted(set(old_flat) | set(new_flat)):
        if key in old_flat and key in new_flat:
            if old_flat[key] != new_flat[key]:
                out.append(f"{key}: {old_flat[key]!r} -> {new_flat[key]!r}")
        elif key in old_flat:
            if old_flat[key] is None and any(re.fullmatch(p, key) for p in ADDED):
                continue  # None -> a mapping that is added on purpose
            moved = [re.sub(p, to, key) for p, to in MOVED.items() if re.fullmatch(p, key)]
            if moved and new_flat.get(moved[0], object()) == old_flat[key]:
                continue
            out.append(f"{key}: {old_flat[key]!r} -> (missing)")
        elif not any(re.fullmatch(p, key) for p in ADDED):
            out.append(f"{key}: (missing) -> {new_flat[key]!r}")
    return out


def test_every_config_builds_what_it_built_before():
    golden = json.loads(GOLDEN.read_text())
    current = record()
    assert sorted(current) == sorted(golden), "experiment files added or removed: re-record"
    diffs = {name: differences(golden[name], current[name]) for name in golden}
    report = "\n".join(f"{name}: {d}" for name, ds in diffs.items() for d in ds)
    print(report)
    assert not report, f"built configs differ from the golden record:\n{report}"


def test_the_comparison_finds_a_changed_key():
    old = {"a": {"b": 1, "c": 2.0}, "_rl_module_spec": {"model_config": None}}
    new = {"a": {"b": 1, "c": 2.5}, "_rl_module_spec": {"model_config": {"agent_ids": ["x"]}}}
    assert differences(old, new) == ["a.c: 2.0 -> 2.5"]
    spec = "_rl_module_spec.rl_module_specs.agent_0.model_config"
    old = {spec: {"state_prefix": True}}
    assert differences(flatten(old), {spec: {"obs_layout": {"state_prefix": True}}}) == []
    assert differences(flatten(old), {spec: {"obs_layout": {"state_prefix": False}}}) != []
