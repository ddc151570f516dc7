"""A griffe extension that turns aik_pin's Sphinx-flavoured docstrings into Markdown.

mkdocstrings reads the docstrings as Markdown with Google-style sections. aik_pin writes
cross-references as Sphinx roles (``:class:`~aik_pin.sim.tracker.Tracker```), formulas as
``.. math::`` and literal blocks after ``::``. This extension rewrites, before the
docstrings are parsed:

- each role into an optional cross-reference (mkdocs-autorefs' ``<autoref identifier=...
  optional>`` element, the one its handlers write for signatures): a link where the target
  is rendered on the site, else plain code, and no warning either way;
- ``.. math::`` and ``.. code-block:: LANG`` into fenced blocks, and a paragraph ending in
  ``::`` into the paragraph and a fenced block of the indented lines that follow;
- a list that follows a line of text directly gets the blank line Markdown needs;
- ``A, B: text`` in ``Args:`` and ``Attributes:`` as one entry per name, ``Raises (from
  X):`` as a ``Raises:`` section, doctest lines as a ``pycon`` block, and the ``#:``
  comment above an attribute as its docstring.

Used by ``mkdocs.yml`` (``plugins: mkdocstrings: handlers: python: options: extensions``).
"""

from __future__ import annotations

import re
import textwrap
from typing import Any

