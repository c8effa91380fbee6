"""Per-window latency of `drillpinn estimate` on this CPU, against the model-based baseline.

Times one 100-s window of a simulated well (L = 3000 m, μs = 0.5, μk = 0.3, wellB): resampling
the record onto the model's grid; μ only (network 1); μ + the full field (both networks) on the
label times × `--n-depths` depths (also through the point-wise path, for the gain of the
separable grid evaluation, and, for a model with a state blend, without it: the march's
cost) and on a 1-s × `--n-depths` grid; and the model-based state
estimate of design.md decision 7 (the simulator re-run with the estimated μ and the window's
motor torque, interpolated to the simulator's 100 Hz, on the label grid), all in the same run.
With the calibrated CNN beside the model (models/cnn.estimator, named by its calibration), the
pair's μ, which `drillpinn estimate` returns by default, with its interval and with the field.
Median and minimum of `--repeats` calls after a warm-up (the numba kernel is compiled or loaded
first).

Uses models/dual_pinn.estimator (or `--model`) when it exists, else an untrained `Estimator` of
the default params.yaml architecture: latency does not depend on the weights.

    python benchmarks/estimate.py [--model PATH|URI] [--repeats 20] [--n-depths 100] [--threads N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from drillpinn import estimate as est
from drillpinn.config import load_params
from drillpinn.estimator import Envelope, Estimator
from drillpinn.evaluation.predict import feasible_mu
from drillpinn.models.configs import model_configs
from drillpinn.models.dual import DualPINN
from drillpinn.normaliser import Normaliser
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import resolve_well
from drillpinn.training.fit import surface_lift

ROOT = Path(__file__).resolve().parents[1]
LENGTH, MU_S, MU_K = 3000.0, 0.5, 0.3


def time_ms(fn, repeats: int) -> tuple[float, float, float]:
    """(median wall, min wall, median CPU of this thread) of `fn` [ms] after one warm-up call.

    On a shared machine the minimum wall time and the calling thread's CPU time are the better
    estimates of the uncontended time; the CPU time counts all the work only with one torch
    thread (the simulator's single-well run stays on the calling thread too).
    """
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.min(wall)), 1e3 * float(np.median(cpu))


def untrained_estimator(params) -> Estimator:
    """The default architecture with plausible normalisation statistics and random weights."""
    sim = params.simulate
    norm = Normaliser((6.3, 2e4), (1.0, 5e3), 3250.0, 430.0, (0.25, 0.5), (0.12, 0.17), 4.0, 2e4)
    n_t = round(sim.duration / sim.label_dt) + 1
    t_label = tuple(float(np.float32(t)) for t in np.arange(n_t) * sim.label_dt)
    lift = surface_lift(norm, sim.string_params(), sim.duration, params.train.inference_smoothing)
    dual, _ = model_configs(params.train, params.seq_len, lift)
    envelope = Envelope((sim.length_min, sim.length_max), resolve_well(sim.well))
    return Estimator(
        "dual_pinn", DualPINN(dual), norm, params.seq_len, sim.duration, t_label, envelope
    )


def _calibrated(spec: str, model: Estimator) -> est.LoadedModel:
    """The model as `estimate` loads it, beside its calibration: the model's own
    `dual_pinn.intervals.json` when there is one, else a copy in a temporary folder with a
    synthetic calibration (the file's size and the work do not depend on its numbers)."""
    import tempfile

    from drillpinn import intervals as iv

    if not est.is_model_uri(spec) and iv.sidecar(spec).is_file():
        return est.load_model(spec)
    folder = Path(tempfile.mkdtemp(prefix="drillpinn-bench-"))
    path = folder / "dual_pinn.estimator"
    model.save(path)
    rng = np.random.default_rng(0)
    mu_hat = rng.uniform(0.2, 0.6, (200, 2))
    regimes = np.array(list(iv.REGIMES) * 100)
    cal = iv.Calibration.fit(
        mu_hat,
        mu_hat * np.exp(0.05 * rng.normal(size=(200, 2))),
        regimes,
        iv.sha256_of(path),
        "synthetic",
    )
    iv.sidecar(path).write_text(json.dumps(cal.to_json()))
    return est.LoadedModel(model, str(path), "file")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default=str(ROOT / "models" / "dual_pinn.estimator"))
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--n-depths", type=int, default=100)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    threads = args.threads or torch.get_num_threads()
    params = load_params(ROOT / "params.yaml")
    if est.is_model_uri(args.model) or Path(args.model).is_file():
        model = est.load_model(args.model).estimator
        which = f"trained model {args.model}"
    else:
        model = untrained_estimator(params)
        which = "untrained Estimator of the default params.yaml architecture"
    sim_params, well = params.simulate.string_params(), resolve_well(params.simulate.well)
    duration = float(model.duration)

    # One simulated well; its surface signals at the model's rate are the "measured" record.
    run = simulate(sim_params, well, LENGTH, MU_S, MU_K, params.simulate.rpm, duration)
    stride = round((run.t.size - 1) / (model.seq_len - 1))
    record = est.surface_record(run.t[::stride], run.omega_td[0, ::stride], run.tau_m[0, ::stride])
    window = est.select_window(record, model.seq_len, duration)
    field = est.estimate_window(model, window, LENGTH, args.n_depths)
    mu = feasible_mu(np.array([[field.mu_k, field.mu_s]]))[0]
    t_sim = np.arange(run.t.size) * sim_params.numerics.dt_out + window.t_start
    tau_100hz = np.interp(t_sim, window.t, window.surface[:, 1])[None]
    t_field = np.round((field.t - window.t_start) / sim_params.numerics.dt_out)
    t_field = t_field * sim_params.numerics.dt_out

    def baseline() -> None:
        simulate(
            sim_params,
            well,
            LENGTH,
            mu[1],
            mu[0],
            params.simulate.rpm,
            duration,
            t_field=t_field,
            depths=field.x[None],
            motor_torque=tau_100hz,
        )

    def field_by_points() -> None:
        # The same field through the point-wise path (`StateField.__call__` on the flattened
        # grid), which `estimate_window` used before the separable grid evaluation.
        surface, scalars = model.inputs(window.surface[None], np.array([LENGTH]))
        with torch.inference_mode():
            out = model.network(surface, scalars)
            t = torch.as_tensor(est.field_times(model, None), dtype=torch.float32)
            grid = torch.meshgrid(t, torch.linspace(0.0, 1.0, args.n_depths), indexing="ij")
            out.state(torch.stack(grid, dim=-1).reshape(1, -1, 2))

    loaded = _calibrated(args.model, model)
    own = est.mu_source(loaded, "dual_pinn")
    pair = est.mu_source(loaded, "pair")  # the default: with the CNN beside the model

    def mu_with_interval(source: est.MuSource) -> None:
        mu_only = est.estimate_window(model, window, LENGTH, None)
        mu_only = est.with_mu_source(source, mu_only, window, LENGTH)
        interval, _ = est.mu_interval(loaded, source, window, LENGTH, mu_only)
        assert interval is not None

    def pair_field() -> None:
        full = est.estimate_window(model, window, LENGTH, args.n_depths)
        est.with_mu_source(pair, full, window, LENGTH)

    n = args.repeats
    coarse = round(duration) + 1
    # numba's parallel kernel resets the OpenMP thread count that torch shares: set it after
    torch.set_num_threads(threads)
    lat = {
        "resample (CSV record -> model grid)": time_ms(
            lambda: est.select_window(record, model.seq_len, duration), n
        ),
        "mu only": time_ms(lambda: est.estimate_window(model, window, LENGTH, None), n),
        "mu + 90 % interval": time_ms(lambda: mu_with_interval(own), n),
        f"mu + field ({field.t.size} x {args.n_depths} grid, label times)": time_ms(
            lambda: est.estimate_window(model, window, LENGTH, args.n_depths), n
        ),
        f"mu + field ({field.t.size} x {args.n_depths}), point-wise path": time_ms(
            field_by_points, n
        ),
        f"mu + field ({coarse} x {args.n_depths} grid, every 1 s)": time_ms(
            lambda: est.estimate_window(model, window, LENGTH, args.n_depths, coarse), n
        ),
        "model-based baseline (re-simulation)": time_ms(baseline, max(3, n // 5)),
    }
    if model.blend is not None:  # the state blend's cost: the same field without the march
        bare = dataclasses.replace(model, blend=None)
        lat[f"mu + field ({field.t.size} x {args.n_depths}), state network alone, no blend"] = (
            time_ms(lambda: est.estimate_window(bare, window, LENGTH, args.n_depths), n)
        )
    if pair.companion is not None:  # what `drillpinn estimate` returns by default
        lat["pair mu (dual PINN + CNN) + 90 % interval"] = time_ms(
            lambda: mu_with_interval(pair), n
        )
        lat[f"pair mu + field ({field.t.size} x {args.n_depths} grid, label times)"] = time_ms(
            pair_field, n
        )
    else:
        why = "; ".join(pair.warnings) or pair.no_interval
        print(f"no calibrated CNN beside the model ({why}): no pair rows")
    print(f"model: {which}")
    print(
        f"window: {duration:g} s, {model.seq_len} samples; torch threads {threads}; "
        f"median of {n} calls ({max(3, n // 5)} for the baseline)"
    )
    width = max(map(len, lat))
    print(f"  {'':<{width}}  {'median':>9}     {'min':>9}     {'CPU':>9}")
    for name, (med, low, cpu) in lat.items():
        print(f"  {name:<{width}}  {med:9.2f} ms  {low:9.2f} ms  {cpu:9.2f} ms")
    base = lat["model-based baseline (re-simulation)"]
    for name, value in lat.items():
        if name.startswith(("mu + field", "pair mu + field")):
            ratios = ", ".join(f"{b / v:.1f}x" for b, v in zip(base, value, strict=True))
            print(f"  baseline / {name}: {ratios} (median, min, CPU)")
    print(f"  load average while measuring: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
