"""Optuna sweeps over loss weights and architecture: search space, sampler, storage, study."""
