"""The README's Python examples run against the current package."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    """The blocks run one after the other in one session, as a reader would run them."""
    monkeypatch.chdir(tmp_path)  # the first block writes replay.html
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 4
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    # what the examples show
    assert namespace["dual"].success and namespace["dual"].replay.free
    assert namespace["straight"].first_contact.pair == ("main_link4_0", "sphere1")
    assert (tmp_path / "replay.html").stat().st_size > 500_000
    assert namespace["arm"].result.success and namespace["arm"].recheck.free
    assert namespace["goals"] and namespace["to_pose"].success
    assert namespace["checker"].group.name == "arm"  # the Panda's
    assert namespace["spheres"].collision_model.ngeoms == 59
    assert namespace["in_bin"].result.success
    assert namespace["result"].success


def test_readme_quick_start_claims_hold():
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    checker = scenario.scene.checker("main", fixed=scenario.full_configuration("start"))
    q, goal = scenario.starts["main"], scenario.goals["main"]
    assert checker.is_valid(q)
    assert not checker.certify_segment(q, goal).free
