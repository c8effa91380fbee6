"""Accuracy cost of low sampling rates for `drillpinn estimate`.

Simulates `--wells` wells (seeded; L, μs, μk drawn from the params.yaml `simulate` ranges, well
profile and variant as there), samples their surface signals at each rate of `--rates` (plain
point sampling of the simulator's 100-Hz output at t = k / rate, as a logger would), estimates
from each record exactly as the command does (the last window, linearly resampled to the model's
grid) and prints a markdown table per rate: mean relative error of μk and μs against the truth,
the mean relative change of μ against the estimate from the model's own rate, the relative L2
error of ω and τ on the (label time × `--n-depths`) grid against the simulated field, and the
relative L2 difference of the resampled input from the input at the model's rate.

    python benchmarks/estimate_rates.py [--model models/dual_pinn.estimator] [--wells 20] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from drillpinn import estimate as est
from drillpinn.config import load_params
from drillpinn.data.dataset import sample_scenarios
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import resolve_well

ROOT = Path(__file__).resolve().parents[1]
SIM_RATE_HZ = 100


def rel_l2(pred: np.ndarray, true: np.ndarray) -> float:
    return float(np.linalg.norm(pred - true) / np.linalg.norm(true))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default=str(ROOT / "models" / "dual_pinn.estimator"))
    parser.add_argument("--wells", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-depths", type=int, default=100)
    parser.add_argument("--rates", type=int, nargs="+", default=[1, 2, 5, 10, 20])
    args = parser.parse_args()
    for rate in args.rates:
        if SIM_RATE_HZ % rate:
            parser.error(f"--rates: {rate} Hz must divide the simulator's {SIM_RATE_HZ} Hz")
    model = est.load_model(args.model)
    estimator = model.estimator
    duration = float(estimator.duration)
    model_rate = (estimator.seq_len - 1) / duration
    params = load_params(ROOT / "params.yaml")
    cfg = params.simulate.model_copy(update={"n_wells": args.wells, "seed": args.seed})
    sc = sample_scenarios(cfg, np.random.default_rng(args.seed))
    t_hat = est.field_times(estimator)
    dt_out = 1 / SIM_RATE_HZ
    run = simulate(
        cfg.string_params(),
        resolve_well(cfg.well),
        sc.length,
        sc.mu_s,
        sc.mu_k,
        cfg.rpm,
        duration,
        t_field=np.round(t_hat * duration / dt_out) * dt_out,
        depths=np.linspace(0.0, 1.0, args.n_depths)[None] * sc.length[:, None],
    )
    mu_true = np.stack([sc.mu_k, sc.mu_s], axis=1)

    def estimate_at(rate: int):
        stride = SIM_RATE_HZ // rate
        mus, fields, inputs = [], [], []
        for i in range(args.wells):
            record = est.surface_record(
                run.t[::stride], run.omega_td[i, ::stride], run.tau_m[i, ::stride]
            )
            window = est.select_window(record, estimator.seq_len, duration)
            e = est.estimate_window(estimator, window, float(sc.length[i]), args.n_depths)
            mus.append([e.mu_k, e.mu_s])
            fields.append((e.omega, e.tau))
            inputs.append(window.surface)
        return np.array(mus), fields, np.array(inputs)

    ref_rate = round(model_rate)
    results = {rate: estimate_at(rate) for rate in sorted({*args.rates, ref_rate})}
    mu_ref, _, in_ref = results[ref_rate]
    print(
        f"model: {args.model} ({model.kind}); {args.wells} simulated wells (seed {args.seed}), "
        f"{duration:g}-s windows, model rate {model_rate:g} Hz, field grid "
        f"{t_hat.size} x {args.n_depths}"
    )
    print()
    print(
        "| rate [Hz] | samples / window | μk rel. err | μs rel. err | μ change vs "
        f"{ref_rate} Hz | ω rel. L2 | τ rel. L2 | input ω / τ rel. diff vs {ref_rate} Hz |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for rate in args.rates:
        mu, fields, inputs = results[rate]
        err = np.abs(mu - mu_true) / mu_true
        change = np.mean(np.abs(mu - mu_ref) / np.abs(mu_ref))
        w_err = np.mean([rel_l2(f[0], run.omega[i]) for i, f in enumerate(fields)])
        t_err = np.mean([rel_l2(f[1], run.tau[i]) for i, f in enumerate(fields)])
        d_w = np.mean([rel_l2(inputs[i, :, 0], in_ref[i, :, 0]) for i in range(args.wells)])
        d_t = np.mean([rel_l2(inputs[i, :, 1], in_ref[i, :, 1]) for i in range(args.wells)])
        print(
            f"| {rate} | {round(duration * rate) + 1} | {err[:, 0].mean():.3f} | "
            f"{err[:, 1].mean():.3f} | {change:.4f} | {w_err:.3f} | {t_err:.3f} | "
            f"{d_w:.4f} / {d_t:.4f} |"
        )


if __name__ == "__main__":
    main()
