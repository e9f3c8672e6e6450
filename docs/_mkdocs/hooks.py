"""MkDocs hooks for the API reference site (``mkdocs.yml``, ``hooks:``).

- The site's home page is the README: it is added as ``index.md``, with its links into
  ``docs/`` made relative to the site (``docs/planner.md`` → ``planner.md``), and the pages'
  links to it (``../README.md``) lead there; the front door stays one file, readable on GitHub
  and in the site alike.
- A generated value (``<!--v SECTION PATH-->0.628<!--/v-->``, ``benchmarks/report_render.py``)
  is shown as its number alone: a line that starts with ``<!--`` starts an HTML block in
  Markdown (in CommonMark's too), which would end the paragraph there and leave the rest of
  the line unrendered, and a value inside a code span would show its comments.

The sources are not changed. The other links beyond ``docs/`` (``benchmarks/README.md``, source
files) point outside the site; ``mkdocs.yml`` reports them at the ``info`` level
(``validation:``), and ``tests/test_docs.py`` checks that every one of them exists.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

README = "README.md"
INTO_DOCS = re.compile(r"(\]\(|<img src=\")docs/")
"""A Markdown link or image whose target is under ``docs/``."""
TO_README = re.compile(r"\]\(\.\./README\.md(?=[#)])")
"""A page's link to the README."""
GENERATED_VALUE = re.compile(r"<!--v [^>\n]*-->(.*?)<!--/v-->")
"""A generated value; group 1 is the number."""


def readme_for_site(text: str) -> str:
    """The README as the site's ``index.md``: links into ``docs/`` relative to the site."""
    return INTO_DOCS.sub(r"\1", text)


def on_files(files: Files, config: Any, **kwargs: Any) -> Files:
    if files.get_file_from_path("index.md") is None:
        readme = Path(config.config_file_path).parent / README
        content = readme_for_site(readme.read_text(encoding="utf-8"))
        files.append(File.generated(config, "index.md", content=content))
    return files


def on_page_markdown(markdown: str, page: Any, **kwargs: Any) -> str:
    markdown = GENERATED_VALUE.sub(r"\1", markdown)
    if page.file.src_uri == "index.md" or "/" in page.file.src_uri:
        return markdown
    return TO_README.sub("](index.md", markdown)
