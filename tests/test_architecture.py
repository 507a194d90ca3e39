"""The import rules of docs/architecture.md hold in the source."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "bpfps"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def _modules(package: str):
    root = SRC / package if (SRC / package).is_dir() else SRC
    files = root.rglob("*.py") if root != SRC else [SRC / f"{package}.py"]
    return sorted(files)


#: The exceptions to the layers: the kernel compiles the shortening stages, whose one
#: source is the planner's (geometry-free) optimize module, and BPFPS-RRT's search on the
#: planner's own compiled helpers (nearest node, parts B and C) and settings; planners
#: still import no geometry.
_ONE_SOURCE = {
    "collision/kernel_shorten.py": {"bpfps.planner.optimize"},
    "collision/kernel_grow.py": {
        "bpfps.planner._arraytree",
        "bpfps.planner._compiled",
        "bpfps.planner.core",
    },
}


@pytest.mark.parametrize(
    "package, forbidden",
    [
        (
            "planner",
            (
                "bpfps.model",
                "bpfps.scene",
                "bpfps.checker",
                "bpfps.viz",
                "matplotlib",
                "pinocchio",
                "coal",
            ),
        ),
        ("collision", ("bpfps.planner", "bpfps.viz", "bpfps.dualarm", "matplotlib")),
        ("dualarm", ("bpfps.viz",)),
        ("scene", ("bpfps.planner", "bpfps.viz")),
        ("trajectory", ("bpfps.scene", "bpfps.viz", "bpfps.planner")),
    ],
)
def test_layers_do_not_import_what_sits_above_them(package, forbidden):
    for path in _modules(package):
        bad = {n for n in _imports(path) if n.startswith(forbidden)} - _ONE_SOURCE.get(
            path.relative_to(SRC).as_posix(), set()
        )
        assert not bad, f"{path.relative_to(SRC)} imports {sorted(bad)}"


def test_nothing_but_the_cli_and_the_demo_imports_viz():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] in ("viz", "cli.py", "demo.py"):
            continue
        assert not {n for n in _imports(path) if n.startswith("bpfps.viz")}, rel


def _table() -> dict[str, set[str] | None]:
    """docs/architecture.md's table: module → the bpfps modules it may import (None:
    anything)."""
    import re

    text = (SRC.parents[1] / "docs" / "architecture.md").read_text(encoding="utf-8")
    rules: dict[str, set[str] | None] = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`"):
            continue
        modules = re.findall(r"`([a-z_.]+)`", cells[0])
        allowed_text = re.sub(r"\([^)]*\)", "", cells[2])  # notes in brackets
        allowed = (
            None
            if "anything" in allowed_text
            else {w for w in re.findall(r"[a-z_]+(?:\.[a-z_]+)*", allowed_text)}
        )
        for module in modules:
            rules[module] = allowed
    return rules


def _targets(path: Path) -> set[str]:
    """The bpfps modules a file imports (``from bpfps.collision import kernel`` names
    ``collision.kernel``), without the ``bpfps.`` prefix."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                package = SRC.parent.joinpath(*sub.split("."))
                is_module = package.is_dir() or package.with_suffix(".py").exists()
                names.add(sub if is_module else node.module)
    return {n[len("bpfps.") :] for n in names if n.startswith("bpfps.")}


def _module_files(module: str) -> list[Path]:
    path = SRC.joinpath(*module.split("."))
    if path.is_dir():
        return sorted(path.rglob("*.py"))
    return [path.with_suffix(".py")] if path.with_suffix(".py").exists() else []


#: The modules every module may import.
LEAVES = ("deferred", "errors", "files", "jit", "progress", "store")


def test_every_module_imports_only_what_the_architecture_table_allows():
    rules = _table()
    assert {"collision.kernel", "collision.tables", "planner", "dualarm", "checker"} <= set(rules)
    checked = 0
    for module, allowed in rules.items():
        if allowed is None:
            continue
        for path in _module_files(module):
            checked += 1
            for target in _targets(path):
                if target in LEAVES:
                    continue
                ok = (
                    target == module
                    or target.startswith(module + ".")
                    or any(target == a or target.startswith(a + ".") for a in allowed)
                    # a top-level package's own modules may import each other
                    or ("." not in module and target.split(".")[0] == module)
                )
                assert ok, f"{path.relative_to(SRC)} imports bpfps.{target}; allowed: {allowed}"
    assert checked > 20


