"""Every Markdown page under docs/ is reachable: listed in mkdocs.yml's ``nav``, or named by
its ``not_in_nav`` / ``exclude_docs`` patterns. ``mkdocs build --strict`` (CI's last step) fails
on an unlisted page; this catches it in the suite, e.g. after the campaign's report writes a new
page into ``docs/reproduce/``."""

from __future__ import annotations

from fnmatch import fnmatch
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _nav_pages(node) -> set[str]:
    if isinstance(node, str):
        return {node}
    if isinstance(node, list):
        return set().union(*(_nav_pages(n) for n in node)) if node else set()
    if isinstance(node, dict):
        return set().union(*(_nav_pages(v) for v in node.values()))
    return set()


def _config() -> dict:
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text())


def _unlisted(config: dict, pages: list[str]) -> list[str]:
    """The pages neither in ``nav`` nor matched by a pattern. The patterns are gitignore-style;
    the ones this project uses are a folder (``examples/results/``) or a glob whose ``*``/``**``
    may cross folders, which ``fnmatch`` matches (pathspec, mkdocs' own matcher, comes only with
    the docs extra, and the suite runs without it)."""
    listed = _nav_pages(config["nav"])
    patterns = [ln.strip() for key in ("not_in_nav", "exclude_docs")
                for ln in config.get(key, "").splitlines()
                if ln.strip() and not ln.strip().startswith("#")]

    def matched(page: str) -> bool:
        return any(page.startswith(pat) if pat.endswith("/") else fnmatch(page, pat)
                   for pat in patterns)

    return [p for p in pages if p not in listed and not matched(p)]


def test_every_docs_page_is_in_the_navigation_or_named_as_not_in_it():
    pages = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    assert _unlisted(_config(), pages) == []


def test_the_check_fails_on_a_page_nobody_listed():
    config = _config()
    assert _unlisted(config, ["index.md", "a_new_page.md", "reproduce/rliable/report.md"]) == [
        "a_new_page.md"]
    config.pop("not_in_nav")
    assert _unlisted(config, ["reproduce/rliable/report.md"]) == ["reproduce/rliable/report.md"]
