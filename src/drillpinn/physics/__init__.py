"""Torch restatement of the simulator's torsional model for physics-informed losses.

Typical use in a training step (all tensors batch-first, batch = wells)::

    profile = StringProfile.from_params(params, lengths, well)      # once, whole dataset
    scales = Scales.for_profile(profile, duration=100.0, rpm=60.0)
    p, s = profile.select(idx), scales.select(idx)                  # this batch's wells
    pts = sample_collocation(len(idx), 1024, generator)             # (t̂, x̂) in [0, 1]²
    # network 2 at pts.interior / pts.top / pts.bit → values, d_dt, d_dx (batch, point, 2)
    tau_m_top = interpolate_signal(tau_m, pts.top[..., 0])
    losses = physics_loss(p, s, mu_hat, FieldSample(pts.interior[..., 1], v, dt, dx),
                          top=FieldSample(pts.top[..., 1], vt, dtt), tau_m_top=tau_m_top,
                          bit=FieldSample(pts.bit[..., 1], vb))

`drillpinn.sim` never imports torch; this package only reads its parameter objects.
"""

from drillpinn.physics.collocation import Collocation, interpolate_signal, sample_collocation
from drillpinn.physics.profile import SectionCoefficients, StringProfile
from drillpinn.physics.residuals import (
    MU_K,
    MU_S,
    FieldSample,
    bit_residual,
    compat_residual,
    momentum_residual,
    momentum_term,
    physics_loss,
    top_residual,
)
from drillpinn.physics.scaling import OMEGA, TAU, PhysicalFields, Scales, to_normalised, to_physical

__all__ = [
    "MU_K",
    "MU_S",
    "OMEGA",
    "TAU",
    "Collocation",
    "FieldSample",
    "PhysicalFields",
    "Scales",
    "SectionCoefficients",
    "StringProfile",
    "bit_residual",
    "compat_residual",
    "interpolate_signal",
    "momentum_residual",
    "momentum_term",
    "physics_loss",
    "sample_collocation",
    "to_normalised",
    "to_physical",
    "top_residual",
]
