"""The figures behind docs/sideways.md's choice of the march and its checks (validation wells).

    python experiments/sideways_checks.py variants [N_WELLS]
        the march's variants on the first N_WELLS (40) validation wells of data/sim, each with
        its true μk (this isolates the march from the μ estimate): the mean over wells of the
        per-well relative L2 of ω and τ on the label grid. `physics.sideways` with the boundary
        read centrally (without and with the steady friction profile) and through the adaptive
        filter, and without damping; and a discrete depth march at 100 Hz that carries the
        sources inside the march (damping only, with and without it, or friction switched by the
        marched speed's stick/slip, or kinetic friction everywhere), which is how the steady
        correction was chosen.
    python experiments/sideways_checks.py simulator
        the two simulator wells of tests/physics/test_sideways.py (wellB, 3000 m; slipping at
        120 RPM with μk/μs = 0.9, and stick-slip at 60 RPM, μs 0.5, μk 0.3) over 10–37 s: the
        march's ω, τ relative L2, the surface speed carried down the string, the bit's stuck
        fraction.

Writes experiments/results/sideways_<command>.json. Needs `dvc repro split` first. Not part of
the pipeline.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _module_field(ds, ids, params, mu_k, smoothing, omega_std):
    from drillpinn.models.boundary import measured_boundary
    from drillpinn.physics import StringProfile
    from drillpinn.physics.sideways import sideways_field

    man = ds.manifest.iloc[ids]
    profile = StringProfile.from_params(params, man["length_m"].to_numpy(), ds.wells(ids))
    s = torch.as_tensor(np.asarray(ds.surface[ids]))
    dt = float(ds.t_surface[1] - ds.t_surface[0])
    w, tau_top = measured_boundary(
        s[..., 0], s[..., 1], dt, smoothing, omega_std, params.top_drive.inertia
    )
    out = sideways_field(
        w,
        tau_top,
        dt,
        profile,
        torch.as_tensor(mu_k),
        torch.as_tensor(np.asarray(ds.t_label, dtype=np.float64)),
        torch.as_tensor(np.asarray(ds.x_label[ids], dtype=np.float64)),
    )
    return out.omega.numpy(), out.tau.numpy()


def _discrete_march(ds, i, well, params, mu_k, omega_c, friction):
    """ω, τ (label time, depth) of well `i` by a first-order depth march at 100 Hz with the
    damping of `params` (and, unless `friction` is "none", the friction) inside the march."""
    from drillpinn.sim.grid import build_grid

    length = float(ds.manifest["length_m"].iloc[i])
    g = build_grid(params, length, well)
    ts = np.asarray(ds.t_surface)
    s = np.asarray(ds.surface[i])
    dt = 0.01
    t = np.arange(0.0, ts[-1] + 1e-9, dt)
    w = np.interp(t, ts, s[:, 0])
    tau0 = np.interp(t, ts, s[:, 1] - params.top_drive.inertia * np.gradient(s[:, 0], ts))
    c = g.c_pipe
    jg = {"p": g.j_pipe * float(g.shear_modulus[0]), "c": g.j_collar * float(g.shear_modulus[-1])}
    jj = {"p": g.j_pipe, "c": g.j_collar}
    a, b = w + c * tau0 / jg["p"], w - c * tau0 / jg["p"]
    xs, om_rows, tau_rows, x = [0.0], [w], [tau0], 0.0
    mat = params.material
    for sec, span in (("p", g.lp), ("c", g.lc)):
        if sec == "c":  # the interface: ω and τ continuous
            om, tau = 0.5 * (a + b), (a - b) * jg["p"] / (2 * c)
            a, b = om + c * tau / jg["c"], om - c * tau / jg["c"]
        pipe = sec == "p"
        fsu = mat.gravity * mat.density * (params.pipe.area if pipe else params.bha.area)
        fsu *= params.pipe.outer_radius if pipe else params.bha.outer_radius
        steps = max(1, round(span / (c * dt)))
        dx = span / steps
        for _ in range(steps):
            om = 0.5 * (a + b)
            source = 2 * g.damp * om
            if friction != "none":
                fk = mu_k * fsu * np.sin(well.inclination(np.array([x + 0.5 * dx]))[0])
                fr = np.sign(om) * fk
                if friction == "stick_slip":
                    fr = np.where(np.abs(om) >= omega_c, fr, 0.0)
                source = source + fr / (g.density * jj[sec])
            a = np.concatenate([[a[0] - dt * source[0]], a[:-1] - dt * source[:-1]])
            b = np.concatenate([b[1:] + dt * source[1:], [b[-1] + dt * source[-1]]])
            x += dx
            xs.append(x)
            om_rows.append(0.5 * (a + b))
            tau_rows.append((a - b) * jg[sec] / (2 * c))
    xs = np.array(xs)
    it = np.searchsorted(t, np.asarray(ds.t_label)).clip(0, len(t) - 1)
    xl = np.asarray(ds.x_label[i])

    def on_labels(rows):
        grid = np.array(rows)[:, it]  # (depth, label time)
        return np.stack([np.interp(xl, xs, grid[:, j]) for j in range(grid.shape[1])])

    return on_labels(om_rows), on_labels(tau_rows)


def variants(n: int) -> dict:
    from drillpinn.data.dataset import read_dataset
    from drillpinn.data.split import read_split
    from drillpinn.sim.params import StringParams

    ds = read_dataset(ROOT / "data/sim")
    split, norm = read_split(ROOT / "data/split")
    ids = list(split.val[:n])
    params = StringParams.for_variant(ds.meta["config"].get("variant", "reference"))
    man = ds.manifest.iloc[ids]
    mu_k = man["mu_k"].to_numpy()
    true_w, true_t = np.asarray(ds.omega[ids]), np.asarray(ds.tau[ids])

    def score(omega, tau) -> dict:
        return {
            "omega_rel_l2": float(np.mean([_rel(omega[k], true_w[k]) for k in range(len(ids))])),
            "tau_rel_l2": float(np.mean([_rel(tau[k], true_t[k]) for k in range(len(ids))])),
        }

    std = float(norm.surface_std[0])
    undamped = dataclasses.replace(
        params, options=dataclasses.replace(params.options, damping="rate", damping_rate=0.0)
    )
    out = {
        "source_free_central": score(
            *_module_field(ds, ids, params, np.zeros(len(ids)), "central", std)
        ),
        "steady_friction_central": score(*_module_field(ds, ids, params, mu_k, "central", std)),
        "steady_friction_adaptive": score(*_module_field(ds, ids, params, mu_k, "adaptive", std)),
        "steady_friction_without_damping_central": score(
            *_module_field(ds, ids, undamped, mu_k, "central", std)
        ),
    }
    wells = ds.wells(ids)
    for name, friction, string in (
        ("in_march_none", "none", params),
        ("in_march_none_without_damping", "none", undamped),
        ("in_march_stick_slip", "stick_slip", params),
        ("in_march_kinetic", "kinetic", params),
    ):
        fields = [
            _discrete_march(ds, i, wells[k], string, mu_k[k], man["omega_c"].iloc[k], friction)
            for k, i in enumerate(ids)
        ]
        out[name] = score(np.stack([f[0] for f in fields]), np.stack([f[1] for f in fields]))
    return {"command": f"python experiments/sideways_checks.py variants {n}", "n_wells": n, **out}


def simulator() -> dict:
    from drillpinn.sim.params import StringParams

    # the test's own two wells and march: one setup, the test asserts it, this reports it
    sys.path.insert(0, str(ROOT / "tests" / "physics"))
    from test_sideways import simulated_pair

    res, out, keep = simulated_pair(StringParams())
    result: dict = {"command": "python experiments/sideways_checks.py simulator"}
    for i, name in enumerate(("slipping", "stick_slip")):
        om, est = res.omega[i][keep], out.omega[i].numpy()[keep]
        result[name] = {
            "min_omega": float(om.min()),
            "omega_rel_l2": _rel(est, om),
            "tau_rel_l2": _rel(out.tau[i].numpy()[keep], res.tau[i][keep]),
            "surface_speed_carried_down_rel_l2": _rel(np.broadcast_to(om[:, :1], om.shape), om),
            "bit_stuck_fraction": float((om[:, -1] < 1.5).mean()),
            "bit_stuck_fraction_marched": float((est[:, -1] < 1.5).mean()),
        }
    return result


def main(argv: list[str]) -> None:
    what = argv[0] if argv else ""
    if what == "variants":
        result = variants(int(argv[1]) if len(argv) > 1 else 40)
    elif what == "simulator":
        result = simulator()
    else:
        raise SystemExit(f"unknown check {what!r}; allowed: variants, simulator")
    dest = ROOT / "experiments" / "results" / f"sideways_{what}.json"
    dest.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
