"""Physics-normalised inputs (`models.inputs`): T₁ against the soft-string integral and the
simulator's own friction, the friction-ratio channels, and both estimators trained with them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drillpinn.models.inputs import unit_friction_torque
from drillpinn.sim.params import StringParams
from drillpinn.sim.well import WellProfile, wellB
from drillpinn.training.fit import section_coefficients


def _flat(name: str, inc: float, depth: float = 6000.0) -> WellProfile:
    return WellProfile(name, (0.0, depth), (inc, inc))


def test_t1_of_straight_wells_is_the_soft_string_value():
    """A straight well at θ: T₁ = sin θ · (w_p (L − L_bha) + w_c L_bha), exactly; vertical: 0."""
    w_p, w_c, bha = 310.0, 940.0, 230.0
    lengths = [2500.0, 4000.0, 2500.0, 2500.0]
    wells = [_flat("h", 90.0), _flat("h", 90.0), _flat("i", 30.0), _flat("v", 0.0)]
    t1 = unit_friction_torque(w_p, w_c, bha, lengths, wells)
    expected = [
        np.sin(np.radians(i)) * (w_p * (L - bha) + w_c * bha)
        for L, i in zip(lengths, (90, 90, 30, 0), strict=True)
    ]
    np.testing.assert_allclose(t1, expected, rtol=1e-12, atol=1e-9)


def test_t1_matches_the_simulators_friction_on_its_grid():
    """T₁ from the per-metre coefficients equals Σ F_s Δx / κ over the simulator's cells (the
    torque-and-drag T₁) on wellB within the grid's quadrature error."""
    from drillpinn.evaluation.torque_drag import unit_friction_torque as grid_t1
    from drillpinn.physics.profile import StringProfile

    params = StringParams()
    w_p, w_c = section_coefficients(params)
    lengths = np.array([2500.0, 3200.0, 4000.0])
    mine = unit_friction_torque(w_p, w_c, params.bha.length, lengths, [wellB()] * 3)
    grid = grid_t1(StringProfile.from_params(params, lengths, wellB()))
    np.testing.assert_allclose(mine, grid, rtol=2e-3)


def test_the_ratio_channels_are_the_apparent_friction(physics_inputs):
    """A steady window: both channels read τ_m / T₁; a top drive speeding up at a constant rate
    shows J_TD·dω/dt less in the second."""
    inp = physics_inputs()
    well, length = _flat("h", 90.0), 3000.0
    t1 = float(inp.t1([length], [well])[0])
    scalars = torch.tensor(
        np.concatenate([[[0.0]], inp.geometry_scalars(np.array([length]), [well])], 1),
        dtype=torch.float32,
    )
    t = np.linspace(0.0, 10.0, 201)
    omega = 6.0 + 0.5 * t  # dω/dt = 0.5 rad/s²
    tau = np.full_like(t, 0.3 * t1)
    surface = np.stack([(omega - 6.0) / 1.0, (tau - 20_000.0) / 5_000.0], -1)[None]
    out = inp.channels(torch.tensor(surface, dtype=torch.float64), scalars.double())[0].numpy()
    assert out.shape == (201, 4)
    np.testing.assert_allclose(out[:, :2], surface[0])
    np.testing.assert_allclose(out[:, 2], 0.3, rtol=1e-5)
    np.testing.assert_allclose(out[:, 3], 0.3 - 2900.0 * 0.5 / t1, rtol=1e-4)


def test_a_vertical_string_gets_the_floored_finite_geometry(physics_inputs):
    """T₁ = 0 (no Coulomb friction) is held at T1_FLOOR of a horizontal string's T₁."""
    from drillpinn.models.inputs import T1_FLOOR

    inp = physics_inputs()
    lengths = np.array([3000.0, 3000.0])
    g = inp.geometry_scalars(lengths, [_flat("v", 0.0), _flat("h", 90.0)])[:, 0]
    assert np.all(np.isfinite(g))
    horizontal = inp.t1(lengths[:1], [_flat("h", 90.0)])[0]
    floor = np.log(T1_FLOOR * inp.w_pipe * 3000.0)
    assert g[0] == pytest.approx((floor - inp.log_t1_mean) / inp.log_t1_std)
    assert g[1] == pytest.approx((np.log(horizontal) - inp.log_t1_mean) / inp.log_t1_std)


