# MPE simple spread (VMAS port): agents spread over the landmarks.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
# VMAS 1.5.2 gives every agent the sum of VMAS 1.2.11's per-agent rewards (about n_agents
# times as much); vmas_semantics "1.2" gives back the per-agent reward the authors had.
base: common.yaml
env: mpe/simple_spread

config:
  num_epochs: 40  # authors' simple spread script 63d7d0f
  entropy_coeff: 0.01  # authors' simple spread script 63d7d0f
  grad_clip: null  # authors' simple spread script 63d7d0f (no clipping)

environment:
  vmas_semantics: "1.2"  # authors' VMAS (1.2.11 / 1.2.12): the per-agent reward of 1.2.11
  scenario_kwargs:
    n_agents: 3  # authors' simple spread script 63d7d0f
    obs_agents: true  # authors' simple spread script 63d7d0f
policy:
  model_config:
    activation: relu  # authors' simple spread script 63d7d0f
