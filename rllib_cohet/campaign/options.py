"""The campaign's options: one frozen value, built once by :mod:`rllib_cohet.campaign.cli`.

Every function of the campaign reads what it needs from a :class:`CampaignOptions`; a
variant (the dry run's small budget, the report's wider scenario list) is a
:func:`dataclasses.replace` of it, never a change in place. What is left ``None``
(``scenarios``, ``search_steps``, ``table3_steps``, ``results``) is the profile's
(:class:`~rllib_cohet.campaign.profiles.Profile`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from rllib_cohet.campaign.constants import BETA_MODES, ROOT, TABLE3_AGENTS, VARIANTS
from rllib_cohet.campaign.profiles import Profile, profile


@dataclass(frozen=True)
class CampaignOptions:
    """What ``rllib reproduce`` runs and where it keeps it (the flags of the same names).

    Budgets are env steps (``steps``: per Table-1 run, ``search_steps``: per search trial,
    ``table3_steps``: per Table-3 run; 0 turns the search or Table 3 off); ``batch`` env
    steps on ``envs`` sub-envs make one iteration. ``time_limit`` is in seconds. ``None``
    (``scenarios``, ``search_steps``, ``table3_steps``, ``results``): the profile's default.
    """

    profile: str = "reference"
    steps: int = 204000
    seeds: int = 4
    scenarios: tuple[str, ...] | None = None
    variants: tuple[str, ...] = tuple(VARIANTS)
    batch: int = 6000
    envs: int = 30
    minibatch: int | None = None
    epochs: int | None = None
    lr: float | None = None
    overrides: tuple[str, ...] = ()
    search_steps: int | None = None
    search_seeds: tuple[int, ...] = (100, 101)
    search_percent: tuple[float, ...] = (5.0, 20.0, 50.0)
    search_plain: tuple[float, ...] = (0.1, 1.0)
    table3_steps: int | None = None
    table3_seeds: int = 2
    table3_agents: tuple[int, ...] = TABLE3_AGENTS
    checkpoint_freq: int = 5
    eval_interval: int = 10
    eval_episodes: int = 32
    jobs: int = 1
    cpus_per_job: int = 1
    time_limit: float | None = None
    ray_address: str | None = None
    results: Path | None = None
    docs: Path = ROOT / "docs" / "reproduce"
    results_md: Path = ROOT / "docs" / "results.md"
    poll_s: float = 5.0
    commit_records: bool = False

    def __post_init__(self) -> None:
        spec = profile(self.profile)  # an unknown profile: ExperimentError
        defaults = {"scenarios": spec.scenarios, "search_steps": spec.search_steps,
                    "table3_steps": spec.table3_steps,
                    "results": ROOT / "results" / spec.results}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)

    @property
    def spec(self) -> Profile:
        """The profile's :class:`Profile` (its folder, version, keys)."""
        return profile(self.profile)

    def iterations(self, env_steps: int) -> int:
        """Training iterations of a budget of ``env_steps`` (0 for 0)."""
        return math.ceil(env_steps / self.batch) if env_steps else 0

    def search_grid(self) -> list[tuple[str, float]]:
        """Every (mode, beta) of the search, percent first."""
        betas = {"percent": self.search_percent, "plain": self.search_plain}
        return [(mode, b) for mode in BETA_MODES for b in betas[mode]]

    def dry_run(self) -> CampaignOptions:
        """One iteration of each kind of job it plans (the search and Table 3 where on),
        into ``<results>_dry_run`` (docs inside it)."""
        results = self.results.parent / (self.results.name + "_dry_run")
        return dataclasses.replace(
            self, results=results, docs=results / "docs", steps=self.batch,
            search_steps=self.batch if self.search_steps else 0,
            table3_steps=self.batch if self.table3_steps else 0, seeds=1, table3_seeds=1,
            table3_agents=(2,), search_percent=self.search_percent[:1],
            search_plain=self.search_plain[:1],
            eval_interval=1 if self.eval_interval else 0)
