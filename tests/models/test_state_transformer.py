import pytest
import torch

from drillpinn.models import StateField, StateTransformer


def test_output_shapes(state_config, inputs):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs(batch=3, points=17)
    assert model(surface, scalars, mu, coords).shape == (3, 17, 2)
    outputs = model.forward_with_derivatives(surface, scalars, mu, coords)
    assert [o.shape for o in outputs] == [(3, 17, 2)] * 3


def test_values_agree_between_forward_and_forward_with_derivatives(state_config, inputs):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs()
    values, _, _ = model.forward_with_derivatives(surface, scalars, mu, coords)
    torch.testing.assert_close(model(surface, scalars, mu, coords), values)


def test_one_encoding_serves_any_split_of_the_points(state_config, inputs):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs(batch=2, points=40)
    field = model.encode(surface, scalars, mu)
    assert isinstance(field, StateField)
    chunks = torch.cat([field(c) for c in coords.split(13, dim=1)], dim=1)
    torch.testing.assert_close(chunks, field(coords))


def test_shared_coordinates_broadcast_over_wells(state_config, inputs):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs(batch=3, points=9)
    grid = coords[:1]  # (1, points, 2): one grid for every well
    field = model.encode(surface, scalars, mu)
    for shared, own in zip(
        field.with_derivatives(grid), field.with_derivatives(grid.expand(3, -1, -1)), strict=True
    ):
        assert shared.shape == (3, 9, 2)
        torch.testing.assert_close(shared, own)


def test_mu_hat_changes_the_field(state_config, inputs):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs()
    assert not torch.allclose(
        model(surface, scalars, mu, coords), model(surface, scalars, mu + 1.0, coords)
    )


@pytest.mark.parametrize("shape", [(3, 5), (3, 5, 3), (2, 5, 2)])
def test_bad_coordinates_raise(state_config, inputs, shape):
    model = StateTransformer(state_config)
    surface, scalars, mu, _ = inputs(batch=3)
    with pytest.raises(ValueError, match="coords"):
        model(surface, scalars, mu, torch.rand(shape))


def test_gradients_reach_every_parameter(state_config, inputs, assert_all_grads):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs()
    values, d_dt, d_dx = model.forward_with_derivatives(surface, scalars, mu, coords)
    (values.square().mean() + d_dt.square().mean() + d_dx.square().mean()).backward()
    assert_all_grads(model)


def test_overfits_one_tiny_batch(state_config, inputs, fit):
    model = StateTransformer(state_config)
    surface, scalars, mu, coords = inputs(batch=4, points=64)
    # A smooth well-dependent target: a travelling wave plus an offset, both per well.
    t, x = coords[..., 0], coords[..., 1]
    amp, offset = torch.randn(4, 1, 2), torch.randn(4, 1, 2)
    wave = torch.stack([torch.cos(6.0 * t - 2.0 * x), torch.sin(6.0 * t - 2.0 * x)], dim=-1)
    target = offset + amp * wave

    def loss():
        return (model(surface, scalars, mu, coords) - target).square().mean()

    first, last = fit(model, loss, 60, 1e-2)
    assert last < first / 10
