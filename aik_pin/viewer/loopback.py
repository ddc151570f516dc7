"""A meshcat server that listens on 127.0.0.1 only; run as ``python -m aik_pin.viewer.loopback``.

meshcat's own ``meshcat-server`` serves its web page on every interface; this one binds
both the web server and the ZeroMQ socket to the loopback address, so the viewer is not
reachable from other machines. It prints ``zmq_url=...`` and ``web_url=...`` (with the
port it really listens on, also for ``--port 0``) and serves until SIGTERM or SIGINT, or
until the ``--parent`` process exits (even by ``kill -9``).
"""

from __future__ import annotations

import argparse
import signal
from typing import Any

import tornado.ioloop
import tornado.web
from meshcat.servers import zmqserver as zs

from ..lifetime import die_with_parent

LOOPBACK = "127.0.0.1"


class _LoopbackApp(tornado.web.Application):
    servers: list[Any]

    def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:  # noqa: ARG002
        server = super().listen(port, address=LOOPBACK, **kwargs)
        self.servers = [*getattr(self, "servers", []), server]
        return server

    def bound_port(self) -> int:
        """The port the web server listens on (the OS's choice for ``--port 0``)."""
        sockets = self.servers[-1]._sockets.values()  # tornado's own record of its sockets
        return int(next(iter(sockets)).getsockname()[1])


class _LoopbackBridge(zs.ZMQWebSocketBridge):
    def make_app(self) -> _LoopbackApp:
        static = {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}
        return _LoopbackApp(
            [
                (r"/static/(.*)", zs.StaticFileHandlerNoCache, static),
                (r"/", zs.WebSocketHandler, {"bridge": self}),
            ]
        )


def main(argv: list[str] | None = None) -> None:
    """Serve until SIGTERM or SIGINT; print ``zmq_url=...`` and ``web_url=...`` first."""
    parser = argparse.ArgumentParser(description="meshcat server on 127.0.0.1")
    parser.add_argument("--port", type=int, default=None, help="web port (default: 7000 up)")
    parser.add_argument("--parent", type=int, default=None, help="exit when this pid exits")
    args = parser.parse_args(argv)
    if args.parent is not None:
        die_with_parent(args.parent)  # a parent killed with kill -9 takes the server along
    loop = tornado.ioloop.IOLoop.current()

    def stop(*_: Any) -> None:
        loop.add_callback_from_signal(loop.stop)

    # handlers first: a signal that comes as soon as the URLs are out still stops cleanly
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    bridge = _LoopbackBridge(host=LOOPBACK, port=args.port)
    port = bridge.app.bound_port()  # not the requested 0
    bridge.fileserver_port = port
    bridge.web_url = f"http://{LOOPBACK}:{port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()


if __name__ == "__main__":
    main()
