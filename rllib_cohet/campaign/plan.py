"""The campaign's plan: every job, done or not, in the order they run, and which are done.

Per scenario (in the order of ``--scenarios``): Table 1 seed by seed (so a campaign cut off
has even cells), then the beta search (one job per (mode, beta), its seeds one after
another), then Table 1 again at the searched (beta, mode) where the search picked another
than the profile's own (once every beta of the search has its rows); at the end Table 3.
Whether a job is done is read from the committed CSVs alone: a row of the profile's version
with the job's key, or, for a cell carried over from an older version
(:mod:`rllib_cohet.campaign.profiles`), a clean row of that version with the job's key before
the suffix and the job's budget.
"""

from __future__ import annotations

import functools

from rllib_cohet.campaign.constants import COHET, ROOT, SEARCH_CSV, TABLES
from rllib_cohet.campaign.job import Job, beta_text, search_key
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.records import RunRecord, SearchRecord, read_records


@functools.cache
def profile_beta(config: str) -> tuple[float, str]:
    """(beta, beta_mode) of a CoHet experiment file: the profile's own (reference: the
    authors'; 20 percent, reverse transport 100 plain)."""
    from rllib_cohet.experiment import load_experiment

    intrinsic = load_experiment(ROOT / config).settings.intrinsic
    return float(intrinsic.beta), str(intrinsic.beta_mode)


@functools.cache
def config_agents(config: str) -> int | None:
    """The ``n_agents`` an experiment file gives its scenario (None: the scenario's own),
    for the time estimates (:mod:`rllib_cohet.campaign.schedule` scales other rows' rates
    to it: reverse transport has 8 agents in v1 and 3 in v2)."""
    from rllib_cohet.experiment import load_experiment

    n = load_experiment(ROOT / config).settings.environment.scenario_kwargs.get("n_agents")
    return None if n is None else int(n)


def own_searched(options: CampaignOptions) -> list[SearchRecord]:
    """The beta search's rows of the profile's version."""
    return [r for r in read_records(options.docs / SEARCH_CSV, SearchRecord)
            if r.profile == options.spec.version]


def chosen_beta(searched: list[SearchRecord], scenario: str,
                variant: str) -> tuple[float, str] | None:
    """The (beta, mode) with the best mean final agent return over its seeds (None: no data).

    Trials without a finite return are left out; a (beta, mode) with none is not eligible.
    """
    scores: dict[tuple[float, str], list[float]] = {}
    for r in searched:
        if r.scenario == scenario and r.variant == variant and r.agent_return == r.agent_return:
            scores.setdefault((r.beta, r.beta_mode), []).append(r.agent_return)
    if not scores:
        return None
    return max(scores, key=lambda k: (sum(scores[k]) / len(scores[k]), k))


def searched_cells(searched: list[SearchRecord]) -> set[tuple[str, str, str, float]]:
    """(scenario, variant, mode, beta) of every search job that has rows (done: a job writes
    the rows of all its seeds at once, when every trial has finished)."""
    return {(r.scenario, r.variant, r.beta_mode, r.beta) for r in searched}


def _common_overrides(options: CampaignOptions) -> tuple[str, ...]:
    """The ``--set`` overrides of every job: the budget's batch and sub-envs, then the
    minibatch, epochs and lr where given, then ``--set``."""
    common = [f"config.train_batch_size_per_learner={options.batch}",
              f"runner.num_envs_per_env_runner={options.envs}"]
    for key, value in (("minibatch_size", options.minibatch), ("num_epochs", options.epochs),
                       ("lr", options.lr)):
        if value is not None:
            common.append(f"config.{key}={value}")
    return (*common, *options.overrides)


def _config(options: CampaignOptions, scenario: str, variant: str) -> str:
    return options.spec.config(scenario, variant)


def _table1_jobs(options: CampaignOptions, s: str, common: tuple[str, ...]) -> list[Job]:
    key = options.spec.key
    return [Job("table1", key(f"{s}_{v}_s{seed}"), s, v, _config(options, s, v), common,
                options.iterations(options.steps), seed=seed,
                beta_source="authors" if v in COHET else "",
                n_agents=config_agents(_config(options, s, v)))
            for seed in range(options.seeds) for v in options.variants]


def _cohet_variants(options: CampaignOptions) -> list[str]:
    return [v for v in COHET if v in options.variants]


