"""Planner options: range checks carry the offending value; the ablation sets."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from bpfps.errors import OptionError
from bpfps.planner import (
    BPFPSOptions,
    GBIRRTOptions,
    GRRTOptions,
    RRTConnectOptions,
    VTRRTOptions,
    ablation_options,
    plan,
    table4_problem,
)

ALL_OPTIONS = [GRRTOptions, VTRRTOptions, GBIRRTOptions, RRTConnectOptions, BPFPSOptions]


@pytest.mark.parametrize("cls", [GRRTOptions, GBIRRTOptions, RRTConnectOptions, BPFPSOptions])
@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, math.inf])
def test_options_raise_option_error_if_step_not_positive_finite(cls, bad: float) -> None:
    with pytest.raises(OptionError) as info:
        cls(step_size=bad)
    assert info.value.name == "step_size"
    assert info.value.value is bad or (math.isnan(bad) and math.isnan(info.value.value))


@pytest.mark.parametrize("cls", [GRRTOptions, VTRRTOptions, GBIRRTOptions, BPFPSOptions])
@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan])
def test_options_raise_option_error_if_goal_probability_outside_unit_interval(
    cls, bad: float
) -> None:
    with pytest.raises(OptionError, match="goal_probability") as info:
        cls(goal_probability=bad)
    assert str(bad) in str(info.value)


@pytest.mark.parametrize("cls", ALL_OPTIONS)
def test_options_raise_option_error_if_max_iterations_zero(cls) -> None:
    with pytest.raises(OptionError, match="max_iterations = 0"):
        cls(max_iterations=0)


@pytest.mark.parametrize("cls", ALL_OPTIONS)
def test_options_raise_option_error_if_max_time_negative(cls) -> None:
    with pytest.raises(OptionError, match="max_time_s = -1"):
        cls(max_time_s=-1.0)


def test_vtrrt_options_raise_option_error_if_step_max_below_step_min() -> None:
    with pytest.raises(OptionError, match="step_max = 2"):
        VTRRTOptions(step_min=5.0, step_max=2.0)


def test_bpfps_options_raise_option_error_if_completeness_unknown() -> None:
    with pytest.raises(OptionError, match="'sometimes'"):
        BPFPSOptions(completeness="sometimes")  # type: ignore[arg-type]


def test_bpfps_options_raise_option_error_if_gain_negative() -> None:
    with pytest.raises(OptionError, match=r"attraction_gain = -1\.5"):
        BPFPSOptions(attraction_gain=-1.5)


def test_replace_rechecks_ranges() -> None:
    with pytest.raises(OptionError, match="step_size"):
        replace(BPFPSOptions(), step_size=-10.0)


def test_options_are_frozen() -> None:
    with pytest.raises(AttributeError):
        BPFPSOptions().step_size = 5.0  # type: ignore[misc]


def test_ablation_options_switch_one_part_at_a_time() -> None:
    sets = ablation_options()
    assert list(sets) == ["RRT-Connect (paper base)", "A", "A+B", "A+B+C", "A+B+C+D"]
    flags = [(o.goal_bias, o.angle_selection, o.potential_field, o.optimize) for o in sets.values()]
    assert flags == [
        (False, False, False, False),
        (True, False, False, False),
        (True, True, False, False),
        (True, True, True, False),
        (True, True, True, True),
    ]
    assert sets["A+B+C+D"] == BPFPSOptions()


def test_plan_raises_option_error_if_options_unknown() -> None:
    with pytest.raises(OptionError, match="dict"):
        plan(table4_problem(), {"step_size": 10.0}, 0)  # type: ignore[arg-type]
