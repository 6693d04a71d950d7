"""The committed configuration reference is the one the settings generate."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from rllib_cohet import settings
from rllib_cohet.settings_reference import COMMAND, PAGE, render, sections

ROOT = Path(__file__).resolve().parents[1]


def test_committed_page_is_current() -> None:
    committed = (ROOT / PAGE).read_text() if (ROOT / PAGE).exists() else ""
    assert committed == render(), (
        f"{PAGE} is stale (the settings changed): regenerate it with `{COMMAND}` from the "
        f"repository root and commit it")


def test_every_settable_key_is_on_the_page() -> None:
    page = render()
    assert [s.SECTION for s in sections()][:2] == ["environment", "policy"]
    for section in sections():
        assert f"## `{section.SECTION}:`" in page
        for f in dataclasses.fields(section):
            if "accepts" in f.metadata:
                row = next(line for line in page.splitlines()
                           if line.startswith(f"| `{f.name}` |"))
                assert f.metadata["accepts"].kind.split()[0] in row
    assert "| `beta` | `0.05` | a number >= 0 |" in page
    assert "| `vf_clip_param` | `.inf` |" in page
    assert "| `use_gae` | not set | true or false | RLlib default |" in page


def test_a_new_section_appears_without_touching_the_generator(monkeypatch) -> None:
    @dataclasses.dataclass(frozen=True)
    class ProbeSettings(settings.Section):
        """A probe section."""

        SECTION = "probe"
        width: int = settings.setting(7, settings.integer(1), "our choice")

    monkeypatch.setattr(settings, "ProbeSettings", ProbeSettings, raising=False)
    assert "| `width` | `7` | an integer >= 1 | our choice |" in render()
