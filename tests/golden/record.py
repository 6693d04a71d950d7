"""Records the built ``PPOConfig`` of every experiment file, JSON-normalised, for the golden test.

``python tests/golden/record.py`` (with the checkout to record on ``PYTHONPATH``) writes
``tests/golden/configs.json``: file name -> ``build_config(load_experiment(file)).to_dict()``
with classes and functions as their qualified names, dataclasses (module specs) as their
fields, floats exact (``repr``), infinities and NaN as strings. ``tests/test_golden.py``
builds the same from the current code and compares key by key.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parent / "configs.json"
#: Keys that hold no setting of ours (RLlib internals that differ between builds).
SKIPPED = frozenset({"stats_cls_lookup"})


def normalise(value: Any) -> Any:
    """``value`` as plain JSON: exact floats, qualified class names, dataclasses by field."""
    if isinstance(value, bool) or value is None or isinstance(value, int | str):
        return value
    if isinstance(value, float):
        return repr(value) if not math.isfinite(value) else value
    if isinstance(value, enum.Enum):
        return f"{type(value).__qualname__}.{value.name}"
    if isinstance(value, type) or callable(value) and hasattr(value, "__qualname__"):
        return f"{value.__module__}.{value.__qualname__}"
    if isinstance(value, dict):
        return {str(k): normalise(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, list | tuple):
        return [normalise(v) for v in value]
    if dataclasses.is_dataclass(value):
        return {"__class__": normalise(type(value)),
                **{f.name: normalise(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if hasattr(value, "tolist"):
        return normalise(value.tolist())
    return repr(value)


def experiment_files(root: Path = ROOT) -> list[Path]:
    """Every experiment YAML under ``configs/`` (base files excluded)."""
    return sorted(p for p in (root / "configs").rglob("*.yaml") if "base" not in p.parts)


def record(root: Path = ROOT) -> dict[str, Any]:
    """File (relative to ``configs/``) -> its normalised ``to_dict()``."""
    from rllib_cohet.experiment import build_config, load_experiment

    out = {}
    for path in experiment_files(root):
        config = build_config(load_experiment(path)).to_dict()
        name = str(path.relative_to(root / "configs"))
        out[name] = normalise({k: v for k, v in config.items() if k not in SKIPPED})
    return out


if __name__ == "__main__":
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT
    GOLDEN.write_text(json.dumps(record(root), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN} ({len(json.loads(GOLDEN.read_text()))} files)")
