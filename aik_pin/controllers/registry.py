"""The one list of laws: the experiment schema, figures, tuning and analysis read it.

A law is registered under its ``law`` key; :func:`register_law` adds one of the user's.
"""

from __future__ import annotations

from ..errors import InvalidInput, UnknownName, names_list
from .base import Controller
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .sosmik import SOSMIK
from .tik import TIK

#: Every registered law by key, in the order figures and tables list them.
LAWS: dict[str, type[Controller]] = {cls.law: cls for cls in (TIK, SOSMIK, CSOSMAIK, CLIK)}


def register_law(cls: type[Controller]) -> type[Controller]:
    """Add a law class to :data:`LAWS` (usable as a class decorator).

    Raises:
        InvalidInput: Not a :class:`Controller` subclass, or its ``law`` key is empty or
            already taken by another class.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise InvalidInput(f"expected a Controller subclass, got {cls!r}")
    if not cls.law:
        raise InvalidInput(f"{cls.__name__} needs a non-empty 'law' key")
    if LAWS.get(cls.law, cls) is not cls:
        raise InvalidInput(f"law {cls.law!r} is already registered by {LAWS[cls.law].__name__}")
    LAWS[cls.law] = cls
    return cls


def law_class(law: str) -> type[Controller]:
    """The class registered under ``law``.

    Raises:
        UnknownName: No such law; the message lists the registered ones.
    """
    try:
        return LAWS[law]
    except (KeyError, TypeError):
        raise UnknownName(
            f"unknown law {law!r}; expected one of: {names_list(list(LAWS))}"
        ) from None


def law_title(law: str) -> str:
    """How figures and tables name a law (its ``title``), or the key itself."""
    cls = LAWS.get(law)
    return (cls.title or cls.law) if cls is not None else law
