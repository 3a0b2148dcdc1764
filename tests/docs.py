"""The README and the documentation pages as the tests read them: their code blocks, each marked
with what is done with it.

A shell or Python block is preceded by one marker (docs/development.md says why):

- ``<!-- example: ID -->``: a test runs it; the tests ask for it by ``example("ID")``;
- ``<!-- parsed: why -->``: too long for CI, so each command's own argument parser checks it;
- ``<!-- not run: why -->``: it needs what these machines lack (a Docker engine, a GPU, a camera).

``<!-- example-output: ID -->`` marks the answer an example shows, which its test compares.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
RUNNABLE = {"sh", "bash", "python"}
MARKER = re.compile(r"<!-- (example|example-output|parsed|not run): *(.*?) *-->")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```\n", re.MULTILINE | re.DOTALL)


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # where the fence opens, 1-based
    language: str
    text: str
    kind: str | None  # the marker's: example, example-output, parsed, not run; None unmarked
    note: str  # the example's ID, or why it is parsed or not run

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


def pages() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


def blocks_of(page: Path) -> list[Block]:
    text = page.read_text()
    found = []
    for fence in FENCE.finditer(text):
        before = text[: fence.start()].rstrip("\n").rsplit("\n", 1)[-1]
        marker = MARKER.fullmatch(before.strip())
        line = text.count("\n", 0, fence.start()) + 1
        kind, note = (marker.group(1), marker.group(2)) if marker else (None, "")
        found.append(Block(page, line, fence.group(1), fence.group(2), kind, note))
    return found


def all_blocks() -> list[Block]:
    return [block for page in pages() for block in blocks_of(page)]


def marked(kind: str, name: str) -> str:
    """The text of the block(s) marked ``kind: name``: one text, wherever it is shown."""
    texts = {b.text for b in all_blocks() if b.kind == kind and b.note == name}
    assert texts, f"no block is marked <!-- {kind}: {name} -->"
    assert len(texts) == 1, f"the copies of {kind} {name} differ: {texts}"
    return texts.pop()


def example(name: str) -> str:
    """The example ``name``, as the README and the docs show it (each copy the same)."""
    return marked("example", name)


def example_output(name: str) -> str:
    """The answer that the example ``name`` shows."""
    return marked("example-output", name)


def page(name: str) -> str:
    """A page's text: ``README`` or the name of a page in docs/ (``serving``)."""
    return (README if name == "README" else DOCS / f"{name}.md").read_text()


def section(text: str, heading: str) -> str:
    """From a heading (any level) to the next heading of the same or a higher level."""
    match = re.search(rf"^(#+) {re.escape(heading)}\n", text, re.MULTILINE)
    assert match, f"no heading {heading!r}"
    level = len(match.group(1))
    end = re.compile(rf"^#{{1,{level}}} ", re.MULTILINE).search(text, match.end())
    return text[match.start() : end.start() if end else None]


def every_page_text() -> str:
    return "\n".join(p.read_text() for p in pages())
