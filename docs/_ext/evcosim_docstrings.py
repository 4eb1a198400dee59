"""Sphinx extension: the project's plain-text docstring conventions as reStructuredText.

The docstrings are written to read well in ``help()`` and in an editor; three of
their conventions are not valid reStructuredText, and this hook rewrites them for
the manual only (the sources stay as they are):

* ``name : text`` lines (with indented continuation lines) describe fields and
  arguments; outside a NumPy-style section they become a bullet list with the
  name as code; inside one (``Parameters``, ``Attributes``, ...) where the text is
  a description rather than a type, the text moves to the description (before
  napoleon reads the section);
* a paragraph ending with ``:`` followed by an indented block (aligned equations,
  a call sequence) becomes a literal block, so the alignment is kept;
* ``|x|`` (an absolute value or a norm) is not a substitution reference: the bars
  are escaped outside code and math.

Equations meant to render are written as ``.. math::`` blocks and ``:math:`` roles
in the docstrings themselves; those are left untouched.
"""

from __future__ import annotations

import re

FIELD = re.compile(r"^([A-Za-z_][\w.]*(?:, [A-Za-z_][\w.]*)*) : (\S.*)$")
BAR = re.compile(r"(?<![\\|`])\|(?=[^\s|])([^|`\n]*?[^\s|\\])\|(?![|_])")
CODE = re.compile(r"(:\w+:`[^`]*`|``[^`]*``|`[^`]*`)")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_bars(line: str) -> str:
    parts = CODE.split(line)
    return "".join(p if i % 2 else BAR.sub(r"\\|\1\\|", p) for i, p in enumerate(parts))


def convert(lines: list[str]) -> list[str]:
    out: list[str] = []
    in_item = False          # inside a converted "name : text" item
    directive = None         # indent of an open ``.. directive::`` block (math, code)
    literal = None           # indent of an open literal block
    for i, line in enumerate(lines):
        blank = not line.strip()
        ind = _indent(line)
        if directive is not None:
            if blank or ind > directive:
                out.append(line)
                continue
            directive = None
        if literal is not None:
            if blank or ind > literal:
                out.append(line)
                continue
            literal = None
        if re.match(r"^\s*\.\. [\w:-]+::", line):
            directive = ind
            in_item = False
            out.append(line)
            continue
        m = FIELD.match(line)
        if m and ind == 0:
            if out and out[-1].strip() and not in_item:
                out.append("")
            out.append(f"* ``{m[1]}`` : {_escape_bars(m[2])}")
            in_item = True
            continue
        if in_item:
            if not blank and ind > 0:
                out.append("  " + _escape_bars(line.strip()))
                continue
            if not blank:
                out.append("")
            in_item = False
        # "text:" then a blank line and an indented block: a literal block
        nxt = next((ln for ln in lines[i + 1:] if ln.strip()), "")
        if (line.rstrip().endswith(":") and not line.rstrip().endswith("::") and i + 1 < len(lines)
                and not lines[i + 1].strip() and _indent(nxt) > ind):
            out.append(_escape_bars(line.rstrip()) + ":")
            literal = ind
            continue
        if line.rstrip().endswith("::"):
            literal = ind
            out.append(line)
            continue
        out.append(_escape_bars(line))
    return out


SECTIONS = {"parameters", "attributes", "returns", "yields", "raises", "other parameters", "arguments"}


def _is_type(text: str, continued: bool) -> bool:
    """A NumPy-style type ("ndarray, shape (n,)", "tuple of str") is short and
    followed by an indented description; anything else is a description."""
    return continued and len(text.replace(", ", ",").split()) <= 4 and not text.rstrip().endswith(".")


def sections_first(lines: list[str]) -> list[str]:
    out: list[str] = []
    section = None
    for i, line in enumerate(lines):
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip().lower() in SECTIONS and re.fullmatch(r"\s*-{3,}\s*", nxt):
            section = _indent(line)
            out.append(line)
            continue
        if section is not None and line.strip() and _indent(line) < section:
            section = None
        if section is not None and _indent(line) == section:
            m = FIELD.match(line.strip())
            if m:
                continued = bool(nxt.strip()) and _indent(nxt) > section
                if not _is_type(m[2], continued):
                    out += [" " * section + m[1], " " * (section + 4) + m[2]]
                    continue
            elif line.strip() and not re.fullmatch(r"-{3,}", line.strip()) and line.strip().lower() not in SECTIONS:
                # a header-like line that is no field ends the section
                if not FIELD.match(line.strip()) and not re.match(r"^[\w, .*]+$", line.strip()):
                    section = None
        out.append(line)
    return out


def before_napoleon(app, what, name, obj, options, lines):
    lines[:] = sections_first(lines)


def process(app, what, name, obj, options, lines):
    lines[:] = convert(lines)


def setup(app):
    app.connect("autodoc-process-docstring", before_napoleon, priority=400)
    app.connect("autodoc-process-docstring", process, priority=600)   # after napoleon
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
