# The reference profile, version 1 (kept so that rows made with it can be traced; version 2
# is configs/reference/*.yaml, docs/reference_profile.md says what changed). CoHet as its
# authors ran it, mixing versions of their scripts (reverse transport: their oldest,
# 3559972; navigation and reverse transport fit the dynamics models on obs dims 0-5 only,
# as their scripts before 5e97511 did). Shared by every configs/reference/v1/*.yaml through
# one base per scenario (base/<scenario>.yaml). Each value names its source: "authors'
# scripts" are the CoHet authors' public training scripts (their late versions, RLlib 2.1,
# VMAS 1.2); "our choice" is this project's where they give nothing we can use.
# Their bugs are not copied: r_int enters the rewards before GAE here (theirs was added
# after), and reverse transport's 'average' weighting is left out.
base: ../../../base/defaults.yaml  # stop, checkpoints, seed: the project's defaults (ours)

config:
  lr: 5.0e-5  # authors' scripts (every scenario)
  gamma: 0.99  # authors' scripts
  lambda_: 0.9  # authors' scripts
  clip_param: 0.2  # authors' scripts
  vf_loss_coeff: 1.0  # authors' scripts
  vf_clip_param: .inf  # authors' scripts (no value clipping)
  use_kl_loss: true  # authors' scripts: a KL term with an adaptive coefficient
  kl_coeff: 0.01  # authors' scripts (initial coefficient; flocking: 0, see base/flocking.yaml)
  kl_target: 0.01  # authors' scripts
  grad_clip_by: global_norm  # authors' RLlib clipped the norm (theirs: over all agents at once)
  # The authors' batch. A campaign with a smaller budget overrides it, e.g.
  # --set config.train_batch_size_per_learner=12000 --set config.minibatch_size=1000
  train_batch_size_per_learner: 60000  # authors' scripts
  minibatch_size: 4096  # authors' scripts
  # 60000 / 300 = 200 steps per sub-env: one whole episode each per iteration, as their
  # batches were made of complete 200-step episodes.
runner:
  num_envs_per_env_runner: 300  # our choice, for whole episodes

environment:
  max_steps: 200  # authors' scripts (200-step episodes; also the project's default)
  heterogeneity: none  # authors' scripts: no agent is made physically different
policy:
  model_config:
    critic: separate  # authors' late scripts: a separate GNN and decoder for the value
    node_velocity: true  # authors' code keeps the agent's own velocity in x_i
    edge_distance: true  # authors' code: e_ij = p_j - p_i, |p_j - p_i|, v_j - v_i
