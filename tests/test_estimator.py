"""The `Estimator`: its file round trip, the same numbers as the LightningModule path it replaced,
refusal of every file that is not an estimator (nothing in it runs), and inference without
Lightning or the training code."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest
import torch

from drillpinn import cli
from drillpinn import estimate as est
from drillpinn.data.dataset import read_dataset
from drillpinn.errors import InputError
from drillpinn.estimator import FORMAT_VERSION, MAGIC, Estimator
from drillpinn.evaluation.predict import predict_cnn, predict_dual


@pytest.fixture(scope="module")
def wells(shrunk_data):
    ds = read_dataset(shrunk_data[0])
    ids = list(range(ds.n_wells))
    return ds, ids, np.asarray(ds.surface[ids]), ds.manifest["length_m"].to_numpy()[ids]


def test_file_round_trip_is_exact_and_deterministic(shrunk_models, wells, tmp_path):
    models, _ = shrunk_models
    _, _, surface, length = wells
    for name in ("dual_pinn", "cnn"):
        original = models / f"{name}.estimator"
        estimator = Estimator.load(original)
        estimator.save(tmp_path / "copy.estimator")
        assert (tmp_path / "copy.estimator").read_bytes() == original.read_bytes()
        state = Estimator.from_lightning_checkpoint(models / f"{name}.ckpt").network.state_dict()
        for key, value in estimator.network.state_dict().items():
            assert torch.equal(value, state[key]) and value.dtype == state[key].dtype, key
        assert not estimator.network.training
        assert estimator.kind == name and estimator.seq_len == surface.shape[1]
    dual = Estimator.load(models / "dual_pinn.estimator")
    assert dual.envelope.well.name == "wellB" and dual.envelope.length_source == "checkpoint"
    assert dual.rate_hz == pytest.approx(20.0) and dual.duration == pytest.approx(4.0)
    with pytest.raises(ValueError, match="μ only"):
        Estimator.load(models / "cnn.estimator").field(surface, length)


# ---------------------------------------------------------------------------------------------
# the old path, kept here as the reference: the LightningModule and the formulas that
# serving.py, estimate.py and evaluation/predict.py each wrote before the Estimator


def _old_module(path: pathlib.Path):
    from drillpinn.config import TrainConfig
    from drillpinn.estimator import _network
    from drillpinn.normaliser import Normaliser
    from drillpinn.training.module import CNNModule, DualPINNModule

    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    hp = ckpt["hyper_parameters"]
    network = _network(hp["kind"], hp["network_config"])
    args = (network, TrainConfig(**hp["train"]), Normaliser.from_dict(hp["norm"]), hp["seq_len"])
    if hp["kind"] == "dual_pinn":
        module = DualPINNModule(*args, hp["duration"], hp["t_label"])
    else:
        module = CNNModule(*args)
    module.load_state_dict(ckpt["state_dict"])
    # the export reads the measured boundary as train.inference_smoothing says, not as trained
    from dataclasses import replace

    from drillpinn.models.inputs import PhysicsInputs
    from drillpinn.models.local import SurfaceLift

    smoothing = hp["train"]["inference_smoothing"]
    for m in module.modules():
        if isinstance(getattr(m, "lift", None), SurfaceLift):
            m.lift = replace(m.lift, smoothing=smoothing)
        # ... and so do the physics inputs' dω_TD/dt (network 1's and the CNN's)
        if isinstance(getattr(m, "inputs", None), PhysicsInputs):
            m.inputs = replace(m.inputs, smoothing=smoothing)
        config = getattr(m, "config", None)
        if isinstance(getattr(config, "inputs", None), PhysicsInputs):
            m.config = replace(config, inputs=replace(config.inputs, smoothing=smoothing))
    return module.eval()


def _old_scalars(module, length, wells):
    """L̂ and, with physics inputs (the module's network 1 config), the normalised log T₁."""
    config = module.model.config
    physics = config.parameter.inputs if hasattr(config, "parameter") else config.inputs
    scalars = module.norm.length(np.asarray(length, dtype=np.float64))[:, None]
    if physics is not None:
        scalars = np.concatenate([scalars, physics.geometry_scalars(length, wells)], axis=1)
    return torch.as_tensor(scalars, dtype=torch.float32)


@torch.no_grad()
def _old_predict_dual(module, surface, length, n_x, wells, chunk=16):
    norm = module.norm
    s = torch.as_tensor(norm.surface(surface), dtype=torch.float32)
    lz = _old_scalars(module, length, wells)
    t_hat, x_hat = module.t_label.cpu(), torch.linspace(0, 1, n_x)
    mus, fields = [], []
    for i in range(0, len(surface), chunk):
        out = module.model(s[i : i + chunk], lz[i : i + chunk])
        mus.append(norm.mu_inverse(out.mu_hat.double()))
        fields.append(norm.state_inverse(out.state.on_grid(t_hat, x_hat).double()))
    return torch.cat(mus).numpy(), torch.cat(fields).numpy()


@torch.no_grad()
def _old_estimate_window(module, window_surface, length, n_depths, well):
    norm = module.norm
    s = torch.as_tensor(norm.surface(window_surface[None]), dtype=torch.float32)
    lz = _old_scalars(module, [float(length)], [well])
    mu_only = norm.mu_inverse(module.model.parameter(s, lz).double())[0].numpy()
    out = module.model(s, lz)
    mu = norm.mu_inverse(out.mu_hat.double())[0].numpy()
    t_hat = np.asarray(module.t_label.cpu(), dtype=np.float64)
    t_hat[-1] = 1.0
    values = out.state.on_grid(
        torch.as_tensor(t_hat, dtype=torch.float32), torch.linspace(0.0, 1.0, n_depths)
    )
    return mu_only, mu, norm.state_inverse(values.double())[0].numpy()


def test_same_numbers_as_the_lightning_module_path(shrunk_models, wells):
    models, _ = shrunk_models
    ds, ids, surface, length = wells
    # the state network's field, as the old path had it (the state blend on top of it, which
    # the old path never had, is checked in tests/test_state_blend.py)
    dual = dataclasses.replace(Estimator.load(models / "dual_pinn.estimator"), blend=None)
    old = _old_module(models / "dual_pinn.ckpt")

    # evaluation: μ and the field of every well on the label grid, bit for bit
    new = predict_dual(dual, ds, ids, repeats=1)
    wells = ds.wells(ids)
    mu, field = _old_predict_dual(old, surface, length, ds.omega.shape[2], wells)
    np.testing.assert_array_equal(new.mu, mu)
    np.testing.assert_array_equal(new.omega, field[..., 0])
    np.testing.assert_array_equal(new.tau, field[..., 1])

    # estimate: one window, μ only and μ + field
    record = est.surface_record(np.asarray(ds.t_surface), surface[1, :, 0], surface[1, :, 1])
    window = est.select_window(record, dual.seq_len, dual.duration)
    mu_only, mu, state = _old_estimate_window(old, window.surface, length[1], 30, wells[1])
    only = est.estimate_window(dual, window, length[1], None, well=wells[1])
    assert (only.mu_k, only.mu_s) == tuple(mu_only)
    full = est.estimate_window(dual, window, length[1], 30, well=wells[1])
    assert (full.mu_k, full.mu_s) == tuple(mu)
    np.testing.assert_array_equal(full.omega, state[..., 0])
    np.testing.assert_array_equal(full.tau, state[..., 1])

    # the CNN baseline
    cnn_old = _old_module(models / "cnn.ckpt")
    with torch.no_grad():
        s = torch.as_tensor(cnn_old.norm.surface(surface), dtype=torch.float32)
        lz = _old_scalars(cnn_old, length, wells)
        mu_cnn = cnn_old.norm.mu_inverse(cnn_old.model(s, lz).double()).numpy()
    cnn = predict_cnn(Estimator.load(models / "cnn.estimator"), ds, ids, repeats=1)
    np.testing.assert_array_equal(cnn.mu, mu_cnn)


def _smoothing(estimator: Estimator) -> str:
    return estimator.network.config.state.lift.smoothing


def test_the_export_reads_the_boundary_as_inference_smoothing_says(shrunk_models, wells):
    """Trained on the raw boundary (train.boundary_smoothing: central), exported reading it
    through the adaptive filter (train.inference_smoothing: adaptive); the same weights."""
    models, _ = shrunk_models
    ds, _, surface, length = wells
    hp = torch.load(models / "dual_pinn.ckpt", weights_only=True)["hyper_parameters"]["train"]
    assert (hp["boundary_smoothing"], hp["inference_smoothing"]) == ("central", "adaptive")
    shipped = Estimator.load(models / "dual_pinn.estimator")
    central = Estimator.from_lightning_checkpoint(models / "dual_pinn.ckpt", "central")
    assert (_smoothing(shipped), _smoothing(central)) == ("adaptive", "central")
    a, b = shipped.network.state_dict(), central.network.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # the reading matters on a noisy window: the measured boundary (x = 0) differs
    rng = np.random.default_rng(0)
    noisy = surface[:2] * (1 + 0.05 * rng.standard_normal(surface[:2].shape))
    two = ds.wells([0, 1])
    fields = [
        e.field(noisy.astype(np.float32), length[:2], None, 8, wells=two)
        for e in (shipped, central)
    ]
    assert not np.allclose(fields[0].tau[..., 0], fields[1].tau[..., 0])


def test_inference_smoothing_is_not_in_the_training_fingerprint(shrunk_params, shrunk_data):
    from drillpinn.training.fit import run_fingerprint

    data, split = shrunk_data
    cfg = shrunk_params.train
    base = run_fingerprint(cfg, data, split)
    assert (
        run_fingerprint(cfg.model_copy(update={"inference_smoothing": "central"}), data, split)
        == base
    )
    assert (
        run_fingerprint(cfg.model_copy(update={"boundary_smoothing": "adaptive"}), data, split)
        != base
    )


# ---------------------------------------------------------------------------------------------
# refusal: nothing in a foreign file runs


class _Plant:
    """Unpickling this creates `target` (a stand-in for arbitrary code)."""

    def __init__(self, target: pathlib.Path):
        self.target = target

    def __reduce__(self):
        return (pathlib.Path.touch, (self.target,))


def _surface_csv(path: pathlib.Path) -> pathlib.Path:
    t = np.arange(0, 10, 0.05)
    pd.DataFrame({"t_s": t, "rpm": 60 + 0 * t, "tau_m_kNm": 10 + 0 * t}).to_csv(path, index=False)
    return path


def _planted_files(tmp_path: pathlib.Path, target: pathlib.Path) -> dict[str, pathlib.Path]:
    files = {"pickle": tmp_path / "evil.estimator", "torch zip": tmp_path / "evil.ckpt"}
    files["pickle"].write_bytes(pickle.dumps(_Plant(target)))
    torch.save({"state_dict": {}, "x": _Plant(target)}, files["torch zip"])
    return files


def test_the_planted_pickle_is_live(tmp_path):
    """The payload does create its file when unpickled: the refusals below test something."""
    target = tmp_path / "ran"
    pickle.loads(pickle.dumps(_Plant(target)))
    assert target.exists()


def test_load_refuses_pickles_and_checkpoints_without_running_them(tmp_path, shrunk_models):
    models, _ = shrunk_models
    target = tmp_path / "code_ran"
    files = _planted_files(tmp_path, target)
    files["lightning"] = models / "dual_pinn.ckpt"  # a real checkpoint: not the safe format
    for kind, path in files.items():
        with pytest.raises(InputError) as err:
            Estimator.load(path)
        message = str(err.value)
        assert "\n" not in message and str(path) in message
        assert "not a drillpinn estimator" in message
        assert ("pickle" if kind == "pickle" else "checkpoint") in message, kind
    assert not target.exists()


def test_header_alone_gives_the_metadata_and_the_same_refusals(tmp_path, shrunk_models):
    """`read_header` (no torch, no weights read) agrees with `load` on what a file is."""
    from drillpinn.estimator_file import read_header

    models, _ = shrunk_models
    path = models / "dual_pinn.estimator"
    metadata = json.loads(json.dumps(Estimator.load(path).metadata()))  # tuples as lists
    assert read_header(path)["metadata"] == metadata
    target = tmp_path / "code_ran"
    for path in _planted_files(tmp_path, target).values():
        with pytest.raises(InputError) as header_err:
            read_header(path)
        with pytest.raises(InputError) as load_err:
            Estimator.load(path)
        assert str(header_err.value) == str(load_err.value)
    assert not target.exists()


def test_load_refuses_other_versions_and_damaged_files(tmp_path, shrunk_models):
    models, _ = shrunk_models
    data = (models / "dual_pinn.estimator").read_bytes()
    start = len(MAGIC) + 8
    size = int.from_bytes(data[len(MAGIC) : start], "little")
    header = json.loads(data[start : start + size])
    header["format_version"] = FORMAT_VERSION + 1
    text = json.dumps(header).encode()
    cases = {
        "version": MAGIC + len(text).to_bytes(8, "little") + text + data[start + size :],
        "truncated": data[: len(data) // 2],
        "header": data[:start] + b"{" * size + data[start + size :],
        "empty": b"",
    }
    expected = {
        "version": f"format version {FORMAT_VERSION + 1}",
        "truncated": "damaged",
        "header": "damaged",
        "empty": "it is empty",
    }
    for case, content in cases.items():
        path = tmp_path / f"{case}.estimator"
        path.write_bytes(content)
        with pytest.raises(InputError, match=expected[case]) as err:
            Estimator.load(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value)
    with pytest.raises(InputError, match="does not exist"):
        Estimator.load(tmp_path / "missing.estimator")


def test_estimate_command_refuses_a_planted_pickle(tmp_path, capsys):
    target = tmp_path / "code_ran"
    csv = _surface_csv(tmp_path / "surface.csv")
    for path in _planted_files(tmp_path, target).values():
        argv = ["estimate", "--input", csv, "--length", "3000", "--model", path]
        assert cli.main([str(a) for a in argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("drillpinn: error: ") and str(path) in err
    assert not target.exists()


@pytest.mark.slow
def test_estimate_process_refuses_a_planted_pickle(tmp_path):
    """The installed command, as a user runs it."""
    target = tmp_path / "code_ran"
    csv = _surface_csv(tmp_path / "surface.csv")
    evil = _planted_files(tmp_path, target)["pickle"]
    argv = ["estimate", "--input", str(csv), "--length", "3000", "--model", str(evil)]
    done = subprocess.run(
        [sys.executable, "-m", "drillpinn.cli", *argv], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "is not a drillpinn estimator" in done.stderr
    assert done.stdout == "" and not target.exists()


# ---------------------------------------------------------------------------------------------
# inference without Lightning


def test_inference_imports_neither_lightning_nor_training(shrunk_models, tmp_path):
    models, _ = shrunk_models
    script = textwrap.dedent(
        f"""
        import sys
        import numpy as np
        import drillpinn.estimator, drillpinn.estimate, drillpinn.serving
        import drillpinn.evaluation.predict, drillpinn.cli
        from drillpinn.estimator import Estimator
        e = Estimator.load({str(models / "dual_pinn.estimator")!r})
        e.field(np.zeros((1, e.seq_len, 2)), np.array([3000.0]), None, 5)
        bad = sorted(m for m in sys.modules
                     if m.split(".")[0] in ("lightning", "pytorch_lightning")
                     or m.startswith("drillpinn.training"))
        print(bad)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_old_checkpoint_takes_the_range_from_the_normaliser(shrunk_models, tmp_path):
    models, _ = shrunk_models
    ckpt = torch.load(models / "dual_pinn.ckpt", map_location="cpu", weights_only=True)
    for key in ("length_range", "well"):
        ckpt["hyper_parameters"].pop(key)
    torch.save(ckpt, tmp_path / "old.ckpt")
    envelope = Estimator.from_lightning_checkpoint(tmp_path / "old.ckpt").envelope
    assert envelope.length_source.startswith("normaliser") and envelope.well.name == "wellB"
    lo, hi = envelope.length_range
    norm = Estimator.load(models / "dual_pinn.estimator").norm
    assert lo < norm.length_mean < hi


def test_the_envelope_records_how_the_training_surveys_were_chosen_and_their_shapes(
    shrunk_models, shrunk_data
):
    """The shrunk data are drawn surveys: both estimators say so (`surveys`) and carry the
    shape ranges of exactly the training wells; both survive the file and the checkpoint."""
    from drillpinn.data.split import read_split
    from drillpinn.survey_shape import shape_ranges

    models, _ = shrunk_models
    data, split = shrunk_data
    ds = read_dataset(data)
    ids = list(read_split(split)[0].train)
    lengths = ds.manifest["length_m"].to_numpy()[ids]
    expected = {k: tuple(v) for k, v in shape_ranges(ds.wells(ids), lengths).items()}
    everyone = shape_ranges(ds.wells(list(range(ds.n_wells))), ds.manifest["length_m"])
    assert {k: tuple(v) for k, v in everyone.items()} != expected  # the validation wells differ
    for name in ("dual_pinn", "cnn"):
        envelope = Estimator.load(models / f"{name}.estimator").envelope
        assert envelope.surveys == "drawn", name
        assert set(envelope.shape_ranges) == set(expected), name
        for key, pair in expected.items():
            assert envelope.shape_ranges[key] == pytest.approx(pair, rel=1e-12), (name, key)
        ckpt = Estimator.from_lightning_checkpoint(models / f"{name}.ckpt").envelope
        assert ckpt.surveys == "drawn" and ckpt.shape_ranges == envelope.shape_ranges


def test_files_without_the_new_envelope_fields_still_load(shrunk_models):
    """An estimator written before `surveys` and `shape_ranges` were fields (the shipped one of
    2026-12-18) reads `surveys` from its drawn-survey note and has no shape ranges; an
    estimator trained on one survey writes neither key, so its bytes are those of before."""
    import dataclasses

    models, _ = shrunk_models
    estimator = Estimator.load(models / "dual_pinn.estimator")
    meta = estimator.metadata()
    env = meta["envelope"]
    assert env["surveys"] == "drawn" and set(env["shape_ranges"]) == {
        "max_inclination_deg",
        "kickoff_m",
        "max_build_deg_per_30m",
    }
    for key in ("surveys", "shape_ranges"):
        env.pop(key)
    old = Estimator.from_metadata(meta).envelope
    assert old.surveys == "drawn" and old.shape_ranges is None  # from well_source's note
    env["well_source"] = "checkpoint"
    assert Estimator.from_metadata(meta).envelope.surveys == "one"
    one = dataclasses.replace(estimator.envelope, surveys="one", shape_ranges=None)
    written = dataclasses.replace(estimator, envelope=one).metadata()["envelope"]
    assert "surveys" not in written and "shape_ranges" not in written
    with pytest.raises(ValueError, match=r"Envelope\.surveys must be one of"):
        dataclasses.replace(estimator.envelope, surveys="many")