def _search_jobs(options: CampaignOptions, s: str, common: tuple[str, ...]) -> list[Job]:
    if options.search_steps <= 0:
        return []
    return [Job("search", options.spec.key(search_key(s, v, mode, beta)), s, v,
                _config(options, s, v), common,
                options.iterations(options.search_steps), seed=options.search_seeds[0],
                beta_mode=mode, betas=(beta,))
            for v in _cohet_variants(options) for mode, beta in options.search_grid()]


def _searched_jobs(options: CampaignOptions, s: str, common: tuple[str, ...],
                   searched: list[SearchRecord]) -> list[Job]:
    """Table 1 at the searched (beta, mode), for each CoHet variant whose search is done and
    picked another than the profile's own."""
    done_searches = searched_cells(searched)
    jobs = []
    for v in _cohet_variants(options):
        if any((s, v, m, b) not in done_searches for m, b in options.search_grid()):
            continue  # the pick waits for every beta of the search
        pick = chosen_beta(searched, s, v)
        if pick is None or pick == profile_beta(_config(options, s, v)):
            continue
        beta, mode = pick
        extra = (f"intrinsic.beta={beta:g}", f"intrinsic.beta_mode={mode}")
        base = f"{s}_{v}_{beta_text(beta, mode)}"
        jobs += [Job("table1", options.spec.key(f"{base}_s{seed}"), s, v,
                     _config(options, s, v), (*common, *extra),
                     options.iterations(options.steps), seed=seed, beta_source="searched")
                 for seed in range(options.seeds)]
    return jobs


def _table3_jobs(options: CampaignOptions, common: tuple[str, ...]) -> list[Job]:
    if options.table3_steps <= 0:
        return []
    return [Job("table3", options.spec.key(f"navigation_cohet_team_n{n}_s{seed}"),
                "navigation", "cohet_team", _config(options, "navigation", "cohet_team"),
                (*common, f"environment.scenario_kwargs.n_agents={n}"),
                options.iterations(options.table3_steps), seed=seed, beta_source="authors",
                n_agents=n)
            for n in options.table3_agents for seed in range(options.table3_seeds)]


def plan(options: CampaignOptions) -> list[Job]:
    """Every job of the campaign, done or not, in the order they run.

    Searched-beta Table 1 runs appear once every mode's search of their scenario and variant
    has rows in beta_search.csv.
    """
    common = _common_overrides(options)
    searched = own_searched(options)
    jobs: list[Job] = []
    for s in options.scenarios:
        jobs += _table1_jobs(options, s, common)
        jobs += _search_jobs(options, s, common)
        jobs += _searched_jobs(options, s, common, searched)
    return jobs + _table3_jobs(options, common)


def finished_rows(options: CampaignOptions) -> list[RunRecord]:
    """Every row of table1.csv and table3.csv, in the order written."""
    return [r for name in TABLES.values()
            for r in read_records(options.docs / name, RunRecord)]


def carried_rows(options: CampaignOptions, rows: list[RunRecord]) -> list[RunRecord]:
    """The rows of ``rows`` that stand for this profile's runs (:mod:`profiles`): of its
    ``carried_from`` version, in a carried cell, at the authors' beta or none, clean (the
    commit not ``-dirty``), with the budget of ``options`` (iterations and env steps)."""
    spec, iterations = options.spec, options.iterations(options.steps)
    return [r for r in rows
            if spec.carried_from and r.profile == spec.carried_from and r.table == "table1"
            and (r.scenario, r.variant) in spec.carried and r.beta_source != "searched"
            and not r.commit.endswith("-dirty") and r.iterations == iterations
            and r.env_steps == iterations * options.batch]


def done_keys(options: CampaignOptions) -> set[str]:
    """Keys of the jobs with committed results: rows in the CSVs of the profile's version,
    and the rows carried over from an older one (:func:`carried_rows`)."""
    spec, rows = options.spec, finished_rows(options)
    keys = {r.key for r in rows if r.profile == spec.version}
    keys |= {spec.key(r.key) for r in carried_rows(options, rows)}
    return keys | {spec.key(search_key(*cell)) for cell in searched_cells(own_searched(options))}


def pending(options: CampaignOptions, skip: set[str]) -> tuple[list[Job], int]:
    """The jobs still to run (not done, not in ``skip``), and how many jobs there are."""
    jobs, done = plan(options), done_keys(options)
    return [j for j in jobs if j.key not in done and j.key not in skip], len(jobs)
