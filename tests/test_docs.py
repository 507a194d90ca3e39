"""The documentation site: it builds offline with warnings as errors, every public module
and name has a reference page, the tutorials (the notebooks, executed by the build) show
their figures and replay, the replay embedded in a page loads nothing from the network,
every internal link resolves, and the code examples in the pages run."""

from __future__ import annotations

import html
import importlib
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import bpfps

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    doctrees = tmp_path_factory.mktemp("doctrees")
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html"]
    proc = subprocess.run(
        [*command, "-d", str(doctrees), str(DOCS), str(out)],
        capture_output=True,
        text=True,
        timeout=1800,
        env={**os.environ, "PYDEVD_DISABLE_FILE_VALIDATION": "1"},
    )
    # Sphinx's own messages ("file:line: WARNING: ..."); the notebook kernels' log lines
    # (ipykernel, tornado) are theirs, and -W already turns any warning into a failure
    warnings = re.findall(r"^(?:\S+: )?(?:WARNING|ERROR|CRITICAL): .*$", proc.stderr, re.M)
    assert proc.returncode == 0 and not warnings, (warnings, proc.stderr[-3000:])
    return out


def _public_modules() -> list[str]:
    names = ["bpfps"]
    for info in pkgutil.walk_packages(bpfps.__path__, "bpfps."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def test_every_public_module_and_starting_name_has_a_reference_page(site):
    api = site / "api" / "generated"
    missing = [m for m in _public_modules() if not (api / f"{m}.html").exists()]
    assert not missing, missing
    for name in bpfps.__all__:
        if name in bpfps._NAMES:
            page = api / f"{bpfps._NAMES[name]}.{name}.html"
            if not page.exists():  # a name a package re-exports: documented where defined
                defined = getattr(bpfps, name).__module__
                page = api / f"{defined}.{name}.html"
            assert page.exists(), (name, page)
        else:
            assert (api / f"{importlib.import_module(f'bpfps.{name}').__name__}.html").exists()


def test_cross_references_link(site):
    page = (site / "api" / "generated" / "bpfps.planner.core.PlanResult.html").read_text()
    assert 'href="bpfps.planner.core.PlanStatus.html' in page


def test_the_tutorials_show_their_figures_and_the_replay(site):
    pages = {p.stem: p.read_text() for p in (site / "tutorials").glob("*.html")}
    assert set(pages) >= {
        "01_model_and_scene",
        "02_planners",
        "03_dual_arm_replay",
        "04_your_scene",
    }
    for name in ("02_planners", "03_dual_arm_replay", "04_your_scene"):
        assert "<img" in pages[name], name
    replay = pages["03_dual_arm_replay"]
    frames = re.findall(r'<iframe srcdoc="(.*?)"', replay, re.S)
    assert frames and "MeshCat" in html.unescape(frames[0])
    assert len(frames[0]) > 500_000


def test_the_embedded_replay_loads_nothing_from_the_network(site):
    for page in (site / "tutorials").glob("*.html"):
        for frame in re.findall(r'<iframe srcdoc="(.*?)"', page.read_text(), re.S):
            inner = html.unescape(frame)
            loads = re.findall(r'(?:src|href)\s*=\s*["\']?(https?:)?//', inner)
            loads += re.findall(r"url\(\s*['\"]?https?://", inner)
            loads += re.findall(r"import\s*\(?\s*['\"]https?://", inner)
            assert not loads, (page.name, loads[:3])


def test_every_internal_link_resolves(site):
    broken = []
    for page in site.rglob("*.html"):
        for target in re.findall(r'href="([^"#?]+)[^"]*"', page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("//"):
                continue
            if not (page.parent / html.unescape(target)).exists():
                broken.append((str(page.relative_to(site)), target))
    assert not broken, broken[:10]


def test_the_code_examples_in_the_pages_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = {}
    for page in sorted(DOCS.glob("*.md")):
        found = re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.S)
        if found:
            blocks[page.name] = found
    literal = re.search(r"::\n\n((?:    .*\n|\n)+)", bpfps.__doc__)
    blocks["bpfps.__doc__"] = [re.sub(r"^    ", "", literal.group(1), flags=re.M)]
    assert "profile.md" in blocks
    for name, code in blocks.items():
        namespace: dict = {}
        for block in code:
            exec(compile(block, name, "exec"), namespace)
