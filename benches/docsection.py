"""Write one generated section of a shared Markdown file (docs/evaluation.md).

Each evaluation script owns the text between ``<!-- BEGIN name -->`` and
``<!-- END name -->``; the rest of the file is kept. A missing section is
appended.
"""

from __future__ import annotations

from pathlib import Path


def write_section(path: str | Path, name: str, text: str) -> None:
    p = Path(path)
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{text.rstrip()}\n{end}\n"
    old = p.read_text() if p.exists() else ""
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        _, tail = rest.split(end, 1)
        new = head + block + tail.lstrip("\n")
    else:
        new = (old.rstrip() + "\n\n" if old.strip() else "") + block
    p.write_text(new)
