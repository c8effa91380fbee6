# The one source of parameters (loaded and validated by src/drillpinn/config.py).
# Default data: the field-ready scenario (issue 14, docs/scenarios.md); `scenario: paper` is the
# paper's dataset (design.md decision 4).
simulate:
  seed: 2024
  scenario: field       # field | paper (from rest at `rpm`, one `omega_c`, the reference PI
                        # gains, on `well` with L ~ U[paper_length])
  field:                # the field scenario: each well a record of window start + `duration` s,
                        # of which the last `duration` s are kept; every value drawn per well
    rpm: [30.0, 150.0]  # set points ~ U[low, high] [rpm]; the first from rest through the 1-s lag
    hold_s: [30.0, 120.0]   # time between set-point changes ~ U [s]
    step_fraction: 0.5  # changes that are steps (through the 1-s lag); the others are ramps ...
    ramp_s: [5.0, 30.0] # ... of U[low, high] s
    window_start_s: [1.0, 300.0]  # window start ~ U on whole seconds [s] ...
    from_rest: 0.25     # ... or 0 (from rest, as the paper's windows) for this fraction
    omega_c: [1.0, 2.0] # stick/slip threshold ~ U [rad/s] (the omega_c suite's 3.0 lies outside)
    gain_factor: [0.5, 2.0]  # kp, ki = reference (38e3, 100e3) × f, f ~ log-U, each on its own
  n_wells: 1000
  length_min: 1500.0    # field scenario: L ~ U[length_min, length_max] [m]
  length_max: 6000.0
  paper_length: [2500.0, 4000.0]  # paper scenario: L ~ U [m] on `well` (survey.mode ignored);
                        # also every suite's but unseen_shapes
  mu_s_min: 0.2         # mu_s ~ U[mu_s_min, mu_s_max]
  mu_s_max: 0.8
  ratio_min: 0.3        # mu_k = r * mu_s, r ~ U[ratio_min, ratio_max]
  ratio_max: 0.9
  omega_c: 1.5          # paper scenario: stick/slip threshold [rad/s]; both: the driller's
                        # "stuck" threshold on the bit speed (reports)
  rpm: 60.0             # paper scenario: target, reached through the reference's 1-s set-point lag
  duration: 100.0       # [s]
  surface_rate_hz: 20   # surface signals decimated from the simulator's 100 Hz
  well: wellB           # or a survey CSV (md_m, inc_deg)
  survey:               # docs/surveys.md
    mode: drawn         # drawn: one survey per well (field scenario) | well: `well` for all
    drawn:              # mode drawn: vertical, kick-off, build, tangent, maybe a second segment
      # (widened 2026-12-25 on development sets, docs/surveys.md; unseen_shapes stays partly
      # outside on every axis)
      kickoff_m: [150.0, 1300.0]      # kick-off depth ~ U [m]
      build_deg_per_30m: [0.5, 6.0]   # build (and drop) rate ~ U [deg/30 m]
      final_inc_deg: [10.0, 90.0]     # inclination after the build ~ U [deg], up to horizontal;
                                      # ≥ 10°: a vertical string has no friction to learn μ from
      second_p: 0.5                   # wells with a second segment ...
      drop_p: 0.5                     # ... of which this fraction drops (S-shape), others build
      tangent_m: [150.0, 1200.0]      # tangent before the second segment ~ U [m]
      second_change_deg: [10.0, 45.0] # its inclination change ~ U [deg], kept within 0-90 deg
  variant: reference    # reference | corrected (README: simulator variants)
  n_cells: 1000
  label_dt: 0.2         # state labels every label_dt seconds ...
  label_depths: 100     # ... at label_depths depths from 0 to L
test:                   # held-out test wells (data/test/): the simulate scenario, their own seed;
  seed: 90210           # read by the evaluate stage only, never by training, tuning or development
  n_wells: 200
calibration:            # the μ intervals' calibration wells (data/calibration/): the simulate
  seed: 27182           # scenario, their own seed; read by the calibrate stage only, so no
  n_wells: 1000         # choice made on validation wells makes the intervals optimistic; 1000:
                        # ~500 per regime, so a calibration's own coverage varies ±1.3 pp, not
                        # ±3 pp (docs/intervals.md)
