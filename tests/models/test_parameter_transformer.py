import pytest
import torch

from drillpinn.models import ParameterTransformer, ParameterTransformerConfig, SurfaceEncoder


def test_output_shape(parameter_config, inputs):
    surface, scalars, _, _ = inputs(batch=3)
    assert ParameterTransformer(parameter_config)(surface, scalars).shape == (3, 2)


def test_token_count_pads_the_last_patch(parameter_config, inputs):
    surface, scalars, _, _ = inputs(batch=2)
    assert parameter_config.n_patches == 7  # ceil(50 / 8)
    tokens = SurfaceEncoder(parameter_config)(surface, scalars)
    assert tokens.shape == (2, 1 + 1 + 7, parameter_config.d_model)  # CLS, scalars, patches


def test_default_config_gives_101_patches():
    assert ParameterTransformerConfig().n_patches == 101  # 2001 samples, 1 s patches


def test_last_sample_reaches_the_output(parameter_config, inputs):
    # The remainder sample (index 49 = 6·8 + 1) must not be dropped by the patching.
    model = ParameterTransformer(parameter_config)
    surface, scalars, _, _ = inputs(batch=1)
    surface.requires_grad_(True)
    model(surface, scalars).sum().backward()
    assert torch.count_nonzero(surface.grad[0, -1]) > 0


def test_without_scalars(inputs):
    config = ParameterTransformerConfig(
        seq_len=50, patch_len=10, d_model=8, n_heads=2, n_layers=1, dim_ff=8, n_scalars=0
    )
    surface, _, _, _ = inputs(batch=2)
    assert ParameterTransformer(config)(surface, torch.zeros(2, 0)).shape == (2, 2)


@pytest.mark.parametrize(
    ("surface_shape", "scalars_shape"),
    [((2, 49, 2), (2, 1)), ((2, 50, 3), (2, 1)), ((2, 50, 2), (2, 0)), ((2, 50, 2), (3, 1))],
)
def test_wrong_input_shapes_raise(parameter_config, surface_shape, scalars_shape):
    """Too few scalars raise; more are allowed (network 2's inclination profile follows network
    1's scalars in the batch and is not read: test_geometry_profile)."""
    model = ParameterTransformer(parameter_config)
    with pytest.raises(ValueError, match="must be"):
        model(torch.zeros(surface_shape), torch.zeros(scalars_shape))


def test_gradients_reach_every_parameter(parameter_config, inputs, assert_all_grads):
    model = ParameterTransformer(parameter_config)
    surface, scalars, mu, _ = inputs()
    ((model(surface, scalars) - mu) ** 2).mean().backward()
    assert_all_grads(model)


def test_overfits_one_tiny_batch(parameter_config, inputs, fit):
    model = ParameterTransformer(parameter_config)
    surface, scalars, mu, _ = inputs(batch=4)
    first, last = fit(model, lambda: ((model(surface, scalars) - mu) ** 2).mean(), 100, 1e-2)
    assert last < first / 10
