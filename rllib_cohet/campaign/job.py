"""One job of the campaign: a run (one seed) or one beta of a beta search (every seed)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Job:
    """One run (``table1`` / ``table3``: one seed) or one beta of a beta search
    (``search``: every search seed)."""

    kind: str
    key: str
    scenario: str
    variant: str
    config: str
    overrides: tuple[str, ...]
    iterations: int
    seed: int = 0
    beta_source: str = ""
    beta_mode: str = ""
    betas: tuple[float, ...] = ()
    n_agents: int | None = None  # Table 3: the agents it sets (else the scenario's own)

    def storage(self, results: Path) -> Path:
        return results / self.kind / self.key

    def state(self, results: Path) -> str:
        """``resume`` (Tune saved a state to continue from) or ``new``."""
        storage = self.storage(results)
        return "resume" if storage.is_dir() and any(storage.rglob("tuner.pkl")) else "new"

    def trials(self, search_seeds: int) -> int:
        """Its Tune trials, run one after another: betas x seeds (a search), else 1."""
        return len(self.betas) * search_seeds if self.kind == "search" else 1

    def iterations_saved(self, results: Path, checkpoint_freq: int) -> int:
        """The training iterations a resume of this job does not run again: per trial (a
        search's seeds), those up to its latest checkpoint, summed; 0 with no checkpoint.

        Tune numbers a trial's checkpoint folders ``checkpoint_000000``, ``..01``, ... in the
        order saved (the count goes on over resumes, and survives ``num_to_keep``), one every
        ``checkpoint_freq`` iterations and one at the end: the folder of index ``k`` holds
        iteration ``min((k + 1) * checkpoint_freq, iterations)``.
        """
        latest: dict[Path, int] = {}  # trial folder -> index of its latest checkpoint
        for c in self.storage(results).rglob("checkpoint_*"):
            index = c.name.removeprefix("checkpoint_")
            if c.is_dir() and index.isdigit():
                latest[c.parent] = max(latest.get(c.parent, 0), int(index))
        return sum(min((k + 1) * checkpoint_freq, self.iterations) for k in latest.values())


def search_key(scenario: str, variant: str, mode: str, beta: float) -> str:
    """The key of one beta search job: one beta of one mode, on every search seed (its
    folder under ``<results>/search``)."""
    return f"{scenario}_{variant}_{mode}_{beta:g}"


def beta_text(beta: float, mode: str) -> str:
    """``b0.1plain``: the part of a searched-beta run's key that names its beta."""
    return f"b{beta:g}{mode}"