suites:                 # out-of-distribution test suites (data/suites/<suite>/, evaluate only;
  seed: 31415           # config.SuitesConfig): the simulate scenario with one condition changed
  n_wells: 100          # wells per suite
  mid_operation_s: 300.0  # mid_operation: the last simulate.duration s of a 300-s record
  rpm: [40.0, 120.0]    # rpm_40, rpm_120: other set points
  noise: [0.02, 0.1]    # noise_0.02, noise_0.1: white noise, fraction of each channel's std
  logger_hz: 1.0        # logger: a 1-Hz record, resampled as `drillpinn estimate` does
  omega_c: 3.0          # omega_c: a stick/slip threshold outside the training value (1.5)
  unseen_shapes:        # unseen_shapes: drawn surveys, ranges partly outside simulate.survey.drawn
    length: [1500.0, 6000.0]          # L ~ U [m] (training: simulate.length_min/max)
    survey:
      kickoff_m: [50.0, 1400.0]       # down to near-vertical wells (late kick-off, slow
      build_deg_per_30m: [0.5, 8.0]   # build) but never a fully vertical one: no friction,
      final_inc_deg: [5.0, 90.0]      # no μ to estimate; up to horizontal
      second_p: 0.7
      drop_p: 0.6
      tangent_m: [100.0, 1500.0]
      second_change_deg: [10.0, 60.0]
split:
  seed: 7
  val_fraction: 0.2
train:                  # (tuned): Optuna trial 14 of study drillpinn-drawn-1, promoted on validation
                        # (two seeds; docs/tuning.md, README "Tuning and estimation")
  seed: 42
  num_threads: 1        # torch threads in train/evaluate (bit-exact reruns need the same count)
  epochs: 100           # paper: 100 epochs, batch 16, AdamW, lr 1e-3
  batch_size: 16
  lr: 0.000595218781395449  # (tuned; 1e-3 before)
  lr_state: 0.0013358566721904989  # (tuned; 5e-3 before) network 2, the state field; network 1
                        # keeps lr
  weight_decay: 0.01
  optimizer: adamw      # adamw | adam
  lr_schedule: cosine   # constant | cosine (decay to lr/100; the paper gives an initial lr)
  grad_clip: 1.0        # max gradient norm, 0 = off
  w_l2: 0.9336302692964722  # (tuned) L = w_l2 L_L2 + w_data L_D + w_pde L_PDE + w_bc L_BC
  w_data: 4.527738582015316  # (tuned)
  w_pde: 0.000115344079310465  # (tuned) the raw PDE residual of an untrained field is O(1e3-1e4)
  w_bc: 0.8746743006025193  # (tuned) (wave fronts in a 100-s window): a small w_pde keeps it
                        # from drowning L_L2 and L_D
  balancing: none       # none | relobralo (adaptive weights on top of w_*)
  physics_to_param_net: false # state/physics losses reach network 1? false since the ablation
                              # (reports/ablation: coupled training cost μ accuracy; paper: true)
  n_data_points: 1024   # label points per well per step
  n_collocation: 512    # (tuned) residual points per well per step
  patch_len: 20         # 1 s at 20 Hz -> 101 tokens
  d_model: 128          # (tuned; 64, 4 heads, 2 layers before)
  n_heads: 2            # (tuned)
  n_layers: 3           # (tuned)
  dim_ff: 128
  state_head: local     # local: time-local decoder over a depth basis, exact surface/bit BCs
                        # (models/local.py); fourier: the paper's global Fourier head
  state_lift: sideways_omega  # local head: the field network 2 corrects: ω marched down the
                        # string from the surface (physics/sideways.py), τ the rigid-body lift;
                        # chosen on validation, two seeds (docs/sideways.md); surface before
  n_modes: 32           # fourier head: modes
  n_basis: 8            # (tuned) local head: depth basis functions per channel (ω, τ)
  knots_per_patch: 10   # (tuned) local head: B-spline time controls per token (1 s / 10 = 0.1 s)
  boundary_smoothing: central  # local head, in training: the measured ω_TD, τ_m, dω_TD/dt
                        # from the raw samples, central differences (models/boundary.py)
  inference_smoothing: adaptive  # local head, in the exported estimator: through a
                        # Savitzky-Golay filter picked per well by its measured noise
                        # (docs/state_head.md: trained central, read adaptive is best)
  state_blend: sideways # dual PINN, in the exported estimator: the field blended with the
                        # sideways march, depth weights fitted on the validation wells at
                        # export (docs/state_blend.md: τ −1.4 pp, ω −0.4 pp on validation,
                        # two seeds); none: the state network's field alone
  physics_inputs: true  # both estimators also get τ_m/T₁, (τ_m − J_TD·dω_TD/dt)/T₁ and log T₁,
                        # T₁ the friction torque per unit μ of the well (models/inputs.py)
  geometry_profile: 16  # network 2 also gets the inclination profile, 2·sin θ − 1 at 16 even
                        # depths (0: none; network 1 and the CNN never read it)
  trunk_geometry: true  # local head: the depth trunk conditioned on the geometry scalars too
                        # (docs/state_head.md: τ −1.9 / −2.3 pp on validation, two seeds)
  cnn_channels: [32, 64, 64, 128]
  cnn_kernel: 7
  cnn_lr: 0.001         # the CNN baseline's own rate (paper 1e-3); train.lr is the dual PINN's
  accelerator: cpu      # cpu | gpu | auto
  devices: 1
  num_nodes: 1
  strategy: auto        # e.g. ddp for several devices
  num_workers: 0
  parallel_estimators: true  # the CNN trains in a second process beside the dual PINN (same
                        # weights as one after the other; one CPU device, no DDP)
  log_every_n_steps: 1
  use_tuned: false      # true: train with reports/tuning/best_params.yaml on top of these
  augment:              # measurement effects on the INPUT surface signals of training batches
                        # only (data/augment.py); labels, μ and the τ_m of the BC stay clean
    enabled: true
    p: 0.5              # half the wells of a batch augmented: the clean 20-Hz case stays seen
    noise_max: 0.1      # noise std ~ U[0, 0.1] × channel std (covers the noise suites' levels)
    gain_max: 0.02      # gain error ~ U[±2 %] per channel (a calibrated sensor's error)
    offset_max: 0.02    # offset ~ U[±0.02] × channel std per channel
    quant_omega: 0.01   # ω_TD step ~ U[0, 0.01] rad/s (≈ 0.1 rpm encoder resolution)
    quant_tau: 100.0    # τ_m step ~ U[0, 100] N m (≈ 0.7 % of the torque std)
    rates_hz: [1, 2, 4, 5, 10, 20]  # logger rate, uniform; resampled as `drillpinn estimate`
                        # does; each must divide simulate.surface_rate_hz
