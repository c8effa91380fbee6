r"""Time-local state decoder: the field at time t from the tokens around t, over a depth basis.

The paper's Fourier head (``fourier.py``) builds S(t, x) from one global code per well; a
smooth sum of 32 travelling waves cannot draw a bit that sticks for 3 s and then slips (the best
32-mode fit of the training fields already has ω ≈ 32 % error). This head is a DeepONet
(Lu et al. 2022, POD-/DeepONet): a *branch* gives per-time coefficients, a *trunk* a depth
basis, and S is their inner product. Written for this project from the papers' idea.

Branch (time-local). Every patch token h_p of the encoder (1 s of surface data at the
defaults) emits ``knots_per_patch`` control points a_j ∈ R^{2K}, one per h = 0.2 s; the
coefficients are a uniform cubic B-spline through them,

    c(t̂) = Σ_j a_j B₃(t̂/h − ½ − j),       control j centred at (j + ½)·h,

so c is C² in time, its time derivative is exact, and the state at t depends on the few tokens
whose controls cover t (attention has already mixed in the rest of the window and M̂).

Trunk (depth). φ_k(x̂; L, M̂) (K per channel) is a tanh MLP of (x̂, b(x̂)) conditioned on the
well through a shift of its first pre-activation computed from (L̂, M̂) — and, with
``StateTransformerConfig.trunk_geometry``, from the geometry scalars too: log T₁ and the
inclination profile sampled along the string (``inputs.PhysicsInputs.n_profile``), so the
depth basis can follow where along this well the friction sits. b = relu(x̂ − x̂_b)·L/L_bha
is the depth into the BHA (x̂_b = 1 − L_bha/L): the collars are ~4× stiffer and carry ~4× the
friction per metre of the pipe, so ω_x and τ_x jump at the interface; the trunk sees the kink as
an input instead of smoothing it over.

Boundary conditions, exact (Sukumar & Srivastava 2022: a lift that satisfies them plus a basis
multiplied by a function that vanishes where they hold). With the measured surface signals
ω_TD(t), τ_m(t) and the top-drive inertia J_TD (the simulator's):

    ω̂(t, x̂) = w(t) + x̂ · Σ_k c^ω_k(t) φ^ω_k(x̂)                  w = ω_TD / ω_ref
    τ̂(t, x̂) = (1 − x̂)·q(t) + x̂(1 − x̂) · Σ_k c^τ_k(t) φ^τ_k(x̂)    q = (τ_m − J_TD dω_TD/dt)/τ_ref

so ω(t, 0) is the measured speed, τ(t, 0) the torque the top drive transmits (its equation of
motion J_TD dω_TD/dt = τ_m − τ(t, 0)) and τ(t, L) = 0 at the free bit, for any weights. w and q
are linear interpolants of the samples, read through ``boundary.py`` (``SurfaceLift.smoothing``:
the raw samples with dω_TD/dt by central differences, or a Savitzky–Golay filter picked per well
by the noise it measures), so surface errors are those of the measurements and of that reading.

Derivatives (for the physics residuals) are exact and built in the forward pass, like the
Fourier head's: B-spline weights have closed-form derivatives, the trunk is differentiated in
forward mode (``CoordinateBranch.forward_with_jacobian``), and the products above follow the
product rule. The tests check them against autograd.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from drillpinn.march import lossless as march_lossless
from drillpinn.march import read_linear
from drillpinn.models.boundary import SMOOTHING, measured_boundary
from drillpinn.models.fourier import N_STATE, CoordinateBranch
from drillpinn.models.validation import require_float, require_int

N_SURFACE = 2  # surface channels (ω_TD, τ_m), in this order
_N_CONDITION = 3  # trunk conditioning: normalised L, normalised (μk, μs)


@dataclass(frozen=True)
class SurfaceLift:
    """What the lift needs to turn the network's normalised inputs into physical boundary values.

    The normaliser's constants (fitted on the training wells), the top-drive inertia and the
    BHA length of the simulated string, and the window. Stored with the network's config, so a
    saved estimator carries them.

    Attributes:
        surface_mean, surface_std: (ω_TD [rad/s], τ_m [N m]) of the surface normaliser.
        omega_ref, tau_ref: state scales [rad/s], [N m] (normalised state = physical / ref).
        length_mean, length_std: of the L normaliser [m].
        top_inertia: J_TD [kg m²]. bha_length: [m]. duration: window T [s].
        smoothing: how the measured boundary is read from the samples (``boundary.py``):
            "central" (raw samples, central differences; estimators saved before the option
            existed) or "adaptive" (a Savitzky–Golay filter picked per well by its noise).
        march: the lift is the measured surface marched down the string along the wave
            equation's characteristics (``physics/sideways.py``; below) instead of the surface
            carried down as a rigid body (False: estimators saved before the option existed).
        march_torque: with `march`, τ's lift is marched too (else ω alone is, and τ's lift stays
            (1 − x̂)·τ(t, 0), the rigid-body one).
        c_pipe, c_collar: wave speeds of the sections as the simulator uses them [m/s];
        z_pipe, z_collar: their impedances J G / c [N m s] (the march only).
    """

    surface_mean: tuple[float, float]
    surface_std: tuple[float, float]
    omega_ref: float
    tau_ref: float
    length_mean: float
    length_std: float
    top_inertia: float
    bha_length: float
    duration: float
    smoothing: str = "central"
    march: bool = False
    march_torque: bool = True
    c_pipe: float = 0.0
    c_collar: float = 0.0
    z_pipe: float = 0.0
    z_collar: float = 0.0

    def __post_init__(self) -> None:
        if self.smoothing not in SMOOTHING:
            raise ValueError(
                f"SurfaceLift.smoothing must be one of {', '.join(SMOOTHING)}, "
                f"got {self.smoothing!r}"
            )
        for name in ("surface_mean", "surface_std"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != N_SURFACE or not all(math.isfinite(v) for v in value):
                raise ValueError(f"SurfaceLift.{name} must be 2 finite numbers, got {value!r}")
            object.__setattr__(self, name, value)
        if min(self.surface_std) <= 0:
            raise ValueError(f"SurfaceLift.surface_std must be positive, got {self.surface_std}")
        for name in ("omega_ref", "tau_ref", "length_std", "top_inertia", "bha_length", "duration"):
            require_float(self, name, getattr(self, name), 0.0, math.inf, open_low=True)
        require_float(self, "length_mean", self.length_mean, 0.0, math.inf, open_low=True)
        if self.march:
            for name in ("c_pipe", "c_collar", "z_pipe", "z_collar"):
                require_float(self, name, getattr(self, name), 0.0, math.inf, open_low=True)


def bspline_weights(u: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Uniform cubic B-spline weights at control-index positions u.

    Args:
        u: (...) positions in units of the control spacing (control j sits at u = j).

    Returns:
        first: (...) long, index of the first of the 4 controls that cover u;
        w, dw: (..., 4) weights and their derivatives with respect to u.
    """
    base = torch.floor(u)
    s = (u - base).unsqueeze(-1)
    s2, s3 = s * s, s * s * s
    w = torch.cat([(1 - s) ** 3, 3 * s3 - 6 * s2 + 4, -3 * s3 + 3 * s2 + 3 * s + 1, s3], dim=-1) / 6
    dw = torch.cat([-((1 - s) ** 2), 3 * s2 - 4 * s, -3 * s2 + 2 * s + 1, s2], dim=-1) / 2
    return base.long() - 1, w, dw


