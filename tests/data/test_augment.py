"""Input augmentation: the logger resampling is `suites.logged`'s, the draws are seeded and in
range, and only the training step's network input is touched."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import torch
from torch import nn

from drillpinn.config import AugmentConfig
from drillpinn.data.augment import (
    Augmentation,
    apply_effects,
    augment_batch,
    draw_effects,
    logger_stride,
    resample_logged,
)
from drillpinn.data.split import Normaliser
from drillpinn.suites import logged

RATE = 20.0
MEAN = (6.2, 27_000.0)  # the training wells' ω_TD [rad/s], τ_m [N m] statistics, rounded
STD = (0.46, 14_700.0)
# every effect off: a test switches on the one it checks
OFF = Augmentation(
    p=1.0, noise_max=0.0, gain_max=0.0, offset_max=0.0, quant_omega=0.0, quant_tau=0.0,
    rates_hz=(20.0,),
)  # fmt: skip


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def _raw(n_wells: int = 4, n: int = 81, seed: int = 0) -> np.ndarray:
    """(well, time, 2) smooth-plus-rough signals around the training statistics [SI]."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    base = np.sin(2 * np.pi * 0.3 * t)[None, :, None] + rng.standard_normal((n_wells, n, 2))
    return np.asarray(MEAN) + np.asarray(STD) * base


def _norm(raw: np.ndarray) -> torch.Tensor:
    return torch.as_tensor((raw - np.asarray(MEAN)) / np.asarray(STD), dtype=torch.float32)


@pytest.mark.parametrize("n", [81, 83, 200])  # (n - 1) a multiple of every stride, or not
@pytest.mark.parametrize("hz", Augmentation().rates_hz)
def test_resampling_equals_the_logger_suite(hz, n):
    raw = _raw(n=n)
    t_surface = np.arange(n) / RATE
    expected = logged(raw, t_surface, hz)
    got = resample_logged(torch.as_tensor(raw), logger_stride(RATE, hz)).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9 * np.max(np.abs(raw)))
    if hz < RATE:  # the check has teeth: a resampled record is not the record
        assert np.max(np.abs(got - raw)) > 1e-3 * np.max(np.abs(raw))


@pytest.mark.parametrize("hz", Augmentation().rates_hz)
def test_augment_batch_resamples_as_the_logger_suite(hz):
    raw = _raw()
    cfg = dataclasses.replace(OFF, rates_hz=(hz,))
    got = augment_batch(_norm(raw), MEAN, STD, RATE, cfg, _gen(0))
    expected = _norm(logged(raw, np.arange(raw.shape[1]) / RATE, hz))
    torch.testing.assert_close(got, expected, rtol=0, atol=1e-5)


def test_logger_rate_must_divide_the_surface_rate():
    with pytest.raises(ValueError, match="logger rate 3 Hz must divide the surface rate"):
        logger_stride(RATE, 3.0)
    with pytest.raises(ValueError, match="must divide"):
        draw_effects((1, 81, 2), STD, RATE, Augmentation(rates_hz=(40.0,)), _gen(0))


def test_same_seed_same_output_other_seed_other_output():
    x = _norm(_raw(n_wells=8))
    cfg = Augmentation(p=1.0)
    a = augment_batch(x, MEAN, STD, RATE, cfg, _gen(5))
    b = augment_batch(x, MEAN, STD, RATE, cfg, _gen(5))
    c = augment_batch(x, MEAN, STD, RATE, cfg, _gen(6))
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    assert not torch.equal(a, x)


def test_probability_zero_returns_the_input_exactly():
    x = _norm(_raw(n_wells=8))
    assert torch.equal(augment_batch(x, MEAN, STD, RATE, Augmentation(p=0.0), _gen(1)), x)


def test_unaugmented_wells_pass_bit_for_bit():
    x = _norm(_raw(n_wells=32))
    cfg = Augmentation(p=0.5)
    fx = draw_effects(tuple(x.shape), STD, RATE, cfg, _gen(3))
    out = augment_batch(x, MEAN, STD, RATE, cfg, _gen(3))
    assert 0 < int(fx.augmented.sum()) < 32  # both kinds present in this draw
    assert torch.equal(out[~fx.augmented], x[~fx.augmented])
    changed = (out != x).flatten(1).any(dim=1)
    assert torch.equal(changed, fx.augmented)


def test_noise_std_is_the_drawn_level():
    n_wells = 16
    x = _norm(_raw(n_wells=n_wells, n=2001))
    cfg = dataclasses.replace(OFF, noise_max=0.2)
    level = draw_effects(tuple(x.shape), STD, RATE, cfg, _gen(7)).level
    out = augment_batch(x, MEAN, STD, RATE, cfg, _gen(7))
    # normalised units: a noise std of level × channel std is `level`; 4002 samples per well
    # give the std to ~1.1 %, so 5 % is loose and still fails for a wrong scale
    est = (out - x).double().flatten(1).std(dim=1)
    big = level > 0.02
    assert int(big.sum()) >= 10
    np.testing.assert_allclose(est[big].numpy(), level[big].numpy(), rtol=0.05)
    assert float(level.max()) <= 0.2


def test_gain_and_offset_are_in_range_and_applied():
    cfg = dataclasses.replace(OFF, gain_max=0.02, offset_max=0.05)
    fx = draw_effects((4000, 3, 2), STD, RATE, cfg, _gen(2))
    assert float(fx.gain.abs().max()) <= 0.02 and float(fx.gain.abs().max()) > 0.019
    for c in range(2):
        off = fx.offset[:, c].abs()
        assert float(off.max()) <= 0.05 * STD[c] and float(off.max()) > 0.049 * STD[c]
    assert float(fx.gain.mean().abs()) < 0.001  # symmetric about 0
    raw = torch.as_tensor(_raw(n_wells=6))
    fx = draw_effects(tuple(raw.shape), STD, RATE, cfg, _gen(4))
    out = apply_effects(raw, STD, fx)
    expected = (1 + fx.gain[:, None]) * raw + fx.offset[:, None]
    torch.testing.assert_close(out, expected, rtol=1e-14, atol=0)


