# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), sampling; everything else is in
# base/sampling_cohet.yaml and base/common.yaml.
reference_sampling_self:
  base: base/sampling_cohet.yaml
  variant: cohet_self  # this file's variant
