"""``aik-pin examples``: the shipped example files, listed or copied into a folder.

The examples are the experiment files (``*.toml``) and scripts (``*.py``) of ``examples/``
(:func:`aik_pin.resources.examples_dir`: the checkout's, or the wheel's copy). Each is
described by its row in the table of that folder's ``README.md`` and listed in the table's
order; a file the table leaves out by the first sentence of its ``description`` key (TOML)
or of its docstring (scripts), after the others. ``aik-pin examples copy DIR`` copies them,
with the ``README.md`` (the keys of an experiment file) and the data files that scripts read
(``*.csv``, ``*.npz``: ``recorded_path.py`` reads ``recorded_path.csv``), into ``DIR``; a
copied file runs where it lands (``aik-pin run DIR/three_link_nominal.toml``): none names
another file by a relative path but a data file next to it, which ``--only`` copies along
with the example of the same stem.
"""

from __future__ import annotations

import argparse
import ast
import re
import shutil
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from . import resources
from .errors import AikPinError, InvalidInput, UnknownName, names_list
from .files import read_text

#: What ``copy`` adds to the examples when it copies all of them.
README = "README.md"
#: Data files an example reads from its own folder; copied with the example of their stem.
DATA_SUFFIXES = (".csv", ".npz")
#: Longest description ``aik-pin examples`` prints [characters]; longer ones are cut.
WIDTH = 100
_FIRST_SENTENCE = re.compile(r"(.+?[.!?])(?:\s+[A-Z]|\s*$)")
#: A row of the README's table: ``| `three_link_eq45.toml` | what it runs |``.
_README_ROW = re.compile(r"^\|\s*`([^`|]+)`\s*\|(.+)\|\s*$", re.MULTILINE)


class CopyRefused(AikPinError, FileExistsError):
    """``aik-pin examples copy`` would overwrite files (and ``--force`` was not given)."""


@dataclass(frozen=True)
class Example:
    """One shipped example: its file and its one-line description."""

    path: Path
    description: str

    @property
    def name(self) -> str:
        """The file name (``three_link_nominal.toml``)."""
        return self.path.name


def _one_line(text: str) -> str:
    """The first sentence of ``text`` on one line (double backticks made single), cut at a
    word to at most :data:`WIDTH` characters."""
    flat = " ".join(text.split()).replace("``", "`")
    match = _FIRST_SENTENCE.match(flat)
    sentence = match.group(1) if match else flat
    if len(sentence) <= WIDTH:
        return sentence
    return sentence[: WIDTH - 4].rsplit(" ", 1)[0].rstrip(",;:") + " ..."


def _readme_rows(folder: Path) -> dict[str, str]:
    """The README table's description of each file it names, in the table's order."""
    readme = folder / README
    text = read_text(readme, "examples README") if readme.is_file() else ""
    return {name: " ".join(case.split()) for name, case in _README_ROW.findall(text)}


def _description(path: Path) -> str:
    """The TOML file's ``description`` or the script's docstring, as one line ("" if none)."""
    text = read_text(path, "example file")
    try:
        if path.suffix == ".toml":
            found = tomllib.loads(text).get("description", "")
        else:
            found = ast.get_docstring(ast.parse(text)) or ""
            found = found.splitlines()[0] if found else ""
    except (tomllib.TOMLDecodeError, SyntaxError, ValueError):
        return ""
    return _one_line(found) if isinstance(found, str) else ""


def shipped_examples(folder: Path | None = None) -> list[Example]:
    """The examples in ``folder`` (default: the shipped ``examples/``): those of the README's
    table in its order, then the others by name."""
    folder = resources.examples_dir() if folder is None else folder
    if not folder.is_dir():
        raise InvalidInput(f"examples folder {str(folder)!r} not found; reinstall aik_pin")
    paths = {
        p.name: p
        for p in sorted(folder.iterdir())
        if p.suffix in (".toml", ".py") and p.is_file() and not p.name.startswith("_")
    }
    rows = {name: case for name, case in _readme_rows(folder).items() if name in paths}
    listed = [Example(paths[name], _one_line(case)) for name, case in rows.items()]
    return listed + [Example(p, _description(p)) for n, p in paths.items() if n not in rows]


def _select(examples: list[Example], only: Sequence[str]) -> list[Example]:
    """The examples named in ``only`` (a file name, or its stem), in the given order."""
    by_name = {e.name: e for e in examples} | {e.path.stem: e for e in examples}
    unknown = [n for n in only if n not in by_name]
    if unknown:
        raise UnknownName(
            f"unknown example {', '.join(map(repr, unknown))}; expected one of: "
            + names_list([e.name for e in examples])
        )
    return list({by_name[n].name: by_name[n] for n in only}.values())


def copy_examples(
    target: str | Path, only: Sequence[str] = (), *, force: bool = False
) -> list[Path]:
    """Copy the examples (those named in ``only``, else all of them and ``README.md``) and
    their data files into ``target``, created if missing; return the written paths.

    Raises:
        CopyRefused: A file to write exists already and ``force`` is false; nothing is copied.
        UnknownName: A name in ``only`` is no shipped example.
        InvalidInput: ``target`` exists and is not a folder, or cannot be written.
    """
    examples = shipped_examples()
    sources = [e.path for e in _select(examples, only)] if only else [e.path for e in examples]
    stems = {p.stem for p in sources}
    folder = resources.examples_dir()
    sources += [
        p
        for p in sorted(folder.iterdir())
        if p.suffix in DATA_SUFFIXES and p.is_file() and (not only or p.stem in stems)
    ]
    readme = folder / README
    if not only and readme.is_file():
        sources.append(readme)
    out = Path(target)
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"{str(out)!r} exists and is not a folder")
    existing = [out / p.name for p in sources if (out / p.name).exists()]
    if existing and not force:
        shown = names_list([p.name for p in existing], limit=5)
        raise CopyRefused(
            f"{len(existing)} of the {len(sources)} files exist already in {str(out)!r} ({shown}); "
            "pass --force to overwrite them, or copy into another folder"
        )
    written = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        for source in sources:
            written.append(Path(shutil.copyfile(source, out / source.name)))
    except OSError as exc:
        raise InvalidInput(f"cannot copy into {str(out)!r}: {exc.strerror or exc}") from None
    return written


def listing(examples: Sequence[Example]) -> str:
    """One line per example: its file name and its description."""
    width = max((len(e.name) for e in examples), default=0)
    return "\n".join(f"{e.name:<{width}}  {e.description}".rstrip() for e in examples)


def examples_command(args: argparse.Namespace) -> int:
    """``aik-pin examples [copy DIR [--only NAME...] [--force]]``."""
    if getattr(args, "action", None) == "copy":
        written = copy_examples(args.dir, args.only or (), force=args.force)
        for path in written:
            print(path)
        first = next((p for p in written if p.suffix == ".toml"), None)
        if first is not None:
            print(f"run one with: aik-pin run {first}", file=sys.stderr)
        return 0
    print(listing(shipped_examples()))
    print("copy them with: aik-pin examples copy DIR [--only NAME ...]", file=sys.stderr)
    return 0
