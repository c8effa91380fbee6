"""The time-local state head: exact boundary conditions, exact derivatives, the BHA kink."""

from dataclasses import replace

import pytest
import torch

from drillpinn.models import StateTransformer, StateTransformerConfig
from drillpinn.models.local import LocalField, SurfaceLift, bspline_weights
from drillpinn.sim.params import StringParams

SEQ_LEN, PATCH = 50, 8
MEAN, STD = (5.0, 8000.0), (2.0, 4000.0)
LIFT = SurfaceLift(MEAN, STD, 6.0, 9000.0, 3250.0, 430.0, 2900.0, 230.0, 4.9)
_SP = StringParams()
# the lift marched down the string, the simulator's sections (L/(cT) ≈ 0.24 of the window)
MARCH = replace(
    LIFT,
    march=True,
    c_pipe=_SP.c_pipe,
    c_collar=_SP.c_collar,
    z_pipe=_SP.j_pipe * _SP.material.shear_modulus_pipe / _SP.c_pipe,
    z_collar=_SP.j_collar * _SP.material.shear_modulus_collar / _SP.c_collar,
)
LIFTS = pytest.mark.parametrize(
    "lift",
    [LIFT, MARCH, replace(MARCH, march_torque=False)],
    ids=["surface", "sideways", "sideways_omega"],
)
CONFIG = dict(
    seq_len=SEQ_LEN, patch_len=PATCH, d_model=16, n_heads=2, n_layers=1, dim_ff=32, n_scalars=1
)


def _field(dtype=torch.float64, batch=3, scale=0.3, lift=LIFT) -> tuple[LocalField, torch.Tensor]:
    """A local field of a randomly initialised head (weights large enough to matter)."""
    cfg = StateTransformerConfig(
        **CONFIG, head="local", lift=lift, n_basis=4, knots_per_patch=3, trunk_hidden=8
    )
    net = StateTransformer(cfg).to(dtype)
    for p in net.parameters():
        torch.nn.init.normal_(p, std=scale)
    surface = torch.randn(batch, SEQ_LEN, 2, dtype=dtype)
    scalars = torch.randn(batch, 1, dtype=dtype)
    mu = torch.randn(batch, 2, dtype=dtype)
    return net.encode(surface, scalars, mu), surface


def _physical(surface: torch.Tensor) -> torch.Tensor:
    return surface * surface.new_tensor(STD) + surface.new_tensor(MEAN)


def test_bspline_weights_are_a_partition_of_unity_with_exact_derivatives():
    u = torch.linspace(0.01, 7.9, 97, dtype=torch.float64, requires_grad=True)
    _, w, dw = bspline_weights(u)
    torch.testing.assert_close(w.sum(-1), torch.ones_like(u))
    assert float(w.min()) >= 0
    for i in range(4):
        (g,) = torch.autograd.grad(w[:, i].sum(), u, retain_graph=True)
        torch.testing.assert_close(g, dw[:, i])


@LIFTS
def test_surface_speed_is_the_measured_one_and_the_bit_is_free(lift):
    field, surface = _field(lift=lift)
    t = torch.linspace(0, 1, SEQ_LEN, dtype=torch.float64)  # the sample times
    x = torch.linspace(0, 1, 9, dtype=torch.float64)
    grid = field.on_grid(t, x)  # (batch, time, depth, 2)
    omega_td = _physical(surface)[..., 0]
    torch.testing.assert_close(grid[:, :, 0, 0] * LIFT.omega_ref, omega_td)
    assert float(grid[:, :, -1, 1].abs().max()) < 1e-12
    assert float(grid[:, :, 1:, 0].sub(grid[:, :, :1, 0]).abs().max()) > 1e-2  # ω varies in x


@LIFTS
def test_surface_torque_is_what_the_top_drive_transmits(lift):
    """τ(t, 0) = τ_m − J_TD dω_TD/dt, the top drive's equation of motion solved for τ(t, 0)."""
    field, surface = _field(lift=lift)
    phys = _physical(surface)
    dt = LIFT.duration / (SEQ_LEN - 1)
    expected = phys[..., 1] - LIFT.top_inertia * torch.gradient(phys[..., 0], spacing=dt, dim=1)[0]
    t = torch.linspace(0, 1, SEQ_LEN, dtype=torch.float64)
    tau_top = field.on_grid(t, torch.zeros(1, dtype=torch.float64))[:, :, 0, 1] * LIFT.tau_ref
    torch.testing.assert_close(tau_top, expected)


