stages:
  validate:
    # every params section is checked here first: a refused value stops dvc repro before
    # any stage removes its outputs (every stage below depends on the stamp); so are the
    # survey and the MLflow store, which can break while params.yaml stays the same: it runs
    # on every dvc repro, and its byte-identical stamp reruns nothing below it
    cmd: python stages/validate.py
    always_changed: true
    deps:
      - stages/validate.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/validate.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/sim_plausibility.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
    params:
      - simulate
      - test
      - suites
      - split
      - train
      - evaluate
      - tune
    outs:
      - data/params_ok.json
  simulate:
    # train + validation wells
    cmd: python stages/simulate.py
    deps:
      - stages/simulate.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/simulate.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - data/params_ok.json
    params:
      - simulate.seed
      - simulate.scenario
      - simulate.field
      - simulate.n_wells
      - simulate.length_min
      - simulate.length_max
      - simulate.paper_length
      - simulate.mu_s_min
      - simulate.mu_s_max
      - simulate.ratio_min
      - simulate.ratio_max
      - simulate.omega_c
      - simulate.rpm
      - simulate.duration
      - simulate.surface_rate_hz
      - simulate.well
      - simulate.survey
      - simulate.variant
      - simulate.n_cells
      - simulate.label_dt
      - simulate.label_depths
    outs:
      - data/sim
  simulate_test:
    # the held-out test wells: the same scenario, their own seed and count; only evaluate
    # reads them (design.md decision 13)
    cmd: python stages/simulate_test.py
    deps:
      - stages/simulate_test.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/simulate.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - data/params_ok.json
    params:
      - simulate.scenario
      - simulate.field
      - simulate.length_min
      - simulate.length_max
      - simulate.paper_length
      - simulate.mu_s_min
      - simulate.mu_s_max
      - simulate.ratio_min
      - simulate.ratio_max
      - simulate.omega_c
      - simulate.rpm
      - simulate.duration
      - simulate.surface_rate_hz
      - simulate.well
      - simulate.survey
      - simulate.variant
      - simulate.n_cells
      - simulate.label_dt
      - simulate.label_depths
      - test.seed
      - test.n_wells
    outs:
      - data/test
  simulate_calibration:
    # the μ intervals' calibration wells: the same scenario, their own seed and count; only
    # calibrate reads them, so no choice made on validation wells makes the intervals optimistic
    cmd: python stages/simulate_calibration.py
    deps:
      - stages/simulate_calibration.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/simulate.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - data/params_ok.json
    params:
      - simulate.scenario
      - simulate.field
      - simulate.length_min
      - simulate.length_max
      - simulate.paper_length
      - simulate.mu_s_min
      - simulate.mu_s_max
      - simulate.ratio_min
      - simulate.ratio_max
      - simulate.omega_c
      - simulate.rpm
      - simulate.duration
      - simulate.surface_rate_hz
      - simulate.well
      - simulate.survey
      - simulate.variant
      - simulate.n_cells
      - simulate.label_dt
      - simulate.label_depths
      - calibration.seed
      - calibration.n_wells
    outs:
      - data/calibration
  split:
    cmd: python stages/split.py
    deps:
      - stages/split.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/data/split.py
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/split.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - data/params_ok.json
      - data/sim
    params:
      - split.seed
      - split.val_fraction
    outs:
      - data/split
  simulate_suites:
    # the out-of-distribution test suites (drillpinn.suites): the simulate scenario with one
    # condition changed, each its own seeded wells; only evaluate reads them. The split gives
    # the noise suites' scale (the training wells' std of each surface channel).
    cmd: python stages/simulate_suites.py
    deps:
      - stages/simulate_suites.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/data/split.py
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/pipeline/suites.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/suites.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - src/drillpinn/window.py
      - data/params_ok.json
      - data/split
    params:
      - suites
      - simulate
    outs:
      - data/suites
  tune:
    # Optional side branch (design.md): `dvc repro tune` runs one worker of the Optuna study,
    # which lives in reports/tuning/study.journal: persisted and git-ignored, deliberately not
    # an out (DVC deletes outs before a run), so every rerun continues the study. train never
    # depends on this stage; it reads best_params.yaml only with train.use_tuned: true.
    # Trials are scored on the validation wells; the test wells are never read.
    cmd: python stages/tune.py
    deps:
      - stages/tune.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/files.py
      - src/drillpinn/march.py
      - src/drillpinn/metrics.py
      - src/drillpinn/models
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/physics/__init__.py
      - src/drillpinn/physics/collocation.py
      - src/drillpinn/physics/profile.py
      - src/drillpinn/physics/residuals.py
      - src/drillpinn/physics/scaling.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/tune.py
      - src/drillpinn/provenance.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/survey_shape.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - src/drillpinn/training
      - src/drillpinn/tuning
      - src/drillpinn/window.py
      - data/params_ok.json
      - data/sim
      - data/split
    params:
      - tune
      - train
      - simulate
    outs:
      - reports/tuning/best_params.yaml:
          cache: false
      - reports/tuning/trials.csv:
          cache: false
  train:
    cmd: python stages/train.py
    deps:
      - stages/train.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data
      - src/drillpinn/distributed.py
      - src/drillpinn/errors.py
      - src/drillpinn/estimator.py
      - src/drillpinn/estimator_file.py
      - src/drillpinn/files.py
      - src/drillpinn/input_stats.py
      - src/drillpinn/march.py
      - src/drillpinn/metrics.py
      - src/drillpinn/models
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/physics/__init__.py
      - src/drillpinn/physics/collocation.py
      - src/drillpinn/physics/profile.py
      - src/drillpinn/physics/residuals.py
      - src/drillpinn/physics/scaling.py
      - src/drillpinn/physics/sideways.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/pipeline/train.py
      - src/drillpinn/provenance.py
      - src/drillpinn/serving.py
      - src/drillpinn/shipped/__init__.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/state_blend.py
      - src/drillpinn/survey_shape.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - src/drillpinn/training
      - src/drillpinn/window.py
      - data/params_ok.json
      - data/sim
      - data/split
    params:
      - train
      - simulate
    outs:
      - models/dual_pinn.ckpt:
          persist: true
      - models/cnn.ckpt:
          persist: true
      - models/dual_pinn.estimator:
          persist: true
      - models/cnn.estimator:
          persist: true
      - models/dual_pinn/history.csv:
          persist: true
      - models/cnn/history.csv:
          persist: true
      - src/drillpinn/shipped/dual_pinn.estimator:
          # the trained default that ships (design.md decision 18): in git, not in the cache
          cache: false
          persist: true
  calibrate:
    # split-conformal μ intervals on the calibration wells (drillpinn.intervals): the dual
    # PINN's, and the pair's with the CNN (what `drillpinn estimate` returns), whose bytes it
    # ships beside the dual PINN's
    cmd: python stages/calibrate.py
    deps:
      - stages/calibrate.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/distributed.py
      - src/drillpinn/driller.py
      - src/drillpinn/errors.py
      - src/drillpinn/estimate.py
      - src/drillpinn/estimator.py
      - src/drillpinn/estimator_file.py
      - src/drillpinn/files.py
      - src/drillpinn/input_stats.py
      - src/drillpinn/intervals.py
      - src/drillpinn/march.py
      - src/drillpinn/models
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/physics/__init__.py
      - src/drillpinn/physics/collocation.py
      - src/drillpinn/physics/profile.py
      - src/drillpinn/physics/residuals.py
      - src/drillpinn/physics/scaling.py
      - src/drillpinn/physics/sideways.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/calibrate.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/serving.py
      - src/drillpinn/serving_pair.py
      - src/drillpinn/shipped/__init__.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/state_blend.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - src/drillpinn/window.py
      - data/params_ok.json
      - data/calibration
      - models/dual_pinn.estimator
      - models/cnn.estimator
    params:
      - train.num_threads
    outs:
      - models/dual_pinn.intervals.json:
          persist: true
      - src/drillpinn/shipped/cnn.estimator:
          # the pair's CNN beside the shipped dual PINN (in git, not in the cache)
          cache: false
          persist: true
      - src/drillpinn/shipped/dual_pinn.intervals.json:
          # beside the estimator that ships (in git, not in the cache)
          cache: false
          persist: true

  evaluate:
    # timings (latency, wall times) go to reports/timings.json, deliberately not an output:
    # every file DVC hashes here is reproducible to the bit
    cmd: python stages/evaluate.py
    deps:
      - stages/evaluate.py
      - src/drillpinn/__init__.py
      - src/drillpinn/argtypes.py
      - src/drillpinn/assimilation
      - src/drillpinn/config.py
      - src/drillpinn/data/__init__.py
      - src/drillpinn/data/dataset.py
      - src/drillpinn/data/split.py
      - src/drillpinn/distributed.py
      - src/drillpinn/driller.py
      - src/drillpinn/errors.py
      - src/drillpinn/estimator.py
      - src/drillpinn/estimator_file.py
      - src/drillpinn/evaluation
      - src/drillpinn/files.py
      - src/drillpinn/input_stats.py
      - src/drillpinn/intervals.py
      - src/drillpinn/march.py
      - src/drillpinn/metrics.py
      - src/drillpinn/models
      - src/drillpinn/normaliser.py
      - src/drillpinn/paths.py
      - src/drillpinn/physics/__init__.py
      - src/drillpinn/physics/collocation.py
      - src/drillpinn/physics/profile.py
      - src/drillpinn/physics/residuals.py
      - src/drillpinn/physics/scaling.py
      - src/drillpinn/physics/sideways.py
      - src/drillpinn/pipeline/__init__.py
      - src/drillpinn/pipeline/evaluate.py
      - src/drillpinn/pipeline/stage.py
      - src/drillpinn/sim/__init__.py
      - src/drillpinn/sim/grid.py
      - src/drillpinn/sim/kernel.py
      - src/drillpinn/sim/params.py
      - src/drillpinn/sim/simulate.py
      - src/drillpinn/sim/surveys.py
      - src/drillpinn/sim/well.py
      - src/drillpinn/startup.py
      - src/drillpinn/state_blend.py
      - src/drillpinn/suites.py
      - src/drillpinn/tracking.py
      - src/drillpinn/tracking_check.py
      - src/drillpinn/window.py
      - data/params_ok.json
      - data/sim
      - data/test
      - data/suites
      - data/split
      - models/dual_pinn.estimator
      - models/dual_pinn.intervals.json
      - models/cnn.estimator
      - models/dual_pinn/history.csv
      - models/cnn/history.csv
      - reports/reference/fourier_head.estimator
      - reports/reference/paper_scenario.estimator
      - reports/reference/untuned.estimator
      - reports/reference/surface_lift.estimator
    params:
      - evaluate
      - simulate
      - test
      - suites
      - train.num_threads
    outs:
      - reports/figures:
          cache: false
      - reports/report.md:
          cache: false
      - reports/metrics_full.json:
          cache: false
      - reports/regimes.md:
          cache: false
      - reports/robustness.md:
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