class LocalHead(nn.Module):
    """Patch tokens + surface signals → a ``LocalField`` (see the module docstring).

    Args:
        d_model: token width. n_basis: K, basis functions per channel. knots_per_patch:
        control points per token. patch_len, seq_len: the encoder's tokenisation.
        trunk_hidden, trunk_layers: the depth MLP. lift: the physical constants.
        n_condition: inputs of the trunk's well conditioning: the first n_condition − 2
            scalars (L̂ alone by default; with ``trunk_geometry`` every geometry scalar, the
            inclination profile included) and the normalised (μk, μs).
    """

    def __init__(
        self,
        d_model: int,
        n_basis: int,
        knots_per_patch: int,
        patch_len: int,
        seq_len: int,
        trunk_hidden: int,
        trunk_layers: int,
        lift: SurfaceLift,
        n_condition: int = 3,
    ) -> None:
        super().__init__()
        self.n_basis, self.knots_per_patch, self.lift = n_basis, knots_per_patch, lift
        self.seq_len = seq_len
        # control spacing in t̂ = t/T: a patch spans patch_len sample steps of 1/(seq_len − 1)
        self.spacing = patch_len / (knots_per_patch * (seq_len - 1))
        self.controls = nn.Linear(d_model, knots_per_patch * N_STATE * n_basis)
        # Small controls start the field at the lift (the measured surface carried down the
        # string as a rigid body, τ linear in depth), every weight still receiving a gradient.
        nn.init.normal_(self.controls.weight, std=0.01)
        nn.init.zeros_(self.controls.bias)
        self.trunk = CoordinateBranch(trunk_hidden, trunk_layers, N_STATE * n_basis)
        # the trunk's well conditioning: L̂ (and, with trunk_geometry, every geometry scalar)
        # and the normalised (μk, μs)
        self.n_condition = n_condition
        self.condition = nn.Linear(n_condition, trunk_hidden)
        for name, value in (
            ("surface_mean", lift.surface_mean),
            ("surface_std", lift.surface_std),
        ):
            self.register_buffer(name, torch.tensor(value, dtype=torch.float32), persistent=False)

    def field(self, tokens: Tensor, surface: Tensor, scalars: Tensor, mu_hat: Tensor) -> LocalField:
        """Args: tokens (batch, n_patches, d_model) encoded patch tokens; surface (batch,
        seq_len, 2) and scalars (batch, ≥ 1) normalised, as the encoder got them (scalars[:, 0]
        is L̂); mu_hat (batch, 2) normalised.
        """
        b, n_p, _ = tokens.shape
        controls = self.controls(tokens).reshape(
            b, n_p * self.knots_per_patch, N_STATE * self.n_basis
        )
        lift = self.lift
        physical = surface * self.surface_std + self.surface_mean  # (batch, seq_len, 2) SI
        omega_td, tau_m = physical[..., 0], physical[..., 1]
        dt = lift.duration / (surface.shape[1] - 1)
        omega_td, tau_top = measured_boundary(
            omega_td, tau_m, dt, lift.smoothing, lift.surface_std[0], lift.top_inertia
        )
        w = omega_td / lift.omega_ref
        q = tau_top / lift.tau_ref
        length = scalars[:, 0] * lift.length_std + lift.length_mean  # (batch,) [m]
        x_bha = 1 - lift.bha_length / length
        known = scalars[:, : self.n_condition - 2]
        shift = self.condition(torch.cat([known, mu_hat], dim=1))
        march = _March.of(lift, w, q, length) if lift.march else None
        return LocalField(self, controls, torch.stack([w, q], dim=-1), shift, x_bha, march)


