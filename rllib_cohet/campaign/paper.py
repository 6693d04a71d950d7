"""The paper's numbers (CoHet, AAMAS 2025, section 5) the report sets beside ours."""

from __future__ import annotations

#: The paper's budget per run: 1000 iterations x 60000 env steps.
PAPER_BUDGET = 1000 * 60000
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
