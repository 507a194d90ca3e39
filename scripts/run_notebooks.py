"""Run every notebook's code cells in order and store what they print as cell outputs.

Usage: python scripts/run_notebooks.py [notebooks/*.ipynb]. Jupyter is not needed: the
cells run in one namespace per notebook (as in tests/test_notebooks.py) and their stdout
is saved as a "stream" output, so the notebooks read well where they are not executed.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")


def run(path: Path) -> None:
    notebook = json.loads(path.read_text(encoding="utf-8"))
    namespace: dict = {"__name__": "__notebook__"}
    count = 0
    for cell in notebook["cells"]:
        if cell["cell_type"] != "code":
            continue
        count += 1
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            exec(compile("".join(cell["source"]), path.name, "exec"), namespace)
        cell["execution_count"] = count
        text = buffer.getvalue()
        cell["outputs"] = (
            [{"name": "stdout", "output_type": "stream", "text": text.splitlines(keepends=True)}]
            if text
            else []
        )
    path.write_text(json.dumps(notebook, indent=1) + "\n", encoding="utf-8")
    print(f"ran {path} ({count} code cells)")


if __name__ == "__main__":
    paths = [Path(p) for p in sys.argv[1:]] or sorted(Path("notebooks").glob("*.ipynb"))
    for notebook in paths:
        run(notebook)
