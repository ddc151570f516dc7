"""A meshcat server that listens on 127.0.0.1 only; run as ``python -m aik_pin.viewer.loopback``.

meshcat's own ``meshcat-server`` serves its web page on every interface; this one binds
both the web server and the ZeroMQ socket to the loopback address, so the viewer is not
reachable from other machines. It prints ``zmq_url=...`` and ``web_url=...`` and serves
until SIGTERM or SIGINT.
"""

from __future__ import annotations

import argparse
import signal
from typing import Any

import tornado.ioloop
import tornado.web
from meshcat.servers import zmqserver as zs

LOOPBACK = "127.0.0.1"


class _LoopbackApp(tornado.web.Application):
    def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:  # noqa: ARG002
        return super().listen(port, address=LOOPBACK, **kwargs)


class _LoopbackBridge(zs.ZMQWebSocketBridge):
    def make_app(self) -> tornado.web.Application:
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
    args = parser.parse_args(argv)
    loop = tornado.ioloop.IOLoop.current()

    def stop(*_: Any) -> None:
        loop.add_callback_from_signal(loop.stop)

    # handlers first: a signal that comes as soon as the URLs are out still stops cleanly
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    bridge = _LoopbackBridge(host=LOOPBACK, port=args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()


if __name__ == "__main__":
    main()
