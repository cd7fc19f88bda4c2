"""Sphinx configuration of the cohesive_rheology documentation.

Build: ``python -m sphinx -W -b html docs <out>`` (``pip install ".[docs]"``).

The API pages under ``api/`` are written here, at build time, from each public module's
``__all__`` (and the top-level names of ``cohesive_rheology``), so that a public name added to
the package appears in the reference without editing the docs.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

os.environ.setdefault("MPLBACKEND", "Agg")

import cohesive_rheology  # noqa: E402

project = "cohesive_rheology"
author = "the cohesive_rheology developers"
copyright = "2026, " + author
release = version = cohesive_rheology.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "source_links",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**/_*.md", "**.ipynb_checkpoints", "gallery/**/*.py", "gallery/**/*.ipynb",
                    "gallery/**/*.zip", "gallery/**/*.json", "gallery/**/*.md5",
                    "gallery/**/*.codeobj.json"]
templates_path = ["_templates"]

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autosummary_generate = True

# autosummary ends a summary at the first ". "; "Eq. (9)" and "Sec. II" are not sentence ends
import sphinx.ext.autosummary as _autosummary  # noqa: E402

_autosummary.WELL_KNOWN_ABBREVIATIONS = tuple(_autosummary.WELL_KNOWN_ABBREVIATIONS) + (
    " Eq.", " Eqs.", "(Eq.", "(Eqs.", " Sec.", "(Sec.", " Fig.", " Figs.", "(Fig.", " Ref.",
    " e.g.", " i.e.", " cf.", " vs.")
autodoc_default_options = {"members": False}
autodoc_typehints = "none"          # numpydoc writes the types from the docstrings
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
}
# the build must not depend on the network: no inventories are fetched
intersphinx_mapping = {}

html_theme = "pydata_sphinx_theme"
html_title = f"cohesive_rheology {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"index": [], "getting_started": []}
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_show_sourcelink = False

def _have(modname: str) -> bool:
    try:
        importlib.import_module(modname)
    except ImportError:
        return False
    return True


# an example that needs a module not yet in the package is left out of the gallery
_GALLERY_NEEDS = {"plot_07_numba_loop.py": "cohesive_rheology.jit"}
_GALLERY_SKIP = [f for f, m in _GALLERY_NEEDS.items() if not _have(m)]

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "ignore_pattern": "|".join([r"__init__\.py"] + [f.replace(".", r"\.") for f in _GALLERY_SKIP]),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "capture_repr": (),
    "matplotlib_animations": False,
    "reset_modules": ("matplotlib",),
}

# ----------------------------------------------------------------------------- API pages

#: (page, title, module, intro) -- one API page per public module; names from ``__all__``.
API_PAGES = [
    ("closures", "Closures", "cohesive_rheology",
     "The closures of Gu, Chialvo & Sundaresan (2014), re-exported at the top level: the "
     "blended public functions and one function per paper equation."),
    ("parameters", "Parameter sets", "cohesive_rheology.parameters",
     "Named parameter sets with per-value provenance (``cohesive_rheology.parameter_set``)."),
    ("units", "Units and SI wrappers", "cohesive_rheology.units",
     "Conversions between SI and the scaled variables, and closures with SI inputs."),
    ("provenance", "Provenance", "cohesive_rheology.provenance",
     "The code version recorded in generated data."),
    ("jit", "Closures for compiled loops", "cohesive_rheology.jit",
     "The closures as numba scalar functions for users' own ``@numba.njit`` code."),
    ("uncertainty", "Uncertainty", "cohesive_rheology.uncertainty",
     "Prediction bands from a parameter set's covariance."),
    ("dem", "DEM", "cohesive_rheology.dem",
     "The reference DEM: scenes, runs, results and replica pooling."),
    ("sweep", "Sweeps", "cohesive_rheology.sweep",
     "TOML sweep specifications, local and Dask runners, the resumable result store."),
    ("calibration", "Calibration", "cohesive_rheology.calibration",
     "lmfit models and the Appendix B fitting steps."),
    ("continuum", "Continuum solvers", "cohesive_rheology.continuum",
     "FiPy chute and plane-shear solvers that consume the closures."),
]

def _public_names(modname: str) -> list[str]:
    mod = importlib.import_module(modname)
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n, o in vars(mod).items() if not n.startswith("_")
                 and not inspect.ismodule(o) and n not in ("annotations",)]
    return sorted(dict.fromkeys(names), key=lambda n: (not n[0].isupper() or n.isupper(),
                                                          n.isupper(), n.lower()))


def _attr_doc(name: str, value) -> str:
    """``#:`` comment of a module-level constant, looked up in the package's modules."""
    from sphinx.pycode import ModuleAnalyzer

    for modname in sorted(m for m in sys.modules if m.startswith("cohesive_rheology")):
        mod = sys.modules[modname]
        if mod is None or getattr(mod, name, object()) is not value:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:
            continue
        if ("", name) in docs:
            return " ".join(line.strip() for line in docs[("", name)]).strip()
    return ""


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "data"


