"""Start, probe and stop the loopback meshcat server of :mod:`aik_pin.viewer.loopback`."""

from __future__ import annotations

import atexit
import os
import queue
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import zmq

from ..errors import InvalidInput

LOOPBACK = "127.0.0.1"


@dataclass
class Server:
    """A running child server: its process and URLs."""

    process: subprocess.Popen[bytes]
    zmq_url: str
    web_url: str
    _closed: bool = field(default=False, repr=False)

    def close(self, timeout: float = 5.0) -> None:
        """Stop the server (SIGTERM, then SIGKILL after ``timeout`` [s]) and reap it."""
        if self._closed:
            return
        self._closed = True
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout)


def _pump(stream: object, out: queue.Queue[bytes]) -> None:
    for line in iter(stream.readline, b""):  # type: ignore[attr-defined]
        out.put(line)
    out.put(b"")


def start_server(port: int | None = None, timeout: float = 30.0) -> Server:
    """Start a loopback meshcat server in a child process and wait for its URLs.

    Raises:
        InvalidInput: The server did not come up within ``timeout`` [s] (port taken...).
    """
    cmd = [sys.executable, "-u", "-m", "aik_pin.viewer.loopback", "--parent", str(os.getpid())]
    if port is not None:
        cmd += ["--port", str(int(port))]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + timeout
    urls: dict[str, str] = {}
    lines: queue.Queue[bytes] = queue.Queue()
    # a reader thread keeps draining stdout, so the child never blocks on a full pipe
    threading.Thread(target=_pump, args=(proc.stdout, lines), daemon=True).start()
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic())).decode().strip()
        except queue.Empty:
            break
        if not line:
            break  # end of output: the child exited
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    if len(urls) < 2:
        proc.kill()
        proc.wait(timeout)
        where = f"port {port}" if port is not None else "ports 7000 and up"
        raise InvalidInput(f"expected a meshcat server on 127.0.0.1 ({where}), got none")
    server = Server(proc, urls["zmq_url"], urls["web_url"])
    atexit.register(server.close)
    return server


def probe(zmq_url: str, timeout: float = 5.0) -> str:
    """The web URL of the meshcat server at ``zmq_url``.

    Raises:
        InvalidInput: Nothing answered within ``timeout`` [s].
    """
    sock: zmq.Socket[bytes] = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        return sock.recv().decode()
    except zmq.ZMQError:
        raise InvalidInput(
            f"expected a meshcat server at {zmq_url}, got no answer in {timeout} s"
        ) from None
    finally:
        sock.close()
