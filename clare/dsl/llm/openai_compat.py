"""An OpenAI-compatible chat-completions client over plain HTTP (standard library only).

Any server that speaks ``POST {base_url}/chat/completions`` works: llama.cpp's ``llama-server``,
Ollama, vLLM, LM Studio, or a hosted API. Configuration comes from options, else from the usual
environment variables: ``OPENAI_BASE_URL`` (or ``OPENAI_API_BASE``), ``OPENAI_MODEL`` and the key
in ``OPENAI_API_KEY`` (the variable's *name* can be changed; the key itself is never an option, so
it does not show in ``ps`` or shell history). Without a model, the first one ``GET {base}/models``
lists is used (local servers usually serve exactly one).

Failures are bounded and clear (docs/security.md):

* **time**: one deadline, ``timeout_s``, bounds the whole wait for one answer: connecting, sending,
  the status line and headers, the body, and any retries and their waits. A watchdog shuts the
  socket down when it passes, so a server that trickles bytes (or a header line that never ends)
  cannot hold clare beyond it;
* **size**: at most ``max_response_bytes`` of body (and http.client's own caps on header lines
  and header count);
* **depth**: the JSON parser's recursion guard stops deep input (a clean "not a chat-completions
  answer", not a RecursionError); only the fields clare uses are kept, ``usage`` cut to
  :data:`MAX_JSON_DEPTH_KEPT` levels; ``NaN`` and infinities become ``null``, lone surrogates
  U+FFFD, so whatever comes back can be written as strict JSON;
* **retries**: at most ``retries`` on 429 and 5xx with exponential backoff that honours
  ``Retry-After``; none on a timeout, a refused connection or another 4xx.

Every failure is a :class:`BackendError` (a ``TranslationError``). The key is sent only in the
``Authorization`` header and is scrubbed from every message clare writes or raises, and so is
every piece of it of :data:`MIN_SECRET_PART` characters or more; excerpts are scrubbed *before*
they are cut, so a cut cannot leave a piece of the key behind.
"""

from __future__ import annotations

import email.utils
import functools
import http.client
import json
import math
import os
import re
import socket
import threading
import time
import urllib.parse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from clare.dsl.llm.backends import (
    ENDPOINT_HINT,
    BackendError,
    Completion,
    EndpointNotConfigured,
    Message,
)
from clare.errors import UsageError

DEFAULT_PUBLIC_BASE = "https://api.openai.com/v1"
RETRY_STATUSES = frozenset({429, 500, 502, 503, 504}) | frozenset(range(505, 600))


#: deepest nesting of a server's ``usage`` object kept in the transcript (deeper parts dropped).
MAX_JSON_DEPTH_KEPT = 4
#: longest excerpt of a server's body quoted in an error (characters, after scrubbing).
EXCERPT_CHARS = 300
#: pieces of a secret this long or longer are scrubbed too (a secret shorter than this, but of
#: 4 characters or more, is scrubbed whole).
MIN_SECRET_PART = 8
REDACTED = "[redacted]"


@functools.lru_cache(maxsize=16)
def _grams(secret: str) -> tuple[str, ...]:
    return tuple(sorted({secret[i:i + MIN_SECRET_PART]
                         for i in range(len(secret) - MIN_SECRET_PART + 1)}))


def _redact_parts(text: str, secret: str) -> str:
    """Replace every run of ``text`` made of pieces of ``secret`` at least
    :data:`MIN_SECRET_PART` long. One C-speed ``str.find`` scan per piece: linear in the text."""
    spans: list[tuple[int, int]] = []
    for gram in _grams(secret):
        i = text.find(gram)
        while i != -1:
            end = i + MIN_SECRET_PART
            while end < len(text) and end - i < len(secret) and text[i:end + 1] in secret:
                end += 1
            spans.append((i, end))
            i = text.find(gram, max(i + 1, end - MIN_SECRET_PART + 1))
    if not spans:
        return text
    spans.sort()
    out, pos, cur_start, cur_end = [], 0, *spans[0]
    for a, b in spans[1:]:
        if a <= cur_end:  # overlapping or touching: one run
            cur_end = max(cur_end, b)
            continue
        out += [text[pos:cur_start], REDACTED]
        pos, cur_start, cur_end = cur_end, a, b
    out += [text[pos:cur_start], REDACTED, text[cur_end:]]
    return "".join(out)


def redact(text: str, secrets: Sequence[str]) -> str:
    """``text`` with every secret (of 4 characters or more) replaced by ``[redacted]``, and every
    piece of a secret of :data:`MIN_SECRET_PART` characters or more as well."""
    for s in secrets:
        if s and len(s) >= 4:
            text = text.replace(s, REDACTED)
            if len(s) > MIN_SECRET_PART:
                text = _redact_parts(text, s)
    return text