import griffe

ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`(?P<text>[^`]+)`")
TITLED = re.compile(r"^(?P<title>.+?)\s*<(?P<target>[^>]+)>$")
DIRECTIVE = re.compile(r"^(?P<indent>\s*)\.\. (?P<name>math|code-block)::\s*(?P<arg>.*)$")
LIST_ITEM = re.compile(r"^\s*(?:[-*+]|\d+\.)\s")
SECTION = re.compile(r"^(?P<indent>\s*)(?P<name>[A-Z][A-Za-z ]*):\s*$")
QUALIFIED = re.compile(
    r"^(?P<indent>\s*)(?P<name>Raises|Returns|Warns|Yields) \((?P<note>[^)]*)\):\s*$"
)
ENTRY = re.compile(r"^(?P<indent>\s+)(?P<name>[\w.]+): (?P<text>.*)$")
GROUPED = re.compile(r"^(?P<indent>\s+)(?P<names>\*{0,2}\w+(?:, \*{0,2}\w+)+): (?P<text>.*)$")


class SphinxRoles(griffe.Extension):
    """Rewrite every docstring of the loaded package (see the module docstring)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        index = _short_names(pkg)
        for obj in _walk(pkg):
            if obj.is_attribute and obj.docstring is None:
                obj.docstring = _comment_docstring(obj)
            if obj.docstring is not None:
                obj.docstring.value = to_markdown(obj.docstring.value, obj, index)


def _walk(obj: griffe.Object) -> list[griffe.Object]:
    found = [obj]
    for member in obj.members.values():
        if not member.is_alias:
            found.extend(_walk(member))  # type: ignore[arg-type]
    return found


def _comment_docstring(attr: griffe.Object) -> griffe.Docstring | None:
    """The ``#:`` comment lines right above an attribute (Sphinx's doc comments), if any."""
    if attr.lineno is None:
        return None
    try:
        lines = attr.module.lines
    except (AttributeError, OSError):
        return None
    found: list[str] = []
    i = attr.lineno - 2
    while i >= 0 and lines[i].lstrip().startswith("#:"):
        found.insert(0, lines[i].lstrip()[2:].removeprefix(" "))
        i -= 1
    if not found:
        return None
    return griffe.Docstring("\n".join(found), lineno=i + 2, parent=attr)


def _short_names(pkg: griffe.Module) -> dict[str, list[str]]:
    index: dict[str, list[str]] = {}
    for obj in _walk(pkg):
        index.setdefault(obj.name, []).append(obj.path)
    return index


def _canonical(obj: griffe.Object, path: str) -> str | None:
    try:
        found = obj.modules_collection.get_member(path)
    except (KeyError, ValueError, AttributeError):
        return None
    try:
        return str(found.final_target.path) if found.is_alias else str(found.path)
    except griffe.AliasResolutionError:
        return None


def resolve(target: str, obj: griffe.Object, index: dict[str, list[str]]) -> str:
    """The canonical path of ``target`` seen from ``obj``, or ``target`` if none is found."""
    if target.startswith("."):
        module = obj.module
        package = module if module.is_init_module else module.parent
        found: griffe.Object | griffe.Alias | None = package
        for name in target[1:].split("."):
            found = found.members.get(name) if found is not None else None
        return str(found.path) if found is not None and not found.is_alias else target
    head, _, rest = target.partition(".")
    if target.startswith(obj.package.name + ".") and (path := _canonical(obj, target)):
        return path
    try:
        base = obj.resolve(head)
    except griffe.NameResolutionError:
        base = None
    if base is not None:
        path = _canonical(obj, f"{base}.{rest}" if rest else base)
        if path:
            return path
    candidates = index.get(target.rsplit(".", 1)[-1], [])
    matching = [p for p in candidates if p.endswith("." + target)]
    if len(matching) == 1:
        return matching[0]
    return target


def _role(match: re.Match[str], obj: griffe.Object, index: dict[str, list[str]]) -> str:
    text = match["text"]
    if titled := TITLED.match(text):
        title, target = titled["title"], titled["target"]
    else:
        short = text.startswith("~")
        target = text.lstrip("~")
        title = target.rsplit(".", 1)[-1] if short else target
    identifier = resolve(target, obj, index)
    return f'<autoref identifier="{identifier}" optional><code>{title}</code></autoref>'


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _block(lines: list[str], start: int, base: int = 0) -> tuple[list[str], int]:
    """The lines from ``start`` on indented deeper than ``base`` (blank lines inside kept),
    and where they end."""
    end = start
    while end < len(lines) and (not lines[end].strip() or _indent(lines[end]) > base):
        end += 1
    while end > start and not lines[end - 1].strip():
        end -= 1
    return lines[start:end], end


def _fence(indent: str, language: str, body: list[str]) -> list[str]:
    code = textwrap.dedent("\n".join(body)).splitlines()
    return ["", f"{indent}```{language}", *(indent + line for line in code), f"{indent}```", ""]


def _split_grouped(lines: list[str]) -> list[str]:
    """``A, B: text`` in an ``Args:`` section as one entry per name, each with the text."""
    out: list[str] = []
    section = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        if heading := SECTION.match(line):
            section = heading["name"]
        grouped = GROUPED.match(line) if section in ("Args", "Attributes") else None
        if not grouped:
            out.append(line)
            i += 1
            continue
        indent = grouped["indent"]
        end = i + 1
        while end < len(lines) and len(lines[end]) - len(lines[end].lstrip()) > len(indent):
            end += 1
        for name in grouped["names"].split(", "):
            out += [f"{indent}{name}: {grouped['text']}", *lines[i + 1 : end]]
        i = end
    return out


def _qualified_sections(lines: list[str]) -> list[str]:
    """``Raises (from X):`` as a ``Raises:`` section whose entries each start ``(from X)``."""
    out: list[str] = []
    note, indent = "", -1
    for line in lines:
        if qualified := QUALIFIED.match(line):
            note, indent = qualified["note"], len(qualified["indent"])
            out.append(f"{qualified['indent']}{qualified['name']}:")
            continue
        entry = ENTRY.match(line)
        if note and entry and len(entry["indent"]) > indent:
            if len(entry["indent"]) == indent + 4:
                line = f"{entry['indent']}{entry['name']}: ({note}) {entry['text']}"
        elif note and line.strip() and len(line) - len(line.lstrip()) <= indent:
            note, indent = "", -1
        out.append(line)
    return out


def _nest_lists(lines: list[str]) -> list[str]:
    """Continuation lines of a top-level list item (indented 2, RST style) indented 4, the
    indent at which Markdown keeps paragraphs and code blocks inside the item."""
    out: list[str] = []
    in_item = False
    for line in lines:
        if LIST_ITEM.match(line) and _indent(line) == 0:
            in_item = True
        elif in_item and line.strip():
            if _indent(line) >= 2:
                line = "  " + line
            else:
                in_item = False
        out.append(line)
    return out


def to_markdown(text: str, obj: griffe.Object, index: dict[str, list[str]]) -> str:
    """``text`` (a docstring seen from ``obj``) rewritten as Markdown."""
    lines = _qualified_sections(text.splitlines())
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        directive = DIRECTIVE.match(line)
        if directive:
            indent = directive["indent"]
            if directive["name"] == "math":
                first = [directive["arg"]] if directive["arg"] else []
                rest, i = _block(lines, i + 1, len(indent))
                body = first + [r.strip() for r in rest]
                out += _fence(indent, "latex", [indent + b for b in body if b])
            else:
                start = i + 1
                while start < len(lines) and not lines[start].strip():
                    start += 1
                body, i = _block(lines, start, len(indent))
                out += _fence(indent, directive["arg"] or "text", body)
            continue
        if line.rstrip().endswith("::") and i + 1 < len(lines) and not lines[i + 1].strip():
            indent = line[: len(line) - len(line.lstrip())]
            start = i + 1
            while start < len(lines) and not lines[start].strip():
                start += 1
            body, end = _block(lines, start, len(indent))
            if body:
                head = line.rstrip()[:-2].rstrip()
                out.append(head + ":" if head and not head.endswith(":") else head)
                out += _fence(indent, "text", body)
                i = end
                continue
        if line.lstrip().startswith(">>>"):
            indent = line[: len(line) - len(line.lstrip())]
            end = i
            while end < len(lines) and lines[end].strip():
                end += 1
            out += _fence(indent, "pycon", lines[i:end])
            i = end
            continue
        if LIST_ITEM.match(line) and out and out[-1].strip() and not LIST_ITEM.match(out[-1]):
            if _indent(out[-1]) >= _indent(line):
                out.append("")
        out.append(line)
        i += 1
    joined = "\n".join(_split_grouped(_nest_lists(out)))
    return ROLE.sub(lambda m: _role(m, obj, index), joined)
