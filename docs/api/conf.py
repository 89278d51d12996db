"""Sphinx configuration of pyfc's API reference (built in CI with warnings as errors:
sphinx-build -W -b html docs/api OUT, .ci/docs_check.sh). It documents the installed pyfc."""
import pyfc

project = "pyfc"
author = "pyfc contributors"
release = version = pyfc.__version__
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
# numpy.typing.ArrayLike by its name, not its expansion (the modules use postponed annotations)
autodoc_type_aliases = {"ArrayLike": "numpy.typing.ArrayLike", "ScenarioSource": "pyfc.ScenarioSource"}
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
exclude_patterns = ["_build"]
html_theme = "alabaster"
