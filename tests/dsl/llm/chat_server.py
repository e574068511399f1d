"""A scripted OpenAI-compatible chat-completions server on loopback, for tests and demos.

It listens on 127.0.0.1 (an ephemeral port by default), answers ``POST /v1/chat/completions``
with the next :class:`Reply` of its script, ``GET /v1/models`` with one model, and records every
request it gets. Nothing reaches beyond the machine.

As a program it serves a list of answers from a JSON file (a list of strings), one per request,
so ``clare translate`` can be tried without a model (this is how docs/translate.md's worked
example was made)::

    python tests/dsl/llm/chat_server.py answers.json --port 8080
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class _QuietServer(ThreadingHTTPServer):
    """Clients that hang up early (a timeout, a refused oversized body) are normal here."""

    def handle_error(self, request: object, client_address: object) -> None:
        import sys

        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


@dataclass
class Reply:
    """One scripted response: a chat answer ``text`` (status 200), or an error ``status`` with
    ``body``; ``delay`` seconds before answering; ``raw`` bytes sent as the body verbatim."""

    text: str | None = None
    status: int = 200
    headers: dict[str, str] = field(default_factory=dict)
    delay: float = 0.0
    body: str | None = None
    raw: bytes | None = None
    echo_auth: bool = False


class ChatServer:
    """``with ChatServer([Reply(text=...), ...]) as server: server.base_url``."""

    def __init__(self, script: list[Reply] | None = None, *, model: str = "scripted-model",
                 host: str = "127.0.0.1", port: int = 0) -> None:
        self.script = list(script or [])
        self.model = model
        self.requests: list[dict] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: object) -> None:  # quiet
                pass

            def _send(self, status: int, body: bytes, headers: dict[str, str] | None = None,
                      ctype: str = "application/json") -> None:
                self.send_response(status)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                for k, v in (headers or {}).items():
                    self.send_header(k, v)
                self.end_headers()
                try:
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass

            def do_GET(self) -> None:  # noqa: N802
                server._record(self, None)
                if self.path.rstrip("/").endswith("/models"):
                    body = {"object": "list", "data": [{"id": server.model, "object": "model"}]}
                    self._send(200, json.dumps(body).encode())
                else:
                    self._send(404, b'{"error": "not found"}')

            def do_POST(self) -> None:  # noqa: N802
                length = int(self.headers.get("Content-Length") or 0)
                raw = self.rfile.read(length) if length else b""
                try:
                    payload = json.loads(raw)
                except ValueError:
                    payload = None
                server._record(self, payload)
                if not self.path.rstrip("/").endswith("/chat/completions"):
                    self._send(404, b'{"error": "not found"}')
                    return
                reply = server._next()
                if reply.delay and server._stop.wait(reply.delay):
                    return
                auth = self.headers.get("Authorization", "")
                if reply.raw is not None:
                    self._send(reply.status, reply.raw, reply.headers, "text/plain")
                    return
                if reply.status != 200 or reply.text is None:
                    body = reply.body if reply.body is not None else json.dumps(
                        {"error": {"message": f"scripted error {reply.status}"}})
                    if reply.echo_auth:
                        body += f" (you sent {auth})"
                    self._send(reply.status, body.encode(), reply.headers)
                    return
                text = reply.text + (f"\n(you sent {auth})" if reply.echo_auth else "")
                doc = {"id": f"chatcmpl-{len(server.requests)}", "object": "chat.completion",
                       "model": server.model,
                       "choices": [{"index": 0, "finish_reason": "stop",
                                    "message": {"role": "assistant", "content": text}}],
                       "usage": {"prompt_tokens": 0, "completion_tokens": 0, "total_tokens": 0}}
                self._send(200, json.dumps(doc).encode(), reply.headers)

        self._httpd = _QuietServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, args=(0.02,),
                                        daemon=True)

    def _record(self, handler: BaseHTTPRequestHandler, payload: object) -> None:
        with self._lock:
            self.requests.append({"method": handler.command, "path": handler.path,
                                  "headers": dict(handler.headers.items()), "json": payload})

    def _next(self) -> Reply:
        with self._lock:
            if not self.script:
                return Reply(status=500, body='{"error": "the test script is exhausted"}')
            return self.script.pop(0)

    @property
    def port(self) -> int:
        return self._httpd.server_address[1]

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    @property
    def chat_requests(self) -> list[dict]:
        return [r for r in self.requests if r["method"] == "POST"]

    def start(self) -> ChatServer:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)

    def __enter__(self) -> ChatServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


@dataclass
class Raw:
    """One hostile response, byte for byte: ``pieces`` are (bytes, seconds to wait before
    sending them); then the connection is closed, or with ``hold`` kept open (sending nothing)
    until the client hangs up or the server stops."""

    pieces: list[tuple[bytes, float]] = field(default_factory=list)
    hold: bool = False

    @classmethod
    def trickle(cls, data: bytes, every: float = 0.2, hold: bool = True) -> Raw:
        """``data`` one byte at a time, ``every`` seconds apart."""
        return cls([(data[i:i + 1], every) for i in range(len(data))], hold=hold)


class RawServer:
    """A loopback server that answers every request with the bytes of ``respond(request)``
    (a :class:`Raw`), for hostile-server tests: slow, malformed, oversized or lying responses.

    ``with RawServer(lambda req: Raw([(b"HTTP/1.1 200 OK\\r\\n...", 0)])) as s: s.base_url``.
    Every loop is bounded: reads time out, waits end when the server stops."""

    def __init__(self, respond, *, host: str = "127.0.0.1") -> None:  # noqa: ANN001
        self.respond = respond
        self.requests: list[bytes] = []
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, 0))
        self._sock.listen(16)
        self._sock.settimeout(0.05)
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._workers: list[threading.Thread] = []

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self._sock.getsockname()[1]}/v1"

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except (TimeoutError, OSError):
                continue
            t = threading.Thread(target=self._handle, args=(conn,), daemon=True)
            t.start()
            self._workers.append(t)

    @staticmethod
    def _read_request(conn: socket.socket) -> bytes:
        data = b""
        deadline = time.monotonic() + 5
        while b"\r\n\r\n" not in data and time.monotonic() < deadline and len(data) < 1 << 20:
            chunk = conn.recv(65536)
            if not chunk:
                return data
            data += chunk
        head, _, body = data.partition(b"\r\n\r\n")
        length = 0
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value.strip() or 0)
        while len(body) < length and time.monotonic() < deadline:
            chunk = conn.recv(65536)
            if not chunk:
                break
            body += chunk
        return head + b"\r\n\r\n" + body

    def _handle(self, conn: socket.socket) -> None:
        try:
            conn.settimeout(5)
            request = self._read_request(conn)
            self.requests.append(request)
            raw = self.respond(request)
            for data, wait in raw.pieces:
                if wait and self._stop.wait(wait):
                    return
                conn.sendall(data)
            if raw.hold:  # until the client gives up (EOF) or the server stops
                conn.settimeout(0.05)
                while not self._stop.is_set():
                    try:
                        if not conn.recv(65536):
                            break
                    except TimeoutError:
                        continue
        except OSError:
            pass  # the client hung up: that is what these tests provoke
        finally:
            conn.close()

    def start(self) -> RawServer:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        for t in self._workers:
            t.join(timeout=5)
        self._sock.close()

    def __enter__(self) -> RawServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("answers", help="JSON file: a list of answer strings, one per request")
    ap.add_argument("--port", type=int, default=8080)
    args = ap.parse_args()
    with open(args.answers, encoding="utf-8") as fh:
        answers = json.load(fh)
    server = ChatServer([Reply(text=a) for a in answers], port=args.port).start()
    print(f"serving {len(answers)} scripted answers at {server.base_url} (Ctrl-C to stop)")
    try:
        server._thread.join()
    except KeyboardInterrupt:
        server.stop()


if __name__ == "__main__":
    main()
