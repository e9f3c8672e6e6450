"""Generated blocks of the docs equal what their renderer makes from the committed results.

A block in ``README.md`` or ``docs/*.md`` is written between

    <!-- generated from PATH -->
    ...
    <!-- end generated -->

and must hold exactly the text of ``PATH`` (a rendered Markdown file under
``benchmarks/results/``). Each rendered file is in turn checked against its renderer applied to
the committed JSON (:data:`RENDERERS`), so a hand edit of a number in either place fails here.
"""

from __future__ import annotations

import json
import re

import pytest
from scripts import ROOT, load_script

BLOCK = re.compile(
    r"<!-- generated from (?P<path>\S+) -->\n(?P<body>.*?)<!-- end generated -->", re.DOTALL
)

RENDERERS = {
    "benchmarks/results/peer_comparison.md": (
        "peer_comparison", "benchmarks/results/peer_comparison.json", "table"),
}  # fmt: skip
"""Rendered file → (research script, committed JSON, the script's function JSON → text)."""


def _docs() -> list:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _blocks() -> list[tuple[str, str, str]]:
    out = []
    for doc in _docs():
        for m in BLOCK.finditer(doc.read_text(encoding="utf-8")):
            out.append((doc.relative_to(ROOT).as_posix(), m["path"], m["body"]))
    return out


def test_there_are_generated_blocks():
    assert any(path in RENDERERS for _, path, _ in _blocks())


def _stale(text: str) -> list[str]:
    """The paths of ``text``'s blocks whose body is not their rendered file's text."""
    return [
        m["path"]
        for m in BLOCK.finditer(text)
        if m["body"].strip() != (ROOT / m["path"]).read_text(encoding="utf-8").strip()
    ]


@pytest.mark.parametrize("doc", [d.relative_to(ROOT).as_posix() for d in _docs()])
def test_blocks_equal_their_rendered_files(doc):
    assert _stale((ROOT / doc).read_text(encoding="utf-8")) == [], f"{doc}: edited by hand"


@pytest.mark.parametrize("path", sorted(RENDERERS))
def test_rendered_file_equals_its_renderer_on_the_json(path):
    script, data, function = RENDERERS[path]
    results = json.loads((ROOT / data).read_text(encoding="utf-8"))
    expected = getattr(load_script(script), function)(results)
    assert (ROOT / path).read_text(encoding="utf-8") == expected


def test_a_hand_edit_is_caught():
    doc, path, body = next(b for b in _blocks() if b[1] in RENDERERS)
    text = (ROOT / doc).read_text(encoding="utf-8")
    digit = re.search(r"\d\.\d\d", body)
    edited = (
        body[: digit.start()] + str((int(body[digit.start()]) + 1) % 10) + body[digit.start() + 1 :]
    )
    assert _stale(text.replace(body, edited, 1)) == [path]