_SURROGATE = re.compile("[\ud800-\udfff]")


def clean_text(text: str) -> str:
    """``text`` with lone surrogates (which no UTF-8 file can hold) replaced by U+FFFD."""
    return _SURROGATE.sub("\ufffd", text)


def clean_json(value: Any) -> Any:
    """A JSON value made writable as strict JSON: non-finite numbers -> None, lone surrogates ->
    U+FFFD (keys too), tuples -> lists. Depth is the caller's bound."""
    if isinstance(value, str):
        return clean_text(value)
    if isinstance(value, bool) or value is None or isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {clean_text(str(k)): clean_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean_json(v) for v in value]
    return clean_text(str(value))


def _finite_or_none(text: str) -> float | None:
    x = float(text)
    return x if math.isfinite(x) else None


def parse_json(data: bytes) -> Any:
    """Parse a server's JSON; ValueError if it is not JSON. ``NaN`` and infinities (and numbers
    too large for a float) become None. Nesting is bounded by the C parser's recursion guard
    (a RecursionError near the interpreter's limit, about 1,000 levels, before the stack is at
    risk), turned into a ValueError here. Strings are returned as parsed: callers take the
    fields they use through :func:`clean_text` / :func:`small_json`."""
    try:
        return json.loads(data, parse_constant=lambda _c: None, parse_float=_finite_or_none)
    except RecursionError:
        raise ValueError("JSON nested too deeply") from None


def small_json(value: Any, depth: int = MAX_JSON_DEPTH_KEPT, width: int = 64) -> Any:
    """A bounded, strict-JSON copy of ``value`` for the transcript (``usage``): at most ``depth``
    levels and ``width`` entries per level, strings of at most 200 characters; what is beyond is
    dropped. Never recurses deeper than ``depth``."""
    if isinstance(value, str):
        return clean_text(value[:200])
    if isinstance(value, bool) or value is None or isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if depth <= 0:
        return None
    if isinstance(value, dict):
        return {clean_text(str(k)[:200]): small_json(v, depth - 1, width)
                for k, v in list(value.items())[:width]}
    if isinstance(value, list):
        return [small_json(v, depth - 1, width) for v in value[:width]]
    return None


def excerpt(data: bytes | str, secrets: Sequence[str], limit: int = EXCERPT_CHARS) -> str:
    """A printable, scrubbed excerpt of a server's body: scrubbed first, *then* cut, so the cut
    cannot leave a piece of a secret behind; control characters become spaces."""
    text = data.decode("utf-8", "replace") if isinstance(data, bytes) else data
    text = redact(clean_text(text), secrets)
    text = "".join(c if c.isprintable() else " " for c in text[: limit + 64])
    return text[:limit].strip()


def _strip_userinfo(url: str) -> str:
    parts = urllib.parse.urlsplit(url)
    if "@" in parts.netloc:
        host = parts.netloc.rsplit("@", 1)[1]
        return urllib.parse.urlunsplit(parts._replace(netloc="[redacted]@" + host))
    return url


def _no_secret(text: str) -> str:
    return re.sub(r"//[^/@\s]*@", "//[redacted]@", text)


def _safe_url(url: str) -> str:
    """The URL without credentials, even when it does not parse."""
    try:
        return clean_text(_strip_userinfo(url))
    except ValueError:
        return clean_text(_no_secret(url))


