"""Fourier head of the state network: a per-well latent → a C∞ field S(t, x) with exact derivatives.

For each output channel c ∈ (ω, τ) and mode m = 1…M the head reads, from the well's latent z,
an amplitude A_cm, a time frequency k_cm, a space frequency q_cm and a phase φ_cm, plus an offset
b_c. A coordinate branch g (a tanh MLP of (t, x), conditioned on the well by a shift of its first
pre-activation computed from z) modulates each mode's amplitude. In normalised coordinates
t ← t/T, x ← x/L (both in [0, 1]):

    θ_cm(t, x) = 2π (k_cm t + q_cm x) + φ_cm
    S_c(t, x)  = b_c + Σ_m A_cm (1 + g_cm(t, x)) cos θ_cm(t, x)

    ∂S_c/∂t = Σ_m A_cm [∂g_cm/∂t cos θ_cm − (1 + g_cm) 2π k_cm sin θ_cm]      (same for x with q)

S is C∞ because cos and tanh are. Frequencies are bounded: k ∈ (0, max_freq_t) cycles per window
through a sigmoid, q ∈ (−max_freq_x, max_freq_x) cycles per string length through a tanh (a wave
runs up or down the string depending on the sign of q relative to k). At initialisation the time
frequencies sit on an even grid (m + ½)·max_freq_t / M, so a 7 s stick-slip period in a 100 s
window (≈ 14 cycles) and its harmonics are covered from the first step.

Why analytic derivatives and not autograd: the physics residuals need ∂S/∂t and ∂S/∂x *and* their
gradients with respect to the weights. Autograd would need ``create_graph=True`` and a second
backward pass through the whole field; here the derivatives are ordinary tensors built in the same
forward pass (forward-mode through the MLP by hand: for h = tanh(W u + b), ∂h = (1 − h²) ⊙ W ∂u),
so one first-order backward suffices, at about twice the cost of the values alone. The tests check
the formulas against ``torch.autograd`` and central finite differences in float64.

The encoding (the coefficients) is computed once per well; evaluating many points costs
O(batch · points · 2 · M) and touches no transformer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.nn import functional as F

N_STATE = 2  # output channels (ω, τ), in this order


class CoordinateBranch(nn.Module):
    """Smooth MLP g(t, x) with tanh activations and its exact Jacobian (forward mode).

    Args:
        hidden: width of every hidden layer.
        n_layers: hidden layers (>= 1).
        n_out: outputs per point.
    """

    def __init__(self, hidden: int, n_layers: int, n_out: int) -> None:
        super().__init__()
        self.inp = nn.Linear(2, hidden)
        self.hidden = nn.ModuleList(nn.Linear(hidden, hidden) for _ in range(n_layers - 1))
        self.out = nn.Linear(hidden, n_out)
        # A small last layer starts the field close to a pure Fourier sum (g ≈ 0) while every
        # weight still receives a gradient.
        nn.init.normal_(self.out.weight, std=0.02)
        nn.init.zeros_(self.out.bias)

    def forward(
        self, coords: Tensor, shift: Tensor, jacobian: bool = False
    ) -> tuple[Tensor, Tensor | None]:
        """Evaluate g and optionally its Jacobian.

        Args:
            coords: (batch or 1, points, 2) normalised (t, x).
            shift: (batch, hidden) per-well shift of the first pre-activation.
            jacobian: also return ∂g/∂(t, x).

        Returns:
            g: (batch, points, n_out).
            jac: (batch, points, 2, n_out), [:, :, 0] = ∂g/∂t, [:, :, 1] = ∂g/∂x; None if not asked.
        """
        h = torch.tanh(self.inp(coords) + shift.unsqueeze(1))  # (batch, points, hidden)
        # ∂(first pre-activation)/∂(t, x) is W_inp, the same for every point: (2, hidden).
        jac = (1 - h * h).unsqueeze(-2) * self.inp.weight.T if jacobian else None
        for layer in self.hidden:
            h = torch.tanh(layer(h))
            if jac is not None:
                jac = (1 - h * h).unsqueeze(-2) * F.linear(jac, layer.weight)
        g = self.out(h)
        if jac is not None:
            jac = F.linear(jac, self.out.weight)
        return g, jac


@dataclass(frozen=True)
class FourierCoefficients:
    """Per-well coefficients of S; C = 2 channels (ω, τ), M modes.

    Attributes:
        bias: (batch, C) offsets b_c.
        amplitude: (batch, C, M) A_cm.
        freq_t: (batch, C, M) k_cm, cycles per window (in t/T).
        freq_x: (batch, C, M) q_cm, cycles per string length (in x/L).
        phase: (batch, C, M) φ_cm [rad].
        shift: (batch, coord_hidden) conditioning of the coordinate branch.
    """

    bias: Tensor
    amplitude: Tensor
    freq_t: Tensor
    freq_x: Tensor
    phase: Tensor
    shift: Tensor


class FourierHead(nn.Module):
    """Latent z → ``FourierCoefficients``; coefficients + coordinates → S and its derivatives.

    Args:
        d_model: latent width.
        n_modes: modes M per channel.
        coord_hidden: width of the coordinate branch.
        coord_layers: hidden layers of the coordinate branch.
        max_freq_t: bound on k, cycles per window.
        max_freq_x: bound on |q|, cycles per string length.
    """

    def __init__(
        self,
        d_model: int,
        n_modes: int,
        coord_hidden: int,
        coord_layers: int,
        max_freq_t: float,
        max_freq_x: float,
    ) -> None:
        super().__init__()
        self.n_modes = n_modes
        self.max_freq_t = max_freq_t
        self.max_freq_x = max_freq_x
        n_coef = N_STATE * n_modes
        self.bias = nn.Linear(d_model, N_STATE)
        self.amplitude = nn.Linear(d_model, n_coef)
        self.freq_t = nn.Linear(d_model, n_coef)
        self.freq_x = nn.Linear(d_model, n_coef)
        self.phase = nn.Linear(d_model, n_coef)
        self.shift = nn.Linear(d_model, coord_hidden)
        self.coords = CoordinateBranch(coord_hidden, coord_layers, n_coef)
        self._init_modes()

    @torch.no_grad()
    def _init_modes(self) -> None:
        # Small weights keep each well's modes near the bias grid at first.
        for lin in (self.freq_t, self.freq_x):
            nn.init.normal_(lin.weight, std=0.02)
        grid = (torch.arange(self.n_modes) + 0.5) / self.n_modes  # k / max_freq_t ∈ (0, 1)
        self.freq_t.bias.copy_(torch.logit(grid).repeat(N_STATE))
        self.freq_x.bias.uniform_(-0.5, 0.5).atanh_()  # |q| < max_freq_x / 2 at first
        self.phase.bias.uniform_(-math.pi, math.pi)

    def coefficients(self, latent: Tensor) -> FourierCoefficients:
        """Args: latent (batch, d_model). Returns the well's ``FourierCoefficients``."""
        modes = (N_STATE, self.n_modes)
        # Each projection: (batch, C · M) -> (batch, C, M)
        return FourierCoefficients(
            bias=self.bias(latent),
            # 1/√M keeps S = O(1) at initialisation whatever the number of modes.
            amplitude=self.amplitude(latent).unflatten(-1, modes) / math.sqrt(self.n_modes),
            freq_t=self.max_freq_t * torch.sigmoid(self.freq_t(latent)).unflatten(-1, modes),
            freq_x=self.max_freq_x * torch.tanh(self.freq_x(latent)).unflatten(-1, modes),
            phase=self.phase(latent).unflatten(-1, modes),
            shift=self.shift(latent),
        )

    def evaluate(self, coef: FourierCoefficients, coords: Tensor) -> Tensor:
        """S on ``coords``.

        Args:
            coef: coefficients of ``batch`` wells.
            coords: (batch or 1, points, 2) normalised (t, x); batch 1 is shared by every well.

        Returns:
            (batch, points, 2) values (channels ω, τ).
        """
        g, _ = self.coords(coords, coef.shift)
        theta = self._phase(coef, coords)
        env = 1 + g.unflatten(-1, theta.shape[-2:])  # (batch, points, C · M) -> (..., C, M)
        return coef.bias.unsqueeze(1) + (coef.amplitude.unsqueeze(1) * env * theta.cos()).sum(-1)

    def evaluate_with_derivatives(
        self, coef: FourierCoefficients, coords: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """S, ∂S/∂t and ∂S/∂x on ``coords`` (derivatives in normalised t/T, x/L).

        Args: as ``evaluate``.

        Returns:
            values, d_dt, d_dx: each (batch, points, 2) (channels ω, τ).
        """
        g, jac = self.coords(coords, coef.shift, jacobian=True)
        theta = self._phase(coef, coords)
        modes = theta.shape[-2:]
        env = 1 + g.unflatten(-1, modes)  # (batch, points, C · M) -> (batch, points, C, M)
        jac = jac.unflatten(-1, modes)  # (batch, points, 2, C · M) -> (batch, points, 2, C, M)
        amp = coef.amplitude.unsqueeze(1)  # (batch, 1, C, M)
        amp_cos = amp * theta.cos()
        amp_env_sin = 2 * math.pi * amp * env * theta.sin()
        values = coef.bias.unsqueeze(1) + (amp_cos * env).sum(-1)
        d_dt = (amp_cos * jac[:, :, 0] - amp_env_sin * coef.freq_t.unsqueeze(1)).sum(-1)
        d_dx = (amp_cos * jac[:, :, 1] - amp_env_sin * coef.freq_x.unsqueeze(1)).sum(-1)
        return values, d_dt, d_dx

    @staticmethod
    def _phase(coef: FourierCoefficients, coords: Tensor) -> Tensor:
        """θ = 2π (k t + q x) + φ: (batch, points, C, M)."""
        t = coords[..., 0, None, None]  # (batch, points) -> (batch, points, 1, 1)
        x = coords[..., 1, None, None]
        k, q = coef.freq_t.unsqueeze(1), coef.freq_x.unsqueeze(1)  # (batch, 1, C, M)
        return 2 * math.pi * (k * t + q * x) + coef.phase.unsqueeze(1)


class StateField:
    """S(t, x) = (ω̂, τ̂) of a batch of wells: encoded once, evaluated on any coordinates.

    Returned by ``StateTransformer.encode``; holds the coefficients (part of the autograd graph,
    so losses on its values reach the encoder) and the head that evaluates them.
    """

    def __init__(self, head: FourierHead, coefficients: FourierCoefficients) -> None:
        self.head = head
        self.coefficients = coefficients

    @property
    def batch_size(self) -> int:
        return self.coefficients.bias.shape[0]

    def __call__(self, coords: Tensor) -> Tensor:
        """Args: coords (batch or 1, points, 2) normalised (t/T, x/L).

        Returns:
            (batch, points, 2) normalised (ω̂, τ̂).
        """
        return self.head.evaluate(self.coefficients, self._checked(coords))

    def with_derivatives(self, coords: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Args: coords (batch or 1, points, 2) normalised (t/T, x/L).

        Returns:
            values, d_dt, d_dx: each (batch, points, 2); d_dt = ∂S/∂(t/T), d_dx = ∂S/∂(x/L)
            (multiply by 1/T, 1/L for physical time and depth).
        """
        return self.head.evaluate_with_derivatives(self.coefficients, self._checked(coords))

    def _checked(self, coords: Tensor) -> Tensor:
        if coords.ndim != 3 or coords.shape[-1] != 2 or coords.shape[0] not in (1, self.batch_size):
            raise ValueError(
                f"coords must be ({self.batch_size} or 1, points, 2), got {tuple(coords.shape)}"
            )
        return coords
