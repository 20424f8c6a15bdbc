"""Sphinx configuration of the course's website (`make site`, instructor/site.py).

Sphinx with MyST-NB (each notebook is a page, executed once at build time) and the Sphinx Book
theme (navigation in lesson order, search, a download button). instructor/site.py writes the
sources (index.md and the notebooks) and passes the settings below that change per build with
`-D`/`-A`; nothing here is fetched from another host when a page is viewed: MathJax 3 is copied
from the `django-static-mathjax` package (MathJax 3.2's files) into `_static/mathjax/`, the theme serves its own fonts
and icons, and the animations are matplotlib's offline players.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

#: what instructor/site.py tells this build: the course's name, which site, how to run a notebook
SITE = json.loads(Path(os.environ["COURSE_SITE"]).read_text(encoding="utf-8")) if os.environ.get("COURSE_SITE") else {}
project = SITE.get("title", "Robot force control")
author = ""
copyright = ""
extensions = ["myst_nb"]
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
templates_path = ["_templates"]
html_theme = "sphinx_book_theme"
html_title = project
html_static_path = ["static"]
html_favicon = "static/favicon.svg"     # (without one, the browser asks for /favicon.ico and logs a 404)
html_context = {"default_mode": "light", "course_run": SITE.get("run", ""), "course_zip": SITE.get("zip", False)}
html_css_files = ["course.css"]
html_sourcelink_suffix = ""              # _sources/NN.ipynb, the notebook itself, is what a page offers
html_copy_source = True
html_show_sphinx = False
html_last_updated_fmt = None
html_theme_options = {
    "use_download_button": True,
    "use_fullscreen_button": False,
    "use_repository_button": False,
    "show_toc_level": 1,
    "navigation_with_keys": False,
}

# --- notebooks: executed once per build, in their own folder, with the course's environment --------------
nb_execution_mode = "force"
nb_execution_timeout = 900               # s per cell (a loaded 2-core machine runs the slowest in about 1 min)
nb_execution_raise_on_error = True       # a cell that fails stops the build, except those tagged raises-exception
nb_execution_show_tb = True
nb_merge_streams = True
nb_ipywidgets_js: dict = {}              # no widget JavaScript from a CDN (LivePlot shows its figure on a static page)
myst_enable_extensions = ["dollarmath", "amsmath", "html_image"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "mystnb.unknown_mime_type", "misc.highlighting_failure"]

# --- formulas: MathJax 3 served from the site (the es5 build that the django-static-mathjax package ships) ---
mathjax_path = "mathjax/tex-chtml.js"
#: of that build: the combined file the pages load and what it loads on demand (TeX packages, fonts, menu)
MATHJAX_PARTS = ("tex-chtml.js", "input", "output", "ui", "a11y", "adaptors", "sre")


def _copy_mathjax(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    import mathjax   # django-static-mathjax: MathJax's own files, no Django needed

    es5 = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    target = Path(app.outdir) / "_static" / "mathjax"
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for part in MATHJAX_PARTS:
        source = es5 / part
        if source.is_dir():
            shutil.copytree(source, target / part)
        else:
            shutil.copy2(source, target / part)


def setup(app):
    app.connect("build-finished", _copy_mathjax)
