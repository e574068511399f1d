"""Regression tests of issue 14 (hardening), LLM side: each named after the fault it pins, each
against a loopback server scripted to behave as a hostile or broken endpoint would."""

from __future__ import annotations

import json
import time

import pytest
from chat_server import Raw, RawServer, Reply
from llm_support import FOUR_FLAGS, RED_INSTRUCTION, RED_TASK, ROOT, fenced

from clare.dsl.llm import BackendError, Message, OpenAIBackend, OpenAIConfig
from clare.dsl.llm import transcript as tr

KEY = "sk-hostile-0123456789abcdefGHIJKLM"  # 34 characters, like the issue's
assert len(KEY) == 34
TIMEOUT = 1.0


def key_pieces(key: str = KEY, n: int = 12) -> list[str]:
    return [key[i:i + n] for i in range(len(key) - n + 1)]


def assert_no_key_piece(*texts: str) -> None:
    for text in texts:
        for piece in key_pieces():
            assert piece not in text, f"a piece of the key leaked: {piece!r}"


def translate(cli, base_url, out, *extra):
    return cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o", out, "--base-url",
               base_url, "--model", "m", "--backoff", "0.01", "--timeout", str(TIMEOUT),
               *extra)


def written(tmp_path) -> str:
    return "".join(p.read_text(encoding="utf-8", errors="replace")
                   for p in tmp_path.rglob("*") if p.is_file())


def strict_records(path) -> list[dict]:
    """Every line of a transcript parses as *strict* JSON (no NaN, no Infinity)."""
    def no_constants(c):
        raise ValueError(f"non-standard JSON constant {c}")

    lines = path.read_text(encoding="utf-8").splitlines()
    return [json.loads(line, parse_constant=no_constants) for line in lines]


# -- time: a trickling server is cut off within --timeout + 1 s --------------------------------

CHAT = json.dumps({"choices": [{"message": {"content": fenced(RED_TASK)}}]}).encode()
#: (sent at once, then trickled one byte every 0.05 s)
TRICKLES = {
    "content-length": (b"", b"HTTP/1.1 200 OK\r\nContent-Length: %d\r\n\r\n" % len(CHAT) + CHAT),
    "chunked": (b"", b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n"
                + b"".join(b"1\r\n" + CHAT[i:i + 1] + b"\r\n" for i in range(len(CHAT)))),
    "endless-header-line": (b"", b"HTTP/1.1 200 OK\r\nX-Slow: " + b"a" * 100_000),
    "endless-status-line": (b"", b"HTTP/1.1 200 " + b"O" * 100_000),
    # http.client lets go of the connection's socket for these: the body must still be cut off
    "http-1.0-body": (b"HTTP/1.0 200 OK\r\n\r\n", CHAT),
    "connection-close-body": (b"HTTP/1.1 200 OK\r\nConnection: close\r\n\r\n", CHAT),
}


@pytest.mark.parametrize("how", sorted(TRICKLES))
def test_trickling_server_is_cut_off_within_the_timeout(cli, tmp_path, how):
    burst, trickled = TRICKLES[how]
    slow = Raw([(burst, 0.0)] + Raw.trickle(trickled, every=0.05).pieces, hold=True)
    with RawServer(lambda _req: slow) as server:
        t0 = time.monotonic()
        rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare")
        elapsed = time.monotonic() - t0
    assert elapsed < TIMEOUT + 1.0, f"held for {elapsed:.1f} s"
    assert rc == 1 and "did not answer within 1 s" in err and "Traceback" not in err
    (error,) = [r for r in strict_records(tmp_path / "red.transcript.jsonl")
                if r["type"] == "error"]
    assert error["kind"] == "timeout"


def test_retries_and_their_waits_stay_within_the_timeout(cli, tmp_path):
    """503s that each come back in time do not add up past --timeout: one deadline for one
    answer, tries and backoff waits included."""
    slow_503 = b"HTTP/1.1 503 Busy\r\nContent-Length: 0\r\n\r\n"
    with RawServer(lambda _req: Raw([(slow_503, 0.4)])) as server:
        t0 = time.monotonic()
        rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare", "--retries", "10",
                               "--backoff", "0.05")
        elapsed = time.monotonic() - t0
    assert rc == 1 and elapsed < TIMEOUT + 1.0 and "Traceback" not in err
    assert "1 s" in err


# -- depth, text, numbers ------------------------------------------------------------------------

def test_deeply_nested_json_body_is_a_malformed_answer_not_a_recursion_error(serve, cli, tmp_path):
    from clare.dsl.llm.openai_compat import parse_json

    server = serve([Reply(raw=b"[" * 5000 + b"]" * 5000)])
    rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare")
    assert rc == 1 and "not a chat-completions answer" in err and "Traceback" not in err
    with pytest.raises(ValueError, match="nested too deeply"):
        parse_json(b'{"a": ' * 100_000 + b"1" + b"}" * 100_000)
    # brackets inside strings are not nesting
    assert parse_json(json.dumps({"t": "[" * 5000}).encode()) == {"t": "[" * 5000}


