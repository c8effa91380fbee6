"""The state blend (`drillpinn.state_blend`): least-squares depth weights, the blended field the
exported dual PINN returns, and what a blend keeps (the measured surface)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.estimator import Estimator
from drillpinn.state_blend import NormalEquations, StateBlend, basis, estimator_march


def _problem(rng, channel: str, c0: float, c1: float, noise: float = 0.0):
    """(y, a, b, x̂): a network field a, a march b and truth y = a + w(x̂)(b − a) (+ noise)."""
    a = rng.standard_normal((3, 7, 11))
    b = rng.standard_normal((3, 7, 11))
    x_hat = np.tile(np.linspace(0.0, 1.0, 11), (3, 1))
    f0, f1 = basis(channel, x_hat[:, None, :])
    w = c0 * f0 + c1 * f1
    return a + w * (b - a) + noise * rng.standard_normal(a.shape), a, b, x_hat


@pytest.mark.parametrize(("channel", "c"), [("omega", (0.7, 0.2)), ("tau", (0.6, 2.5))])
def test_least_squares_recovers_known_depth_weights(channel, c):
    y, a, b, x_hat = _problem(np.random.default_rng(0), channel, *c)
    sums = NormalEquations(channel)
    sums.add(y[:2], a[:2], b[:2], x_hat[:2])  # added well by well: the same sums
    sums.add(y[2:], a[2:], b[2:], x_hat[2:])
    np.testing.assert_allclose(sums.solve(), c, atol=1e-10)


@pytest.mark.parametrize(
    ("channel", "c"),
    [("omega", (1.4, 0.3)), ("omega", (-0.5, 0.6)), ("omega", (1.5, 1.2)), ("tau", (1.3, 0.5)),
     ("tau", (0.2, 5.0)), ("tau", (0.5, -1.0))],
)  # fmt: skip
def test_weights_outside_0_1_give_the_best_weight_inside(channel, c):
    y, a, b, x_hat = _problem(np.random.default_rng(1), channel, *c, noise=0.1)
    sums = NormalEquations(channel)
    sums.add(y, a, b, x_hat)
    best = np.array(sums.solve())
    w = StateBlend(**{"omega": (0.0, 0.0), "tau": (0.0, 0.0), channel: tuple(best)}).weight(
        channel, np.linspace(0.0, 1.0, 101)
    )
    assert w.min() >= 0.0 and w.max() <= 1.0 + 1e-12
    # no feasible point of a finer brute-force grid is better by more than the grid's step
    g0, g1 = np.meshgrid(np.linspace(0, 1, 201), np.linspace(0, 4, 801), indexing="ij")
    grid = np.stack([g0.ravel(), g1.ravel()], axis=1)
    f0, f1 = basis(channel, np.linspace(0.0, 1.0, 101))
    wg = grid[:, :1] * f0 + grid[:, 1:] * f1
    grid = grid[(wg >= 0).all(axis=1) & (wg <= 1).all(axis=1)]
    brute = float(sums.sse(grid).min())
    assert float(sums.sse(best)) <= brute * (1 + 1e-3)
    # and the sums give the squared error computed directly
    wx = (
        best[0] * basis(channel, x_hat[:, None, :])[0]
        + best[1] * basis(channel, x_hat[:, None, :])[1]
    )
    assert float(sums.sse(best)) == pytest.approx(float(((a + wx * (b - a) - y) ** 2).sum()))


def test_weights_outside_0_1_are_refused():
    with pytest.raises(ValueError, match=r"StateBlend\.tau must be 2 coefficients"):
        StateBlend((0.5, 0.5), (1.2, 0.0))
    with pytest.raises(ValueError, match=r"StateBlend\.tau"):
        StateBlend((0.5, 0.5), (0.5, -0.1))  # negative near the bit
    with pytest.raises(ValueError, match=r"StateBlend\.omega"):
        StateBlend((float("nan"), 0.5), (0.5, 0.0))
    with pytest.raises(ValueError, match="channel must be one of"):
        NormalEquations("speed")


def test_apply_is_the_depth_weighted_mean_and_keeps_the_bit_torque():
    blend = StateBlend((1.0, 0.0), (0.5, 1.0))
    x_hat = np.array([0.0, 0.5, 1.0])
    net = (np.zeros((1, 2, 3)), np.zeros((1, 2, 3)))
    march = (np.ones((1, 2, 3)), np.full((1, 2, 3), 4.0))
    omega, tau = blend.apply(net, march, x_hat)
    np.testing.assert_allclose(omega[0, 0], [1.0, 0.5, 0.0])  # the march at the surface
    # τ's weight: (1 − x̂)(0.5(1 − x̂) + x̂) = 0.5, 0.375, 0: the network's τ = 0 at the bit
    np.testing.assert_allclose(tau[0, 1], [2.0, 1.5, 0.0])
    assert StateBlend.from_dict(blend.to_dict()) == blend


def test_the_export_fits_the_blend_on_the_validation_wells(shrunk_models, shrunk_data, tmp_path):
    """The train stage's dual PINN (shrunk) carries a blend fitted on every validation well; its
    field is the depth-weighted mean of the state network's and the march's, the measured
    surface is kept, and the file round trip keeps the blend."""
    models, _ = shrunk_models
    dual = Estimator.load(models / "dual_pinn.estimator")
    split, _ = read_split(shrunk_data[1])
    assert dual.blend is not None and dual.blend.n_wells == len(split.val)
    assert dual.blend.variant == "reference"  # the shrunk data's simulate.variant
    dual.save(tmp_path / "copy.estimator")
    again = Estimator.load(tmp_path / "copy.estimator")
    assert again.blend == dual.blend
    assert (tmp_path / "copy.estimator").read_bytes() == (
        models / "dual_pinn.estimator"
    ).read_bytes()

    ds = read_dataset(shrunk_data[0])
    ids = [0, 1]
    surface, length = np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]
    wells = ds.wells(ids)
    x_hat = np.linspace(0.0, 1.0, 9)
    blended = dual.field(surface, length, None, x_hat, wells)
    bare = dataclasses.replace(dual, blend=None).field(surface, length, None, x_hat, wells)
    march = estimator_march(
        dual, dual.blend, surface, length, wells, bare.mu[:, 0], dual.label_times().numpy(), x_hat
    )
    for c, name in enumerate(("omega", "tau")):
        w = dual.blend.weight(name, x_hat)
        expected = (1 - w) * getattr(bare, name) + w * march[c]
        np.testing.assert_allclose(getattr(blended, name), expected, rtol=1e-12, atol=1e-9)
        # at the surface both read the measured boundary the same way
        scale = np.abs(getattr(bare, name)).max()
        np.testing.assert_allclose(march[c][..., 0], getattr(bare, name)[..., 0], atol=2e-3 * scale)
    np.testing.assert_array_equal(blended.mu, bare.mu)
    # τ(t, L) = 0 at the free bit, as the state network builds it
    np.testing.assert_array_equal(blended.tau[..., -1], bare.tau[..., -1])
    assert np.abs(bare.tau[..., -1]).max() < 1e-6 * np.abs(bare.tau).max()


def test_state_blend_is_not_in_the_training_fingerprint(shrunk_params, shrunk_data):
    from drillpinn.training.fit import run_fingerprint

    cfg = shrunk_params.train
    assert cfg.state_blend == "sideways"  # params.yaml's default
    base = run_fingerprint(cfg, *shrunk_data)
    assert run_fingerprint(cfg.model_copy(update={"state_blend": "none"}), *shrunk_data) == base


def test_no_blend_without_state_blend(shrunk_params, shrunk_data):
    from drillpinn.pipeline.train import blend_wells

    p = shrunk_params.model_copy(
        update={"train": shrunk_params.train.model_copy(update={"state_blend": "none"})}
    )
    assert blend_wells(p, *shrunk_data) is None
    found = blend_wells(shrunk_params, *shrunk_data)
    assert found is not None and found.variant == shrunk_params.simulate.variant
