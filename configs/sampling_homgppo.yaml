# VMAS sampling with HomGPPO: the HetGPPO network, one set of parameters for every agent
# (policy.sharing: all), the HetGPPO paper's homogeneous baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
sampling_homgppo:
  base: base/defaults.yaml
  env: sampling
  variant: hetgppo
  policy:
    sharing: all
