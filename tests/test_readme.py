"""The README's Python examples run against the current package."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 2
    namespaces = []
    for block in blocks:
        namespace: dict = {}
        exec(compile(block, "README.md", "exec"), namespace)
        namespaces.append(namespace)
    # what the examples show: the arm plan and the point plan are solved and re-checked
    assert namespaces[0]["plan"].success and namespaces[0]["plan"].recheck.free
    assert namespaces[1]["result"].success


def test_readme_quick_start_claims_hold():
    from bpfps.scenario import load_scenario

    scenario = load_scenario("paper-table5")
    checker = scenario.scene.checker("main", fixed=scenario.full_configuration("start"))
    q, goal = scenario.starts["main"], scenario.goals["main"]
    assert checker.is_valid(q)
    assert not checker.certify_segment(q, goal).free