def test_estimators_train_with_physics_inputs_and_read_the_survey(
    shrunk_params, shrunk_data, tmp_path
):
    """Both estimators train with the inputs on; the saved estimator gives the same μ after a
    round trip, and the survey it is told reaches the networks."""
    from drillpinn import tracking
    from drillpinn.data.dataset import read_dataset
    from drillpinn.estimator import Estimator
    from drillpinn.pipeline.train import export_trained
    from drillpinn.training.fit import FitBudget, fit

    data, split = shrunk_data
    cfg = shrunk_params.train.model_copy(update={"physics_inputs": True})
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracking.configure(uri, tmp_path)
    with tracking.tracked_run("train"):
        trained = fit(
            cfg,
            shrunk_params.simulate,
            data,
            split,
            tmp_path / "models",
            uri,
            progress=False,
            budget=FitBudget(max_epochs=1),
        )
        files = export_trained(tmp_path / "models", trained)
    ds = read_dataset(data)
    ids = np.flatnonzero(ds.manifest["length_m"].to_numpy() <= wellB().max_depth)[:3]
    assert len(ids) >= 2  # wells the default survey (wellB) reaches
    surface = np.asarray(ds.surface[ids])
    length = ds.manifest["length_m"].to_numpy()[ids]
    own = ds.wells(ids)
    for name, path in files.items():
        est = Estimator.load(path)
        inp = est.physics_inputs
        assert inp is not None and inp.ratio_std[0] > 0, name
        again = Estimator.load(path)
        np.testing.assert_array_equal(est.mu(surface, length, own), again.mu(surface, length, own))
        # without surveys the default one (simulate.well) is assumed; another survey changes
        # the estimate
        default = est.mu(surface, length, [wellB()] * len(ids))
        np.testing.assert_array_equal(est.mu(surface, length), default)
        assert not np.allclose(est.mu(surface, length, own), default), name
        other = est.mu(surface, length, [_flat("h", 90.0)] * len(ids))
        assert not np.allclose(other, default), name


def test_the_survey_check_of_geometry_networks_uses_the_trained_t1_range(physics_inputs):
    """With physics inputs `estimate --well` compares T₁ with the training wells' range (not
    with one trained survey): inside it no warning, a horizontal or vertical string outside."""
    from drillpinn.plausibility import survey_check

    base = physics_inputs()
    t1_b = float(base.t1([3000.0], [wellB()])[0])
    inp = physics_inputs(log_t1_range=(np.log(0.8 * t1_b), np.log(1.2 * t1_b)))
    info, notes = survey_check(wellB(), None, 3000.0, inp)
    assert notes == [] and info["given_to_networks"] is True
    assert info["unit_torque_Nm"] == pytest.approx(t1_b)
    _, notes = survey_check(_flat("h", 90.0), None, 3000.0, inp)
    assert len(notes) == 1 and "outside the training wells'" in notes[0]
    _, notes = survey_check(_flat("v", 2.0), None, 3000.0, inp)
    assert len(notes) == 1 and "near-vertical" in notes[0]


