"""The plausible ranges of simulate's inputs: their ends pass, a value beyond warns in one line."""

from __future__ import annotations

import pytest

from drillpinn.sim_plausibility import check_well, implausible


def test_the_range_ends_are_plausible():
    assert check_well(3000.0, 0.5, 0.3, 60.0) == []
    assert check_well(300.0, 1.0, 0.05, 5.0) == check_well(15000.0, 0.05, 0.05, 300.0) == []


def test_a_value_beyond_is_one_line_naming_value_and_range():
    message = implausible("--mu-s", "mu", 1e6)
    assert (
        message == "--mu-s 1e+06 is outside the plausible range 0.05 … 1 of a friction coefficient"
    )
    assert implausible("--rpm", "rpm", 4.9) is not None


def test_breakaway_torque_is_the_static_friction_integral_along_the_string():
    """μs·∫ g ρ A r_o sin θ dx: at L = 3000 m on wellB (vertical to 500 m, a linear build to 60°
    at 1600 m, then 60°), in closed form per section (pipe to 2770 m, the 230-m BHA below);
    it scales with μs, a plausible well is not warned, an absurd μs is, and a survey too short
    gives no figure."""
    import math

    from drillpinn.sim.params import BHAParams, MaterialParams, PipeParams
    from drillpinn.sim.well import WellProfile
    from drillpinn.sim_plausibility import breakaway_torque

    mat, pipe, bha = MaterialParams(), PipeParams(), BHAParams()
    build = 1100.0 / (math.pi / 3) * (1 - math.cos(math.pi / 3))  # ∫ sin θ over the build
    sin60 = math.sin(math.pi / 3)
    per_m = mat.gravity * mat.density  # × A r_o sin θ
    exact = per_m * pipe.area * pipe.outer_radius * (build + (2770.0 - 1600.0) * sin60)
    exact += per_m * bha.area * bha.outer_radius * 230.0 * sin60
    assert breakaway_torque(3000.0, 1.0) == pytest.approx(exact, rel=0.01)
    assert breakaway_torque(3000.0, 0.5) == pytest.approx(0.5 * breakaway_torque(3000.0, 1.0))
    assert check_well(3000.0, 0.5, 0.3, 60.0) == []
    (warning,) = check_well(3000.0, 50.0, 0.3, 60.0)
    assert warning.startswith("--mu-s 50 is outside")
    assert "; break-away torque on --length 3000: 3." in warning
    short = WellProfile("short", (0.0, 1000.0), (0.0, 0.0))
    assert breakaway_torque(3000.0, 0.5, short) is None


DEEP = ((0.0, 1000.0, 20000.0), (0.0, 60.0, 60.0))  # a survey that reaches every warned length


def test_every_warned_value_states_the_torque_it_gives():
    """A warned μs or L names the break-away torque μs·Σ fs_unit·Δx, a warned μk the steady
    rotation torque μk·Σ fs_unit·Δx, a warned RPM that the speed sets neither (Coulomb
    friction) and both figures; the separate torque line is then not repeated (#19)."""
    from drillpinn.sim.well import WellProfile
    from drillpinn.sim_plausibility import breakaway_torque, friction_torque

    mu_s, mu_k = breakaway_torque(3000.0, 50.0), friction_torque(3000.0, 30.0)
    assert mu_k == pytest.approx(30.0 / 50.0 * mu_s)  # one integral, two coefficients
    warned = check_well(3000.0, 50.0, 30.0, 1e6)
    assert len(warned) == 3, warned
    assert warned[0].endswith(
        f"; break-away torque on --length 3000: {mu_s:.3g} N m (beyond the 2e+05 N m a top "
        "drive delivers)"
    )
    assert f"; steady rotation torque on --length 3000: {mu_k:.3g} N m" in warned[1]
    assert warned[2].startswith("--rpm 1e+06 is outside the plausible range 5 … 300")
    assert "the speed sets no friction torque (Coulomb friction" in warned[2]
    assert (
        f"takes {mu_k:.3g} N m to rotate at any speed, {mu_s:.3g} N m to break away" in (warned[2])
    )
    # an absurd speed alone still names the (plausible) torques of the string
    (rpm_only,) = check_well(3000.0, 0.5, 0.3, 1e6)
    assert f"{breakaway_torque(3000.0, 0.5):.3g} N m to break away" in rpm_only
    assert "beyond" not in rpm_only
    deep = WellProfile("deep", *DEEP)
    (length_only,) = check_well(20000.0, 0.5, 0.3, 60.0, deep)
    torque = breakaway_torque(20000.0, 0.5, deep)
    assert torque > 2e5 and length_only.startswith("--length 20000 is outside")
    assert f"break-away torque with --mu-s 0.5: {torque:.3g} N m (beyond" in length_only


