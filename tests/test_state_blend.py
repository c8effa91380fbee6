"""The state blend (`drillpinn.state_blend`): least-squares depth weights, the blended field the
exported dual PINN returns, and what a blend keeps (the measured surface)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drillpinn.data.dataset import read_dataset
from drillpinn.data.split import read_split
from drillpinn.estimator import Estimator
from drillpinn.state_blend import NormalEquations, StateBlend, estimator_march


def _problem(rng, w0: float, w1: float, noise: float = 0.0):
    """(y, a, b, x̂): a network field a, a march b and truth y = a + w(x̂)(b − a) (+ noise)."""
    a = rng.standard_normal((3, 7, 11))
    b = rng.standard_normal((3, 7, 11))
    x_hat = np.tile(np.linspace(0.0, 1.0, 11), (3, 1))
    w = w0 + (w1 - w0) * x_hat[:, None, :]
    return a + w * (b - a) + noise * rng.standard_normal(a.shape), a, b, x_hat


def test_least_squares_recovers_known_depth_weights():
    y, a, b, x_hat = _problem(np.random.default_rng(0), 0.7, 0.2)
    sums = NormalEquations()
    sums.add(y[:2], a[:2], b[:2], x_hat[:2])  # added well by well: the same sums
    sums.add(y[2:], a[2:], b[2:], x_hat[2:])
    np.testing.assert_allclose(sums.solve(), (0.7, 0.2), atol=1e-10)


@pytest.mark.parametrize(("w0", "w1"), [(1.4, 0.3), (-0.5, 0.6), (1.5, 1.2), (0.4, -0.3)])
def test_weights_outside_the_square_are_the_best_point_inside_it(w0, w1):
    y, a, b, x_hat = _problem(np.random.default_rng(1), w0, w1, noise=0.1)
    sums = NormalEquations()
    sums.add(y, a, b, x_hat)
    best = np.array(sums.solve())
    assert np.all((best >= 0.0) & (best <= 1.0))
    grid = np.linspace(0.0, 1.0, 101)  # brute force over the square
    brute = min(sums.sse(np.array([u, v])) for u in grid for v in grid)
    assert sums.sse(best) <= brute + 1e-9
    # and it is the truth's squared error, computed directly
    w = best[0] + (best[1] - best[0]) * x_hat[:, None, :]
    assert sums.sse(best) == pytest.approx(float(((a + w * (b - a) - y) ** 2).sum()))


def test_weights_outside_0_1_are_refused():
    with pytest.raises(ValueError, match=r"StateBlend.tau must be 2 weights in \[0, 1\]"):
        StateBlend((0.5, 0.5), (1.2, 0.0))
    with pytest.raises(ValueError, match=r"StateBlend\.omega"):
        StateBlend((float("nan"), 0.5), (0.5, 0.0))


def test_apply_is_the_depth_weighted_mean():
    blend = StateBlend((1.0, 0.0), (0.5, 0.25))
    x_hat = np.array([0.0, 0.5, 1.0])
    net = (np.zeros((1, 2, 3)), np.zeros((1, 2, 3)))
    march = (np.ones((1, 2, 3)), np.full((1, 2, 3), 4.0))
    omega, tau = blend.apply(net, march, x_hat)
    np.testing.assert_allclose(omega[0, 0], [1.0, 0.5, 0.0])  # the march at the surface
    np.testing.assert_allclose(tau[0, 1], [2.0, 1.5, 1.0])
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
