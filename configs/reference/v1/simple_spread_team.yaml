# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), simple_spread; everything else is in
# base/simple_spread_cohet.yaml and base/common.yaml.
reference_simple_spread_team:
  base: base/simple_spread_cohet.yaml
  variant: cohet_team  # this file's variant
