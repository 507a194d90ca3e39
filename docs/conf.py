"""Sphinx configuration of the bpfps site (``make docs`` → ``docs/_build/html``).

Sphinx with autodoc + napoleon (the docstrings are Google style: ``Args:``, ``Raises:``)
and autosummary for the reference, MyST for the Markdown guides, and myst-nb to execute
the notebooks as tutorials at build time (their outputs are never committed). It builds
offline; warnings are errors (``-W`` in ``make docs`` and in the test that builds it).
"""

from __future__ import annotations

from importlib import metadata

project = "bpfps"
author = "the bpfps developers"
release = metadata.version("bpfps")
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.intersphinx",
    "myst_nb",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "api/generated/**/*.md"]
templates_path = ["_templates"]

# the reference: every public module, class and function, from the docstrings
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_class_signature = "separated"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True
intersphinx_mapping: dict = {}  # offline: no inventories fetched
add_module_names = False

# the guides (Markdown) and the tutorials (the notebooks, executed by the build)
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_in_temp = True  # the notebooks write their files to a temporary folder
nb_merge_streams = True
nb_output_stderr = "remove"  # progress bars; an error still fails the build

html_theme = "furo"
html_title = f"bpfps {release}"
html_static_path: list = []
napoleon_use_ivar = True  # attributes as fields of their class, not objects twice
suppress_warnings = ["myst.header"]  # the measured results start at H3 (as written)


def _title_results(app, docname: str, source: list[str]) -> None:
    """A measured result (``make results`` writes tables without a title) gets its path as
    its title, so that it shows in the table of contents."""
    if docname.startswith("results/") and not source[0].lstrip().startswith("# "):
        source[0] = f"# {docname.removeprefix('results/')}\n\n" + source[0]


def setup(app) -> None:
    app.connect("source-read", _title_results)
