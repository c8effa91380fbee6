import torch

from drillpinn.models import CNNBaseline, CNNBaselineConfig


def test_output_shape_any_length(cnn_config):
    model = CNNBaseline(cnn_config)
    for time in (50, 2001):
        assert model(torch.randn(3, time, 2), torch.randn(3, 1)).shape == (3, 2)


def test_default_config_halves_time_per_block():
    model = CNNBaseline(CNNBaselineConfig())
    features = model.blocks(torch.randn(2, 2, 2001))  # (batch, channels, time)
    assert features.shape == (2, 128, 126)  # 2001 -> 1001 -> 501 -> 251 -> 126


def test_gradients_reach_every_parameter(cnn_config, inputs, assert_all_grads):
    model = CNNBaseline(cnn_config)
    surface, scalars, mu, _ = inputs()
    ((model(surface, scalars) - mu) ** 2).mean().backward()
    assert_all_grads(model)


def test_overfits_one_tiny_batch(cnn_config, inputs, fit):
    model = CNNBaseline(cnn_config)
    surface, scalars, mu, _ = inputs(batch=4)
    first, last = fit(model, lambda: ((model(surface, scalars) - mu) ** 2).mean(), 100, 1e-2)
    assert last < first / 10
