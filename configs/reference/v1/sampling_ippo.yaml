# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v1 (docs/reference_profile.md), sampling; everything else is in
# base/sampling.yaml and base/common.yaml.
reference_sampling_ippo:
  base: base/sampling.yaml
  variant: ippo  # this file's variant
