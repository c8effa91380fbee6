stages:
  simulate:
    cmd: python stages/simulate.py
    deps:
      - stages/simulate.py
      - src/drillpinn/sim
      - src/drillpinn/data/dataset.py
      - src/drillpinn/config.py
      - src/drillpinn/pipeline.py
    params:
      - simulate.seed
      - simulate.n_wells
      - simulate.length_min
      - simulate.length_max
      - simulate.mu_s_min
      - simulate.mu_s_max
      - simulate.ratio_min
      - simulate.ratio_max
      - simulate.omega_c
      - simulate.rpm
      - simulate.duration
      - simulate.surface_rate_hz
      - simulate.well
      - simulate.variant
      - simulate.n_cells
      - simulate.label_dt
      - simulate.label_depths
    outs:
      - data/sim
  split:
    cmd: python stages/split.py
    deps:
      - stages/split.py
      - data/sim
      - src/drillpinn/data/split.py
      - src/drillpinn/pipeline.py
    params:
      - split.seed
      - split.val_fraction
    outs:
      - data/split
  tune:
    # Optional side branch (design.md): `dvc repro tune` runs one worker of the Optuna study,
    # which lives in reports/tuning/study.journal: persisted and git-ignored, deliberately not
    # an out (DVC deletes outs before a run), so every rerun continues the study. train never
    # depends on this stage; it reads best_params.yaml only with train.use_tuned: true.
    cmd: python stages/tune.py
    deps:
      - stages/tune.py
      - data/sim
      - data/split
      - src/drillpinn/tuning
      - src/drillpinn/training
      - src/drillpinn/models
      - src/drillpinn/physics
      - src/drillpinn/data/datamodule.py
    params:
      - tune
      - train
    outs:
      - reports/tuning/best_params.yaml:
          cache: false
      - reports/tuning/trials.csv:
          cache: false
  train:
    cmd: python stages/train.py
    deps:
      - stages/train.py
      - data/sim
      - data/split
      - src/drillpinn/models
      - src/drillpinn/physics
      - src/drillpinn/training
      - src/drillpinn/data/datamodule.py
      - src/drillpinn/serving.py
    params:
      - train
    outs:
      - models:
          persist: true
  evaluate:
    cmd: python stages/evaluate.py
    deps:
      - stages/evaluate.py
      - data/sim
      - data/split
      - models
      - src/drillpinn/evaluation
      - src/drillpinn/serving.py
    params:
      - evaluate
    outs:
      - reports/figures:
          cache: false
      - reports/report.md:
          cache: false
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/plots/mu_estimates.csv:
          cache: false
plots:
  - mu_k_estimates:
      template: scatter
      x: mu_k_true
      y:
        reports/plots/mu_estimates.csv: [mu_k_dual_pinn, mu_k_cnn]
  - mu_s_estimates:
      template: scatter
      x: mu_s_true
      y:
        reports/plots/mu_estimates.csv: [mu_s_dual_pinn, mu_s_cnn]
  - reports/figures:
