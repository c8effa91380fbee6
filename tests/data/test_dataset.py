"""Dataset generation, storage and split on a shrunk copy of the real params."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from drillpinn.data.dataset import directory_hash, generate, read_dataset, write_dataset
from drillpinn.data.split import split_wells
from drillpinn.errors import InputError
from drillpinn.normaliser import Normaliser


@pytest.fixture(scope="module")
def dataset(shrunk_params):
    return generate(shrunk_params.simulate)


def test_shapes_dtypes_and_ranges(dataset, shrunk_params):
    cfg = shrunk_params.simulate
    n_t = round(cfg.duration * cfg.surface_rate_hz) + 1
    n_lab = round(cfg.duration / cfg.label_dt) + 1
    assert dataset.surface.shape == (cfg.n_wells, n_t, 2) and dataset.surface.dtype == np.float64
    assert dataset.omega.shape == (cfg.n_wells, n_lab, cfg.label_depths)
    assert dataset.omega.dtype == np.float32 and dataset.tau.dtype == np.float32
    assert np.all(np.isfinite(dataset.omega)) and np.all(np.isfinite(dataset.surface))
    m = dataset.manifest
    assert list(m["well_id"]) == list(range(cfg.n_wells))
    assert m["length_m"].between(cfg.length_min, cfg.length_max).all()
    assert (m["mu_k"] <= m["mu_s"]).all()
    np.testing.assert_allclose(m["mu_k"], m["ratio"] * m["mu_s"], rtol=1e-15)
    # depths from 0 to each well's own L; the surface depth is the top drive speed
    np.testing.assert_allclose(dataset.x_label[:, -1], m["length_m"])
    assert np.all(dataset.x_label[:, 0] == 0)
    np.testing.assert_allclose(dataset.t_surface[1], 1 / cfg.surface_rate_hz)


def test_paper_surface_is_the_simulator_output_decimated(paper_sim):
    """Paper scenario: well 0 re-simulated alone at 100 Hz from rest at the one set point,
    every 5th sample, is its 20 Hz surface signal."""
    from drillpinn.sim.simulate import simulate
    from drillpinn.sim.well import wellB

    cfg = paper_sim
    dataset = generate(cfg)
    row = dataset.manifest.iloc[0]
    res = simulate(
        cfg.string_params(), wellB(), row.length_m, row.mu_s, row.mu_k, cfg.rpm, cfg.duration
    )
    np.testing.assert_array_equal(dataset.surface[0, :, 0], res.omega_td[0, ::5])
    np.testing.assert_array_equal(dataset.surface[0, :, 1], res.tau_m[0, ::5])
    np.testing.assert_array_equal(dataset.omega[0, :, -1], res.omega[0, ::2, -1])
    m = dataset.manifest
    assert (m["window_start_s"] == 0).all() and (m["rpm"] == cfg.rpm).all()
    assert (m["omega_c"] == cfg.omega_c).all()
    # `scenario: paper` alone: every well on wellB, L within the paper's 2500-4000 m
    assert dataset.wells() == [wellB()] * len(m)
    assert m["length_m"].between(2500.0, 4000.0).all()


def test_field_window_is_the_last_part_of_the_well_own_record(dataset, shrunk_params):
    """Field scenario: each well's window is the last `duration` s of a record of
    window_start + duration s under its own schedule, ω_c and gains, re-timed to start at 0."""
    from drillpinn.data.dataset import sample_scenarios, schedule_targets
    from drillpinn.sim.simulate import simulate, steps_for

    cfg = shrunk_params.simulate
    sc = sample_scenarios(cfg, np.random.default_rng(cfg.seed))
    m = dataset.manifest
    i = int(np.argmax(m["window_start_s"].to_numpy()))  # a window that starts mid-operation
    start = float(m["window_start_s"][i])
    assert start > 0
    record = start + cfg.duration
    n = steps_for(record, 0.01)
    rpm = schedule_targets(sc.schedules[i], n, 0.01)
    first = round(start / 0.01)
    at_label = first + np.rint(dataset.t_label / 0.01).astype(int)  # the window's label times
    res = simulate(
        cfg.string_params(),
        dataset.wells([i])[0],  # its own drawn survey
        m["length_m"][i],
        m["mu_s"][i],
        m["mu_k"][i],
        rpm[None, :],
        record,
        t_field=at_label * 0.01,
        depths=dataset.x_label[i],
        omega_c=m["omega_c"][i],
        kp=m["kp"][i],
        ki=m["ki"][i],
    )
    np.testing.assert_array_equal(dataset.surface[i, :, 0], res.omega_td[0, first::5])
    np.testing.assert_array_equal(dataset.tau_m_full[i], res.tau_m[0, first:])
    assert abs(dataset.surface[i, 0, 0]) > 0.1  # the string already turns at the window start
    assert dataset.t_surface[0] == 0 and dataset.t_label[0] == 0
    # the state labels are the record's fields at the window's times
    np.testing.assert_array_equal(dataset.omega[i], res.omega[0])
    np.testing.assert_allclose(m["rpm"][i], rpm[first:].mean(), rtol=1e-12)


def test_field_draws_stay_in_their_ranges_and_share_l_and_mu_with_paper(shrunk_params):
    from drillpinn.data.dataset import sample_scenarios

    cfg = shrunk_params.simulate.model_copy(update={"n_wells": 400})
    f = cfg.field
    sc = sample_scenarios(cfg, np.random.default_rng(cfg.seed))
    paper = sample_scenarios(
        cfg.model_copy(update={"scenario": "paper"}), np.random.default_rng(cfg.seed)
    )  # the same L range: the field draws extend the paper's, whatever the range
    np.testing.assert_array_equal(sc.length, paper.length)
    np.testing.assert_array_equal(sc.mu_s, paper.mu_s)
    rest = sc.window_start == 0
    assert 0.15 < rest.mean() < 0.35  # from_rest = 0.25 of 400 wells
    starts = sc.window_start[~rest]
    assert starts.min() >= f.window_start_s[0] and starts.max() <= f.window_start_s[1]
    assert np.all(starts == np.round(starts))  # whole seconds
    assert np.all((sc.omega_c >= f.omega_c[0]) & (sc.omega_c <= f.omega_c[1]))
    from drillpinn.sim.params import TopDriveParams

    factor = sc.kp / TopDriveParams().kp
    assert factor.min() >= f.gain_factor[0] and factor.max() <= f.gain_factor[1]
    assert not np.allclose(sc.kp / TopDriveParams().kp, sc.ki / TopDriveParams().ki)
    values = np.concatenate([v for _, v in sc.schedules])
    assert values.min() >= f.rpm[0] and values.max() <= f.rpm[1]
    changes = [t.size for t, _ in sc.schedules]
    assert max(changes) > 1  # some schedules change their set point
    # a well's schedule does not depend on how many wells are drawn
    fewer = sample_scenarios(
        cfg.model_copy(update={"n_wells": 10}), np.random.default_rng(cfg.seed)
    )
    for (ta, va), (tb, vb) in zip(sc.schedules[:10], fewer.schedules, strict=True):
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(va, vb)


def test_same_params_give_byte_identical_files(shrunk_params, dataset, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    write_dataset(dataset, tmp_path / "a")
    write_dataset(generate(shrunk_params.simulate), tmp_path / "b")
    assert directory_hash(tmp_path / "a") == directory_hash(tmp_path / "b")
    other = shrunk_params.simulate.model_copy(update={"seed": 99})
    (tmp_path / "c").mkdir()
    write_dataset(generate(other), tmp_path / "c")
    assert directory_hash(tmp_path / "c") != directory_hash(tmp_path / "a")
    back = read_dataset(tmp_path / "a")
    np.testing.assert_array_equal(back.omega, dataset.omega)


def test_read_incomplete_dataset_refused(tmp_path):
    with pytest.raises(InputError, match="incomplete"):
        read_dataset(tmp_path)


def test_split_disjoint_deterministic_and_complete():
    a = split_wells(50, 0.2, seed=3)
    b = split_wells(50, 0.2, seed=3)
    c = split_wells(50, 0.2, seed=4)
    assert a == b and a != c
    assert len(a.val) == 10 and len(a.train) == 40
    assert not set(a.train) & set(a.val)
    assert sorted(a.train + a.val) == list(range(50))


def test_split_refuses_an_empty_side():
    with pytest.raises(ValueError, match="at least one well"):
        split_wells(3, 0.1, seed=0)


def test_normaliser_uses_train_wells_only(dataset):
    split = split_wells(dataset.n_wells, 0.25, seed=0)
    norm = Normaliser.fit(dataset, split.train)
    np.testing.assert_allclose(
        norm.surface_mean, dataset.surface[split.train].mean(axis=(0, 1)), rtol=1e-12
    )
    # round trip of every transform
    mu = dataset.manifest[["mu_k", "mu_s"]].to_numpy()
    np.testing.assert_allclose(norm.mu_inverse(norm.mu(mu)), mu, rtol=1e-12)
    z = norm.mu(mu[split.train])
    np.testing.assert_allclose(z.mean(axis=0), 0, atol=1e-12)
    assert Normaliser.from_json(norm.to_json()) == norm


def _drawn(cfg, **ranges):
    survey = cfg.survey.model_copy(
        update={"mode": "drawn", "drawn": cfg.survey.drawn.model_copy(update=ranges)}
    )
    return cfg.model_copy(update={"survey": survey, "length_max": 5500.0})


def test_drawn_surveys_are_stored_per_well_and_read_back(shrunk_params, dataset, tmp_path):
    cfg = _drawn(shrunk_params.simulate)
    drawn = generate(cfg)
    m = drawn.manifest
    assert len(drawn.surveys) == cfg.n_wells and list(m["survey"]) == list(range(cfg.n_wells))
    # the survey draws are a stream of their own: L and μ are those of mode well (seed alike)
    from drillpinn.data.dataset import sample_scenarios

    well_mode = cfg.model_copy(update={"survey": cfg.survey.model_copy(update={"mode": "well"})})
    same = sample_scenarios(well_mode, np.random.default_rng(cfg.seed))
    np.testing.assert_array_equal(m["length_m"], same.length)
    np.testing.assert_array_equal(m["mu_s"], same.mu_s)
    assert m["length_m"].max() > 4000.0  # beyond wellB: only drawn surveys reach it
    for w, length in zip(drawn.wells(), m["length_m"], strict=True):
        assert w.max_depth >= length
    write_dataset(drawn, tmp_path)
    back = read_dataset(tmp_path)
    assert back.surveys == drawn.surveys
    assert back.wells([3, 1]) == [drawn.surveys[3], drawn.surveys[1]]
    np.testing.assert_array_equal(back.manifest["survey"], m["survey"])
    # the file is part of the dataset's identity
    before = directory_hash(tmp_path)
    text = (tmp_path / "surveys.json").read_text()
    (tmp_path / "surveys.json").write_text(text.replace('"drawn_0"', '"drawn_x"'))
    assert directory_hash(tmp_path) != before


def test_mode_well_stores_the_one_survey_and_old_datasets_read_as_it(wellb_sim, tmp_path):
    from drillpinn.sim.well import wellB

    dataset = generate(wellb_sim)
    assert dataset.surveys == (wellB(),) and (dataset.manifest["survey"] == 0).all()
    assert dataset.wells([0, 2]) == [wellB(), wellB()]
    write_dataset(dataset, tmp_path)
    # a dataset written before surveys were stored: no surveys.json, no manifest column
    (tmp_path / "surveys.json").unlink()
    manifest = pd.read_parquet(tmp_path / "manifest.parquet").drop(columns="survey")
    manifest.to_parquet(tmp_path / "manifest.parquet")
    old = read_dataset(tmp_path)
    assert old.surveys == () and old.wells() == [wellB()] * dataset.n_wells


def test_a_drawn_well_is_its_own_survey_simulated(shrunk_params):
    from drillpinn.sim.simulate import simulate

    cfg = _drawn(shrunk_params.simulate.model_copy(update={"scenario": "paper"}))
    ds = generate(cfg)
    row = ds.manifest.iloc[2]
    res = simulate(
        cfg.string_params(),
        ds.wells([2])[0],
        row.length_m,
        row.mu_s,
        row.mu_k,
        cfg.rpm,
        cfg.duration,
    )
    np.testing.assert_array_equal(ds.surface[2, :, 1], res.tau_m[0, ::5])


def test_a_malformed_surveys_file_is_one_line(dataset, tmp_path):
    write_dataset(dataset, tmp_path)
    (tmp_path / "surveys.json").write_text('[{"name": "x", "md": [0, 10]}]')
    with pytest.raises(InputError, match=r"surveys.json is not a list of \{name, md, incl"):
        read_dataset(tmp_path)


def test_a_well_whose_survey_is_not_stored_is_one_line(dataset):
    """A manifest that names surveys the dataset does not hold (surveys.json lost) is refused,
    not read as simulate.well."""
    import dataclasses

    from drillpinn.errors import InputError

    assert "survey" in dataset.manifest.columns and dataset.surveys
    lost = dataclasses.replace(dataset, surveys=())
    with pytest.raises(InputError, match="refers to survey 0, but 0 surveys are stored"):
        lost.wells([0])