def test_import_bpfps_gives_the_starting_names_lazily():
    """``import bpfps`` loads none of the heavy modules; each public name resolves to the
    object its module defines."""
    import subprocess
    import sys

    code = (
        "import sys, bpfps\n"
        "heavy = [m for m in ('pinocchio', 'numba', 'coal', 'bpfps.scene') if m in sys.modules]\n"
        "print(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    import importlib

    import bpfps

    for name in bpfps.__all__:
        value = getattr(bpfps, name)
        if name in bpfps._NAMES:
            assert value is getattr(importlib.import_module(bpfps._NAMES[name]), name)
    assert set(dir(bpfps)) >= set(bpfps.__all__)


def test_toppra_loads_without_the_splines_and_plots_it_imports_for_itself():
    """load_toppra defers scipy.interpolate, scipy.sparse and matplotlib.pyplot (about 1 s)
    and leaves no stand-in behind: later imports get the real modules, and toppra's own
    splines still work through the deferred names."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from bpfps.trajectory import load_toppra, parameterize\n"
        "load_toppra()\n"
        "heavy = ('scipy.interpolate', 'scipy.sparse', 'matplotlib.pyplot')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
        "t = parameterize(np.array([[0.0, 0.0], [1.0, 0.5]]), np.ones(2), np.ones(2))\n"
        "print(round(t.duration, 6) > 0)\n"
        "import toppra\n"
        "path = toppra.SplineInterpolator(np.linspace(0, 1, 4), np.arange(8.0).reshape(4, 2))\n"
        "print(np.allclose(path(1.0), [6.0, 7.0]))\n"
        "import matplotlib.pyplot as plt, scipy.interpolate as si, scipy.sparse as sp\n"
        "print(type(plt).__name__, type(si).__name__, hasattr(plt, 'figure'))\n"
        "print(type(sp).__name__, sp.csc_matrix(np.eye(2)).nnz)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:5] == ["[]", "True", "True", "module module True", "module 2"], (
        out.stdout
    )


def test_numba_starts_without_scipy_linalg_and_still_calls_blas():
    """bpfps.jit defers the scipy.linalg that numba imports to look for BLAS (0.15-0.3 s of
    every command): after it nothing of scipy.linalg is loaded, numba still believes BLAS is
    there, and a compiled ``np.dot``, ``@`` and ``np.linalg.solve`` (the IK descent's) run on
    the real BLAS and LAPACK (imported then)."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "import bpfps.jit\n"
        "print([m for m in sys.modules if m.startswith('scipy.linalg')])\n"
        "import numba, numba.np.arraymath as am\n"
        "print(am._HAVE_BLAS)\n"
        "f = numba.njit(lambda a, b: np.linalg.solve(a @ a.T + np.eye(2), np.dot(a, b)))\n"
        "a, b = np.arange(6.0).reshape(2, 3), np.ones(3)\n"
        "print(np.allclose(f(a, b), np.linalg.solve(a @ a.T + np.eye(2), a @ b)))\n"
        "import scipy.linalg.cython_blas as blas\n"
        "print(type(blas).__name__, hasattr(blas, '__pyx_capi__'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:4] == ["[]", "True", "True", "module True"], out.stdout


def test_deferred_imports_leave_nothing_behind_and_resolve_on_use():
    """A stand-in holds only while the block runs; a name taken from it imports the real
    module when called; a module already imported is not stood in for."""
    import sys

    from bpfps.deferred import DeferredModule, deferred_imports

    assert "json" in sys.modules or __import__("json")
    name = "xml.dom.minidom"
    was = sys.modules.pop(name, None)
    try:
        with deferred_imports({name: ("parseString",), "json": None}):
            stand_in = sys.modules[name]
            assert isinstance(stand_in, DeferredModule)
            assert not isinstance(sys.modules["json"], DeferredModule)
            parse = stand_in.parseString
        assert sys.modules.get(name) is not stand_in
        assert parse("<a><b/></a>").documentElement.tagName == "a"
        assert not isinstance(sys.modules[name], DeferredModule)
    finally:
        if was is not None:
            sys.modules[name] = was


def test_toppra_is_told_once_which_solvers_are_installed():
    """load_toppra keeps toppra's answer to "which QP solvers are installed" (it asked
    importlib on every algorithm it made): the same answer, no more lookups, and a
    parameterisation still runs."""
    import subprocess
    import sys

    code = (
        "import importlib.util, numpy as np\n"
        "import toppra.solverwrapper as w\n"
        "before = w.available_solvers(False)\n"
        "from bpfps.trajectory import load_toppra, parameterize\n"
        "load_toppra(); load_toppra()\n"
        "calls = []\n"
        "real = importlib.util.find_spec\n"
        "importlib.util.find_spec = lambda *a, **k: calls.append(a) or real(*a, **k)\n"
        "t = parameterize(np.array([[0.0, 0.0], [1.0, 0.5]]), np.ones(2), np.ones(2))\n"
        "print(w.available_solvers(False) == before, len(calls), t.duration > 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "0", "True"], out.stdout + out.stderr
