"""The error classes of :mod:`aik_pin.errors`: each is an ``AikPinError`` and the builtin it
means (``ValueError``, ``LookupError``), so ``except ValueError`` keeps working."""

from __future__ import annotations

import pytest

import aik_pin
from aik_pin.errors import (
    AikPinError,
    InvalidExperiment,
    InvalidGain,
    InvalidInput,
    InvalidURDF,
    UnknownName,
)

BUILTINS = {
    InvalidGain: ValueError,
    InvalidInput: ValueError,
    InvalidURDF: ValueError,
    UnknownName: LookupError,
    InvalidExperiment: ValueError,
    aik_pin.ResultFileError: ValueError,
}


@pytest.mark.parametrize(("cls", "builtin"), list(BUILTINS.items()))
def test_every_error_inherits_the_base_and_its_builtin(cls: type, builtin: type) -> None:
    assert issubclass(cls, AikPinError) and issubclass(cls, builtin)