def _chat_body(content: str, model: str = "m", usage: str = "{}") -> bytes:
    head = json.dumps({"model": "MODEL", "choices": [{"message": {"content": "CONTENT"},
                                                      "finish_reason": "stop"}]})
    return (head.replace('"MODEL"', json.dumps(model)).replace('"CONTENT"', content)
            .replace("}]}", "}], \"usage\": " + usage + "}")).encode()


def test_lone_surrogate_in_answer_or_model_keeps_the_transcript_whole(serve, cli, tmp_path):
    content = json.dumps(fenced(RED_TASK))[:-1] + '\\udcff"'  # a lone surrogate escape
    body = _chat_body(content, model="m\udcff")
    server = serve([Reply(raw=body)])
    rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare")
    assert rc == 0, err
    recs = strict_records(tmp_path / "red.transcript.jsonl")
    assert [r["type"] for r in recs] == ["session", "exchange", "result"]
    assert recs[1]["answer"].endswith("\ufffd")
    assert "\ufffd" in (tmp_path / "red.clare").read_text(encoding="utf-8")  # the header's model


def test_nan_in_usage_is_written_as_strict_json(serve, cli, tmp_path):
    body = _chat_body(json.dumps(fenced(RED_TASK)),
                      usage='{"prompt_tokens": NaN, "total_tokens": Infinity, "x": 1e999}')
    server = serve([Reply(raw=body)])
    rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare")
    assert rc == 0, err
    (ex,) = [r for r in strict_records(tmp_path / "red.transcript.jsonl")
             if r["type"] == "exchange"]
    assert ex["usage"] == {"prompt_tokens": None, "total_tokens": None, "x": None}


# -- the key -------------------------------------------------------------------------------------

def test_key_echoed_across_the_excerpt_cut_leaks_no_piece(serve, cli, tmp_path, monkeypatch):
    """The issue's leak: the body was cut at 300 characters before the key was scrubbed, so a key
    that straddles the cut survived in part (30 of 34 characters)."""
    monkeypatch.setenv("CLARE_TEST_KEY", KEY)
    prefix = len(" (you sent Bearer ")
    server = serve([Reply(status=401, body="x" * (300 - prefix - 30), echo_auth=True)])
    rc, out, err = translate(cli, server.base_url, tmp_path / "red.clare",
                             "--api-key-env", "CLARE_TEST_KEY")
    assert rc == 1 and "401" in err
    assert server.chat_requests[0]["headers"]["Authorization"] == f"Bearer {KEY}"
    assert_no_key_piece(out, err, written(tmp_path))


def test_key_echoed_across_the_malformed_answer_cut_leaks_no_piece(cli, tmp_path, monkeypatch):
    """Same, on the 'not a chat-completions answer' path (cut at 200)."""
    monkeypatch.setenv("CLARE_TEST_KEY", KEY)

    def respond(request: bytes) -> Raw:
        auth = [line for line in request.split(b"\r\n") if line.lower().startswith(
            b"authorization:")][0].split(b":", 1)[1].strip()
        body = b"<" * 180 + auth + b">"
        return Raw([(b"HTTP/1.1 200 OK\r\nContent-Length: %d\r\n\r\n" % len(body) + body, 0)])

    with RawServer(respond) as server:
        rc, out, err = translate(cli, server.base_url, tmp_path / "red.clare",
                                 "--api-key-env", "CLARE_TEST_KEY")
    assert rc == 1 and "not a chat-completions answer" in err
    assert_no_key_piece(out, err, written(tmp_path))


def test_every_long_piece_of_the_key_is_redacted():
    from clare.dsl.llm.openai_compat import MIN_SECRET_PART, excerpt, redact

    for piece in key_pieces(n=MIN_SECRET_PART):
        text = f"before {piece} after"
        assert redact(text, [KEY]) == "before [redacted] after"
    # pieces joined by other text, the key twice, the key in pieces of 8 next to each other
    assert redact(f"{KEY[:20]}--{KEY[10:]}", [KEY]) == "[redacted]--[redacted]"
    assert KEY[:12] not in redact(KEY[:12] + KEY, [KEY])
    assert redact("nothing here", [KEY]) == "nothing here"
    # a short secret is still scrubbed whole, not in pieces
    assert redact("pw=abcd1234!", ["abcd1234"]) == "pw=[redacted]!"
    # scrubbed before cut: the cut cannot leave a piece
    assert KEY[:10] not in excerpt(b"x" * 290 + KEY.encode(), [KEY])


