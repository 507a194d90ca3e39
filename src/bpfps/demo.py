"""`bpfps demo` (`make demo`): both arms of the paper's scene, planned, checked and recorded.

It plans ``paper-table5`` with BPFPS-RRT (both arms, prioritised: the slave against the
moving main arm), validates the executed motion by a fine replay of every pair, and writes
into ``out/demo``:

* ``plan.json`` -- the plan (schema ``bpfps.plan``), ``joints.png`` -- the paper's Figure 12;
* ``replay.html`` -- the motion, the trees and the raw and optimised flange paths, as one
  self-contained page that plays offline;
* ``no_planning.html`` -- both arms moving straight at once (the paper's Figure 10), with a
  marker where they first touch;
* ``summary.md`` -- the table printed at the end.
"""

from __future__ import annotations

from pathlib import Path

from bpfps.dualarm.command import options_for, run
from bpfps.dualarm.io import load_plan
from bpfps.dualarm.plan import straight_motion
from bpfps.dualarm.replay import replay
from bpfps.files import write_text_atomically


def run_demo(
    scenario_name: str = "paper-table5",
    seed: int = 0,
    out: str | Path = "out/demo",
    planner: str = "BPFPS-RRT",
) -> tuple[int, str]:
    """Plan, validate, record; return (exit status as ``bpfps plan``, the report)."""
    from bpfps import viz

    out = Path(out)
    status, summary = run(scenario_name, planner, "prioritised", seed, out)
    lines = [summary, ""]
    data, scenario, motion = load_plan(out / "plan.json")
    files = [out / "plan.json"]
    if motion is not None:
        files.append(out / "joints.png")
        recording = viz.export_html(viz.plan_drawing(data, scenario, motion), out / "replay.html")
        files.append(recording.path)
        lines.append(
            f"replay.html: {recording.bytes / 1e6:.2f} MB, {recording.frames} frames, "
            f"{recording.duration_s:.2f} s, fetches nothing ({len(recording.urls)} URLs)"
        )
    straight = straight_motion(
        scenario.scene, scenario.starts, scenario.goals, options_for(planner, "prioritised")
    )
    found = replay(straight)
    drawing = viz.motion_drawing(
        straight,
        f"bpfps: {scenario.name}, no planning",
        [f"{scenario.name}: no planning, both arms straight at once", found.summary()],
    )
    if found.first_contact is not None:
        contact = found.first_contact
        q = straight.configurations([contact.time_s])[0]
        drawing.markers.append(viz.contact_marker(scenario.scene, q, contact.pair))
    files.append(viz.export_html(drawing, out / "no_planning.html").path)
    write_text_atomically((out / "summary.md"), summary + "\n")
    files.append(out / "summary.md")
    lines += [
        "",
        "files: " + ", ".join(str(p) for p in files),
        f"open {out / 'replay.html'} in a browser (it plays offline, no server), or serve it "
        f"live on meshcat (127.0.0.1 only): bpfps replay {out / 'plan.json'} --live",
    ]
    return status, "\n".join(lines)
