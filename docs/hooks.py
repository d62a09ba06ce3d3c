"""mkdocs hooks: the generated pages (``docs/gen_pages.py``) join the build and its navigation.

The pages are made in memory at each build, never written into ``docs/``, so they cannot go
stale or be edited by hand.
"""

from __future__ import annotations

import importlib.util
import logging
import re
from pathlib import Path

from mkdocs.structure.files import File

LOG = logging.getLogger("mkdocs.hooks")


def _generator():
    spec = importlib.util.spec_from_file_location("gen_pages", Path(__file__).with_name("gen_pages.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


def on_config(config):
    """The generated sections go after the hand-written pages of ``mkdocs.yml``'s nav."""
    config["nav"] = [*config["nav"], *GEN.nav()]
    return config


def on_files(files, config):
    """Every generated page as a file of the build."""
    for path, text in GEN.pages().items():
        files.append(File.generated(config, path, content=text))
    return files


# The docstrings cross-reference in Sphinx's roles (:func:`x`); Markdown renders the role's name
# as text before the code span, so it goes.
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj):(?=<code>)")


def on_page_content(html, page, config, files):
    """The API pages without the roles' names."""
    return ROLE.sub("", html)
