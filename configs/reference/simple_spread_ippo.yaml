# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v2 (docs/reference_profile.md), simple_spread; everything else is in
# base/simple_spread.yaml and base/common.yaml.
reference_v2_simple_spread_ippo:
  base: base/simple_spread.yaml
  variant: ippo  # this file's variant