@LIFTS
def test_adaptive_boundary_is_imposed_exactly_as_read(lift):
    """With `smoothing="adaptive"` the lift carries the filtered reading of the samples
    (models/boundary.py): ω(t, 0), τ(t, 0) equal it exactly, τ(t, L) = 0 still, and the
    derivatives stay exact."""
    from drillpinn.models.boundary import boundary_signals

    lift = replace(lift, smoothing="adaptive")
    field, surface = _field(lift=lift)
    phys = _physical(surface)
    dt = lift.duration / (SEQ_LEN - 1)
    w, tau, dw = boundary_signals(phys[..., 0], phys[..., 1], dt, "adaptive", STD[0])
    assert not torch.allclose(w, phys[..., 0])  # unit-variance noise: a wide filter
    t = torch.linspace(0, 1, SEQ_LEN, dtype=torch.float64)
    grid = field.on_grid(t, torch.tensor([0.0, 1.0], dtype=torch.float64))
    torch.testing.assert_close(grid[:, :, 0, 0] * lift.omega_ref, w)
    torch.testing.assert_close(grid[:, :, 0, 1] * lift.tau_ref, tau - lift.top_inertia * dw)
    assert float(grid[:, :, -1, 1].abs().max()) < 1e-12
    coords = torch.rand(3, 20, 2, dtype=torch.float64, requires_grad=True)
    values, d_dt, _ = field.with_derivatives(coords)
    (g,) = torch.autograd.grad(values[..., 1].sum(), coords)
    torch.testing.assert_close(g[..., 0], d_dt[..., 1])
    with pytest.raises(ValueError, match="smoothing must be one of central, adaptive"):
        replace(LIFT, smoothing="median")


@LIFTS
def test_derivatives_match_autograd(lift):
    field, _ = _field(lift=lift)
    coords = torch.rand(3, 40, 2, dtype=torch.float64, requires_grad=True)
    values, d_dt, d_dx = field.with_derivatives(coords)
    torch.testing.assert_close(field(coords), values)
    for c in range(2):
        (g,) = torch.autograd.grad(values[..., c].sum(), coords, retain_graph=True)
        torch.testing.assert_close(g[..., 0], d_dt[..., c])
        torch.testing.assert_close(g[..., 1], d_dx[..., c])


@LIFTS
def test_grid_equals_pointwise_evaluation(lift):
    field, _ = _field(batch=2, lift=lift)
    t = torch.linspace(0, 1, 11, dtype=torch.float64)
    x = torch.linspace(0, 1, 7, dtype=torch.float64)
    tt, xx = torch.meshgrid(t, x, indexing="ij")
    points = torch.stack([tt.flatten(), xx.flatten()], dim=-1)[None]
    torch.testing.assert_close(field(points).reshape(2, 11, 7, 2), field.on_grid(t, x))


@LIFTS
def test_depth_derivative_jumps_at_the_bha_but_the_field_is_continuous(lift):
    field, _ = _field(batch=1, lift=lift)
    x_bha = float(field.x_bha[0])
    eps = 1e-7
    coords = torch.tensor([[[0.5, x_bha - eps], [0.5, x_bha + eps]]], dtype=torch.float64)
    values, _, d_dx = field.with_derivatives(coords)
    assert float((values[0, 0] - values[0, 1]).abs().max()) < 1e-4
    assert float((d_dx[0, 0] - d_dx[0, 1]).abs().max()) > 1e-3


def test_the_state_at_t_depends_on_the_tokens_around_t_only():
    """Controls are local: changing the last second of the window leaves the head's share of
    the field at the start untouched once attention is taken out (one patch token per control
    group), which is what makes a stuck spell at t independent of a slip 50 s later."""
    field, _ = _field(batch=1)
    t = torch.tensor([[0.05, 0.95]], dtype=torch.float64)
    c, _ = field._coefficients(t)
    controls = field.controls.clone()
    field.controls = controls.clone()
    field.controls[:, -3:] += 1.0  # the last token's controls
    c2, _ = field._coefficients(t)
    torch.testing.assert_close(c[:, 0], c2[:, 0])
    assert not torch.allclose(c[:, 1], c2[:, 1])


def test_local_head_needs_its_lift_and_old_configs_mean_fourier():
    with pytest.raises(ValueError, match="lift is required"):
        StateTransformerConfig(**CONFIG, head="local")
    with pytest.raises(ValueError, match="head must be one of"):
        StateTransformerConfig(**CONFIG, head="spline")
    assert StateTransformerConfig(**CONFIG).head == "fourier"
    from dataclasses import asdict

    cfg = StateTransformerConfig(**CONFIG, head="local", lift=LIFT)
    again = StateTransformerConfig(**asdict(cfg))  # the saved estimator's JSON, read back
    assert again == cfg and isinstance(again.lift, SurfaceLift)