def test_quantisation_puts_values_on_the_grid():
    cfg = dataclasses.replace(OFF, quant_omega=0.05, quant_tau=200.0)
    raw = torch.as_tensor(_raw(n_wells=8))
    fx = draw_effects(tuple(raw.shape), STD, RATE, cfg, _gen(9))
    assert torch.all(fx.step >= 0)
    assert torch.all(fx.step <= torch.tensor([0.05, 200.0], dtype=torch.float64))
    out = apply_effects(raw, STD, fx)
    k = out / fx.step[:, None]
    assert float((k - k.round()).abs().max()) < 1e-6
    assert float((out - raw).abs().max() / 200.0) <= 0.5  # rounding moves by half a step at most
    assert not torch.equal(out, raw)


def _config(enabled: bool):
    return AugmentConfig(
        enabled=enabled, p=1.0, noise_max=0.1, gain_max=0.02, offset_max=0.02,
        quant_omega=0.01, quant_tau=100.0, rates_hz=[1.0, 20.0],
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# the modules: only the training step's network input is augmented


class _Spy(nn.Module):
    """Records the surface each forward pass sees, then runs the wrapped network."""

    def __init__(self, network: nn.Module):
        super().__init__()
        self.network, self.config, self.seen = network, network.config, []

    def forward(self, surface, scalars):
        self.seen.append(surface.clone())
        return self.network(surface, scalars)

    def __getattr__(self, name):
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self.network, name)


def _setup(shrunk_params, enabled: bool, kind: str, n_wells: int = 4):
    from drillpinn.models.cnn import CNNBaseline
    from drillpinn.models.configs import model_configs
    from drillpinn.models.dual import DualPINN
    from drillpinn.training.module import CNNModule, DualPINNModule

    sim = shrunk_params.simulate
    seq_len, n_t, n_x = shrunk_params.seq_len, 5, 4
    train = shrunk_params.train.model_copy(
        update={"augment": _config(enabled), "state_head": "fourier", "physics_inputs": False}
    )
    norm = Normaliser(MEAN, STD, 3000.0, 400.0, (0.3, 0.5), (0.1, 0.2), 8.0, 25_000.0)
    dual_cfg, cnn_cfg = model_configs(train, seq_len)
    if kind == "cnn":
        rate = float(sim.surface_rate_hz)
        module = CNNModule(_Spy(CNNBaseline(cnn_cfg)), train, norm, seq_len, surface_rate_hz=rate)
    else:
        t_label = np.linspace(0, sim.duration, n_t).tolist()
        module = DualPINNModule(
            _Spy(DualPINN(dual_cfg)), train, norm, seq_len, sim.duration, t_label
        )
    g = _gen(0)
    batch = {
        "well": torch.arange(n_wells),
        "surface": torch.randn(n_wells, seq_len, 2, generator=g),
        "scalars": torch.randn(n_wells, 1, generator=g),
        "mu": torch.randn(n_wells, 2, generator=g),
        "state": torch.randn(n_wells, n_t, n_x, 2, generator=g),
        "tau_m": torch.randn(n_wells, seq_len, generator=g) * 1e4,
        "length": torch.full((n_wells,), 3000.0),
    }
    return module, batch


@pytest.mark.parametrize("kind", ["cnn", "dual_pinn"])
def test_training_step_augments_the_input_and_validation_does_not(shrunk_params, kind):
    module, batch = _setup(shrunk_params, True, kind)
    original = {k: v.clone() for k, v in batch.items()}
    with warnings.catch_warnings():  # no Trainer attached: self.log warns and does nothing
        warnings.simplefilter("ignore")
        module.training_step(batch, 0)
        module.validation_step(batch, 0)
    seen_train, seen_val = module.model.seen[0], module.model.seen[-1]
    assert not torch.equal(seen_train, batch["surface"])  # p = 1: every well augmented
    assert torch.equal(seen_val, batch["surface"])
    for key, value in original.items():  # the batch itself (labels, μ, τ_m) is untouched
        assert torch.equal(batch[key], value), key


@pytest.mark.parametrize("kind", ["cnn", "dual_pinn"])
def test_augmented_batch_changes_the_surface_only(shrunk_params, kind):
    module, batch = _setup(shrunk_params, True, kind)
    out = module.augmented(batch)
    assert set(out) == set(batch)
    for key in batch:
        assert (out[key] is batch[key]) == (key != "surface"), key
    again = module.augmented(batch)  # same (seed, step): the same draw
    assert torch.equal(again["surface"], out["surface"])


def test_disabled_augmentation_leaves_the_batch(shrunk_params):
    module, batch = _setup(shrunk_params, False, "cnn")
    assert module.augmentation is None
    assert module.augmented(batch) is batch


def test_augmentation_stream_leaves_the_step_generator_alone():
    from drillpinn.training.module import _augment_generator, _step_generator

    step = torch.rand(5, generator=_step_generator(42, 3))
    aug = torch.rand(5, generator=_augment_generator(42, 3))
    assert not torch.equal(step, aug)
    assert torch.equal(torch.rand(5, generator=_augment_generator(42, 3)), aug)
    assert not torch.equal(torch.rand(5, generator=_augment_generator(42, 4)), aug)
