"""Adaptive loss balancing: ReLoBRaLo (Bischof & Kraus 2021, "Multi-objective loss balancing
for physics-informed deep learning"), our implementation from the paper's equations.

λ_i(t) = α [ρ λ_i(t−1) + (1 − ρ) λ̂_i(t; 0)] + (1 − α) λ̂_i(t; t−1),
λ̂_i(t; t') = m · softmax_i( L_i(t) / (T · L_i(t')) ),
with ρ ~ Bernoulli(saudade) the "random look-back". The weights multiply the fixed weights of
params.yaml; they carry no gradient. The look-back draw uses a generator seeded per step so a
resumed run repeats it.
"""

from __future__ import annotations

import torch


class ReLoBRaLo:
    """State of the balancer over `n_terms` loss terms (kept in the checkpoint)."""

    def __init__(
        self, n_terms: int, alpha: float = 0.999, temperature: float = 0.1, saudade: float = 0.999
    ):
        self.n, self.alpha, self.temperature, self.saudade = n_terms, alpha, temperature, saudade
        self.lambdas = torch.ones(n_terms)
        self.initial: torch.Tensor | None = None
        self.previous: torch.Tensor | None = None

    def _softmax_ratio(self, losses: torch.Tensor, ref: torch.Tensor) -> torch.Tensor:
        ratio = losses / (self.temperature * ref.clamp_min(1e-12))
        return self.n * torch.softmax(ratio - ratio.max(), dim=0)

    def update(self, losses: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """New weights (n_terms,) from the current detached losses (n_terms,)."""
        losses = losses.detach().double().cpu()
        if self.initial is None:
            self.initial = self.previous = losses
            return self.lambdas.clone()
        rho = float(torch.rand((), generator=generator) < self.saudade)
        hist = rho * self.lambdas + (1 - rho) * self._softmax_ratio(losses, self.initial)
        new = self.alpha * hist + (1 - self.alpha) * self._softmax_ratio(losses, self.previous)
        self.lambdas, self.previous = new.float(), losses
        return self.lambdas.clone()

    def state_dict(self) -> dict:
        return {"lambdas": self.lambdas, "initial": self.initial, "previous": self.previous}

    def load_state_dict(self, state: dict) -> None:
        self.lambdas = state["lambdas"]
        self.initial, self.previous = state["initial"], state["previous"]
