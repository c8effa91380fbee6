"""The plausible ranges of a simulated well's inputs, stated once for `drillpinn simulate` and
the validate stage (params.yaml's `simulate` section).

The simulator accepts any positive friction, speed and length, and none of them makes it
diverge or grow its memory (the cell count is fixed; a length beyond the survey and a field
too large are refused elsewhere). A value outside these ranges is still simulated, with a
warning, because it is more likely a typo (μs = 1e6, RPM in rad/s·1000) than a plan:

- **friction coefficient** μs, μk in [0.05, 1.0]: cased hole with oil-based mud ≈ 0.1–0.2,
  open hole with water-based mud ≈ 0.2–0.5 (torque-and-drag practice); 1.0 already means a
  side force as large as the friction it causes;
- **top-drive speed** in [5, 300] RPM: below 5 the string hardly turns, above 300 is beyond
  what top drives deliver;
- **measured depth** L in [300, 15000] m: a string must be longer than its 230-m BHA, and the
  longest wells drilled are about 15 km;
- the resulting **break-away torque** μs·Σ fs_unit·Δx, the surface torque that sets the whole
  string turning (the default string on the well's survey), up to 2·10⁵ N·m: the largest top
  drives deliver about 1.5·10⁵ N·m. It is what the simulator's torque scale follows, so a
  warned μs or L names it (the range of it over the drawn wells, for params.yaml), and a
  warned μk the steady rotation torque μk·Σ fs_unit·Δx. The friction is Coulomb's: no
  torque depends on the speed, so a warned RPM says so and names the torques the string
  takes to rotate and to break away at any speed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from drillpinn.errors import InputError

# quantity -> (low, high, what it is); the ranges above, in the simulator's units
PLAUSIBLE: dict[str, tuple[float, float, str]] = {
    "mu": (0.05, 1.0, "a friction coefficient"),
    "rpm": (5.0, 300.0, "a top-drive speed [RPM]"),
    "length": (300.0, 15000.0, "a well's measured depth [m]"),
}
MAX_BREAKAWAY_TORQUE = 2e5  # [N m], above what the largest top drives deliver (≈ 1.5e5)


def implausible(name: str, quantity: str, value: float) -> str | None:
    """A one-line warning when `value` of input `name` lies outside `quantity`'s plausible range
    (a key of `PLAUSIBLE`), else None."""
    low, high, what = PLAUSIBLE[quantity]
    if low <= value <= high:
        return None
    return f"{name} {value:g} is outside the plausible range {low:g} … {high:g} of {what}"


def friction_torque(length: float, mu: float, well=None) -> float | None:
    """μ·Σ fs_unit·Δx [N m] of the default string of measured depth `length` on `well`
    (a `WellProfile`, default wellB): with μs the break-away torque, the surface torque that
    sets the whole string turning; with μk the steady rotation torque, the same at every
    speed (Coulomb friction). None where the survey does not reach `length` or the string is
    no longer than its BHA."""
    from drillpinn.sim.grid import build_grid
    from drillpinn.sim.params import StringParams
    from drillpinn.sim.well import wellB

    well = wellB() if well is None else well
    params = StringParams()
    if not params.bha.length < length <= well.max_depth:
        return None
    grid = build_grid(params, float(length), well)
    return float(mu * np.sum(grid.fs_unit * grid.dx))


def breakaway_torque(length: float, mu_s: float, well=None) -> float | None:
    """`friction_torque` with the static coefficient μs."""
    return friction_torque(length, mu_s, well)


def _no_torque(length: float, well) -> str:
    """Why `friction_torque` gives no figure for `length` on `well`."""
    from drillpinn.sim.params import StringParams
    from drillpinn.sim.well import wellB

    well = wellB() if well is None else well
    if length > well.max_depth:
        return f"the survey {well.name} covers only 0–{well.max_depth:g} m"
    return f"the string is no longer than its {StringParams().bha.length:g}-m BHA"


def _torque_text(low: float, high: float, mark: bool = True) -> str:
    """`low` … `high` N m (one figure when equal), marked (`mark`) where beyond a top drive."""
    span = f"{high:.3g}" if np.isclose(low, high) else f"{low:.3g} … {high:.3g}"
    if mark and high > MAX_BREAKAWAY_TORQUE:
        return f"{span} N m (beyond the {MAX_BREAKAWAY_TORQUE:.0e} N m a top drive delivers)"
    return f"{span} N m"


def _torque_note(label: str, torques: tuple, why_none: str) -> str:
    """`label: <torques>`, or `label: none, why_none` where a torque is None."""
    if None in torques:
        return f"{label}: none, {why_none}"
    return f"{label}: {_torque_text(*torques)}"


# the model's friction is Coulomb's: no friction torque depends on the speed; only the
# linear damping of the wave equation grows with it
SPEED_FREE = "the speed sets no friction torque (Coulomb friction; only the damping grows with it)"


def _speed_note(who: str, steady: tuple, breakaway: tuple, why_none: str) -> str:
    """What a warned speed gives: no torque of its own, and the torques `who` takes at any."""
    if None in (*steady, *breakaway):
        return f"{SPEED_FREE}, and none is known here: {why_none}"
    beyond = (
        f" (beyond the {MAX_BREAKAWAY_TORQUE:.0e} N m a top drive delivers)"
        if max(*steady, *breakaway) > MAX_BREAKAWAY_TORQUE
        else ""
    )
    return (
        f"{SPEED_FREE}: {who} {_torque_text(*steady, mark=False)} to rotate at any speed, "
        f"{_torque_text(*breakaway, mark=False)} to break away{beyond}"
    )


def _range_warnings(checks) -> list[str]:
    """`implausible` of every (name, quantity, value, note), the warnings only, each followed
    by its note (the torque it gives)."""
    return [f"{w}; {note}" for name, q, v, note in checks if (w := implausible(name, q, v))]


def _torque_warning(name: str, length: float, mu_s: float, well) -> list[str]:
    torque = breakaway_torque(length, mu_s, well)
    if torque is None or torque <= MAX_BREAKAWAY_TORQUE:
        return []
    return [
        f"{name} give a break-away torque of {torque:.3g} N m, beyond the "
        f"{MAX_BREAKAWAY_TORQUE:.0e} N m a top drive delivers"
    ]


def check_well(length: float, mu_s: float, mu_k: float, rpm: float, well=None) -> list[str]:
    """Warnings for one well's inputs, named as `drillpinn simulate`'s options (`well`: its
    survey, a `WellProfile`, default wellB). A warned μ or L states the friction torque it
    gives; a warned RPM states that it gives none and the torques the string takes at any
    speed. A plausible μs and L whose break-away torque is beyond a top drive get a line of
    their own."""
    why = _no_torque(length, well)
    breakaway = (breakaway_torque(length, mu_s, well),) * 2
    steady = (friction_torque(length, mu_k, well),) * 2
    on = f"on --length {length:g}"
    checks = (
        (
            "--length",
            "length",
            length,
            _torque_note(f"break-away torque with --mu-s {mu_s:g}", breakaway, why),
        ),
        ("--mu-s", "mu", mu_s, _torque_note(f"break-away torque {on}", breakaway, why)),
        ("--mu-k", "mu", mu_k, _torque_note(f"steady rotation torque {on}", steady, why)),
        ("--rpm", "rpm", rpm, _speed_note(f"{on} the string takes", steady, breakaway, why)),
    )
    out = _range_warnings(checks)
    if any(implausible(n, q, v) for n, q, v, _ in checks[:2]):
        return out  # the break-away torque is in the μs or L warning already
    return out + _torque_warning(f"--mu-s {mu_s:g} and --length {length:g}", length, mu_s, well)


@dataclass(frozen=True)
class _Ranges:
    """`simulate.survey.drawn` as `sim.surveys` reads it (from the section's mapping)."""

    kickoff_m: list
    build_deg_per_30m: list
    final_inc_deg: list
    second_p: float
    drop_p: float
    tangent_m: list
    second_change_deg: list


def check_section(section: Mapping) -> list[str]:
    """Warnings for params.yaml's `simulate` section (its keys, as a mapping): the ends of the
    drawn L and μs ranges, the smallest and largest μk they give (μk = r·μs), the RPM, and in
    the field scenario the ends of its set-point range. A warned L or μs states the span of
    the drawn wells' break-away torques, a warned μk that of their steady rotation torques, a
    warned RPM that it gives none; a plausible range whose largest break-away torque is
    beyond a top drive gets a line of its own. With drawn surveys the torques are those of
    the steepest drawn shape (`sim.surveys.steepest_survey`), an upper bound."""
    from drillpinn.sim.surveys import steepest_survey
    from drillpinn.sim.well import resolve_well

    lengths = (section["length_min"], section["length_max"])
    mu_s = (section["mu_s_min"], section["mu_s_max"])
    mu_k = (section["ratio_min"] * mu_s[0], section["ratio_max"] * mu_s[1])
    survey = section.get("survey") or {"mode": "well"}
    try:
        if survey["mode"] == "drawn":  # every drawn well's torque is at most the steepest's
            well = steepest_survey(_Ranges(**survey["drawn"]), lengths[1])
        else:
            well = resolve_well(section["well"])
    except InputError:  # a bad survey is refused by the validate stage and the simulate stages
        well, why = None, f"simulate.well {section['well']!r} cannot be read"
        breakaway = steady = (None, None)
    else:
        why = _no_torque(lengths[1], well)
        breakaway = tuple(
            breakaway_torque(L, mu, well) for L, mu in zip(lengths, mu_s, strict=True)
        )
        steady = tuple(friction_torque(L, mu, well) for L, mu in zip(lengths, mu_k, strict=True))
    breakaway_note = _torque_note("break-away torques of the drawn wells", breakaway, why)
    steady_note = _torque_note("steady rotation torques of the drawn wells", steady, why)
    speed_note = _speed_note("the drawn wells take", steady, breakaway, why)
    field_rpm = section["field"]["rpm"] if section.get("scenario") == "field" else []
    checks = (
        ("simulate.length_min", "length", lengths[0], breakaway_note),
        ("simulate.length_max", "length", lengths[1], breakaway_note),
        ("simulate.mu_s_min", "mu", mu_s[0], breakaway_note),
        ("simulate.mu_s_max", "mu", mu_s[1], breakaway_note),
        ("smallest mu_k (ratio_min × mu_s_min)", "mu", mu_k[0], steady_note),
        ("largest mu_k (ratio_max × mu_s_max)", "mu", mu_k[1], steady_note),
        ("simulate.rpm", "rpm", section["rpm"], speed_note),
        *((f"simulate.field.rpm[{i}]", "rpm", v, speed_note) for i, v in enumerate(field_rpm)),
    )
    out = _range_warnings(checks)
    if well is None or any(implausible(n, q, v) for n, q, v, _ in checks[:4]):
        return out
    name = "simulate.mu_s_max and simulate.length_max"
    return out + _torque_warning(name, lengths[1], mu_s[1], well)
