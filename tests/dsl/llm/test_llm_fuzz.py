"""Fuzzing the LLM client (issue 14): hypothesis generates whole HTTP responses (status lines,
headers, framing, bodies, split points and delays) that a loopback server sends byte for byte to
``clare translate``. Whatever arrives, clare ends with exit 0 or 1 and no traceback, within
``--timeout`` (+ slack), writes strict-JSON transcripts, and never writes or prints a piece of the
key of 12 characters or more.

``slow``: 500 cases in CI's smaller form (``CLARE_SLOW_SCALE`` 0.1, the default), 5000 at 1.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import time
from pathlib import Path

import pytest
from chat_server import Raw, RawServer
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from llm_support import FOUR_FLAGS, RED_INSTRUCTION, RED_TASK, fenced

from clare.cli import main

SCALE = float(os.environ.get("CLARE_SLOW_SCALE", "0.1"))
CASES = max(500, int(5000 * SCALE))
KEY = "sk-fuzz-ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
PIECES = [KEY[i:i + 12] for i in range(len(KEY) - 11)]
TIMEOUT = 0.5
#: generous, since a shared CI machine can stall any single case for a second or two; the
#: deterministic trickle tests (test_llm_hostile.py) pin the issue's bound of --timeout + 1 s,
#: and a trickle here lasts far longer than this unless it is cut off
SLACK = 4.0

ECHOES = st.sampled_from([
    "", KEY, f"Bearer {KEY}", KEY[:30], KEY[4:], KEY[10:25], KEY[:12] + " " + KEY[12:],
    json.dumps(KEY)[1:-1], "\\u0073" + KEY[1:],
])


def _json_text(draw) -> str:
    """Text for a JSON string: task code, prose, unicode, lone surrogate escapes, the key."""
    base = draw(st.sampled_from([fenced(RED_TASK), "I cannot do that.", "", "```python\n```"]))
    noise = draw(st.text(max_size=40))
    escaped = json.dumps(base + noise)[1:-1]
    extra = draw(st.sampled_from(["", "\\udcff", "\\ud800", "\\udfff\\ud800", "\\u0000"]))
    return escaped + extra + draw(ECHOES)


@st.composite
def bodies(draw) -> bytes:
    kind = draw(st.sampled_from(["chat"] * 4 + ["nested", "bytes", "json", "numbers"]))
    if kind == "chat":
        content = draw(st.sampled_from(['"' + _json_text(draw) + '"', "null", "42", "[]",
                                        '{"a": 1}']))
        model = draw(st.sampled_from(['"m"', '"m\\udcff"', "NaN", "1e999", "[]", '""',
                                      '"' + draw(ECHOES) + '"']))
        usage = draw(st.sampled_from(["{}", '{"prompt_tokens": NaN}', '{"t": Infinity}',
                                      '{"t": -1e400, "d": {"x": NaN}}', "null", '"x"']))
        finish = draw(st.sampled_from(['"stop"', "null", "7", '"\\udcff"']))
        choices = draw(st.sampled_from([
            '[{"message": {"content": C}, "finish_reason": F}]', "[]", "null", '[{}]',
            '[{"message": null}]', '{"0": 1}']))
        doc = ('{"model": M, "choices": ' + choices + ', "usage": U}').replace(
            "C", content, 1).replace("F", finish, 1).replace("M", model, 1).replace(
            "U", usage, 1)
        return doc.encode("utf-8", "surrogatepass")
    if kind == "nested":
        n = draw(st.sampled_from([10, 63, 64, 65, 1000, 5000, 100_000]))
        opener = draw(st.sampled_from([b"[", b'{"a":', b"[{\"a\":"]))
        return opener * n + b"1" + draw(st.sampled_from([b"]", b"}", b"}]"])) * n
    if kind == "numbers":
        return b'{"choices": [{"message": {"content": "x"}}], "usage": {"n": 1' + b"0" * \
            draw(st.integers(0, 400)) + b'}}'
    if kind == "json":
        return json.dumps(draw(st.recursive(
            st.none() | st.booleans() | st.floats() | st.text(max_size=10),
            lambda xs: st.lists(xs, max_size=3) | st.dictionaries(st.text(max_size=5), xs,
                                                                  max_size=3),
            max_leaves=10))).encode()
    return draw(st.binary(max_size=300)) + draw(ECHOES).encode()


HEADER_LINES = st.sampled_from([
    b"Retry-After: 0", b"Retry-After: 0.01", b"Retry-After: nan", b"Retry-After: inf",
    b"Retry-After: -5", b"Retry-After: 1e9", b"Retry-After: Wed, 21 Oct 2015 07:28:00 GMT",
    b"Retry-After: Fri, 31 Dec 9999 23:59:59 GMT", b"Retry-After: soon", b"Retry-After:",
    b"Content-Type: text/html", b"X-Junk: \xff\xfe\x00", b"no colon here", b": empty name",
    b"X-Long: " + b"a" * 70_000, b"Connection: close", b"Connection: keep-alive",
    b"Transfer-Encoding: gzip", b"Content-Length: 12, 13",
])


@st.composite
def responses(draw) -> Raw:
    code = draw(st.sampled_from([200] * 6 + [201, 204, 301, 400, 401, 403, 404, 418, 429, 500,
                                             502, 503, 599, 99, 1000]))
    status = draw(st.sampled_from([f"HTTP/1.1 {code} OK", f"HTTP/1.0 {code} Reason",
                                   f"HTTP/1.1 {code}", "HTTP/1.1 abc OK", "ICY 200 OK",
                                   "HTTP/2 200", ""])).encode()
    if draw(st.integers(0, 19)) == 0:
        status = draw(st.binary(max_size=30))
    body = draw(bodies())
    if code != 200 and draw(st.booleans()):
        body = b'{"error": {"message": "' + draw(ECHOES).encode() + b'"}} ' + b"x" * \
            draw(st.integers(0, 400)) + draw(ECHOES).encode()
    framing = draw(st.sampled_from(["length"] * 3 + ["short", "long", "bad", "chunked",
                                                     "chunked-bad", "close"]))
    head = [status] + draw(st.lists(HEADER_LINES, max_size=4))
    if framing in ("length", "short", "long", "bad"):
        n = {"length": len(body), "short": max(0, len(body) - 5), "long": len(body) + 5}.get(
            framing)
        head.append(b"Content-Length: " + (str(n).encode() if n is not None else b"x7"))
        payload = body
    elif framing.startswith("chunked"):
        head.append(b"Transfer-Encoding: chunked")
        size = draw(st.integers(1, 64))
        chunks = [body[i:i + size] for i in range(0, len(body), size)]
        payload = b"".join(b"%x\r\n%s\r\n" % (len(c), c) for c in chunks)
        payload += b"zz\r\n" if framing == "chunked-bad" else b"0\r\n\r\n"
    else:
        head.append(b"Connection: close")
        payload = body
    data = b"\r\n".join(head) + b"\r\n\r\n" + payload
    # delivery: at once, in pieces with tiny delays, or (rarely) trickled past the deadline
    cuts = sorted(draw(st.lists(st.integers(0, len(data)), max_size=4)))
    pieces, last = [], 0
    for c in [*cuts, len(data)]:
        pieces.append((data[last:c], draw(st.sampled_from([0.0, 0.0, 0.001, 0.005]))))
        last = c
    # hypothesis favours boundary values (0, the ends of a range): a residue is rarely one, so
    # about 1 case in 50 trickles and 1 in 50 holds, not 1 in 4
    rare = draw(st.integers(0, 10**9)) % 50
    if rare == 17:  # then held open: if not cut off, at least 10 s
        i = draw(st.integers(0, len(data)))
        pieces = [(data[:i], 0.0)] + [(data[j:j + 1], 0.05) for j in range(i, len(data))]
        return Raw(pieces + [(b"", 10.0)], hold=True)
    hold = framing == "close" and rare == 33  # no length, never closed
    return Raw(pieces, hold=hold)


@pytest.fixture(scope="module")
def server():
    with RawServer(lambda _req: Raw()) as s:
        yield s


def _strict(line: str) -> dict:
    def no_constants(c):
        raise ValueError(c)

    return json.loads(line, parse_constant=no_constants)


@pytest.mark.slow
@settings(max_examples=CASES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(response=responses())
def test_any_http_response_ends_cleanly_in_time_and_leaks_no_key(server, monkeypatch, response):
    monkeypatch.setenv("CLARE_TEST_KEY", KEY)
    server.respond = lambda _req: response
    with tempfile.TemporaryDirectory() as tmp:
        out, err = io.StringIO(), io.StringIO()
        t0 = time.monotonic()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["translate", RED_INSTRUCTION, "--env", str(FOUR_FLAGS), "-o",
                       f"{tmp}/red.clare", "--base-url", server.base_url, "--model", "m",
                       "--api-key-env", "CLARE_TEST_KEY", "--timeout", str(TIMEOUT),
                       "--retries", "1", "--backoff", "0", "--max-attempts", "1"])
        elapsed = time.monotonic() - t0
        files = {p.name: p.read_bytes().decode("utf-8") for p in Path(tmp).iterdir()}
    assert rc in (0, 1), err.getvalue()
    assert "Traceback" not in err.getvalue()
    assert elapsed < TIMEOUT + SLACK, f"held for {elapsed:.2f} s"
    for line in files["red.transcript.jsonl"].splitlines():
        _strict(line)
    assert ("red.clare" in files) == (rc == 0)
    for text in (out.getvalue(), err.getvalue(), *files.values()):
        for piece in PIECES:
            assert piece not in text, piece
