"""``<docs>/sweep_log.jsonl``: one JSON line per sweep start and per ``--forget``.

A sweep's line holds ``date``, ``commit`` and ``command`` (the report's *Sweeps* line); a
``--forget`` line holds ``date``, ``commit``, ``forgot`` (keys) and ``why`` (the report's
*Run again from scratch* lines).
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path

from rllib_cohet.campaign.constants import SWEEP_LOG
from rllib_cohet.campaign.git import git_commit


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="minutes")


def log_entry(docs: Path, **entry) -> None:
    """Appends ``{"date": now, "commit": HEAD, **entry}`` to the log in ``docs``."""
    with (docs / SWEEP_LOG).open("a") as f:
        f.write(json.dumps({"date": _now(), "commit": git_commit(), **entry}) + "\n")


def read_log(docs: Path) -> tuple[list[dict], list[dict]]:
    """The log's (sweep entries, forget entries), each in the order written."""
    log = docs / SWEEP_LOG
    logged = [json.loads(line) for line in log.read_text().splitlines()] if log.is_file() else []
    return [e for e in logged if "command" in e], [e for e in logged if "forgot" in e]
