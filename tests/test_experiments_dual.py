"""E3 (Table 6) and the overlapping workspace (§3.2)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bpfps.errors import OptionError
from bpfps.experiments.table6 import _verdict, _words, format_table6, run_table6, table6_options
from bpfps.experiments.workspace import overlap, reachable


def test_workspace_closed_form_reaches_every_flange_position_forward_kinematics_gives(dual_arm):
    model, data = dual_arm.model, dual_arm.model.createData()
    main = dual_arm.group("main")
    base = np.array(model.jointPlacements[main.joint_ids[0]].translation)
    rng = np.random.default_rng(0)
    flanges = {"main": [], "slave": []}
    for _ in range(500):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.framesForwardKinematics(model, data, q)
        for arm in flanges:
            flanges[arm].append(data.oMf[model.getFrameId(f"{arm}_flange")].translation.copy())
    assert reachable(np.array(flanges["main"]), base, main.lower, main.upper).all()
    mirrored = np.array(flanges["slave"]) * np.array([1.0, -1.0, 1.0])
    assert reachable(mirrored, base, main.lower, main.upper).all()
    far = base + np.array([[1.2, 0.0, 0.0], [0.0, 0.0, -1.3], [0.7, 0.7, 0.7]])
    assert not reachable(far, base, main.lower, main.upper).any()


def test_overlap_volume_is_reproducible_and_its_error_shrinks_with_samples():
    a = overlap(20_000, seed=3)
    b = overlap(20_000, seed=3)
    assert a.volume_m3 == b.volume_m3 and a.volume_m3 > 0.1
    big = overlap(160_000, seed=4)
    assert big.standard_error_m3 < a.standard_error_m3 / 2.5
    assert abs(big.volume_m3 - a.volume_m3) < 4 * a.standard_error_m3
    assert big.volume_m3 < min(big.main_volume_m3, big.slave_volume_m3)
    # the two arms mirror each other: the same volume within the sampling error
    assert abs(big.main_volume_m3 - big.slave_volume_m3) < 0.05


def test_table6_runs_every_planner_and_prints_the_papers_columns():
    result = run_table6("paper-table5", "default", runs=2, progress=False)
    text = format_table6(result)
    for planner in ("G-RRT", "VT-RRT", "GBI-RRT", "BPFPS-RRT", "RRT-Connect"):
        assert f"| {planner} | main |" in text
    assert "2.08 / 1.25 / 20/20" in text  # the paper's BPFPS-RRT, main arm
    summary = result.summary()
    assert summary["BPFPS-RRT"]["main_successes"] == 2
    assert summary["BPFPS-RRT"]["job_s"]["median"] > 0


def test_table6_options_raise_OptionError_for_an_unknown_configuration():
    with pytest.raises(OptionError, match="config"):
        table6_options("BPFPS-RRT", "fast")  # type: ignore[arg-type]


def test_table6_claims_an_equal_figure_does_not_reproduce_a_paper_reduction():
    # equal paths (both planners found the same one) are no reduction, whatever the sign
    assert _words(0.0) == "unchanged"
    assert _verdict(0.0, 19.4) == "does not reproduce"
    assert _verdict(-0.0, -5.0) == "does not reproduce"
    assert _verdict(0.01, 0.0) == "reproduces"
    assert _verdict(12.0, 19.4) == "reproduces in sign"
    assert _verdict(-3.0, 19.4) == "does not reproduce"
    assert _words(-3.0) == "increased by 3.0 %"