def test_a_survey_too_short_for_a_figure_says_so():
    (warning,) = check_well(20000.0, 0.5, 0.3, 60.0)  # wellB ends at 4000 m
    assert warning.endswith(
        "break-away torque with --mu-s 0.5: none, the survey wellB covers only 0–4000 m"
    )
    (rpm,) = check_well(20000.0, 0.5, 0.3, 1e6)[1:]
    assert "and none is known here: the survey wellB covers only 0–4000 m" in rpm


def test_plausible_values_beyond_a_top_drive_get_their_own_line():
    from drillpinn.sim.well import WellProfile

    (warning,) = check_well(15000.0, 1.0, 0.3, 60.0, WellProfile("deep", *DEEP))
    assert warning.startswith("--mu-s 1 and --length 15000 give a break-away torque of 3.8")


def test_section_warnings_give_the_drawn_wells_torque_span(shrunk_mapping):
    """params.yaml's ranges: the span runs from the smallest μ on the shortest string to the
    largest on the longest (the integral grows with both)."""
    from drillpinn.sim_plausibility import breakaway_torque, check_section, friction_torque

    section = shrunk_mapping["simulate"]
    section["survey"]["mode"] = "well"  # on wellB, within its 4000 m
    section["length_min"], section["length_max"] = section["paper_length"]
    section["rpm"] = 1e6
    section["field"]["rpm"] = [30.0, 150.0]
    lo, hi = section["length_min"], section["length_max"]
    (rpm,) = check_section(section)
    steady = (
        friction_torque(lo, section["ratio_min"] * section["mu_s_min"]),
        friction_torque(hi, section["ratio_max"] * section["mu_s_max"]),
    )
    breakaway = (
        breakaway_torque(lo, section["mu_s_min"]),
        breakaway_torque(hi, section["mu_s_max"]),
    )
    assert rpm.startswith("simulate.rpm 1e+06 is outside")
    assert (
        f"the drawn wells take {steady[0]:.3g} … {steady[1]:.3g} N m to rotate at any speed, "
        f"{breakaway[0]:.3g} … {breakaway[1]:.3g} N m to break away"
    ) in rpm
    section["rpm"] = 60.0
    section["mu_s_min"] = 0.01
    mu_s, mu_k = check_section(section)
    low = breakaway_torque(lo, 0.01)
    assert mu_k.startswith("smallest mu_k (ratio_min × mu_s_min) 0.003 is outside")
    low_k = friction_torque(lo, section["ratio_min"] * 0.01)
    assert mu_k.endswith(
        f"; steady rotation torques of the drawn wells: {low_k:.3g} … {steady[1]:.3g} N m"
    )
    assert mu_s.startswith("simulate.mu_s_min 0.01 is outside the plausible range 0.05 … 1")
    assert mu_s.endswith(
        f"; break-away torques of the drawn wells: {low:.3g} … {breakaway[1]:.3g} N m"
    )
    section["well"] = "missing.csv"
    unread, _ = check_section(section)
    assert unread.endswith(
        "; break-away torques of the drawn wells: none, simulate.well 'missing.csv' cannot be read"
    )


def test_drawn_surveys_warn_with_their_steepest_shape(shrunk_mapping):
    """mode drawn: the torques are the steepest drawn shape's (an upper bound on every drawn
    well's), and a length beyond wellB still gets its figure."""
    from drillpinn.config import SurveyRanges
    from drillpinn.sim.surveys import steepest_survey
    from drillpinn.sim_plausibility import breakaway_torque, check_section

    section = shrunk_mapping["simulate"]
    section["survey"]["mode"] = "drawn"
    section["length_max"] = 6000.0
    section["rpm"] = 1e6
    (rpm,) = check_section(section)
    steep = steepest_survey(SurveyRanges(**section["survey"]["drawn"]), 6000.0)
    high = breakaway_torque(6000.0, section["mu_s_max"], steep)
    assert high > breakaway_torque(4000.0, section["mu_s_max"])  # longer and steeper than wellB
    assert f"… {high:.3g} N m to break away" in rpm
