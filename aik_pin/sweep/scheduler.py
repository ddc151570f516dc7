"""The ``--scheduler`` address: checked at once, connected to within a stated time.

``dask.distributed`` alone takes 15-45 s to give up on a port where nothing listens, waits
without end on one where something else listens, and raises a ``TypeError`` for a
``tls://`` address without certificates. Here:

- the address must read ``tcp://HOST:PORT`` (or ``HOST:PORT``); anything else is refused
  before any connection;
- a plain TCP connection is tried first, so a refused port or an unknown host is reported
  at once;
- the Dask handshake then has :data:`CONNECT_TIMEOUT` seconds in all. The connection runs
  in a daemon thread, so a scheduler that never answers cannot keep the caller.
"""

from __future__ import annotations

import re
import socket
import threading
import time
from typing import Any

from ..errors import InvalidInput
from ..extras import require

#: The feature that needs the ``dask`` extra (:func:`aik_pin.extras.require`).
FEATURE = "a sweep on a Dask cluster (--scheduler)"

#: Seconds to reach a scheduler, the TCP connection and the Dask handshake together.
CONNECT_TIMEOUT = 5.0

_ADDRESS = re.compile(
    r"^(?:tcp://)?(?P<host>[A-Za-z0-9._-]+|\[[0-9A-Fa-f:.]+\]):(?P<port>\d{1,5})$"
)


def parse_address(address: str) -> tuple[str, int]:
    """``(host, port)`` of a ``tcp://HOST:PORT`` address.

    Raises:
        InvalidInput: Another scheme, no port, or a port outside 1..65535.
    """
    if not isinstance(address, str):
        raise InvalidInput(f"expected --scheduler tcp://HOST:PORT, got {address!r}")
    scheme = address.partition("://")[0] if "://" in address else "tcp"
    if scheme != "tcp":
        raise InvalidInput(
            f"expected --scheduler tcp://HOST:PORT, got {address!r}: aik-pin connects to a "
            f"scheduler over tcp:// only ({scheme}:// needs a security setup it does not take)"
        )
    found = _ADDRESS.match(address.strip())
    if found is None or not 1 <= int(found["port"]) <= 65535:
        raise InvalidInput(f"expected --scheduler tcp://HOST:PORT (port 1-65535), got {address!r}")
    return found["host"].strip("[]"), int(found["port"])


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, within ``timeout`` [s].

    Raises:
        InvalidInput: A malformed address (at once), nothing listening or an unknown host
            (at once), or no Dask handshake within ``timeout``.
        MissingExtra: ``distributed`` is not installed (the ``dask`` extra).
    """
    host, port = parse_address(address)
    distributed = require("distributed", "dask", FEATURE)
    url = f"tcp://{host}:{port}" if ":" not in host else f"tcp://[{host}]:{port}"
    deadline = time.monotonic() + timeout
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InvalidInput(f"cannot reach the scheduler {address!r}: {reason}") from None
    box: dict[str, Any] = {}

    def handshake() -> None:
        try:
            left = max(0.5, deadline - time.monotonic())
            box["client"] = distributed.Client(url, timeout=left, set_as_default=False)
        except BaseException as exc:  # noqa: BLE001 - reported by the caller's thread
            box["error"] = exc

    thread = threading.Thread(target=handshake, name="aik-pin-scheduler", daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()))
    if "client" in box:
        return box["client"]
    error = box.get("error")
    why = f"{type(error).__name__}: {error}" if error is not None else "no answer"
    raise InvalidInput(
        f"cannot reach the scheduler {address!r} within {timeout:g} s ({why}); is it a "
        "dask.distributed scheduler?"
    )
