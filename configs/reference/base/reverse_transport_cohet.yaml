# Reference profile v2, reverse_transport, CoHet variants: the intrinsic reward's settings.
# Included by <scenario>_team.yaml and <scenario>_self.yaml.
base: reverse_transport.yaml

policy:
  comm_radius: 0.65  # authors' reverse transport script 652e0bb (the GNN's and N_i's)
intrinsic:
  error: mse  # authors' scripts: mean squared error over the observation dims
  beta: 30  # authors' reverse transport script 652e0bb
  # plain: r_ext + beta r_int; their 'average' neighbour weighting is not available here
  beta_mode: plain  # authors' reverse transport script 652e0bb ('normal' there)
  dynamics_loss_dims: null  # authors' scripts from 5e97511 on: f_i fits every observation dim
  # Their f_i took one Adam step per collected 200-step episode (1 per 200 env steps). Here
  # it steps on PPO's minibatches for dynamics_epochs passes over each train batch of B
  # rows: ceil(20 B / 4096) steps, 1 per 204.8 env steps (6000-step batch: 30 steps).
  dynamics_epochs: 20  # our choice, for the authors' rate of dynamics updates