def test_a_survey_shaped_unlike_the_training_wells_is_warned_feature_by_feature(physics_inputs):
    """Inside the training wells' T₁ range a survey can still have a shape they never had: a
    kick-off at 50 m and a build of 8°/30 m get one warning naming both (not the inclination,
    which is inside); wellB inside every range, or ranges not stored (older files), none."""
    from drillpinn.estimator import Envelope
    from drillpinn.plausibility import survey_check

    base = physics_inputs()
    t1_b = float(base.t1([3000.0], [wellB()])[0])
    inp = physics_inputs(log_t1_range=(np.log(0.5 * t1_b), np.log(2.0 * t1_b)))
    ranges = {
        "max_inclination_deg": (10.0, 90.0),
        "kickoff_m": (200.0, 1300.0),
        "max_build_deg_per_30m": (1.0, 4.0),
    }
    envelope = Envelope((1500.0, 6000.0), wellB(), surveys="drawn", shape_ranges=ranges)
    info, notes = survey_check(wellB(), envelope, 3000.0, inp)
    assert notes == [] and info["trained_shape_ranges"]["kickoff_m"] == [200.0, 1300.0]
    sharp = WellProfile("sharp", (0.0, 50.0, 237.5, 4000.0), (0.0, 0.0, 50.0, 50.0))
    info, notes = survey_check(sharp, envelope, 3000.0, inp)
    assert info["shape"]["max_build_deg_per_30m"] == pytest.approx(8.0)
    assert not any("friction torque per unit" in n for n in notes)  # T₁ is inside
    (line,) = notes
    assert line.startswith("survey 'sharp' down to L = 3000 m has a shape unlike the training")
    assert "kick-off depth 58 m, against 200–1300 m" in line  # 50 m + 2° at 8°/30 m
    assert "sharpest build or drop 8°/30 m, against 1–4°/30 m" in line
    assert "inclination" not in line
    old = Envelope((1500.0, 6000.0), wellB(), surveys="drawn")
    assert survey_check(sharp, old, 3000.0, inp)[1] == []


def test_drawn_wells_get_their_own_survey_s_geometry_in_training(shrunk_params, tmp_path):
    """On a dataset of drawn surveys the training scalars are (L̂, log T₁ of each well's own
    survey), in row order, and the normalisation is fitted on those; the wells differ."""
    from drillpinn.data.datamodule import WellDataModule
    from drillpinn.pipeline.simulate import run_simulate
    from drillpinn.pipeline.split import run_split
    from drillpinn.training.fit import build_module

    sim = shrunk_params.simulate
    survey = sim.survey.model_copy(update={"mode": "drawn"})
    sim = sim.model_copy(update={"survey": survey, "length_max": 5500.0})
    data, split = tmp_path / "sim", tmp_path / "split"
    run_simulate(sim, data, progress=False)
    run_split(shrunk_params.split, data, split)
    cfg = shrunk_params.train.model_copy(update={"physics_inputs": True})
    dm = WellDataModule(data, split, cfg.batch_size, cfg.seed)
    dm.setup()
    module = build_module("dual_pinn", cfg, dm, sim)
    inputs = module.model.config.parameter.inputs
    # the estimator's envelope will say its survey is only the default one
    from drillpinn.estimator import _envelope

    assert module.hparams["surveys"] == "drawn"
    assert "trained on drawn surveys" in _envelope(dict(module.hparams), dm.norm).well_source
    for wells, ids in ((dm.train_set, dm.split.train), (dm.val_set, dm.split.val)):
        own = dm.dataset.wells(ids)
        assert len({w.name for w in own}) == len(ids)  # one survey per well
        length = dm.dataset.manifest["length_m"].to_numpy()[ids]
        expected = inputs.geometry_scalars(length, own)[:, 0]
        np.testing.assert_allclose(wells.scalars[:, 1].numpy(), expected, rtol=1e-6, atol=1e-6)
        one_shape = inputs.geometry_scalars(length, [_flat("h", 90.0)] * len(ids))[:, 0]
        assert not np.allclose(expected, one_shape, atol=1e-3)  # the survey matters
    train_log_t1 = np.log(
        inputs.t1(
            dm.dataset.manifest["length_m"].to_numpy()[dm.split.train],
            dm.dataset.wells(dm.split.train),
        )
    )
    assert inputs.log_t1_mean == pytest.approx(train_log_t1.mean())
    assert inputs.log_t1_range == pytest.approx((train_log_t1.min(), train_log_t1.max()))
