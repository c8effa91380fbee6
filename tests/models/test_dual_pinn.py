import torch

from drillpinn.models import DualPINN, StateField


def test_outputs(dual_config, inputs):
    model = DualPINN(dual_config())
    surface, scalars, _, coords = inputs(batch=3, points=5)
    out = model(surface, scalars)
    assert out.mu_hat.shape == (3, 2)
    assert isinstance(out.state, StateField)
    assert out.state(coords).shape == (3, 5, 2)


def test_state_uses_the_estimated_mu(dual_config, inputs):
    model = DualPINN(dual_config())
    surface, scalars, _, coords = inputs()
    out = model(surface, scalars)
    direct = model.state(surface, scalars, out.mu_hat, coords)
    torch.testing.assert_close(out.state(coords), direct)


def _state_loss(model, inputs):
    surface, scalars, _, coords = inputs()
    values, d_dt, d_dx = model(surface, scalars).state.with_derivatives(coords)
    return values.square().mean() + d_dt.square().mean() + d_dx.square().mean()


def test_detach_mu_stops_state_gradients_into_the_parameter_network(dual_config, inputs):
    model = DualPINN(dual_config(detach_mu=True))
    _state_loss(model, inputs).backward()
    assert all(p.grad is None for p in model.parameter.parameters())
    assert any(p.grad is not None and p.grad.any() for p in model.state.parameters())


def test_without_detach_state_gradients_reach_the_parameter_network(
    dual_config, inputs, assert_all_grads
):
    model = DualPINN(dual_config(detach_mu=False))
    _state_loss(model, inputs).backward()
    assert_all_grads(model)


def test_joint_loss_reaches_every_parameter_with_detach(dual_config, inputs, assert_all_grads):
    model = DualPINN(dual_config(detach_mu=True))
    surface, scalars, mu, coords = inputs()
    out = model(surface, scalars)
    ((out.mu_hat - mu).square().mean() + out.state(coords).square().mean()).backward()
    assert_all_grads(model)


def test_overfits_one_tiny_batch(dual_config, inputs, fit):
    model = DualPINN(dual_config())
    surface, scalars, mu, coords = inputs(batch=4, points=32)
    target = torch.randn(4, 1, 2) + torch.randn(4, 1, 2) * torch.cos(6.0 * coords[..., :1])

    def loss():
        out = model(surface, scalars)
        return (out.mu_hat - mu).square().mean() + (out.state(coords) - target).square().mean()

    first, last = fit(model, loss, 60, 1e-2)
    assert last < first / 10
