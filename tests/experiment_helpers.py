"""The shipped experiment files, and edited copies of them for the tests of bad input."""

from __future__ import annotations

from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def nominal_toml(**replace: str) -> str:
    """``examples/three_link_nominal.toml`` with each key of ``replace`` replaced by its value
    (every key must occur in the file)."""
    text = (EXAMPLES / "three_link_nominal.toml").read_text(encoding="utf-8")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text
