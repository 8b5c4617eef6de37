"""A real webhook receiver for the tests: an ``http.server`` thread on loopback.

It verifies every message's Standard Webhooks signature with the subscription's secret (the
same check an MES runs, :func:`app.webhooks.signing.verify`), records each received message in
order (duplicates included: a receiver tells them by ``webhook-id``) and answers with
``status`` (settable, to make deliveries fail).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from app.webhooks.signing import SignatureError, verify


@dataclass
class Received:
    msg_id: str
    timestamp: int
    body: dict[str, Any]
    at: float  # time.time() when it arrived


@dataclass
class Receiver:
    secret: str = ""
    status: int = 204
    messages: list[Received] = field(default_factory=list)
    unsigned: list[str] = field(default_factory=list)  # what failed verification, and why
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _server: ThreadingHTTPServer | None = None

    @property
    def url(self) -> str:
        assert self._server is not None
        return f"http://127.0.0.1:{self._server.server_address[1]}/hook"

    def start(self) -> Receiver:
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("content-length", "0")))
                headers = {k.lower(): v for k, v in self.headers.items()}
                with receiver._lock:
                    try:
                        msg_id = verify(receiver.secret, headers, body)
                    except SignatureError as err:
                        receiver.unsigned.append(f"{err}: {headers}")
                        status = 400
                    else:
                        receiver.messages.append(
                            Received(msg_id, int(headers["webhook-timestamp"]), json.loads(body), time.time())
                        )
                        status = receiver.status
                self.send_response(status)
                self.send_header("content-length", "0")
                self.end_headers()

            def log_message(self, *args: Any) -> None:
                return

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self._server.serve_forever, name="webhook-receiver", daemon=True).start()
        return self

    def stop(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()

    def snapshot(self) -> list[Received]:
        with self._lock:
            return list(self.messages)

    def unique(self) -> dict[str, Received]:
        """First arrival of each webhook-id."""
        out: dict[str, Received] = {}
        for m in self.snapshot():
            out.setdefault(m.msg_id, m)
        return out
