"""Other libraries' differential IK run as laws of aik_pin (the ``[peers]`` extra).

- :class:`~aik_pin.peers.pink_law.PinkLaw` (``law = "pink"``): pink on the controller's
  Pinocchio model copy;
- :class:`~aik_pin.peers.mink_law.MinkLaw` (``law = "mink"``): mink on a MuJoCo model built
  from the arm's URDF that follows that copy.

Each is a first-order law: the loop integrates ``q`` with the velocity the peer returns.
What each is given, tick by tick, is in :mod:`aik_pin.peers.base` and in each module;
``docs/guide/peers.md`` says it for users. Importing this package needs neither pink nor
mink: a run of a peer law imports its library, or raises
:class:`~aik_pin.errors.MissingExtra` with ``pip install "aik_pin[peers]"``.
"""

from .base import PeerLaw
from .mink_law import MinkLaw
from .pink_law import PinkLaw

__all__ = ["MinkLaw", "PeerLaw", "PinkLaw"]
