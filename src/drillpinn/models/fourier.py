"""Fourier head of the state network: a per-well latent → a C∞ field S(t, x) with exact derivatives.

From the well's latent z the head reads, for each mode m = 1…M, a time frequency k_m and a space
frequency q_m, and for each output channel c ∈ (ω, τ) an amplitude R_cm, a phase ψ_cm and an
offset b_c. A coordinate branch e_m = 1 + g_m(t, x) (g a tanh MLP of (t, x), conditioned on the
well by a shift of its first pre-activation computed from z) modulates each mode's amplitude
smoothly in time and depth (start-up transient, depth profile). In normalised coordinates
t ← t/T, x ← x/L (both in [0, 1]):

    θ_m(t, x) = 2π (k_m t + q_m x)
    S_c(t, x) = b_c + Σ_m R_cm e_m(t, x) cos(θ_m + ψ_cm)
              = b_c + Σ_m e_m (A_cm cos θ_m + B_cm sin θ_m),   A = R cos ψ, B = −R sin ψ

    ∂S_c/∂t = Σ_m ∂e_m/∂t (A_cm cos θ_m + B_cm sin θ_m)
                + e_m 2π k_m (B_cm cos θ_m − A_cm sin θ_m)            (same for x with q_m)

The frequencies are shared by ω and τ on purpose: the linear part of the PDE
(τ_t + JG ω_x = 0, Jρ ω_t + τ_x = −F) maps a wave (k, q) of ω onto the same (k, q) of τ, so a
field whose channels use different frequency sets could not satisfy it mode by mode; sharing them
also halves the per-point work. Each channel keeps its own amplitude and phase.

S is C∞ because cos and tanh are. Frequencies are bounded: k ∈ (0, max_freq_t) cycles per window
through a sigmoid, q ∈ (−max_freq_x, max_freq_x) cycles per string length through a tanh (a wave
runs up or down the string depending on the sign of q). At initialisation the time frequencies sit
near an even grid (m + ½)·max_freq_t / M, so a ~7 s stick-slip period in a 100 s window (≈ 14
cycles) and its harmonics are covered from the first step.

Why analytic derivatives and not autograd: the physics residuals need ∂S/∂t and ∂S/∂x *and* their
gradients with respect to the weights. Autograd would need ``create_graph=True`` and a second
backward pass through the whole field; here the derivatives are ordinary tensors built in the same
forward pass (forward mode through the MLP by hand: for h = tanh(W u + b), ∂h = (1 − h²) ⊙ W ∂u),
so one first-order backward suffices. Forward + backward for 16 wells × 2048 points on one CPU
thread: values only 42 ms, values + analytic derivatives 141 ms, values + autograd derivatives
(``create_graph``) 211 ms. The tests check the formulas against ``torch.autograd`` and central
finite differences in float64.

The encoding (the coefficients) is computed once per well; evaluating P points costs
O(batch · P · M · coord_hidden) and touches no transformer. Mode sums are batched matrix products
(``torch.bmm``), which on a CPU are much faster than broadcast products followed by sums.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.nn import functional as F

N_STATE = 2  # output channels (ω, τ), in this order
# Grid points (wells × times × depths) evaluated at once by `StateField.on_grid`, in blocks of
# times: bounds the scratch memory to 2^16 × (2 hidden + 2 M) floats (25 MB at the default
# widths) and holds one well's 501 × 100 label grid in one block. With the scratch buffers the
# block size hardly matters for speed (1 thread, trained default head, 501 × 100: 12.0 ms in one
# block, 12.9 ms in blocks of 2^15, 15.4 ms in blocks of 2^13; 22 ms without the buffers).
GRID_BLOCK = 2**16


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

    def forward(self, coords: Tensor, shift: Tensor) -> Tensor:
        """g on ``coords``.

        Args:
            coords: (batch or 1, points, 2) normalised (t, x).
            shift: (batch, hidden) per-well shift of the first pre-activation.

        Returns:
            (batch, points, n_out).
        """
        h = torch.tanh(self.inp(coords) + shift.unsqueeze(1))  # (batch, points, hidden)
        for layer in self.hidden:
            h = torch.tanh(layer(h))
        return self.out(h)

    def forward_with_jacobian(
        self, coords: Tensor, shift: Tensor
    ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """g, ∂g/∂t and ∂g/∂x on ``coords`` (args as ``forward``); each (batch, points, n_out).

        Forward mode, one tangent per coordinate: for h' = tanh(W h + b),
        ∂h' = (1 − h'²) ⊙ (W ∂h). The two tangents are kept as separate tensors of the shape of
        h, so every product is a plain same-shape one (much faster on a CPU than broadcasting a
        (…, 2, hidden) layout).
        """
        h = torch.tanh(self.inp(coords) + shift.unsqueeze(1))  # (batch, points, hidden)
        slope = 1 - h * h
        tangents = [slope * w for w in self.inp.weight.T]  # ∂h/∂t, ∂h/∂x: W_inp columns
        for layer in self.hidden:
            h = torch.tanh(layer(h))
            slope = 1 - h * h
            tangents = [slope * F.linear(d, layer.weight) for d in tangents]
        d_dt, d_dx = (F.linear(d, self.out.weight) for d in tangents)
        return self.out(h), (d_dt, d_dx)


@dataclass(frozen=True)
class FourierCoefficients:
    """Per-well coefficients of S; C = 2 channels (ω, τ), M modes.

    Attributes:
        bias: (batch, C) offsets b_c.
        amplitude: (batch, C, M) R_cm.
        phase: (batch, C, M) ψ_cm [rad].
        freq_t: (batch, M) k_m, cycles per window (in t/T).
        freq_x: (batch, M) q_m, cycles per string length (in x/L).
        shift: (batch, coord_hidden) conditioning of the coordinate branch.
    """

    bias: Tensor
    amplitude: Tensor
    phase: Tensor
    freq_t: Tensor
    freq_x: Tensor
    shift: Tensor

    def quadrature(self) -> tuple[Tensor, Tensor]:
        """A = R cos ψ and B = −R sin ψ, each (batch, M, C) (modes first, for ``bmm``)."""
        # (batch, C, M) -> (batch, M, C)
        amp, phase = self.amplitude.transpose(1, 2), self.phase.transpose(1, 2)
        return amp * phase.cos(), -amp * phase.sin()


class FourierHead(nn.Module):
    """Latent z → ``FourierCoefficients``; coefficients + coordinates → S and its derivatives.

    Args:
        d_model: latent width.
        n_modes: modes M.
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
        self.bias = nn.Linear(d_model, N_STATE)
        self.amplitude = nn.Linear(d_model, N_STATE * n_modes)
        self.phase = nn.Linear(d_model, N_STATE * n_modes)
        self.freq_t = nn.Linear(d_model, n_modes)
        self.freq_x = nn.Linear(d_model, n_modes)
        self.shift = nn.Linear(d_model, coord_hidden)
        self.coords = CoordinateBranch(coord_hidden, coord_layers, n_modes)
        self._init_modes()

    @torch.no_grad()
    def _init_modes(self) -> None:
        # Small weights keep each well's frequencies near the bias grid at first.
        for lin in (self.freq_t, self.freq_x):
            nn.init.normal_(lin.weight, std=0.02)
        grid = (torch.arange(self.n_modes) + 0.5) / self.n_modes  # k / max_freq_t ∈ (0, 1)
        self.freq_t.bias.copy_(torch.logit(grid))
        self.freq_x.bias.uniform_(-0.5, 0.5).atanh_()  # |q| < max_freq_x / 2 at first
        self.phase.bias.uniform_(-math.pi, math.pi)

    def coefficients(self, latent: Tensor) -> FourierCoefficients:
        """Args: latent (batch, d_model). Returns the wells' ``FourierCoefficients``."""
        per_channel = (N_STATE, self.n_modes)
        return FourierCoefficients(
            bias=self.bias(latent),
            # (batch, C · M) -> (batch, C, M); 1/√M keeps S = O(1) at initialisation.
            amplitude=self.amplitude(latent).unflatten(-1, per_channel) / math.sqrt(self.n_modes),
            phase=self.phase(latent).unflatten(-1, per_channel),  # (batch, C · M) -> (.., C, M)
            freq_t=self.max_freq_t * torch.sigmoid(self.freq_t(latent)),
            freq_x=self.max_freq_x * torch.tanh(self.freq_x(latent)),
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
        g = self.coords(coords, coef.shift)  # (batch, points, M)
        theta = _phase(coef, coords)
        env = 1 + g
        a, b = coef.quadrature()
        values = torch.bmm(env * theta.cos(), a) + torch.bmm(env * theta.sin(), b)
        return values + coef.bias.unsqueeze(1)

    def evaluate_grid(self, coef: FourierCoefficients, t: Tensor, x: Tensor) -> Tensor:
        """S on the tensor grid t × x: the values of ``evaluate`` on its points, 2–3× faster.

        A grid makes two parts of the work separable: the coordinate branch's first
        pre-activation is (W_t t_i + b + shift) + W_x x_j, one row per time plus one per depth,
        and the phase is θ_m = α_mi + β_mj, so with cos θ = cos α cos β − sin α sin β (the sine
        likewise) each mode's term is

            A cos θ + B sin θ = cos α (A cos β + B sin β) + sin α (B cos β − A sin β)

        i.e. trigonometry on n_t + n_x rows instead of n_t · n_x points, and per depth one
        (n_t × M) @ (M × C) product. Only the branch's hidden and output layers still cost per
        point. Without autograd the per-point tensors are written into reusable per-thread
        buffers (``_Scratch``): on a CPU the page faults of freshly allocated multi-MB tensors
        cost about half as much as the arithmetic (see ``GRID_BLOCK``; `benchmarks/estimate.py`
        measures the whole estimate).

        Args:
            coef: coefficients of ``batch`` wells.
            t: (n_t,) normalised times t/T; x: (n_x,) normalised depths x/L.

        Returns:
            (batch, n_t, n_x, 2) values (channels ω, τ).
        """
        branch = self.coords
        w_t, w_x = branch.inp.weight.T  # (hidden,) each
        pre_t = (t[:, None] * w_t + branch.inp.bias) + coef.shift[:, None]  # (batch, n_t, hidden)
        pre_x = x[:, None] * w_x  # (n_x, hidden)
        alpha = 2 * math.pi * coef.freq_t[:, None] * t[None, :, None]  # (batch, n_t, M)
        beta = 2 * math.pi * coef.freq_x[:, None] * x[None, :, None]  # (batch, n_x, M)
        cos_b, sin_b = beta.cos()[..., None], beta.sin()[..., None]  # (batch, n_x, M, 1)
        a, b = (q[:, None] for q in coef.quadrature())  # (batch, 1, M, C)
        n_b, n_x, n_t, m = pre_t.shape[0], x.numel(), t.numel(), self.n_modes
        by_cos = (a * cos_b + b * sin_b).reshape(n_b * n_x, m, N_STATE)
        by_sin = (b * cos_b - a * sin_b).reshape(n_b * n_x, m, N_STATE)
        # Per-point tensors, depth-major (batch, n_x, n_t, ·) so that the mode sum is one batched
        # product per depth. Without autograd they live in this thread's scratch buffers.
        scratch = _Scratch(pre_t, enabled=not (torch.is_grad_enabled() and pre_t.requires_grad))
        hidden = pre_t.shape[-1]
        h = scratch.add("h", pre_t[:, None], pre_x[None, :, None]).tanh_()
        rows = n_b * n_x * n_t
        for i, layer in enumerate(branch.hidden):
            h2d = h.reshape(rows, hidden)
            h = scratch.addmm(f"h{i % 2}", layer.bias, h2d, layer.weight.T).tanh_()
        env = scratch.addmm(
            "env", branch.out.bias + 1, h.reshape(rows, hidden), branch.out.weight.T
        )
        env = env.reshape(n_b, n_x, n_t, m)  # e = 1 + g
        flat = (n_b * n_x, n_t, m)
        # (batch, 1, n_t, M) factors broadcast over the depths (no per-point copy of them)
        wave = scratch.mul("wave", env, alpha.cos()[:, None])
        values = torch.bmm(wave.reshape(flat), by_cos)
        wave = scratch.mul("wave", env, alpha.sin()[:, None])
        values = values.baddbmm(wave.reshape(flat), by_sin)
        values = values.reshape(n_b, n_x, n_t, N_STATE).transpose(1, 2)
        return values + coef.bias[:, None, None]

    def evaluate_with_derivatives(
        self, coef: FourierCoefficients, coords: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """S, ∂S/∂t and ∂S/∂x on ``coords`` (derivatives in normalised t/T, x/L).

        Args: as ``evaluate``.

        Returns:
            values, d_dt, d_dx: each (batch, points, 2) (channels ω, τ).
        """
        g, (g_t, g_x) = self.coords.forward_with_jacobian(coords, coef.shift)
        theta = _phase(coef, coords)
        cos, sin = theta.cos(), theta.sin()
        env = 1 + g
        a, b = coef.quadrature()  # (batch, M, C)
        # Values and the phase part of both derivatives in two products: columns
        # [S | 2π k-term | 2π q-term], each C wide.
        k = 2 * math.pi * coef.freq_t.unsqueeze(-1)  # (batch, M, 1)
        q = 2 * math.pi * coef.freq_x.unsqueeze(-1)
        by_cos = torch.cat([a, k * b, q * b], dim=-1)  # (batch, M, 3 C)
        by_sin = torch.cat([b, -k * a, -q * a], dim=-1)
        out = torch.bmm(env * cos, by_cos) + torch.bmm(env * sin, by_sin)  # (batch, points, 3 C)
        values, d_dt, d_dx = out.split(N_STATE, dim=-1)
        # Envelope part Σ_m ∂e_m (A_cm cos θ_m + B_cm sin θ_m) of each derivative.
        d_dt = d_dt + torch.bmm(g_t * cos, a) + torch.bmm(g_t * sin, b)
        d_dx = d_dx + torch.bmm(g_x * cos, a) + torch.bmm(g_x * sin, b)
        return values + coef.bias.unsqueeze(1), d_dt, d_dx


_SCRATCH = threading.local()  # per thread: {name: flat tensor} reused by grid evaluations


class _Scratch:
    """Element-wise ops and products written into this thread's reusable flat buffers.

    On a CPU, the first touch of a freshly allocated multi-MB tensor page-faults; reusing the
    memory of the previous call takes that cost off every real-time estimate. A buffer grows
    when a larger one is needed; each thread has its own, so concurrent callers never share.
    Disabled (plain, autograd-friendly ops) when gradients flow: autograd keeps intermediates
    alive for the backward pass, so they cannot be overwritten.
    """

    def __init__(self, like: Tensor, enabled: bool) -> None:
        self.like, self.enabled = like, enabled

    def _out(self, name: str, shape: torch.Size) -> Tensor:
        pool = _SCRATCH.__dict__
        numel = math.prod(shape)
        buf = pool.get(name)
        if (
            buf is None
            or buf.numel() < numel
            or buf.dtype != self.like.dtype
            or buf.device != self.like.device
        ):
            # A normal (not inference) tensor: usable in place both inside and outside
            # torch.inference_mode.
            with torch.inference_mode(False):
                buf = torch.empty(numel, dtype=self.like.dtype, device=self.like.device)
            pool[name] = buf
        return buf[:numel].view(shape)

    def add(self, name: str, a: Tensor, b: Tensor) -> Tensor:
        if not self.enabled:
            return a + b
        return torch.add(a, b, out=self._out(name, torch.broadcast_shapes(a.shape, b.shape)))

    def mul(self, name: str, a: Tensor, b: Tensor) -> Tensor:
        if not self.enabled:
            return a * b
        return torch.mul(a, b, out=self._out(name, torch.broadcast_shapes(a.shape, b.shape)))

    def addmm(self, name: str, bias: Tensor, a: Tensor, b: Tensor) -> Tensor:
        if not self.enabled:
            return torch.addmm(bias, a, b)
        return torch.addmm(bias, a, b, out=self._out(name, torch.Size((a.shape[0], b.shape[1]))))


def _phase(coef: FourierCoefficients, coords: Tensor) -> Tensor:
    """θ = 2π (k t + q x): (batch, points, M)."""
    # (batch, M) twice -> (batch, 2, M), rows (k, q)
    freq = 2 * math.pi * torch.stack([coef.freq_t, coef.freq_x], dim=1)
    return torch.matmul(coords, freq)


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

    def on_grid(self, t: Tensor, x: Tensor, max_points: int | None = GRID_BLOCK) -> Tensor:
        """The field on the tensor grid t × x (``FourierHead.evaluate_grid``).

        Args:
            t: (n_t,) normalised times t/T; x: (n_x,) normalised depths x/L.
            max_points: evaluate at most this many points (wells × times × depths) at once, in
                blocks of times (at least one time per block), to bound memory; None: all
                at once.

        Returns:
            (batch, n_t, n_x, 2) normalised (ω̂, τ̂).
        """
        if t.ndim != 1 or x.ndim != 1:
            raise ValueError(
                f"t and x must be 1-D, got shapes {tuple(t.shape)} and {tuple(x.shape)}"
            )
        if max_points is not None and max_points < 1:
            raise ValueError(f"max_points must be at least 1, got {max_points}")
        rows = (
            t.numel() if max_points is None else max(1, max_points // (self.batch_size * x.numel()))
        )
        blocks = [
            self.head.evaluate_grid(self.coefficients, t[i : i + rows], x)
            for i in range(0, t.numel(), rows)
        ]
        return blocks[0] if len(blocks) == 1 else torch.cat(blocks, dim=1)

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
