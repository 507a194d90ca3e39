"""The command line: every documented command runs and prints or writes what it says."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from bpfps.cli import build_parser, main


def test_demo_plans_both_arms_validates_and_records(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for name in ("plan.json", "joints.png", "replay.html", "no_planning.html", "summary.md"):
        assert (out / name).stat().st_size > 0, name
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert plan["solved"] and plan["validation"]["free"]
    assert plan["no_planning"]["first_contact"] is not None
    assert "| main | solved |" in text and "| slave | solved |" in text
    assert "no planning (both arms straight at once): COLLIDES" in text
    assert f"bpfps replay {out / 'plan.json'} --live" in text
    assert "fetches nothing (0 URLs)" in text


def test_bench_checks_prints_a_row_per_query_and_group(capsys):
    assert main(["bench", "checks", "--samples", "3", "--repeat", "2"]) == 0
    out = capsys.readouterr().out
    for group in ("main", "both"):
        for backend in ("kernel", "coal"):
            for row in (
                f"| is_valid | {group}, {backend} |",
                f"| clearance | {group}, {backend} |",
                f"certified 0.1 rad segment, free space | {group}, {backend}",
            ):
                assert row in out


def test_bench_table4_writes_tables_and_figures(tmp_path, capsys):
    out_dir = tmp_path / "t4"
    assert main(["bench", "table4", "--runs", "2", "--out", str(out_dir), "--quiet"]) == 0
    assert "A+B+C+D" in capsys.readouterr().out
    names = {p.name for p in out_dir.iterdir()}
    assert {
        "table4.json",
        "table4_runs.csv",
        "table4.md",
        "table4_boxplots.png",
        "table4_trees.png",
    } <= names
    data = json.loads((out_dir / "table4.json").read_text())
    assert data["runs"] == 2 and len(data["records"]["A+B+C+D"]) == 2


def test_bench_repulsion_sweep_runs(capsys):
    assert main(["bench", "repulsion-sweep", "--runs", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| paper field |" in out and "RRT-Connect (Kuffner) + D" in out


def test_cli_bench_raises_SystemExit_if_runs_is_not_positive(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "table4", "--runs", "0"])
    assert "--runs: expected an integer >= 1, got 0" in capsys.readouterr().err


def test_plan_writes_plan_json_and_joints_png_and_exits_0(tmp_path, capsys):
    import json

    from bpfps.dualarm.io import load_plan

    out = tmp_path / "plan"
    assert main(["plan", "paper-table5", "--seed", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "solved" in text and "replay: free" in text and "no planning" in text
    assert {p.name for p in out.iterdir()} == {"plan.json", "joints.png"}
    data = json.loads((out / "plan.json").read_text())
    assert data["schema"] == "bpfps.plan" and data["version"] == 2 and data["solved"]
    assert data["validation"]["free"] and data["no_planning"]["first_contact"]["time_s"] > 0
    assert len(data["sampled"]["times_s"]) == len(data["sampled"]["main_rad"])
    _, scenario, motion = load_plan(out / "plan.json")
    assert (
        scenario.name == "paper-table5"
        and abs(motion.duration - data["figures"]["duration_s"]) < 1e-9
    )
    # a version-1 file (a plan, no task: what bpfps wrote before tasks) still reads
    old = tmp_path / "old.json"
    old.write_text(json.dumps({**data, "version": 1}))
    _, _, again = load_plan(old)
    assert again.duration == motion.duration


def test_plan_of_a_scenario_with_one_arm_to_move_plans_that_arm(tmp_path, capsys):
    import json

    out = tmp_path / "x"
    assert main(["plan", "slave-reaching-across", "--out", str(out)]) == 0
    data = json.loads((out / "plan.json").read_text())
    assert data["mode"] == "single" and set(data["arms"]) == {"main"}
    assert data["validation"]["free"]


def test_plan_of_another_robots_group_takes_that_groups_step_rule(tmp_path, capsys):
    # Baxter's 14 joints: the CLI planned them at the six-joint arm's 3 rad adaptive step
    # (the shipped bookshelf hit its 5 s cap at seed 0), not at what plan_arm gives 14 joints
    from bpfps.dualarm.command import options_for
    from bpfps.jointspace import default_step

    for planner in ("BPFPS-RRT", "RRT-Connect"):
        main_options = options_for(planner, "prioritised", joints=14).main
        assert main_options.step_size == default_step(14)[0] != default_step(6)[0]
    out = tmp_path / "bx"
    assert main(["plan", "baxter-spheres-bookshelf", "--out", str(out)]) == 0
    data = json.loads((out / "plan.json").read_text())
    assert data["mode"] == "single" and set(data["arms"]) == {"both_arms"}
    assert data["validation"]["free"]


def test_plan_exits_2_for_a_scenario_without_a_goal(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[groups.main]\nstart_deg = [0, 0, 0, 0, 0, 0]\n')
    assert main(["plan", str(path), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "no start and goal for 'main'" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_plan_exits_2_for_an_unknown_planner_or_a_negative_seed(tmp_path, capsys):
    assert main(["plan", "paper-table5", "--planner", "PRM", "--out", str(tmp_path / "x")]) == 2
    assert "unknown planner 'PRM'" in capsys.readouterr().err
    assert main(["plan", "paper-table5", "--seed", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "seed" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_plan_exits_2_for_a_goal_in_collision(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    from importlib import resources

    text = (resources.files("bpfps") / "scenarios" / "paper-table5.toml").read_text()
    # a sphere where the main arm's goal puts its forearm
    text += (
        '\n[[obstacles]]\nname = "in_the_way"\n'
        "sphere = { centre = [0.314, 0.398, 0.342], radius = 0.05 }\n"
    )
    scenario.write_text(text)
    assert main(["plan", str(scenario), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "goal of both arms is in collision" in err and "in_the_way" in err
    assert not (tmp_path / "x").exists()


def test_plan_exits_3_when_no_plan_is_found_within_the_caps(tmp_path, capsys, monkeypatch):
    from dataclasses import replace

    from bpfps.dualarm import command

    def hopeless(planner, mode, max_time_s=5.0, joints=None):
        o = command.DualArmOptions(mode=mode)
        tiny = replace(
            command.joint_space_planners()["BPFPS-RRT"], max_iterations=1, max_time_s=0.01
        )
        # the slave gets no time at all: one iteration can be enough for a lucky draw
        return replace(o, main=tiny, slave=replace(tiny, max_time_s=1e-9))

    monkeypatch.setattr(command, "options_for", hopeless)
    assert main(["plan", "arms-swap-sides", "--out", str(tmp_path / "x")]) == 3
    err = capsys.readouterr().err
    assert "not planned" in err
    assert (tmp_path / "x" / "plan.json").exists()  # the failure is recorded


def test_robot_reports_what_loaded_what_is_checked_and_plans(capsys, tmp_path):
    """``bpfps robot``: so100 (no SRDF) gets MoveIt's rules, most of its box is free, and the
    test plans solve and pass the re-check (exit 0); a robot whose every state is in
    self-contact says so and exits 3; bad input exits 2 with one line."""
    assert main(["robot", "so100", "--convex", "--plans", "2"]) == 0
    out = capsys.readouterr().out
    assert "MoveIt's rules" in out and "adjacent 4" in out
    assert "2 solved" in out and "0 failing" in out
    free = float(out.split("free share of 1000 seeded random states: ")[1].split(" %")[0])
    assert free > 50.0
    urdf = tmp_path / "fold.urdf"  # two boxes that overlap whatever the joint does
    urdf.write_text(
        "<robot name='fold'><link name='a'><collision><geometry><box size='0.2 0.2 0.2'/>"
        "</geometry></collision></link><link name='b'/><link name='c'><collision><geometry>"
        "<box size='0.2 0.2 0.2'/></geometry></collision></link>"
        "<joint name='j1' type='revolute'><parent link='a'/><child link='b'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "<joint name='j2' type='revolute'><parent link='b'/><child link='c'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
        "</robot>"
    )
    srdf = tmp_path / "fold.srdf"  # a disable list that leaves the overlapping pair in
    srdf.write_text("<robot name='fold'><disable_collisions link1='a' link2='b' /></robot>")
    assert main(["robot", str(urdf), "--srdf", str(srdf)]) == 3
    out = capsys.readouterr().out
    assert "free share of 1000 seeded random states: 0.0 %" in out
    assert "almost nothing is free" in out
    assert main(["robot", "no-such-robot"]) == 2
    assert "no-such-robot" in capsys.readouterr().err
    assert main(["robot", "so100", "--srdf", "x.srdf"]) == 2
    assert "srdf" in capsys.readouterr().err


def _curves(seed: int, sizes=(6, 6)):
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, 10.1, 1011)
    panels = []
    for label, size in zip(("main arm, deg", "slave arm, deg"), sizes, strict=True):
        q = np.cumsum(rng.normal(size=(times.size, size)), axis=0) * 3.0
        panels.append((label, [f"θ{k + 1}" for k in range(size)], q))
    return times, panels


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)))


def test_a_prepared_figure_filled_in_is_the_image_a_new_figure_draws():
    from bpfps.figures import figure_png, layout_of, prepared_figure

    times, panels = _curves(0)
    title = "paper-table5: prioritised"
    layout = layout_of(panels, title)
    filled = figure_png(times, panels, title, (layout, prepared_figure(layout)))
    new = figure_png(times, panels, title)
    assert filled[:8] == b"\x89PNG\r\n\x1a\n"
    np.testing.assert_array_equal(_pixels(filled), _pixels(new))
    # a figure of another layout (three joints in a panel, another title) is drawn anew
    other_times, other = _curves(1, (6, 3))
    drawn = figure_png(other_times, other, "another", (layout, prepared_figure(layout)))
    new = figure_png(other_times, other, "another")
    np.testing.assert_array_equal(_pixels(drawn), _pixels(new))


def test_the_painter_child_draws_what_it_was_sent():
    from bpfps.figures import Painter, figure_png, layout_of

    times, panels = _curves(2)
    painter = Painter.start()
    assert painter is not None
    try:
        painter.prepare(layout_of(panels, "title"))
        painter.submit(times, panels, "title")
        prepared = painter.png()
        painter.submit(times, panels, "not the prepared title")
        new = painter.png()
    finally:
        painter.close()
    np.testing.assert_array_equal(_pixels(prepared), _pixels(figure_png(times, panels, "title")))
    expected = figure_png(times, panels, "not the prepared title")
    np.testing.assert_array_equal(_pixels(new), _pixels(expected))