@dataclass(frozen=True)
class OpenAIConfig:
    """Where and how to call; ``api_key`` is kept out of ``repr`` and of :meth:`describe`."""

    base_url: str
    model: str = ""
    api_key: str = field(default="", repr=False)
    timeout_s: float = 120.0
    retries: int = 3
    backoff_s: float = 1.0
    max_backoff_s: float = 30.0
    max_retry_after_s: float = 120.0
    temperature: float | None = 0.0
    max_tokens: int | None = None
    max_response_bytes: int = 8 * 1024 * 1024

    @classmethod
    def from_env(cls, *, base_url: str | None = None, model: str | None = None,
                 api_key_env: str = "OPENAI_API_KEY", environ: Mapping[str, str] | None = None,
                 **options: object) -> OpenAIConfig:
        """Options first, then environment variables. With no base URL anywhere, a key alone
        means the public OpenAI API; with neither, :class:`EndpointNotConfigured` (exit 2)."""
        env = os.environ if environ is None else environ
        key = env.get(api_key_env, "") if api_key_env else ""
        url = base_url or env.get("OPENAI_BASE_URL") or env.get("OPENAI_API_BASE") or ""
        if not url:
            if not key:
                raise EndpointNotConfigured("no LLM endpoint is configured", hint=ENDPOINT_HINT)
            url = DEFAULT_PUBLIC_BASE
        cfg = cls(base_url=url.rstrip("/"), model=model or env.get("OPENAI_MODEL", ""),
                  api_key=key, **options)  # type: ignore[arg-type]
        cfg.validate()
        return cfg

    def validate(self) -> None:
        """UsageError for a URL clare cannot call, a timeout that is not a positive finite
        number, negative retries or backoff, or a key that an HTTP header cannot carry."""
        shown = _safe_url(self.base_url)
        hint = "e.g. http://127.0.0.1:8080/v1"
        try:
            parts = urllib.parse.urlsplit(self.base_url)
            port = parts.port
        except ValueError as err:
            raise UsageError(f"base URL {shown!r} is malformed ({_no_secret(str(err))})",
                             hint=hint) from None
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise UsageError(f"base URL {shown!r} is not an http(s) URL", hint=hint)
        if port == 0:
            raise UsageError(f"base URL {shown!r}: port 0 cannot be connected to", hint=hint)
        if any(not c.isprintable() or c.isspace() for c in self.base_url):
            raise UsageError(f"base URL {shown!r} contains spaces or control characters",
                             hint=hint)
        for name, value in (("timeout", self.timeout_s), ("backoff", self.backoff_s),
                            ("max_backoff", self.max_backoff_s),
                            ("max_retry_after", self.max_retry_after_s)):
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise UsageError(f"the {name} must be a finite number of seconds, "
                                 f"got {value!r}")
        if self.timeout_s <= 0:
            raise UsageError("the timeout must be positive")
        if self.backoff_s < 0:
            raise UsageError("the backoff cannot be negative")
        if self.retries < 0:
            raise UsageError("retries cannot be negative")
        if self.temperature is not None and not math.isfinite(self.temperature):
            raise UsageError(f"the temperature must be a finite number, got {self.temperature}")
        if self.max_response_bytes < 1:
            raise UsageError("the response size cap must be positive")
        if self.api_key and not all(33 <= ord(c) < 127 for c in self.api_key):
            raise UsageError("the API key contains spaces, control or non-ASCII characters, "
                             "which an HTTP header cannot carry",
                             hint="check the variable named by --api-key-env")


