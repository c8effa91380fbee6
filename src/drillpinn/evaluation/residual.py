"""PDE and boundary residuals of any state estimate on the label grid (finite differences).

Every estimator is judged the same way: its ω, τ on the label grid (well, time, depth) are
differenced (second-order central in the interior, `np.gradient`) and fed to the very residual
functions the training loss uses (`drillpinn.physics.residuals`), with the μ that estimator
claims. The simulated labels themselves give the floor this coarse grid allows (the `truth`
row of the report): a 0.2-s, L/99 grid cannot resolve a torsional wave front, so only
differences between estimators are meaningful, not the absolute level.
"""

from __future__ import annotations

import numpy as np
import torch

from drillpinn.physics.collocation import interpolate_signal
from drillpinn.physics.profile import StringProfile
from drillpinn.physics.residuals import (
    bit_residual,
    compat_residual,
    momentum_residual,
    top_residual,
)
from drillpinn.physics.scaling import PhysicalFields, Scales


def grid_residuals(
    omega: np.ndarray,
    tau: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    mu: np.ndarray,
    tau_m: np.ndarray,
    profile: StringProfile,
    scales: Scales,
) -> dict[str, np.ndarray]:
    """RMS dimensionless residuals per well.

    Args:
        omega, tau: (well, time, depth) [rad/s], [N m] on times `t` (time,) [s] and depths
            `x` (well, depth) [m] from 0 to L.
        mu: (well, 2) (μk, μs) of the estimate. tau_m: (well, n) motor torque over the window.
        profile, scales: the same wells, float64.

    Returns:
        {'pde': (well,), 'bc': (well,)}: root of the mean of the two PDE (resp. boundary)
        mean-square residuals, as in the training loss.
    """
    w = torch.tensor(np.array(omega, dtype=np.float64))
    s = torch.tensor(np.array(tau, dtype=np.float64))
    tt = torch.tensor(np.array(t, dtype=np.float64))
    n_w, n_t, n_x = w.shape
    w_t, w_x, s_t, s_x = [], [], [], []
    for i in range(n_w):
        xi = torch.tensor(np.array(x[i], dtype=np.float64))
        gw = torch.gradient(w[i], spacing=(tt, xi))
        gs = torch.gradient(s[i], spacing=(tt, xi))
        w_t.append(gw[0])
        w_x.append(gw[1])
        s_t.append(gs[0])
        s_x.append(gs[1])
    flat = lambda v: v.reshape(n_w, n_t * n_x)  # noqa: E731  (well, time·depth)
    fields = PhysicalFields(
        flat(w),
        flat(s),
        flat(torch.stack(w_t)),
        flat(torch.stack(s_t)),
        flat(torch.stack(w_x)),
        flat(torch.stack(s_x)),
    )
    xx = torch.tensor(np.array(x, dtype=np.float64))[:, None, :].expand(n_w, n_t, n_x)
    coef = profile.at(flat(xx.contiguous()))
    mu_t = torch.tensor(np.array(mu, dtype=np.float64))
    r_c = compat_residual(fields, coef, scales).square().mean(1)
    r_m = momentum_residual(fields, coef, mu_t, profile.omega_c, scales).square().mean(1)

    top = PhysicalFields(w[:, :, 0], s[:, :, 0], torch.stack(w_t)[:, :, 0])
    t_hat = (tt / tt[-1]).expand(n_w, n_t)
    tm = interpolate_signal(torch.tensor(np.array(tau_m, dtype=np.float64)), t_hat)
    r_top = top_residual(top, tm, profile.top_inertia, scales).square().mean(1)
    r_bit = bit_residual(PhysicalFields(w[:, :, -1], s[:, :, -1]), scales).square().mean(1)
    return {
        "pde": torch.sqrt(0.5 * (r_c + r_m)).numpy(),
        "bc": torch.sqrt(0.5 * (r_top + r_bit)).numpy(),
    }