def test_the_marched_lift_is_the_sideways_march_and_carries_waves_with_their_delay():
    """With the network's share switched off, the marched lift's ω is `physics.sideways`' field
    on the same samples (its τ vanishes at the bit instead of carrying the steady friction
    profile), and a pulse at the surface shows at depth x̂ a time x̂·L/c later."""
    import dataclasses

    from drillpinn.physics import StringProfile
    from drillpinn.physics.sideways import sideways_field
    from drillpinn.sim.well import wellB

    field, surface = _field(lift=MARCH, batch=2)
    field.controls = torch.zeros_like(field.controls)
    t = torch.linspace(0, 1, SEQ_LEN, dtype=torch.float64)
    x = torch.linspace(0, 1, 11, dtype=torch.float64)
    grid = field.on_grid(t, x)
    length = field.x_bha.new_tensor(MARCH.bha_length) / (1 - field.x_bha)  # (batch,) [m]
    # no damping and μk = 0: sideways_field's τ is then the source-free march's too
    free = dataclasses.replace(_SP.options, damping="rate", damping_rate=0.0)
    profile = StringProfile.from_params(
        dataclasses.replace(_SP, options=free), length.tolist(), wellB()
    )
    phys = _physical(surface)
    dt = MARCH.duration / (SEQ_LEN - 1)
    d_omega = torch.gradient(phys[..., 0], spacing=dt, dim=1)[0]  # the lift's "central" reading
    ref = sideways_field(
        phys[..., 0],
        phys[..., 1] - MARCH.top_inertia * d_omega,
        dt,
        profile,
        torch.zeros(2, dtype=torch.float64),
        t * MARCH.duration,
        length[:, None] * x[None, :],
    )
    torch.testing.assert_close(grid[..., 0] * MARCH.omega_ref, ref.omega)
    tt = t[None, :, None].expand(2, -1, x.numel()).reshape(2, -1)
    xx = x[None, None, :].expand(2, SEQ_LEN, -1).reshape(2, -1)
    lossless, _, _ = field.march.lossless(tt, xx, field.x_bha)
    tau = lossless[..., 1].reshape(2, SEQ_LEN, -1) * MARCH.tau_ref
    torch.testing.assert_close(tau, ref.tau, rtol=1e-9, atol=1e-6 * float(ref.tau.abs().max()))
    # the lift itself takes x̂·τ(t, L) off, so that the bit is free
    bit = tau[..., -1:]
    torch.testing.assert_close(grid[..., 1] * MARCH.tau_ref, tau - x * bit)
    # a speed pulse in an otherwise still record (no torque: α = β = ω) travels down
    pulse = torch.zeros(1, SEQ_LEN, 2, dtype=torch.float64)
    pulse[0, 20, 0] = 1.0
    field, _ = _field(lift=MARCH, batch=1)
    field = LocalField(
        field.head,
        torch.zeros_like(field.controls),
        pulse,
        field.shift,
        field.x_bha,
        type(field.march).of(MARCH, pulse[..., 0], pulse[..., 1], length[:1]),
    )
    depth = 0.5
    fine = torch.linspace(0, 1, 2001, dtype=torch.float64)
    at = field.on_grid(fine, torch.tensor([depth], dtype=torch.float64))[0, :, 0, 0]
    peaks = fine[at > 0.49]  # the down wave (½) and the up wave (½) at t ± x/c
    delay = depth * float(length[0]) / (MARCH.c_pipe * MARCH.duration)
    t0 = 20 / (SEQ_LEN - 1)
    assert float(peaks.min()) == pytest.approx(t0 - delay, abs=2e-3)
    assert float(peaks.max()) == pytest.approx(t0 + delay, abs=2e-3)


def test_bad_lift_values_name_the_field():
    with pytest.raises(ValueError, match=r"SurfaceLift\.top_inertia"):
        SurfaceLift(MEAN, STD, 6.0, 9000.0, 3250.0, 430.0, -1.0, 230.0, 4.9)
    with pytest.raises(ValueError, match="surface_std"):
        SurfaceLift(MEAN, (0.0, 1.0), 6.0, 9000.0, 3250.0, 430.0, 2900.0, 230.0, 4.9)
    with pytest.raises(ValueError, match=r"SurfaceLift\.c_collar"):
        replace(MARCH, c_collar=0.0)
