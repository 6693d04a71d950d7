# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v2 (docs/reference_profile.md), navigation; everything else is in
# base/navigation_cohet.yaml and base/common.yaml.
reference_v2_navigation_team:
  base: base/navigation_cohet.yaml
  variant: cohet_team  # this file's variant