def test_key_echoed_in_the_answer_and_model_is_scrubbed_from_the_completion(serve):
    body = _chat_body(json.dumps(f"text {KEY[3:]} text"), model=f"model-{KEY[:15]}")
    server = serve([Reply(raw=body)])
    cfg = OpenAIConfig(base_url=server.base_url, model="m", api_key=KEY, retries=0)
    c = OpenAIBackend(cfg).complete([Message("user", "hi")])
    assert_no_key_piece(c.text, c.model)


# -- options and outputs -------------------------------------------------------------------------

@pytest.mark.parametrize("option", [["--timeout", "nan"], ["--timeout", "inf"],
                                    ["--timeout=-inf"], ["--backoff", "nan"],
                                    ["--temperature", "nan"]])
def test_non_finite_option_is_a_usage_error(cli, tmp_path, option):
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o",
                     tmp_path / "red.clare", "--base-url", "http://127.0.0.1:9/v1", "--model",
                     "m", *option)
    assert rc == 2 and "finite" in err and "Traceback" not in err


@pytest.mark.parametrize("url", ["http://127.0.0.1:99999/v1", "http://127.0.0.1:0/v1",
                                 "http://[::1/v1", "http://[zz::1]/v1", "http://a b/v1",
                                 "http://user:hunter2pass@[::1/v1"])
def test_bad_base_url_is_a_usage_error(cli, tmp_path, url):
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o",
                     tmp_path / "red.clare", "--base-url", url, "--model", "m")
    assert rc == 2 and "base URL" in err and "Traceback" not in err
    assert "hunter2pass" not in err


def test_key_that_a_header_cannot_carry_is_a_usage_error_that_does_not_show_it(
        cli, tmp_path, monkeypatch):
    monkeypatch.setenv("CLARE_TEST_KEY", "sk-line\nbreak-0123456789")
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o",
                     tmp_path / "red.clare", "--base-url", "http://127.0.0.1:9/v1", "--model",
                     "m", "--api-key-env", "CLARE_TEST_KEY")
    assert rc == 2 and "HTTP header" in err and "break-0123456789" not in err


def test_output_that_is_a_directory_fails_before_the_model_is_asked(serve, cli, tmp_path):
    server = serve([Reply(text=fenced(RED_TASK))])
    folder = tmp_path / "out"
    folder.mkdir()
    rc, _, err = translate(cli, server.base_url, folder)
    assert rc == 2 and "is a directory" in err and "Traceback" not in err
    rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare", "--transcript", folder)
    assert rc == 2 and "is a directory" in err
    assert server.chat_requests == []  # nothing was asked, nothing paid for


def test_paraphrase_output_that_is_a_directory_fails_before_the_model_is_asked(serve, cli,
                                                                             tmp_path):
    server = serve([Reply(text="[]")])
    folder = tmp_path / "out.toml"
    folder.mkdir()
    task = ROOT / "examples" / "tasks" / "flag_return.clare"
    rc, _, err = cli("paraphrase", task, "-o", folder, "--base-url", server.base_url,
                     "--model", "m")
    assert rc == 2 and "is a directory" in err and "Traceback" not in err
    assert server.chat_requests == []


def test_http_errors_are_backend_errors_with_scrubbed_excerpts(serve):
    server = serve([Reply(status=418, body="\x1b[31mred\x1b[0m " + KEY)])
    cfg = OpenAIConfig(base_url=server.base_url, model="m", api_key=KEY, retries=0)
    with pytest.raises(BackendError) as info:
        OpenAIBackend(cfg).complete([Message("user", "hi")])
    assert info.value.kind == "http" and "\x1b" not in str(info.value)
    assert_no_key_piece(str(info.value))


def test_transcript_read_back_of_a_hostile_exchange(serve, cli, tmp_path):
    server = serve([Reply(raw=_chat_body('"\\ud800\\udc00 ok \\udfff"'))])
    translate(cli, server.base_url, tmp_path / "red.clare", "--max-attempts", "1")
    recs = list(tr.read(tmp_path / "red.transcript.jsonl"))
    (ex,) = [r for r in recs if r["type"] == "exchange"]
    assert ex["answer"] == "\U00010000 ok \ufffd"  # a valid pair kept, a lone half replaced


def test_deep_or_wide_usage_is_cut_before_the_transcript(serve, cli, tmp_path):
    deep = '{"a": ' * 500 + "1" + "}" * 500
    wide = "{" + ", ".join(f'"k{i}": {i}' for i in range(1000)) + "}"
    body = _chat_body(json.dumps(fenced(RED_TASK)), usage='{"deep": D, "wide": W}'.replace(
        "D", deep).replace("W", wide))
    server = serve([Reply(raw=body)])
    rc, _, err = translate(cli, server.base_url, tmp_path / "red.clare")
    assert rc == 0, err
    (ex,) = [r for r in strict_records(tmp_path / "red.transcript.jsonl")
             if r["type"] == "exchange"]
    assert ex["usage"]["deep"] == {"a": {"a": {"a": None}}}
    assert len(ex["usage"]["wide"]) == 64
