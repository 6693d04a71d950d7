"""The paper's numbers (CoHet, AAMAS 2025, section 5) the report sets beside ours."""

from __future__ import annotations

#: Reading A of the paper's budget per run (its text: a batch of 60000 env steps, Figure 4
#: "after 1000 iterations"): 1000 iterations x 60000 env steps.
PAPER_BUDGET_A = 1000 * 60000
#: Reading B (Table 1's caption taken literally, "after 2 x 10^5 environment steps"): 2e5 env
#: steps per run in all, about 3.3 iterations of 60000. Neither reading is established.
PAPER_BUDGET_B = 200_000
#: The paper's Table 1 (mean episodic reward after 2e5 environment steps).
PAPER_TABLE1 = {
    "flocking": {"ippo": -0.73, "hetgppo": -0.49, "cohet_team": 0.41, "cohet_self": 0.28},
    "navigation": {"ippo": 2.93, "hetgppo": 0.75, "cohet_team": 1.97, "cohet_self": 1.80},
    "reverse_transport": {"ippo": 7.92, "hetgppo": 0.96, "cohet_team": 5.27,
                          "cohet_self": 5.13},
    "sampling": {"ippo": 26.13, "hetgppo": 17.81, "cohet_team": 34.86, "cohet_self": 31.75},
    "joint_passage": {"ippo": -112.47, "hetgppo": -55.10, "cohet_team": -2.73,
                      "cohet_self": -9.11},
    "simple_spread": {"ippo": -528.98, "hetgppo": -701.15, "cohet_team": -477.73,
                      "cohet_self": -390.18},
}
#: The paper's Table 2 (mean intrinsic reward of an agent after 1000 iterations).
PAPER_TABLE2 = {
    "flocking": (-0.0013, -0.0023), "navigation": (-0.0052, -0.0027),
    "reverse_transport": (-0.0011, -0.0050), "sampling": (-0.2289, -1.118),
    "simple_spread": (-0.3458, -0.1890), "joint_passage": (-0.0145, -0.0249),
}
#: The paper's Table 3 (CoHet_team, navigation, mean episodic reward after 1000 episodes).
PAPER_TABLE3 = {1: 0.9983, 2: 1.6803, 3: 1.7812, 4: 1.9698, 8: 2.6768, 16: 2.9670}
#: Differences checked against the paper's Table 1: (a, b) means mean(a) - mean(b).
CLAIMS = (("cohet_team", "hetgppo"), ("cohet_self", "hetgppo"), ("ippo", "hetgppo"),
          ("cohet_team", "cohet_self"))
#: The 60000-step reference iteration measured on this project's 2-core CPU machine.
FULL_ITERATION = (
    "One 60000-step iteration of the reference profile (sampling, CoHet_team, 300 sub-envs, "
    "minibatch 4096, 45 epochs) took 119.8 s and 130.5 s on one core of the 2-core CPU "
    "machine this project is developed on (commit 94d2ed6, `rllib train -f "
    "configs/reference/v1/sampling_team.yaml --stop '{\"training_iteration\": 2}'`). 1000 "
    "iterations are therefore about 35 hours per run there, 96 runs about 3400 core-hours."
)

#: What the paper's Table 1 reports, as the authors' code computes it.
PAPER_METRIC = (
    "The paper's Table 1 reports RLlib's `episode_reward_mean` (RLlib 2.1, old API stack) "
    "over training episodes, i.e. with stochastic actions. VMAS 1.2.11's RLlib wrapper hands "
    "RLlib the mean of the agents' rewards at each step, so per episode that figure is the sum "
    "over steps of the mean reward over agents. Ours, *agent return*, is "
    "`env_runners/agent_mean_episode_return_mean`: an episode's extrinsic return summed over "
    "agents and divided by their number, over training episodes with stochastic actions: per "
    "episode the same quantity. What differs is which episodes are averaged (RLlib 2.1 "
    "reports recent episodes within its smoothing window, 100 by default; ours: *final* "
    "above), the budget, and the VMAS version that scores the episodes (below)."
)
#: Per scenario, what still separates our return scale from the paper's, and why (VMAS 1.2.x,
#: which the authors pinned at 1.2.11 / 1.2.12, against the 1.5.2 run here).
SCALE_CAUSES = {
    "flocking": "none known: no reward or physics change between VMAS 1.2.x and 1.5.2; the "
                "gap is the budget's and the profile's.",
    "navigation": "reward code unchanged; but an agent's return is bounded near its start-goal "
                  "distance plus the final reward (about 1.1), and the paper reports 2.93 "
                  "(IPPO, Table 1) and up to 2.97 (Table 3): its navigation figure is "
                  "probably not a per-agent mean (*unclear*).",
    "reverse_transport": "VMAS 1.2.x ignores `package_mass` (the package weighs 50 whatever "
                         "the config says) and uses the world defaults substeps 1 and "
                         "collision_force 100; 1.5.2 honours the mass and uses substeps 5 and "
                         "collision_force 500: another task's physics, with no known factor "
                         "between the scales.",
    "sampling": "none known: no reward or physics change between VMAS 1.2.x and 1.5.2; the "
                "gap is the budget's and the profile's.",
    "joint_passage": "VMAS 1.2.x counts each wall contact once per passage box (14 boxes; the "
                     "penalty loop sits inside the loop over boxes): -0.06 per contact becomes "
                     "about -0.84 per sphere per step, which fits the paper's -55 to -112. "
                     "1.5.2 counts it once, so our returns are near +0.7.",
    "simple_spread": "from VMAS 1.2.13 every agent receives the sum of the old per-agent "
                     "rewards, so our returns are n_agents (3) x those of 1.2.11 (ours / 3 is "
                     "on the paper's scale); 1.2.11 also gave all sub-envs one landmark "
                     "layout.",
}
#: What still separates the scales where the cell ran ``environment.vmas_semantics: "1.2"``
#: (profile v2's joint passage, reverse transport and simple spread), replacing SCALE_CAUSES.
SCALE_CAUSES_1_2 = {
    "joint_passage": "run under `vmas_semantics: \"1.2\"` (1.2.x's count: a sphere against a "
                     "perimeter wall costs 14 x -0.06 per step): the paper's penalty, yet the "
                     "policies learnt here rarely touch a wall, so returns stay near +0.7. A "
                     "policy pressing the spheres against a wall scores about -190 per episode "
                     "under VMAS 1.2.11 and under \"1.2\" alike (docs/reference_profile.md); "
                     "the paper's -55 to -112 mean one sphere on a wall in a third to two "
                     "thirds of the steps.",
    "reverse_transport": "run under `vmas_semantics: \"1.2\"` (package mass 50, substeps 1, "
                         "collision_force 100, as in 1.2.x): the paper's physics; what remains "
                         "is the budget, the profile (652e0bb's package size is *unclear*) and "
                         "changes to the physics engine between the versions.",
    "simple_spread": "run under `vmas_semantics: \"1.2\"` (1.2.11's per-agent reward, about "
                     "1/n_agents of 1.5.2's): the paper's values lie between this scale and "
                     "1.5.2's (docs/reference_profile.md), so which VMAS or metric produced "
                     "them is *unclear*; not reproduced: 1.2.11's one landmark layout for all "
                     "sub-envs.",
}
#: Scenarios whose returns here are n_agents x those of the VMAS the paper ran (SCALE_CAUSES).
SCALED_BY_AGENTS = ("simple_spread",)
