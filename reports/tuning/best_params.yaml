# Best trial of Optuna study 'drillpinn-drawn-1'. Training uses the `train` values
# on top of params.yaml only with `train.use_tuned: true` (promote them on purpose).
study:
  name: drillpinn-drawn-1
  best_trial: 14
  value: 0.18236028961837292
  n_complete: 9
  n_trials: 40
train:
  balancing: none
  lr: 0.000595218781395449
  lr_state: 0.0013358566721904989
  w_l2: 0.9336302692964722
  w_data: 4.527738582015316
  w_pde: 0.000115344079310465
  w_bc: 0.8746743006025193
  n_layers: 3
  d_model: 128
  n_heads: 2
  n_basis: 8
  knots_per_patch: 10
  patch_len: 20
  n_collocation: 512