class OpenAIBackend:
    """Chat completions over HTTP (see module docstring)."""

    name = "openai"

    def __init__(self, config: OpenAIConfig, *,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self._sleep = sleep
        self._model = config.model

    # -- what the transcript may know ----------------------------------------------------

    @property
    def secrets(self) -> tuple[str, ...]:
        return (self.config.api_key,) if self.config.api_key else ()

    def describe(self) -> dict:
        c = self.config
        return {"backend": self.name, "base_url": _strip_userinfo(c.base_url),
                "model": self._model or "(the first the server lists)",
                "timeout_s": c.timeout_s, "retries": c.retries,
                "temperature": c.temperature, "max_tokens": c.max_tokens,
                "api_key": "set" if c.api_key else "none"}

    def _scrub(self, text: str) -> str:
        return redact(text, self.secrets)

    # -- HTTP ------------------------------------------------------------------------------

    def _request(self, method: str, path: str, body: bytes | None,
                 deadline: float) -> tuple[int, dict, bytes]:
        """One HTTP exchange, all of it (connect, send, headers, body) before ``deadline``
        (``time.monotonic()``); returns (status, lower-cased headers, body). Raises
        TimeoutError past the deadline, OSError / HTTPException / ValueError otherwise."""
        c = self.config
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise TimeoutError
        parts = urllib.parse.urlsplit(c.base_url)
        conn_cls = http.client.HTTPSConnection if parts.scheme == "https" else \
            http.client.HTTPConnection
        conn = conn_cls(parts.hostname, parts.port, timeout=remaining)
        headers = {"Accept": "application/json", "User-Agent": "clare-translate"}
        if body is not None:
            headers["Content-Type"] = "application/json"
        if c.api_key:
            headers["Authorization"] = f"Bearer {c.api_key}"
        target = (parts.path.rstrip("/") + path) or "/"
        expired = threading.Event()
        # the socket, kept here: http.client drops conn.sock when a response will close the
        # connection (HTTP/1.0, "Connection: close", no length), while the response still reads it
        held: list[socket.socket] = []

        def cut_off() -> None:
            # wakes a recv/send blocked in another thread: the read sees EOF at once
            expired.set()
            for sock in held:
                try:
                    socket.socket.shutdown(sock, socket.SHUT_RDWR)
                except OSError:
                    pass

        watchdog = threading.Timer(remaining, cut_off)
        watchdog.daemon = True
        watchdog.start()
        try:
            conn.connect()
            if conn.sock is not None:
                held.append(conn.sock)
            if expired.is_set():
                raise TimeoutError
            conn.request(method, target, body=body, headers=headers)
            resp = conn.getresponse()
            chunks, size = [], 0
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or expired.is_set():
                    raise TimeoutError
                for sock in held:
                    sock.settimeout(remaining)
                chunk = resp.read(64 * 1024)
                if not chunk:
                    break
                size += len(chunk)
                if size > c.max_response_bytes:
                    raise BackendError(
                        "too-large",
                        f"the response is larger than {c.max_response_bytes} bytes; refused",
                        hint="a task file is a few kilobytes: check --max-tokens and the server")
                chunks.append(chunk)
            if expired.is_set():  # the body may have been cut short by the watchdog
                raise TimeoutError
            hdrs = {k.lower(): v for k, v in resp.getheaders()}
            return resp.status, hdrs, b"".join(chunks)
        except BackendError:
            raise
        except (OSError, http.client.HTTPException, ValueError, EOFError):
            if expired.is_set() or time.monotonic() >= deadline:
                raise TimeoutError from None
            raise
        finally:
            watchdog.cancel()
            conn.close()

    def _call(self, method: str, path: str, body: bytes | None, log: list[dict],
              deadline: float | None = None) -> tuple[int, dict, bytes]:
        """``_request`` with the retry policy, all before one deadline (``timeout_s`` from now
        unless given); every try is appended to ``log``."""
        c = self.config
        where = f"{_safe_url(c.base_url)}{path}"
        if deadline is None:
            deadline = time.monotonic() + c.timeout_s

        def timed_out(entry: dict) -> BackendError:
            log.append(entry)
            return BackendError(
                "timeout", f"{where} did not answer within {c.timeout_s:g} s",
                hint="a large local model may need more time: raise --timeout", http=log)

        for attempt in range(c.retries + 1):
            t0 = time.monotonic()
            try:
                status, headers, data = self._request(method, path, body, deadline)
            except TimeoutError:
                raise timed_out({"try": attempt + 1, "error": "timeout",
                                 "elapsed_s": round(time.monotonic() - t0, 3)}) from None
            except BackendError as err:
                log.append({"try": attempt + 1, "error": err.kind})
                err.http = tuple(log)
                raise
            except (OSError, http.client.HTTPException, ValueError, EOFError) as err:
                if isinstance(err, ConnectionResetError | http.client.RemoteDisconnected) and \
                        attempt < c.retries:
                    wait = min(c.max_backoff_s, c.backoff_s * 2 ** attempt)
                    if time.monotonic() + wait >= deadline:
                        raise timed_out({"try": attempt + 1, "error": type(err).__name__,
                                         "elapsed_s": round(time.monotonic() - t0, 3)}) \
                            from None
                    log.append({"try": attempt + 1, "error": type(err).__name__, "wait_s": wait})
                    self._sleep(wait)
                    continue
                log.append({"try": attempt + 1, "error": type(err).__name__})
                if isinstance(err, http.client.HTTPException | ValueError | EOFError) and \
                        not isinstance(err, ConnectionResetError | UnicodeError):
                    raise BackendError("malformed", f"{where} did not answer in HTTP "
                                       f"({type(err).__name__})", hint=ENDPOINT_HINT,
                                       http=log) from None
                reason = excerpt(getattr(err, "strerror", None) or type(err).__name__,
                                 self.secrets)
                raise BackendError("unreachable", f"cannot reach {where}: {reason}",
                                   hint=ENDPOINT_HINT, http=log) from None
            entry = {"try": attempt + 1, "status": status,
                     "elapsed_s": round(time.monotonic() - t0, 3)}
            log.append(entry)
            if status in RETRY_STATUSES and attempt < c.retries:
                wait = min(c.max_backoff_s, c.backoff_s * 2 ** attempt)
                asked = _retry_after(headers.get("retry-after"))
                if asked is not None:
                    if asked > c.max_retry_after_s:
                        raise BackendError(
                            "http", f"{where} answered {status} and asked to retry after "
                            f"{asked:g} s, more than the {c.max_retry_after_s:g} s clare waits",
                            hint="try again later", http=log)
                    wait = asked
                if time.monotonic() + wait >= deadline:
                    raise BackendError(
                        "timeout", f"{where} answered {status}; waiting {wait:g} s to retry "
                        f"would pass the {c.timeout_s:g} s timeout",
                        hint="try again later, or raise --timeout", http=log)
                entry["wait_s"] = wait
                self._sleep(wait)
                continue
            return status, headers, data
        raise AssertionError("unreachable")  # pragma: no cover

    def _fail(self, status: int, data: bytes, tries: int, log: list[dict]) -> BackendError:
        quoted = excerpt(data, self.secrets)
        reason = http.client.responses.get(status, "")
        times = f" ({tries} tries)" if tries > 1 else ""
        hint = None
        if status in (401, 403):
            hint = "check the key in OPENAI_API_KEY (or the variable named by --api-key-env)"
        elif status == 404:
            hint = "check --base-url (most servers want the /v1 suffix) and --model"
        elif status == 429 or status >= 500:
            hint = "the server is busy or failing: try again later, or raise --retries"
        return BackendError(
            "http", f"{_safe_url(self.config.base_url)} answered {status} {reason}{times}"
            + (f": {quoted}" if quoted else ""), hint=hint, http=log)

    # -- the interface -----------------------------------------------------------------------

    def resolve_model(self, deadline: float | None = None) -> str:
        """The configured model, or the first one the server lists."""
        if self._model:
            return self._model
        log: list[dict] = []
        status, _, data = self._call("GET", "/models", None, log, deadline)
        if status == 200:
            try:
                listed = parse_json(data)["data"]
                if listed and isinstance(listed[0].get("id"), str) and listed[0]["id"]:
                    self._model = self._scrub(clean_text(listed[0]["id"][:200]))
                    return self._model
            except (ValueError, KeyError, TypeError, AttributeError, IndexError):
                pass
        raise BackendError("malformed", "no model was given and the server lists none",
                           hint="pass --model NAME or set OPENAI_MODEL", http=log)

    def complete(self, messages: Sequence[Message]) -> Completion:
        c = self.config
        t0 = time.monotonic()
        deadline = t0 + c.timeout_s  # one answer: model listing, tries and waits included
        model = self.resolve_model(deadline)
        payload: dict = {"model": model, "messages": [m.to_dict() for m in messages],
                         "stream": False}
        if c.temperature is not None:
            payload["temperature"] = c.temperature
        if c.max_tokens is not None:
            payload["max_tokens"] = c.max_tokens
        log: list[dict] = []
        status, _, data = self._call("POST", "/chat/completions",
                                     json.dumps(payload).encode(), log, deadline)
        elapsed = time.monotonic() - t0
        if status != 200:
            raise self._fail(status, data, len(log), log)
        try:
            doc = parse_json(data)
            choice = doc["choices"][0]
            text = choice["message"]["content"]
            if not isinstance(text, str):
                raise TypeError
        except (ValueError, KeyError, IndexError, TypeError, AttributeError):
            raise BackendError("malformed", "not a chat-completions answer: "
                               f"{excerpt(data, self.secrets, 200)!r}",
                               hint="is --base-url an OpenAI-compatible endpoint (…/v1)?",
                               http=log) from None
        usage = doc.get("usage") if isinstance(doc.get("usage"), dict) else None
        finish = choice.get("finish_reason")
        served = doc.get("model")
        # a server that echoes the key into its answer must not make clare repeat or store it
        return Completion(text=self._scrub(clean_text(text)),
                          model=self._scrub(clean_text(served[:200]) if isinstance(served, str)
                                            and served else model),
                          elapsed_s=round(elapsed, 3),
                          finish_reason=self._scrub(clean_text(finish[:100]))
                          if isinstance(finish, str) else None,
                          usage=None if usage is None else _scrub_json(small_json(usage),
                                                                       self.secrets),
                          http=tuple(log))


def _scrub_json(value: Any, secrets: Sequence[str]) -> Any:
    if isinstance(value, str):
        return redact(value, secrets)
    if isinstance(value, dict):
        return {redact(k, secrets): _scrub_json(v, secrets) for k, v in value.items()}
    if isinstance(value, list):
        return [_scrub_json(v, secrets) for v in value]
    return value


def _retry_after(value: str | None) -> float | None:
    """Seconds to wait from a ``Retry-After`` header (delta-seconds or an HTTP date)."""
    if not value:
        return None
    value = value.strip()
    try:
        seconds = float(value)
    except ValueError:
        pass
    else:
        return None if math.isnan(seconds) else max(0.0, seconds)
    try:
        when = email.utils.parsedate_to_datetime(value)
        if when is None:
            return None
        return max(0.0, when.timestamp() - time.time())
    except (TypeError, ValueError, IndexError, OverflowError):
        return None