@dataclass(frozen=True)
class _March:
    """The lift marched down the string (``SurfaceLift.march``), per well, normalised.

    The source-free march of ``drillpinn.march`` on the surface invariants α̂ = ŵ + q̂/ẑ_p,
    β̂ = ŵ − q̂/ẑ_p (ẑ = Z·ω_ref/τ_ref) in normalised time t̂ and depth x̂ (k = L/(c T)), with its
    exact derivatives. τ̂ is then made to vanish at the bit by subtracting x̂·τ̂(t̂, 1): the
    friction and damping that carry the torque off along the string, spread evenly, for the
    network to correct.
    """

    invariants: Tensor  # (batch, seq_len, 2): α̂, β̂ samples
    k_pipe: Tensor  # (batch,) L/(c_p T)
    k_collar: Tensor  # (batch,) L/(c_c T)
    r: float  # Z_p / Z_c
    z_pipe: float  # ẑ_p
    z_collar: float  # ẑ_c

    @classmethod
    def of(cls, lift: SurfaceLift, w: Tensor, q: Tensor, length: Tensor) -> _March:
        scale = lift.omega_ref / lift.tau_ref
        z_p, z_c = lift.z_pipe * scale, lift.z_collar * scale
        invariants = torch.stack([w + q / z_p, w - q / z_p], dim=-1)
        return cls(
            invariants,
            length / (lift.c_pipe * lift.duration),
            length / (lift.c_collar * lift.duration),
            lift.z_pipe / lift.z_collar,
            z_p,
            z_c,
        )

    def _read(self, channel: int, u: Tensor) -> tuple[Tensor, Tensor]:
        """Invariant `channel` and its t̂-slope at t̂ = u (batch, points); held outside [0, 1]."""
        return read_linear(self.invariants[..., channel], u)

    def lossless(self, t: Tensor, x: Tensor, x_bha: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """(ω̂, τ̂) of the source-free march, with ∂/∂t̂ and ∂/∂x̂: each (batch, points, 2)."""
        values, d_dt, d_dx = march_lossless(
            self._read,
            t,
            x,
            x_bha[:, None],
            self.k_pipe[:, None],
            self.k_collar[:, None],
            self.r,
            self.z_pipe,
            self.z_collar,
            derivatives=True,
        )
        assert d_dt is not None and d_dx is not None
        return values, d_dt, d_dx

    def lift(
        self, t: Tensor, x: Tensor, x_bha: Tensor, torque: bool = True
    ) -> tuple[Tensor, Tensor, Tensor]:
        """The lift (ω̂, τ̂ − x̂·τ̂(t̂, 1)) with ∂/∂t̂ and ∂/∂x̂: each (batch, points, 2). With
        `torque` off, τ̂'s channel is the source-free march's as it is (the caller replaces it),
        and the march to the bit is not done."""
        values, d_dt, d_dx = self.lossless(t, x, x_bha)
        if not torque:
            return values, d_dt, d_dx
        bit, bit_dt, _ = self.lossless(t, torch.ones_like(x), x_bha)
        zero = torch.zeros_like(x)
        values = values - torch.stack([zero, x * bit[..., 1]], dim=-1)
        d_dt = d_dt - torch.stack([zero, x * bit_dt[..., 1]], dim=-1)
        d_dx = d_dx - torch.stack([zero, bit[..., 1]], dim=-1)
        return values, d_dt, d_dx


class LocalField:
    """S(t, x) = (ω̂, τ̂) of a batch of wells from ``LocalHead.field``; same interface as
    ``StateField`` (call on coordinates, ``with_derivatives``, ``on_grid``)."""

    def __init__(
        self,
        head: LocalHead,
        controls: Tensor,
        boundary: Tensor,
        shift: Tensor,
        x_bha: Tensor,
        march: _March | None = None,
    ) -> None:
        self.head = head
        self.controls = controls  # (batch, n_controls, 2K)
        self.boundary = boundary  # (batch, seq_len, 2): w, q samples
        self.shift = shift  # (batch, trunk_hidden)
        self.x_bha = x_bha  # (batch,)
        self.march = march  # the marched lift, or None (the rigid-body lift)

    @property
    def batch_size(self) -> int:
        return self.controls.shape[0]

    # ---- pieces ------------------------------------------------------------------------------

    def _coefficients(self, t: Tensor) -> tuple[Tensor, Tensor]:
        """c and ∂c/∂t̂ at t (batch, points): each (batch, points, 2K)."""
        b, p = t.shape
        n_c = self.controls.shape[1]
        first, w, dw = bspline_weights(t / self.head.spacing - 0.5)
        index = first.unsqueeze(-1) + torch.arange(4, device=t.device)  # (batch, points, 4)
        inside = (index >= 0) & (index < n_c)
        w, dw = w * inside, dw * inside / self.head.spacing
        flat = index.clamp(0, n_c - 1).reshape(b, p * 4, 1).expand(-1, -1, self.controls.shape[2])
        picked = torch.gather(self.controls, 1, flat).reshape(b, p, 4, -1)
        return (w.unsqueeze(-1) * picked).sum(2), (dw.unsqueeze(-1) * picked).sum(2)

    def _boundary(self, t: Tensor) -> tuple[Tensor, Tensor]:
        """(w, q) and their t̂-derivatives at t (batch, points): each (batch, points, 2); held
        outside [0, 1], where the derivatives are zero."""
        return read_linear(self.boundary, t)

    def _trunk_inputs(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """(x̂, depth into the BHA) (batch, points, 2) and ∂b/∂x̂ (batch, points)."""
        x_bha = self.x_bha[:, None]
        scale = 1 / (1 - x_bha)
        into = torch.relu(x - x_bha) * scale
        # ≥ at x̂_b: the collar starts there, as in the marched lift (`march.lossless`)
        return torch.stack([x, into], dim=-1), (x >= x_bha).to(x.dtype) * scale

    def _basis(self, x: Tensor, derivative: bool) -> tuple[Tensor, Tensor | None]:
        """φ with its boundary multiplier, and ∂/∂x̂ of that product: (batch, points, 2K)."""
        k = self.head.n_basis
        inputs, d_into = self._trunk_inputs(x)
        xm = x.unsqueeze(-1)
        mult = torch.cat([xm.expand(*x.shape, k), (xm * (1 - xm)).expand(*x.shape, k)], dim=-1)
        if not derivative:
            return mult * self.head.trunk(inputs, self.shift), None
        phi, (d_x, d_into_phi) = self.head.trunk.forward_with_jacobian(inputs, self.shift)
        d_phi = d_x + d_into.unsqueeze(-1) * d_into_phi
        d_mult = torch.cat(
            [torch.ones_like(xm).expand(*x.shape, k), (1 - 2 * xm).expand(*x.shape, k)], dim=-1
        )
        return mult * phi, d_mult * phi + mult * d_phi

    def _marched(self, t: Tensor, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """The marched lift and its t̂-, x̂-derivatives (batch, points, 2); with
        `SurfaceLift.march_torque` off, τ's channel is the rigid-body lift's."""
        assert self.march is not None
        torque = self.head.lift.march_torque
        values, d_dt, d_dx = self.march.lift(t, x, self.x_bha, torque=torque)
        if torque:
            return values, d_dt, d_dx
        boundary, d_boundary = self._boundary(t)
        q, dq = boundary[..., 1], d_boundary[..., 1]
        values = torch.stack([values[..., 0], (1 - x) * q], dim=-1)
        d_dt = torch.stack([d_dt[..., 0], (1 - x) * dq], dim=-1)
        d_dx = torch.stack([d_dx[..., 0], -q], dim=-1)
        return values, d_dt, d_dx

    def _lift(self, boundary: Tensor, x: Tensor) -> Tensor:
        """(w, (1 − x̂) q) from boundary (batch, points, 2) and x (batch, points)."""
        return torch.stack([boundary[..., 0], (1 - x) * boundary[..., 1]], dim=-1)

    def _sum(self, c: Tensor, basis: Tensor) -> Tensor:
        """Σ_k per channel: (batch, points, 2K) × (batch, points, 2K) → (batch, points, 2)."""
        prod = c * basis
        return prod.reshape(*prod.shape[:-1], N_STATE, self.head.n_basis).sum(-1)

    def _points(self, coords: Tensor) -> tuple[Tensor, Tensor]:
        coords = self._checked(coords).expand(self.batch_size, -1, -1)
        return coords[..., 0], coords[..., 1]

    # ---- the StateField interface ----------------------------------------------------------

    def __call__(self, coords: Tensor) -> Tensor:
        """Args: coords (batch or 1, points, 2) normalised (t/T, x/L).

        Returns:
            (batch, points, 2) normalised (ω̂, τ̂).
        """
        t, x = self._points(coords)
        c, _ = self._coefficients(t)
        basis, _ = self._basis(x, derivative=False)
        if self.march is not None:
            return self._marched(t, x)[0] + self._sum(c, basis)
        boundary, _ = self._boundary(t)
        return self._lift(boundary, x) + self._sum(c, basis)

    def with_derivatives(self, coords: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Args: coords (batch or 1, points, 2).

        Returns:
            values, d_dt, d_dx: each (batch, points, 2), d_dt = ∂S/∂(t/T), d_dx = ∂S/∂(x/L).
        """
        t, x = self._points(coords)
        c, dc = self._coefficients(t)
        basis, d_basis = self._basis(x, derivative=True)
        if self.march is not None:
            lift, lift_dt, lift_dx = self._marched(t, x)
        else:
            boundary, d_boundary = self._boundary(t)
            lift, lift_dt = self._lift(boundary, x), self._lift(d_boundary, x)
            lift_dx = torch.stack([torch.zeros_like(x), -boundary[..., 1]], dim=-1)
        values = lift + self._sum(c, basis)
        d_dt = lift_dt + self._sum(dc, basis)
        d_dx = lift_dx + self._sum(c, d_basis)
        return values, d_dt, d_dx

    def on_grid(self, t: Tensor, x: Tensor, max_points: int | None = None) -> Tensor:
        """The field on the tensor grid t × x.

        Args:
            t: (n_t,) normalised times; x: (n_x,) normalised depths. max_points: unused (the
                grid is a product of a (n_t × 2K) and a (2K × n_x) matrix per well, no scratch).

        Returns:
            (batch, n_t, n_x, 2) normalised (ω̂, τ̂).
        """
        if t.ndim != 1 or x.ndim != 1:
            raise ValueError(
                f"t and x must be 1-D, got shapes {tuple(t.shape)} and {tuple(x.shape)}"
            )
        b, k = self.batch_size, self.head.n_basis
        t_b = t.to(self.controls.dtype).expand(b, -1)
        x_b = x.to(self.controls.dtype).expand(b, -1)
        c, _ = self._coefficients(t_b)  # (batch, n_t, 2K)
        basis, _ = self._basis(x_b, derivative=False)  # (batch, n_x, 2K)
        boundary, _ = self._boundary(t_b)  # (batch, n_t, 2)
        channels = []
        for ch in range(N_STATE):
            part = slice(ch * k, (ch + 1) * k)
            channels.append(torch.bmm(c[..., part], basis[..., part].transpose(1, 2)))
        field = torch.stack(channels, dim=-1)  # (batch, n_t, n_x, 2)
        if self.march is not None:
            n_t, n_x = t.numel(), x.numel()
            tt = t_b[:, :, None].expand(-1, -1, n_x).reshape(b, -1)
            xx = x_b[:, None, :].expand(-1, n_t, -1).reshape(b, -1)
            lift = self._marched(tt, xx)[0].reshape(b, n_t, n_x, N_STATE)
            return field + lift
        omega_lift = boundary[..., 0][:, :, None].expand(-1, -1, x.numel())
        tau_lift = boundary[..., 1][:, :, None] * (1 - x_b)[:, None, :]
        return field + torch.stack([omega_lift, tau_lift], dim=-1)

    def _checked(self, coords: Tensor) -> Tensor:
        if coords.ndim != 3 or coords.shape[-1] != 2 or coords.shape[0] not in (1, self.batch_size):
            raise ValueError(
                f"coords must be ({self.batch_size} or 1, points, 2), got {tuple(coords.shape)}"
            )
        return coords


def check_local_sizes(
    owner: object, n_basis: int, knots_per_patch: int, hidden: int, layers: int
) -> None:
    """The local head's sizes, with the owner's name in the message."""
    require_int(owner, "n_basis", n_basis, 1)
    require_int(owner, "knots_per_patch", knots_per_patch, 1)
    require_int(owner, "trunk_hidden", hidden, 1)
    require_int(owner, "trunk_layers", layers, 1)
