"""Sphinx configuration of chromaseg's documentation site.

Built by ``scripts/build-docs`` (warnings are errors). The API reference is
generated from the numpydoc docstrings of the installed package; the user
guide's pictures are written by ``make_figures.py`` into ``_generated/``
before the build; the evaluation and benchmark tables are included from
``docs/*.md``.
"""

from __future__ import annotations

import chromaseg

project = "chromaseg"
author = "the chromaseg authors"
copyright = "2026, the chromaseg authors (MIT)"
release = chromaseg.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", ".gitignore"]

# numpydoc: the docstrings are the reference; no autosummary stubs per member.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autodoc_typehints = "none"
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}

# The included docs/*.md files start at level-2 headings and use GitHub's
# Markdown tables and HTML comments.
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

html_theme = "pydata_sphinx_theme"
html_title = f"chromaseg {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "icon_links": [],
}
html_static_path: list[str] = []


# --------------------------------------------------------------------------- docstring repairs
# The docstrings are written for `help()` first: plain-text maths such as
# |a| (absolute values), ``n``³ and wide simple tables. Three repairs make them valid
# reStructuredText without changing what `help()` shows; each docstring
# repaired is listed (not a warning) so that it can be fixed at its source.

import re  # noqa: E402

_RULE = re.compile(r"^(\s*)(=+)((\s+=+)+)\s*$")
# ``x``³: an inline literal must be followed by a space or punctuation.
_LITERAL = re.compile(r"``[^`]+``")
_AFTER_OK = set(" \t-.,:;!?\\/'\")]}>")


def _fix_literals(line: str) -> str:
    if line.count("``") % 2:  # a literal across lines: leave the line alone
        return line
    out, last = [], 0
    for m in _LITERAL.finditer(line):
        out.append(line[last:m.end()])
        if m.end() < len(line) and line[m.end()] not in _AFTER_OK:
            out.append("\\ ")
        last = m.end()
    return "".join(out) + line[last:]


_ABS = re.compile(r"(?<![\\|`\w])\|(?=[^\s|])([^|`\n]*?[^\s|\\])\|(?![|\w_])")
repaired: list[str] = []


def _gaps(rule: str) -> list[tuple[int, int]]:
    """Column gaps (start, end) of a simple-table rule line."""
    cols = [(m.start(), m.end()) for m in re.finditer(r"=+", rule)]
    return [(a[1], b[0]) for a, b in zip(cols, cols[1:])]


def _fix_tables(lines: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(lines):
        m = _RULE.match(lines[i])
        if not m:
            out.append(lines[i])
            i += 1
            continue
        # a simple table: top rule, header, header rule, rows, bottom rule
        rules = [i]
        j = i + 1
        while j < len(lines) and len(rules) < 3:
            if _RULE.match(lines[j]):
                rules.append(j)
            elif not lines[j].strip():
                break
            j += 1
        if len(rules) < 3:
            out.append(lines[i])
            i += 1
            continue
        block = lines[i: rules[2] + 1]
        gaps = _gaps(lines[i])
        bad = any(any(line[a:b].strip() for a, b in gaps if len(line) > a) for line in block if not _RULE.match(line))
        if bad:
            indent = m.group(1)
            out += [f"{indent}::", ""] + [f"{indent}    {line[len(indent):]}" for line in block]
        else:
            out += block
        i = rules[2] + 1
    return out


def _repair(app, what, name, obj, options, lines):  # type: ignore[no-untyped-def]
    before = list(lines)
    fixed = _fix_tables(list(lines))
    in_literal = False
    for k, line in enumerate(fixed):
        stripped = line.strip()
        if stripped.endswith("::"):
            in_literal = True
            continue
        if in_literal and stripped and not line.startswith((" ", "\t")):
            in_literal = False
        grid_row = stripped.startswith("+-") or (stripped.startswith("|") and stripped.endswith("|")
                                                 and stripped.count("|") > 2)
        if not in_literal and not grid_row:
            fixed[k] = _fix_literals(_ABS.sub(r"\\|\1\\|", line))
    if fixed != before:
        lines[:] = fixed
        repaired.append(name)


def _report(app, exception):  # type: ignore[no-untyped-def]
    if repaired:
        print(f"conf.py: docstring markup repaired for {len(repaired)} object(s): " + ", ".join(sorted(set(repaired))))


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("autodoc-process-docstring", _repair, priority=400)
    app.connect("build-finished", _report)
