"""One simulated well as the `.npz` archive that `drillpinn simulate` writes (docs/simulator.md).

The archive holds the 100-Hz surface signals `t`, `omega_td` [rad/s], `tau_m` [N m], `omega_sp`,
the fields `omega`, `tau` with axes (t_field, x) at every cell node `x` [m], the inputs of the run
and the simulator parameters as JSON, so a run can be repeated from its file alone.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from drillpinn import __version__
from drillpinn.sim.grid import WellGrid
from drillpinn.sim.params import StringParams
from drillpinn.sim.simulate import simulate
from drillpinn.sim.well import WellProfile


def simulate_archive(
    params: StringParams,
    well: WellProfile,
    grid: WellGrid,
    length: float,
    mu_s: float,
    mu_k: float,
    rpm: float,
    duration: float,
    t_field: np.ndarray,
    variant: str,
) -> dict[str, np.ndarray]:
    """Simulate one well from rest and return the arrays of its archive, by name.

    `grid` is `build_grid(params, length, well)` (the caller builds it while checking its
    inputs); `t_field` [s] are the times of the stored fields, multiples of `dt_out`.

    Raises:
        SimulationDiverged: the state turned non-finite.
    """
    result = simulate(params, well, length, mu_s, mu_k, rpm, duration, t_field=t_field)
    return {
        "t": result.t,
        "omega_td": result.omega_td[0],
        "tau_m": result.tau_m[0],
        "omega_sp": result.omega_sp[0],
        "x": result.x[0],
        "t_field": result.t_field,
        "omega": result.omega[0],
        "tau": result.tau[0],
        "theta": grid.theta,
        "fs": mu_s * grid.fs_unit,
        "n_sub": np.int64(grid.n_sub),
        "L": np.float64(length),
        "mu_s": np.float64(mu_s),
        "mu_k": np.float64(mu_k),
        "rpm": np.float64(rpm),
        "duration": np.float64(duration),
        "omega_c": np.float64(params.omega_c),
        "variant": np.str_(variant),
        "well": np.str_(well.name),
        "well_md": np.asarray(well.md, dtype=float),
        "well_inclination_deg": np.asarray(well.inclination_deg, dtype=float),
        "params_json": np.str_(json.dumps(dataclasses.asdict(params), sort_keys=True)),
        "drillpinn_version": np.str_(__version__),
    }
