"""Reading experiment YAML: strict parsing, ``base:`` includes and ``--set`` overrides.

Three things plain ``yaml.safe_load`` gets wrong for config files, fixed here:

- A key given twice in one mapping silently keeps the last value; here it is an error.
- YAML 1.1 (PyYAML) reads ``1e-4`` as the *string* ``"1e-4"`` (its floats need a dot);
  here exponent floats without a dot are floats, as in YAML 1.2.
- No composition. ``base: <path>`` in an experiment pulls in another experiment body (a
  file holding one mapping: ``run``, ``stop``, ``config``, ...; the path is relative to the
  file that names it). The including file wins key by key, mappings merge recursively,
  except ``stop``, which replaces the base's whole (stop criteria are alternatives, not
  settings to merge). A base may itself have a ``base:``.

Pure Python (PyYAML only): nothing here imports Ray or torch.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from rllib_cohet.settings import ExperimentError

#: YAML 1.2 floats, including ``1e-4`` and ``5E3`` (PyYAML needs ``1.0e-4``).
_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)

#: Keys whose mapping an including file replaces whole instead of merging into.
REPLACED_WHOLE = frozenset({"stop"})

BASE_KEY = "base"


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats that refuses duplicate keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise ExperimentError(
                    f"key {key!r} is given twice (line {key_node.start_mark.line + 1}); "
                    f"keep one"
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


StrictLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789.")
)


def parse_yaml(text: str, where: str) -> Any:
    """Parses YAML ``text``; syntax errors become an :class:`ExperimentError` at ``where``."""
    try:
        return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - StrictLoader is a SafeLoader
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ExperimentError(f"{where}: invalid YAML{line}: {problem}") from None


def read_yaml(path: Path) -> Any:
    """Reads and parses one YAML file."""
    try:
        text = path.read_text()
    except OSError as e:
        raise ExperimentError(f"cannot read {path}: {e.strerror}") from None
    try:
        return parse_yaml(text, str(path))
    except ExperimentError as e:
        msg = str(e)
        raise ExperimentError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def resolve_base(body: dict[str, Any], origin: Path, chain: tuple[Path, ...] = (),
                 prepare: Callable[[dict, Path], dict] | None = None) -> dict:
    """Returns ``body`` merged over its ``base:`` chain (see the module docstring).

    Args:
        body: One experiment body, possibly with a ``base`` key.
        origin: The file ``body`` came from (relative base paths start from its folder).
        chain: Files already being included (to refuse cycles).
        prepare: Applied to each base body read (e.g. refusing old keys) before merging.
    """
    if BASE_KEY not in body:
        return body
    base_ref = body[BASE_KEY]
    if not isinstance(base_ref, str) or not base_ref:
        raise ExperimentError(f"{origin}: base must be a relative file path, got {base_ref!r}")
    path = (origin.parent / base_ref).resolve()
    if path in chain or path == origin.resolve():
        raise ExperimentError(f"{origin}: base {base_ref!r} includes itself (cycle)")
    if not path.is_file():
        raise ExperimentError(f"{origin}: base file {base_ref!r} not found (looked at {path})")
    base = read_yaml(path)
    if not isinstance(base, dict):
        raise ExperimentError(f"{path}: a base file must hold one mapping (an experiment body)")
    if prepare is not None:
        base = prepare(base, path)
    base = resolve_base(base, path, (*chain, origin.resolve()), prepare)
    own = {k: v for k, v in body.items() if k != BASE_KEY}
    return merge(base, own)


def merge(base: dict[str, Any], over: dict[str, Any], top: bool = True) -> dict[str, Any]:
    """Deep-merges ``over`` into a copy of ``base`` (``stop`` at the top is replaced whole)."""
    out = dict(base)
    for key, value in over.items():
        if (
            isinstance(value, dict)
            and isinstance(out.get(key), dict)
            and not (top and key in REPLACED_WHOLE)
        ):
            out[key] = merge(out[key], value, top=False)
        else:
            out[key] = value
    return out


def apply_override(body: dict[str, Any], assignment: str) -> None:
    """Applies one ``--set key.path=value`` to ``body`` in place.

    The value is parsed as YAML (``1e-4`` a float, ``true`` a bool, ``[64, 64]`` a list,
    ``null`` None); missing intermediate mappings are created. Whether the key is valid is
    checked later, with the rest of the experiment.
    """
    key, sep, raw = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ExperimentError(
            f"--set {assignment!r}: expected KEY=VALUE with a dotted key, "
            f"e.g. --set config.lr=1e-4"
        )
    parts = key.split(".")
    if any(not p for p in parts):
        raise ExperimentError(f"--set {assignment!r}: empty part in the dotted key {key!r}")
    if not raw.strip():
        raise ExperimentError(f"--set {assignment!r}: no value after '=' (use null for None)")
    value = parse_yaml(raw, f"--set {assignment!r}")
    node = body
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            where = ".".join(parts[: depth + 1])
            raise ExperimentError(
                f"--set {assignment!r}: {where} is {child!r}, not a mapping, so it has no "
                f"key {parts[depth + 1]!r}"
            )
        node = child
    node[parts[-1]] = value
