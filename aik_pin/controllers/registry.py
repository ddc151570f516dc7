"""The one list of laws: the experiment schema, figures, tuning and analysis read it.

A law is registered under its ``law`` key. :func:`register_law` adds one in this process
(a class decorator); an installed package adds its laws to every process, ``aik-pin``
included, through the entry-point group :data:`ENTRY_POINT_GROUP`, e.g. in its
``pyproject.toml``::

    [project.entry-points."aik_pin.laws"]
    my-law = "my_package.my_law:MyLaw"

Those entries are loaded once, on the first lookup of a law that is not registered yet or
of the whole list (:func:`registered_laws`): a run of the built-in laws never scans them.
"""

from __future__ import annotations

from importlib.metadata import entry_points

from ..errors import InvalidInput, UnknownName, names_list
from ..peers.mink_law import MinkLaw
from ..peers.pink_law import PinkLaw
from .base import Controller
from .clik import CLIK
from .csosm_aik import CSOSMAIK
from .sosmik import SOSMIK
from .tik import TIK

#: Every registered law by key, in the order figures and tables list them. Read it through
#: :func:`registered_laws`, which adds the installed packages' laws first.
LAWS: dict[str, type[Controller]] = {
    cls.law: cls for cls in (TIK, SOSMIK, CSOSMAIK, CLIK, PinkLaw, MinkLaw)
}

#: Entry-point group of installed packages' laws: each entry names a Controller subclass.
ENTRY_POINT_GROUP = "aik_pin.laws"

#: Entry points that could not be registered, by name: why (for the unknown-law message).
BROKEN_ENTRY_POINTS: dict[str, str] = {}
_entry_points_loaded = False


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


def registered_laws() -> dict[str, type[Controller]]:
    """:data:`LAWS`, with the laws of installed packages' entry points registered first.

    An entry point that fails to import or is not a :class:`Controller` subclass is left
    out and noted in :data:`BROKEN_ENTRY_POINTS`; asking for its law then says why.
    """
    global _entry_points_loaded
    if not _entry_points_loaded:
        _entry_points_loaded = True
        for entry in entry_points(group=ENTRY_POINT_GROUP):
            try:
                register_law(entry.load())
            except Exception as exc:  # noqa: BLE001 - any import error of a foreign package
                BROKEN_ENTRY_POINTS[entry.name] = f"{entry.value}: {type(exc).__name__}: {exc}"
    return LAWS


def find_law(law: object) -> type[Controller] | None:
    """The class registered under ``law``, looked up among the installed packages' laws
    too when it is not registered yet; ``None`` when there is none."""
    if not isinstance(law, str):
        return None
    return LAWS.get(law) or registered_laws().get(law)


def unknown_law(law: object) -> str:
    """The message for a law that is not registered: the known ones, and any broken entry."""
    message = f"unknown law {law!r}; expected one of: {names_list(list(registered_laws()))}"
    if isinstance(law, str) and law in BROKEN_ENTRY_POINTS:
        message += f" (the entry point {law!r} did not load: {BROKEN_ENTRY_POINTS[law]})"
    else:
        message += " (a law of your own: name its module in the experiment file's imports)"
    return message


def law_class(law: str) -> type[Controller]:
    """The class registered under ``law``.

    Raises:
        UnknownName: No such law; the message lists the registered ones.
    """
    cls = find_law(law)
    if cls is None:
        raise UnknownName(unknown_law(law))
    return cls


def law_title(law: str) -> str:
    """How figures and tables name a law (its ``title``), or the key itself."""
    cls = find_law(law)
    return (cls.title or cls.law) if cls is not None else law