evaluate:
  n_example_wells: 3    # test wells drawn as maps, one per role (<= 3): sticks hard, settles, in between
  latency_repeats: 20   # latency = median of this many single-well runs
  bootstrap_resamples: 2000  # 95 % percentile intervals over wells
  bootstrap_seed: 0
  references: [fourier_head, paper_scenario, untuned, surface_lift]  # frozen estimators
                        # of reports/reference/ evaluated beside the default: the paper's Fourier
                        # head, the paper-scenario-trained network, the default before tuning
                        # and the default before the marched lift (reports/reference/README.md)
  assimilation:         # the ensemble Kalman filter rows (model_based, hybrid; issue 17,
                        # docs/assimilation.md); settings chosen on validation wells there
    n_wells: 50         # the first 50 test wells (every estimator also reported on them)
    n_members: 32
    update_s: 0.5       # [s], a multiple of 1/surface_rate_hz
    torque_obs_std: 3000.0  # [N m]
    inflation: 1.02
    param_jitter: 0.01
    prior_rel_std: [0.03, 0.11]  # hybrid: (μk, μs) std = this × the dual PINN's estimate (its
                        # validation mean relative errors, 2.3 % and 8.8 %, as a 1σ spread)
    seed: 0
tune:                   # Optuna sweep over train keys (docs/tuning.md); writes reports/tuning/
  seed: 2025
  study_name: drillpinn-drawn-3 # change it when you change the space, budget or data (old
                                # trials stay comparable); -drawn-3: the marched lift
                                # (train.state_lift, 2026-12-22); -drawn-2: trial 14 of -drawn-1
                                # promoted into train (2026-12-22); -drawn-1 tuned the defaults
                                # of 2026-12-18 (its trials are reports/tuning/trials.csv)
  n_trials: 40          # trials each worker (each `dvc repro tune`) adds to the study
  max_epochs: 10        # per-trial budget: epochs ...
  max_wells: 400        # ... on the first max_wells train wells (max_wells/4 val wells); null = all
  pruner_startup_trials: 5  # MedianPruner: no pruning until 5 trials finished ...
  pruner_warmup_epochs: 2   # ... nor before epoch 2 of a trial
  log_uniform:          # [low, high], sampled log-uniformly
    lr: [1.0e-4, 3.0e-3]
    lr_state: [1.0e-3, 2.0e-2]  # network 2 (the local state head), around its default 0.005
    w_l2: [0.1, 10.0]   # the w_* are sampled only in trials with balancing = none
    w_data: [0.1, 10.0]
    w_pde: [1.0e-4, 0.1]  # around the train defaults (the raw residuals are large)
    w_bc: [1.0e-3, 1.0]
  int_range:            # [low, high], uniform integers
    n_layers: [1, 4]
  choices:              # categorical
    balancing: [none, relobralo]
    d_model: [32, 64, 128]
    n_heads: [2, 4]     # every head count must divide every d_model
    patch_len: [10, 20, 40]
    n_basis: [8, 16, 24]        # local head: depth basis functions per channel
    knots_per_patch: [2, 5, 10] # local head: time controls per token (0.5, 0.2, 0.1 s apart
                                # in a 1-s token, patch_len 20)
    n_collocation: [256, 512, 1024, 2048]
