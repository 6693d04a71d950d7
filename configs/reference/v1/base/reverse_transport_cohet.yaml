# Reference profile v1, reverse_transport, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: reverse_transport.yaml

policy:
  comm_radius: 0.75  # authors' late reverse transport script (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 100  # authors' late reverse transport script
  # plain: r_ext + beta r_int; their 'average' weighting (a bug) is left out
  beta_mode: plain  # authors' late reverse transport script
  dynamics_loss_dims: [0, 6]  # authors' late reverse transport script: f_i fits obs dims 0-5 only
