# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), flocking; everything else is in
# base/flocking_cohet.yaml and base/common.yaml.
reference_flocking_team:
  base: base/flocking_cohet.yaml
  variant: cohet_team  # this file's variant
