"""drillpinn: Aarsnes-Shor torsional drill-string simulator and dual PINN estimator."""

__version__ = "0.1.0"
