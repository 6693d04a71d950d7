# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), sampling; everything else is in
# base/sampling_cohet.yaml and base/common.yaml.
reference_sampling_team:
  base: base/sampling_cohet.yaml
  variant: cohet_team  # this file's variant
