"""Tiny configs and shared checks for the model tests (each test well under a second on a CPU)."""

import math
from collections.abc import Callable

import pytest
import torch
from torch import nn

from drillpinn.models import (
    CNNBaselineConfig,
    DualPINNConfig,
    ParameterTransformerConfig,
    StateTransformerConfig,
)
from drillpinn.models.inputs import PhysicsInputs

# 50 samples in patches of 8: 7 tokens, the last one edge-padded with 6 copies.
TINY_ENCODER = dict(
    seq_len=50, patch_len=8, d_model=16, n_heads=2, n_layers=1, dim_ff=32, n_scalars=1
)
TINY_HEAD = dict(n_modes=6, coord_hidden=8, coord_layers=2, max_freq_t=6.0, max_freq_x=2.0)


@pytest.fixture(scope="session", autouse=True)
def _import_optimizer_machinery() -> None:
    # The first torch.optim optimizer of a process imports torch._dynamo (~1 s); paying it here
    # keeps the per-test durations about the tests.
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])


@pytest.fixture(autouse=True)
def _seed_and_one_thread():
    # Tiny tensors: thread start-up costs more than it saves, and on a shared 2-core machine
    # intra-op threads that spin-wait for a busy core slow a test down by 10-100x.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def parameter_config() -> ParameterTransformerConfig:
    return ParameterTransformerConfig(**TINY_ENCODER)


@pytest.fixture
def state_config() -> StateTransformerConfig:
    return StateTransformerConfig(**TINY_ENCODER, **TINY_HEAD)


@pytest.fixture
def cnn_config() -> CNNBaselineConfig:
    return CNNBaselineConfig(channels=(8, 16), kernel_size=5, mlp_hidden=16)


@pytest.fixture
def dual_config(parameter_config, state_config) -> Callable[..., DualPINNConfig]:
    def make(detach_mu: bool = False) -> DualPINNConfig:
        return DualPINNConfig(parameter_config, state_config, detach_mu=detach_mu)

    return make


@pytest.fixture
def inputs() -> Callable[..., tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]]:
    """make(batch, points) -> surface (b, 50, 2), scalars (b, 1), mu (b, 2), coords (b, p, 2)."""

    def make(batch: int = 3, points: int = 17):
        return (
            torch.randn(batch, TINY_ENCODER["seq_len"], 2),
            torch.randn(batch, 1),
            torch.randn(batch, 2),
            torch.rand(batch, points, 2),
        )

    return make


def _assert_every_parameter_has_gradient(module: nn.Module) -> None:
    for name, p in module.named_parameters():
        assert p.grad is not None, f"{name} got no gradient"
        assert torch.count_nonzero(p.grad) > 0, f"{name} got an all-zero gradient"


@pytest.fixture
def assert_all_grads() -> Callable[[nn.Module], None]:
    """check(module): after backward(), every parameter has a gradient with a nonzero entry."""
    return _assert_every_parameter_has_gradient


def _fit(module: nn.Module, loss_fn: Callable[[], torch.Tensor], steps: int, lr: float):
    opt = torch.optim.Adam(module.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses[0], losses[-1]


@pytest.fixture
def fit() -> Callable[..., tuple[float, float]]:
    """fit(module, loss_fn, steps, lr): Adam on one fixed batch -> (first loss, last loss)."""
    return _fit


@pytest.fixture
def physics_inputs() -> Callable[..., PhysicsInputs]:
    """`physics_inputs(**overrides)`: the scaling of the geometry inputs of a wellB-like string
    (a 10-s window, T₁ ≈ 5e5 N m per unit μ), any field overridden."""

    def make(**kw) -> PhysicsInputs:
        base = dict(
            w_pipe=300.0,
            w_collar=900.0,
            bha_length=230.0,
            top_inertia=2900.0,
            duration=10.0,
            surface_mean=(6.0, 20_000.0),
            surface_std=(1.0, 5_000.0),
            log_t1_mean=math.log(5e5),
            log_t1_std=0.3,
            ratio_mean=(0.0, 0.0),
            ratio_std=(1.0, 1.0),
        )
        return PhysicsInputs(**{**base, **kw})

    return make
