"""The out-of-distribution test suites (drillpinn.suites) on the shrunk config: each suite is
what its name says, and the suites are deterministic and differ from each other."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

import drillpinn.suites as suites_mod
from drillpinn.config import parse_params
from drillpinn.data.dataset import generate, read_dataset, sample_scenarios
from drillpinn.errors import InputError
from drillpinn.estimate import SurfaceRecord, select_window
from drillpinn.files import directory_hash
from drillpinn.pipeline.simulate import held_out_scenario
from drillpinn.pipeline.suites import run_suites
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import resolve_well
from drillpinn.suites import generate_suite, suite_names, suite_specs

STD = (2.0, 3000.0)  # (ω_TD [rad/s], τ_m [N m]): a noise scale for the unit tests


def _spec(params, name):
    return next(s for s in suite_specs(params) if s.name == name)


@pytest.fixture
def suites_dir(shrunk_suites):
    return shrunk_suites


def test_names_follow_params(shrunk_params):
    assert suite_names(shrunk_params) == [
        "paper",
        "mid_operation",
        "rpm_40",
        "rpm_120",
        "noise_0.02",
        "noise_0.1",
        "logger",
        "omega_c",
        "unseen_shapes",
    ]


def test_paper_suite_is_the_paper_protocol_with_its_own_wells(shrunk_params):
    spec = _spec(shrunk_params, "paper")
    assert shrunk_params.simulate.scenario == "field"  # whatever the training scenario
    assert spec.cfg.scenario == "paper"
    own = {"seed", "n_wells", "scenario", "survey", "length_min", "length_max"}
    cfg, sim = spec.cfg.model_dump(), shrunk_params.simulate.model_dump()
    assert {k: v for k, v in cfg.items() if k not in own} == {
        k: v for k, v in sim.items() if k not in own
    }
    assert spec.cfg.survey.mode == "well" and sim["survey"]["mode"] == "drawn"
    assert (spec.cfg.length_min, spec.cfg.length_max) == tuple(spec.cfg.paper_length)
    assert spec.cfg.n_wells == shrunk_params.suites.n_wells
    assert spec.cfg.seed not in (shrunk_params.simulate.seed, shrunk_params.test.seed)
    assert spec.noise is None and spec.logger_hz is None and spec.changed == {}


def test_mid_operation_is_the_last_window_of_a_longer_run(shrunk_params):
    spec = _spec(shrunk_params, "mid_operation")
    ds = generate_suite(spec, STD)
    sim, record = shrunk_params.simulate, shrunk_params.suites.mid_operation_s
    assert ds.meta["config"]["duration"] == record
    assert ds.meta["suite"]["changed"]["window_start_s"] == record - sim.duration
    # the same wells simulated over the whole record, sampled from t = 0
    sc = sample_scenarios(spec.cfg, np.random.default_rng(spec.cfg.seed))
    t_all = np.arange(round(record / sim.label_dt) + 1) * sim.label_dt
    depths = np.linspace(0.0, 1.0, sim.label_depths)[None, :] * sc.length[:, None]
    res = simulate(
        sim.string_params(),
        resolve_well(sim.well),
        sc.length,
        sc.mu_s,
        sc.mu_k,
        sim.rpm,
        record,
        t_field=t_all,
        depths=depths,
    )
    n_label, n_motor = ds.t_label.size, ds.tau_m_full.shape[1]
    np.testing.assert_array_equal(ds.omega, res.omega[:, -n_label:])
    np.testing.assert_array_equal(ds.tau, res.tau[:, -n_label:])
    np.testing.assert_array_equal(ds.tau_m_full, res.tau_m[:, -n_motor:])
    stride = round(100 / sim.surface_rate_hz)
    n_surf = ds.t_surface.size
    np.testing.assert_array_equal(ds.surface[..., 0], res.omega_td[:, ::stride][:, -n_surf:])
    np.testing.assert_array_equal(ds.surface[..., 1], res.tau_m[:, ::stride][:, -n_surf:])
    # re-timed to start at 0, the window of the training set; the string already turns
    np.testing.assert_allclose(ds.t_label, np.arange(n_label) * sim.label_dt, atol=1e-9)
    assert ds.t_surface[0] == 0.0 and ds.t_surface[-1] == pytest.approx(sim.duration)
    assert np.all(np.abs(ds.surface[:, 0, 0]) > 0.1)  # top drive [rad/s] at t = 0
    assert np.all(np.abs(ds.omega[:, 0, :]).max(axis=1) > 0.1)  # string at t = 0
    assert np.all(ds.manifest["duration_s"] == sim.duration)


def test_rpm_suites_settle_near_their_set_point(shrunk_mapping):
    shrunk_mapping["simulate"].update(duration=20.0)
    shrunk_mapping["suites"].update(mid_operation_s=30.0)
    params = parse_params(shrunk_mapping)
    for rpm in params.suites.rpm:
        ds = generate_suite(_spec(params, f"rpm_{rpm:g}"), STD)
        assert ds.meta["config"]["rpm"] == rpm and set(ds.manifest["rpm"]) == {rpm}
        late = ds.t_surface >= 10.0
        mean_rpm = ds.surface[:, late, 0].mean(axis=1) * 60 / (2 * np.pi)
        np.testing.assert_allclose(mean_rpm, rpm, rtol=0.05)


@pytest.mark.parametrize("name", ["noise_0.02", "noise_0.1"])
def test_noise_suites_keep_clean_labels_and_add_the_stated_noise(shrunk_params, name):
    spec = _spec(shrunk_params, name)
    ds = generate_suite(spec, STD)
    clean = generate(spec.cfg)  # the same wells without measurement effects
    for field in ("omega", "tau", "tau_m_full", "t_label", "x_label", "t_surface"):
        np.testing.assert_array_equal(getattr(ds, field), getattr(clean, field), err_msg=field)
    noise = ds.surface - clean.surface
    level = float(name.split("_")[1])
    assert spec.noise == level and ds.meta["suite"]["noise_std"] == pytest.approx(
        [level * s for s in STD]
    )
    # 2 wells × 81 samples per channel: the sample std is within ~6 % of the true one (1 σ)
    np.testing.assert_allclose(noise.std(axis=(0, 1)), np.array(STD) * level, rtol=0.2)
    assert np.abs(noise.mean(axis=(0, 1)) / (np.array(STD) * level)).max() < 0.3


def test_logger_suite_is_the_resampled_logger_record(shrunk_params):
    spec = _spec(shrunk_params, "logger")
    ds = generate_suite(spec, STD)
    clean = generate(spec.cfg)
    stride = round(shrunk_params.simulate.surface_rate_hz / shrunk_params.suites.logger_hz)
    t_log = clean.t_surface[::stride]
    for w in range(ds.n_wells):
        record = SurfaceRecord(t_log, clean.surface[w, ::stride, 0], clean.surface[w, ::stride, 1])
        window = select_window(record, ds.t_surface.size, shrunk_params.simulate.duration)
        np.testing.assert_array_equal(ds.surface[w], window.surface)
    np.testing.assert_array_equal(ds.surface[:, ::stride], clean.surface[:, ::stride])
    np.testing.assert_array_equal(ds.omega, clean.omega)
    assert not np.array_equal(ds.surface, clean.surface)


def test_omega_c_suite_says_its_threshold(suites_dir, shrunk_params):
    meta = json.loads((suites_dir / "omega_c" / "meta.json").read_text())
    assert meta["config"]["omega_c"] == shrunk_params.suites.omega_c == 3.0
    assert meta["suite"]["changed"] == {"omega_c": 3.0}
    paper = json.loads((suites_dir / "paper" / "meta.json").read_text())
    assert paper["config"]["omega_c"] == shrunk_params.simulate.omega_c


def test_unseen_shapes_lie_on_their_own_drawn_surveys(suites_dir, shrunk_params):
    spec = _spec(shrunk_params, "unseen_shapes")
    u = shrunk_params.suites.unseen_shapes
    assert spec.seed[1] == suites_mod.KINDS["unseen_shapes"] == 6
    assert spec.cfg.survey.mode == "drawn" and spec.cfg.survey.drawn == u.survey
    assert spec.changed == {"length": u.length, "survey": u.survey.model_dump()}
    assert spec.cfg.survey.drawn != shrunk_params.simulate.survey.drawn  # its own ranges
    # partly outside the training ranges on every axis of the survey (params.yaml's promise)
    train = shrunk_params.simulate.survey.drawn
    for axis in (
        "kickoff_m",
        "build_deg_per_30m",
        "final_inc_deg",
        "tangent_m",
        "second_change_deg",
    ):
        (lo_u, hi_u), (lo_t, hi_t) = getattr(u.survey, axis), getattr(train, axis)
        assert lo_u < lo_t or hi_u > hi_t, f"{axis}: {lo_u, hi_u} inside training {lo_t, hi_t}"
    assert u.survey.second_p > train.second_p
    # its lengths are training's (1500-6000 m), not out of distribution; they reach past the
    # paper suite's (simulate.paper_length), the comparison issue 15's criterion makes
    assert (u.length[0], u.length[1]) == (
        shrunk_params.simulate.length_min,
        shrunk_params.simulate.length_max,
    )
    assert u.length[1] > shrunk_params.simulate.paper_length[1]
    ds = read_dataset(suites_dir / "unseen_shapes")
    m = ds.manifest
    assert len(ds.surveys) == shrunk_params.suites.n_wells
    assert m["length_m"].between(*u.length).all()
    assert all(w.max_depth >= L for w, L in zip(ds.wells(), m["length_m"], strict=True))
    # each well simulated on its own survey, the paper protocol otherwise
    row = m.iloc[1]
    cfg = spec.cfg
    res = simulate(
        cfg.string_params(),
        ds.wells([1])[0],
        row.length_m,
        row.mu_s,
        row.mu_k,
        cfg.rpm,
        cfg.duration,
    )
    np.testing.assert_array_equal(ds.surface[1, :, 1], res.tau_m[0, ::5])
    # every other suite lies on simulate.well
    paper = read_dataset(suites_dir / "paper")
    assert paper.wells() == [resolve_well(shrunk_params.simulate.well)] * len(paper.manifest)


def test_suites_but_unseen_shapes_keep_their_wells_whatever_training_draws(shrunk_mapping):
    """Every suite but unseen_shapes lies on simulate.well with simulate.paper_length:
    training on drawn surveys over 1500-6000 m (the default) leaves them the wells they are
    when training draws on wellB over 2500-4000 m (issue 15)."""
    assert shrunk_mapping["simulate"]["survey"]["mode"] == "drawn"
    shrunk_mapping["simulate"]["survey"]["mode"] = "well"
    shrunk_mapping["simulate"]["length_min"] = 2500.0
    shrunk_mapping["simulate"]["length_max"] = 4000.0
    base = {s.name: s for s in suite_specs(parse_params(shrunk_mapping))}
    shrunk_mapping["simulate"]["survey"]["mode"] = "drawn"
    shrunk_mapping["simulate"]["length_min"] = 1500.0
    shrunk_mapping["simulate"]["length_max"] = 6000.0
    drawn = {s.name: s for s in suite_specs(parse_params(shrunk_mapping))}
    for name in base:
        if name == "unseen_shapes":
            continue
        assert drawn[name].cfg.survey.mode == "well", name
        assert (drawn[name].cfg.length_min, drawn[name].cfg.length_max) == (2500.0, 4000.0)
        same = ("length_min", "length_max", "seed", "rpm", "omega_c", "duration")
        assert {k: getattr(drawn[name].cfg, k) for k in same} == {
            k: getattr(base[name].cfg, k) for k in same
        }, name
    assert drawn["unseen_shapes"].cfg.length_max == 6000.0
    shrunk_mapping["simulate"]["paper_length"] = [2500.0, 4500.0]
    with pytest.raises(InputError, match=r"paper_length reaches 4500 m, beyond the survey"):
        suite_specs(parse_params(shrunk_mapping))


def test_suites_are_deterministic_and_differ(suites_dir, shrunk_params, shrunk_data, tmp_path):
    again = tmp_path / "suites"
    run_suites(shrunk_params, shrunk_data[1], again)
    names = suite_names(shrunk_params)
    assert sorted(p.name for p in suites_dir.iterdir()) == sorted(names)
    for name in names:
        assert directory_hash(again / name) == directory_hash(suites_dir / name), name
    lengths = {n: tuple(read_dataset(suites_dir / n).manifest["length_m"]) for n in names}
    assert len(set(lengths.values())) == len(names)
    others = {
        tuple(generate(cfg).manifest["length_m"][:2])
        for cfg in (shrunk_params.simulate, held_out_scenario(shrunk_params))
    }
    assert not others & {v[:2] for v in lengths.values()}


def test_a_new_set_point_leaves_the_other_suites_alone(shrunk_mapping, shrunk_params):
    shrunk_mapping["suites"]["rpm"] = [40.0, 120.0, 90.0]
    more = {s.name: s for s in suite_specs(parse_params(shrunk_mapping))}
    for spec in suite_specs(shrunk_params):
        assert dataclasses.asdict(more[spec.name]) == dataclasses.asdict(spec), spec.name
    assert "rpm_90" in more


def test_an_interrupted_run_keeps_the_previous_suites(
    suites_dir, shrunk_params, shrunk_data, tmp_path, monkeypatch
):
    out = tmp_path / "data" / "suites"
    shutil.copytree(suites_dir, out)
    before = directory_hash(out)
    calls, write = [], suites_mod.write_dataset

    def fail_second(ds, directory):  # the first suite written, the second interrupted
        calls.append(directory)
        if len(calls) == 2:
            raise KeyboardInterrupt
        write(ds, directory)

    monkeypatch.setattr(suites_mod, "write_dataset", fail_second)
    with pytest.raises(KeyboardInterrupt):
        run_suites(shrunk_params, shrunk_data[1], out)
    assert directory_hash(out) == before
    assert [p.name for p in out.parent.iterdir()] == ["suites"]  # no temporary left behind
