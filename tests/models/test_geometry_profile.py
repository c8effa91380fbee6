"""The inclination profile given to the state network (`train.geometry_profile`,
`train.trunk_geometry`): what it samples, that network 1 and the CNN never read it, that the
depth trunk does, and that the boundary conditions stay exact whatever it holds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drillpinn.models import (
    DualPINN,
    DualPINNConfig,
    ParameterTransformerConfig,
    StateTransformerConfig,
)
from drillpinn.models.cnn import CNNBaseline
from drillpinn.models.configs import dual_config_from_dict, model_configs
from drillpinn.models.local import SurfaceLift
from drillpinn.sim.well import wellB

SEQ_LEN = 41
LIFT = SurfaceLift((5.0, 8000.0), (2.0, 4000.0), 6.0, 9000.0, 3250.0, 430.0, 2900.0, 230.0, 4.0)


def test_the_profile_is_two_sin_theta_minus_one_at_even_depths(physics_inputs):
    """wellB, L = 3000 m, 4 samples at 375, 1125, 1875, 2625 m: 0°, 60·625/1100°, 60°, 60°."""
    got = physics_inputs(n_profile=4).geometry_scalars([3000.0], [wellB()])
    incs = np.radians([0.0, 60.0 * 625.0 / 1100.0, 60.0, 60.0])
    np.testing.assert_allclose(got[0, 1:], 2 * np.sin(incs) - 1, rtol=1e-12, atol=1e-12)
    none = physics_inputs(n_profile=0).geometry_scalars([3000.0], [wellB()])
    np.testing.assert_array_equal(got[:, :1], none)
    with pytest.raises(ValueError, match="n_profile"):
        physics_inputs(n_profile=-1)


def _configs(physics_inputs, train_overrides: dict):
    from drillpinn.config import TrainConfig, load_params

    params = load_params()
    base = params.train.model_dump()
    base.update(d_model=16, n_heads=2, n_layers=1, dim_ff=32, patch_len=8, n_basis=4)
    base.update(train_overrides)
    cfg = TrainConfig.model_validate(base)
    return model_configs(cfg, SEQ_LEN, LIFT, physics_inputs(n_profile=cfg.geometry_profile))


def test_network_1_and_the_cnn_read_l_and_log_t1_only_network_2_the_profile(physics_inputs):
    dual_cfg, cnn_cfg = _configs(physics_inputs, {"geometry_profile": 8, "trunk_geometry": True})
    assert dual_cfg.parameter.n_scalars == cnn_cfg.n_scalars == 2
    assert dual_cfg.state.n_scalars == 10 and dual_cfg.state.trunk_geometry
    torch.manual_seed(0)
    net, cnn = DualPINN(dual_cfg).eval(), CNNBaseline(cnn_cfg).eval()
    surface = torch.randn(3, SEQ_LEN, 2)
    scalars = torch.randn(3, 10)
    other = scalars.clone()
    other[:, 2:] = torch.randn(3, 8)  # another inclination profile, same L̂ and log T₁
    with torch.no_grad():
        a, b = net(surface, scalars), net(surface, other)
        torch.testing.assert_close(a.mu_hat, b.mu_hat, rtol=0, atol=0)
        torch.testing.assert_close(cnn(surface, scalars), cnn(surface, other), rtol=0, atol=0)
        t = torch.linspace(0, 1, SEQ_LEN)
        x = torch.linspace(0, 1, 9)
        ga, gb = a.state.on_grid(t, x), b.state.on_grid(t, x)
    assert float((ga - gb)[:, :, 1:-1].abs().max()) > 1e-4  # the trunk reads the profile
    # ... and the boundary conditions hold exactly for either profile
    torch.testing.assert_close(ga[:, :, 0, 0], gb[:, :, 0, 0], rtol=0, atol=0)
    assert float(ga[:, :, -1, 1].abs().max()) == float(gb[:, :, -1, 1].abs().max()) == 0.0


def test_without_trunk_geometry_the_trunk_reads_l_only_and_old_configs_load(physics_inputs):
    dual_cfg, _ = _configs(physics_inputs, {"geometry_profile": 0, "trunk_geometry": False})
    assert dual_cfg.state.n_scalars == dual_cfg.parameter.n_scalars == 2
    assert DualPINN(dual_cfg).state.head.condition.in_features == 3  # L̂, μ̂k, μ̂s
    from dataclasses import asdict

    saved = asdict(dual_cfg)
    for section in ("parameter", "state"):
        saved[section]["inputs"].pop("n_profile")
    saved["state"].pop("trunk_geometry")
    back = dual_config_from_dict(saved)
    assert back.state.inputs.n_profile == 0 and back.state.trunk_geometry is False
    with pytest.raises(ValueError, match="trunk_geometry must be a bool"):
        StateTransformerConfig(**{**asdict(dual_cfg.state), "trunk_geometry": 1})
    wide = ParameterTransformerConfig(**{**asdict(dual_cfg.parameter), "n_scalars": 3})
    with pytest.raises(ValueError, match="network 2 reads network 1's and more"):
        DualPINNConfig(wide, dual_cfg.state)