def _sections(modname: str, names: list[str], level: str = "-") -> list[str]:
    """autosummary tables (functions, classes) and data entries for ``modname.<names>``."""
    mod = importlib.import_module(modname)
    groups: dict[str, list[str]] = {"class": [], "function": [], "data": []}
    for n in names:
        obj = getattr(mod, n)
        if not inspect.ismodule(obj):
            groups[_kind(obj)].append(n)
    lines = [f".. currentmodule:: {modname}", ""]
    for kind, heading in (("function", "Functions"), ("class", "Classes"),
                          ("data", "Constants")):
        if not groups[kind]:
            continue
        lines += [heading, level * len(heading), ""]
        if kind == "data":
            for n in groups[kind]:
                value = getattr(mod, n)
                text = repr(value)
                doc = _attr_doc(n, value)
                lines += [f".. py:data:: {n}"]
                if len(text) <= 70:
                    lines += [f"   :value: {text}"]
                else:
                    lines += [f"   :type: {type(value).__name__}"]
                lines += [""]
                if doc:
                    lines += ["   " + doc, ""]
            continue
        lines += [".. autosummary::", "   :toctree: generated", "   :nosignatures:"]
        if kind == "class":
            lines.append("   :template: class.rst")
        lines += [""] + [f"   {n}" for n in groups[kind]] + [""]
    return lines


def _write_api_pages(app) -> None:
    outdir = DOCS / "api"
    outdir.mkdir(exist_ok=True)
    written = []
    for page, title, modname, intro in API_PAGES:
        try:
            mod = importlib.import_module(modname)
        except ImportError:
            continue
        names = _public_names(modname)
        lines = [title, "=" * len(title), "", f".. py:module:: {modname}", "", intro, ""]
        if modname == "cohesive_rheology":
            # the parameter names are documented on the parameters page (same path)
            params_mod = importlib.import_module("cohesive_rheology.parameters")
            names = [n for n in names if getattr(params_mod, n, None) is not getattr(mod, n)]
            lines += _sections(modname, names)
        else:
            # names re-exported at the top level are documented by that (shorter) path
            top = [n for n in names if getattr(cohesive_rheology, n, None) is getattr(mod, n)
                   and not inspect.ismodule(getattr(mod, n))
                   and not isinstance(getattr(mod, n), (int, float, str, tuple))]
            rest = [n for n in names if n not in top]
            if top:
                head = "Imported from ``cohesive_rheology``"
                lines += [head, "-" * len(head), ""]
                lines += _sections("cohesive_rheology", top, level="~")
                if rest:
                    head = f"In ``{modname}``"
                    lines += [head, "-" * len(head), ""]
                    lines += _sections(modname, rest, level="~")
            else:
                lines += _sections(modname, rest)
        text = "\n".join(lines)
        path = outdir / f"{page}.rst"
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(page)
    index = ["API reference", "=============", "",
             "Every public name, by the import path users write (internal module layout may "
             "change). The command line is documented on :doc:`cli`.", "",
             ".. toctree::", "   :maxdepth: 1", ""] + [f"   {p}" for p in written] + ["   cli", ""]
    text = "\n".join(index)
    path = outdir / "index.rst"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


_write_api_pages(None)

# ----------------------------------------------------------------------------- pages of others

#: top-level pages that a toctree of the site lists by name
_KNOWN_TOP = {"index", "getting_started", "closures", "parameters", "calibration",
              "running_at_scale", "cfd"}


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _write_page_hooks() -> None:
    """Snippets the guide includes (``guide/_*.md``, not pages themselves): the compiled-code
    part of "own solver" (``docs/cfd.md`` when it exists) and a toctree of any other top-level
    page, so that a page added to ``docs/`` is in the site (and no -W build fails on it)."""
    guide = DOCS / "guide"
    if (DOCS / "cfd.md").exists():
        compiled = ("The C header (`cohesive_rheology.get_include()`), the Fortran module, the "
                    "parameter vector, cells at rest, a py-pde client and the speed of each are "
                    "on {doc}`/cfd`.\n\n```{toctree}\n:hidden:\n\n/cfd\n```\n")
    else:
        compiled = ("A numba, C or Fortran interface to the same equations is planned "
                    "(`cohesive_rheology.jit`, a C header and a Fortran module); until it "
                    "lands, call the numpy API on whole fields as above.\n")
    _write_if_changed(guide / "_compiled.md", compiled)
    extra = sorted(p.stem for p in DOCS.glob("*.md")
                   if p.stem not in _KNOWN_TOP and not p.stem.startswith("_"))
    more = ""
    if extra:
        more = ("## More pages\n\n```{toctree}\n:maxdepth: 1\n\n"
                + "".join(f"/{s}\n" for s in extra) + "```\n")
    _write_if_changed(guide / "_more.md", more)
    reports = sorted(p.stem for p in (DOCS / "validation").glob("*.md")
                     if p.stem not in {"index", "dem", "lammps", "continuum"}
                     and not p.stem.startswith("_"))
    more = ("```{toctree}\n:maxdepth: 1\n\n" + "".join(f"{s}\n" for s in reports) + "```\n"
            if reports else "")
    _write_if_changed(DOCS / "validation" / "_more.md", more)


_write_page_hooks()


def setup(app):
    return {"parallel_read_safe": True}
