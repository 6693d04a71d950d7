"""The campaign's git: the commit a run starts from, and committing the records it wrote.

Records (``--docs`` and ``--results-md``) are committed, with ``--commit-records``, at the
moments they change for good: when a job has written its rows, and when a sweep stops
(after the report). Only those paths go into the commit (``git commit -- <paths>``), so
whatever else is staged or changed in the checkout stays as it is.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from pathlib import Path

from rllib_cohet.campaign.constants import ROOT, RUN_INPUTS


def _git(root: Path, *args: str, check: bool = False) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True,
                          check=check)


#: The campaign's modules that only read records and write the report (and this one, which
#: only names commits): a run never imports them, so a change to them leaves
#: :func:`git_commit` where it was.
REPORT_ONLY = tuple(f"rllib_cohet/campaign/{m}.py" for m in (
    "report", "verdicts", "statistics", "figures", "paper", "rliable_section", "versions",
    "git"))


def _run_pathspec() -> list[str]:
    return [*RUN_INPUTS, *(f":(exclude){p}" for p in REPORT_ONLY)]


def git_commit(root: Path = ROOT) -> str:
    """The code's commit: the short hash of the last commit that changed :data:`RUN_INPUTS`
    (what a run executes) outside :data:`REPORT_ONLY`, ``-dirty`` when a tracked file of
    them differs from it.

    Not HEAD's: the records' own commits (``--commit-records``), docs, README and the report's
    code move HEAD without changing a run, so rows of one frozen code state carry one commit.
    """
    spec = _run_pathspec()
    commit = (_git(root, "log", "-1", "--format=%h", "--", *spec).stdout.strip()
              or _git(root, "rev-parse", "--short", "HEAD").stdout.strip() or "unknown")
    changed = _git(root, "status", "--porcelain", "--untracked-files=no", "--",
                   *spec).stdout
    return commit + ("-dirty" if changed else "")


def commit_records(paths: Sequence[Path], message: str) -> str | None:
    """Commits the current contents of ``paths`` (files or folders, new files included) and
    nothing else; returns the new commit's short hash, or None when they hold no change.

    Raises:
        RuntimeError: the paths are not in one git checkout, or git refused the commit
            (its message).
    """
    paths = [Path(p).resolve() for p in paths]
    where = paths[0] if paths[0].is_dir() else paths[0].parent
    top = _git(where, "rev-parse", "--show-toplevel")
    if top.returncode:
        raise RuntimeError(f"--commit-records: {where} is not in a git checkout "
                           f"({top.stderr.strip()})")
    root = Path(top.stdout.strip())
    names = [str(p.relative_to(root)) for p in paths if p.exists()]
    if not names or not _git(root, "status", "--porcelain", "--", *names).stdout.strip():
        return None
    done = _git(root, "add", "-A", "--", *names)
    if not done.returncode:
        done = _git(root, "commit", "-q", "-m", message, "--", *names)
    if done.returncode:
        raise RuntimeError(f"--commit-records: git refused the commit: "
                           f"{(done.stderr or done.stdout).strip()}")
    return _git(root, "rev-parse", "--short", "HEAD").stdout.strip()
