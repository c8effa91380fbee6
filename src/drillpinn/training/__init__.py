"""LightningModules, losses and fit()."""
