"""`clare translate` against a real chat-completions server on 127.0.0.1, scripted per test.

Each test ends as a user would expect (a task file, or a clear message and exit code, never a
traceback) and checks the transcript saved beside the output.
"""

from __future__ import annotations

import json
import time

from chat_server import Reply
from llm_support import FOUR_FLAGS, RED_INSTRUCTION, RED_TASK, fenced

from clare.dsl import load_task
from clare.dsl.llm import openai_compat
from clare.dsl.llm import transcript as tr

FAST = ["--backoff", "0.01", "--timeout", "5", "--model", "m"]


def translate(cli, server, out, *extra: str):
    return cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o", out,
               "--base-url", server.base_url, *FAST, *extra)


def records(path, kind=None):
    recs = list(tr.read(path))
    return [r for r in recs if kind is None or r["type"] == kind]


def test_code_wrapped_in_prose_and_fences_is_extracted(serve, cli, tmp_path):
    answer = fenced(RED_TASK, "Sure! I decomposed the task into three sub-tasks.",
                    "The `switch` state goes back to `red` when the flag is lost.")
    server = serve([Reply(text=answer)])
    out = tmp_path / "red.clare"
    rc, stdout, err = translate(cli, server, out)
    assert rc == 0, err
    assert "attempt 1" in stdout
    a = load_task(out)
    assert [s.name for s in a.states] == ["red", "switch", "goal"]
    assert a.names(a.run([{"found_red"}, {"found_red", "found_switch"}])) == \
        ["red", "switch", "goal"]
    assert "Sure!" not in out.read_text()
    # the request was a well-formed chat completion
    (req,) = server.chat_requests
    assert req["json"]["model"] == "m"
    assert [m["role"] for m in req["json"]["messages"]] == ["system", "user"]
    assert RED_INSTRUCTION in req["json"]["messages"][1]["content"]
    # transcript: session, one exchange, result
    t = tmp_path / "red.transcript.jsonl"
    kinds = [r["type"] for r in records(t)]
    assert kinds == ["session", "exchange", "result"]
    (ex,) = records(t, "exchange")
    assert ex["answer"] == answer and ex["ok"] is True
    assert ex["messages"] == req["json"]["messages"]
    assert ex["http"][0]["status"] == 200
    assert records(t, "result")[0]["ok"] is True


def test_syntax_error_then_fix(serve, cli, tmp_path):
    broken = RED_TASK.replace('"red": advance_if(has("found_red"), "switch", "red"),',
                              '"red": advance_if(has("found_red") "switch", "red"),')
    server = serve([Reply(text=fenced(broken)), Reply(text=fenced(RED_TASK))])
    out = tmp_path / "red.clare"
    rc, _, err = translate(cli, server, out)
    assert rc == 0, err
    assert load_task(out).num_states == 3
    first, second = records(tmp_path / "red.transcript.jsonl", "exchange")
    assert not first["ok"] and second["ok"]
    syntax = [d for d in first["diagnostics"] if d["code"] == "E001"]
    assert syntax and syntax[0]["line"] == 14  # line 14 of the answer (prose + fence included)
    # the diagnostics went back as the next message, after the wrong answer
    msgs = server.chat_requests[1]["json"]["messages"]
    assert [m["role"] for m in msgs] == ["system", "user", "assistant", "user"]
    assert msgs[2]["content"] == fenced(broken)
    assert "E001" in msgs[3]["content"] and "line 14" in msgs[3]["content"]


def test_unknown_event_then_fix(serve, cli, tmp_path):
    # an event the environment does not have (declared, so the language itself accepts it)
    wrong = RED_TASK.replace('"found_purple", "found_switch"]',
                             '"found_purple", "found_switch", "found_gate"]') \
        .replace('has("found_switch")', 'all_of(has("found_switch"), has("found_gate"))')
    # and an undeclared one (the language rejects it)
    undeclared = RED_TASK.replace('has("found_red"), "switch"', 'has("found_redd"), "switch"')
    server = serve([Reply(text=fenced(wrong)), Reply(text=fenced(undeclared)),
                    Reply(text=fenced(RED_TASK))])
    out = tmp_path / "red.clare"
    rc, stdout, err = translate(cli, server, out)
    assert rc == 0, err
    assert "attempt 3" in stdout
    ex = records(tmp_path / "red.transcript.jsonl", "exchange")
    assert [d["code"] for d in ex[0]["diagnostics"] if d["severity"] == "error"] == ["T301"]
    assert any("found_gate" in d["message"] for d in ex[0]["diagnostics"] if d["code"] == "T301")
    assert [d["code"] for d in ex[1]["diagnostics"] if d["severity"] == "error"] == ["E040"]
    second_feedback = server.chat_requests[2]["json"]["messages"][-1]["content"]
    assert "E040" in second_feedback and "found_red" in second_feedback  # did-you-mean hint
    assert load_task(out).events == ("found_red", "found_green", "found_blue", "found_purple",
                                     "found_switch")


def test_failing_expectation_then_fix(serve, cli, tmp_path):
    # plausible but wrong: forgets that a lost flag sends the team back
    forgetful = RED_TASK.replace('''advance_case(
        (has("found_switch"), "goal"),
        (not_has("found_red"), "red"),
        default="switch",
    )''', 'advance_if(has("found_switch"), "goal", "switch")')
    server = serve([Reply(text=fenced(forgetful)), Reply(text=fenced(RED_TASK))])
    out = tmp_path / "red.clare"
    rc, _, err = translate(cli, server, out, "--expect", "found_red;found_red,found_switch -> goal",
                           "--expect", "found_red;- -> red")
    assert rc == 0, err
    first, second = records(tmp_path / "red.transcript.jsonl", "exchange")
    (failed,) = [d for d in first["diagnostics"] if d["code"] == "T303"]
    assert "found_red;-" in failed["message"] and "red -> switch -> switch" in failed["message"]
    assert "T303" in server.chat_requests[1]["json"]["messages"][-1]["content"]
    # the expectations were in the first prompt too
    assert "found_red;- -> red" in server.chat_requests[0]["json"]["messages"][1]["content"]
    a = load_task(out)
    assert a.names(a.run([{"found_red"}, set()])) == ["red", "switch", "red"]
    assert "found_red;- -> red" in out.read_text()  # recorded in the file's header


def test_garbage_until_attempts_run_out(serve, cli, tmp_path):
    garbage = ["I am sorry, I cannot help with that.",
               fenced("def automaton():\n    return 42\n"),
               "{not even close"]
    server = serve([Reply(text=g) for g in garbage])
    out = tmp_path / "red.clare"
    rc, _, err = translate(cli, server, out, "--max-attempts", "3")
    assert rc == 1
    assert not out.exists()
    assert "no task file written: 3 attempt(s)" in err
    assert "Traceback" not in err
    assert len(server.chat_requests) == 3
    ex = records(tmp_path / "red.transcript.jsonl", "exchange")
    assert [e["answer"] for e in ex] == garbage
    assert all(not e["ok"] and e["diagnostics"] for e in ex)
    assert ex[0]["diagnostics"][0]["code"] == "T305"
    (result,) = records(tmp_path / "red.transcript.jsonl", "result")
    assert result["ok"] is False and result["attempts"] == 3
    assert result["diagnostics"] == ex[-1]["diagnostics"]
    # the last diagnostics are printed
    assert ex[-1]["diagnostics"][0]["code"] in err


def test_timeout_is_a_clear_error(serve, cli, tmp_path):
    server = serve([Reply(text=fenced(RED_TASK), delay=3.0)])
    out = tmp_path / "red.clare"
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS, "-o", out,
                     "--base-url", server.base_url, "--model", "m", "--timeout", "0.3")
    # the server does answer, correctly, after 3 s: a client that waited for it would have
    # written the task and exited 0
    assert rc == 1
    assert "did not answer within 0.3 s" in err and "--timeout" in err
    assert "Traceback" not in err and not out.exists()
    recs = records(tmp_path / "red.transcript.jsonl")
    assert [r["type"] for r in recs] == ["session", "error", "result"]
    assert recs[1]["kind"] == "timeout" and recs[1]["http"][0]["error"] == "timeout"
    assert len(server.chat_requests) == 1  # a timeout is not retried


def test_429_then_success_honours_retry_after(serve, cli, tmp_path, monkeypatch):
    server = serve([Reply(status=429, headers={"Retry-After": "0.3"}),
                    Reply(status=429, headers={"Retry-After": "0"}),
                    Reply(text=fenced(RED_TASK))])
    out = tmp_path / "red.clare"
    slept = []
    real_init = openai_compat.OpenAIBackend.__init__

    def init(self, config, *, sleep=time.sleep):
        real_init(self, config, sleep=lambda s: (slept.append(s), sleep(s)))

    monkeypatch.setattr(openai_compat.OpenAIBackend, "__init__", init)
    rc, _, err = translate(cli, server, out)
    assert rc == 0, err
    assert slept == [0.3, 0.0]  # the waits the server asked for, not the backoff's
    (ex,) = records(tmp_path / "red.transcript.jsonl", "exchange")
    assert [h["status"] for h in ex["http"]] == [429, 429, 200]
    assert ex["http"][0]["wait_s"] == 0.3 and ex["http"][1]["wait_s"] == 0.0
    assert load_task(out).num_states == 3


def test_retry_after_beyond_the_cap_gives_up(serve, cli, tmp_path):
    server = serve([Reply(status=429, headers={"Retry-After": "3600"})])
    rc, _, err = translate(cli, server, tmp_path / "red.clare")
    assert rc == 1 and "asked to retry after 3600 s" in err
    assert len(server.chat_requests) == 1


def test_500s_are_retried_a_bounded_number_of_times(serve, cli, tmp_path):
    server = serve([Reply(status=500)] * 4)
    out = tmp_path / "red.clare"
    rc, _, err = translate(cli, server, out, "--retries", "3")
    assert rc == 1
    assert "answered 500 Internal Server Error (4 tries)" in err
    assert "Traceback" not in err and not out.exists()
    assert len(server.chat_requests) == 4
    (error,) = records(tmp_path / "red.transcript.jsonl", "error")
    assert [h["status"] for h in error["http"]] == [500] * 4
    # exponential backoff between the tries (0.01, 0.02, 0.04)
    assert [h.get("wait_s") for h in error["http"]] == [0.01, 0.02, 0.04, None]


def test_503_then_success(serve, cli, tmp_path):
    server = serve([Reply(status=503), Reply(status=502), Reply(text=fenced(RED_TASK))])
    rc, _, err = translate(cli, server, tmp_path / "red.clare")
    assert rc == 0, err
    assert len(server.chat_requests) == 3


def test_other_4xx_are_not_retried_and_say_what_to_check(serve, cli, tmp_path):
    server = serve([Reply(status=401, body='{"error": "bad key"}')])
    rc, _, err = translate(cli, server, tmp_path / "red.clare")
    assert rc == 1 and "401" in err and "OPENAI_API_KEY" in err
    assert len(server.chat_requests) == 1


def test_no_endpoint_configured_says_how_to_point_at_one(cli, tmp_path):
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS,
                     "-o", tmp_path / "red.clare")
    assert rc == 2
    assert "no LLM endpoint is configured" in err
    assert "--base-url" in err and "OPENAI_BASE_URL" in err and "llama" in err
    assert "Traceback" not in err


def test_unreachable_endpoint_says_how_to_point_at_one(serve, cli, tmp_path):
    server = serve([])
    url = server.base_url
    server.stop()  # nothing listens there any more
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS,
                     "-o", tmp_path / "red.clare", "--base-url", url, "--model", "m",
                     "--timeout", "2")
    assert rc == 1
    assert "cannot reach" in err and "OPENAI_BASE_URL" in err
    assert "Traceback" not in err


def test_model_is_taken_from_the_server_when_not_given(serve, cli, tmp_path):
    server = serve([Reply(text=fenced(RED_TASK))], model="served-model")
    rc, _, err = cli("translate", RED_INSTRUCTION, "--env", FOUR_FLAGS,
                     "-o", tmp_path / "red.clare", "--base-url", server.base_url)
    assert rc == 0, err
    assert server.requests[0]["method"] == "GET" and server.requests[0]["path"] == "/v1/models"
    assert server.chat_requests[0]["json"]["model"] == "served-model"
    (session,) = records(tmp_path / "red.transcript.jsonl", "session")
    assert session["backend"]["base_url"] == server.base_url


def test_malformed_answer_is_a_clear_error(serve, cli, tmp_path):
    server = serve([Reply(raw=b"<html>not json</html>")])
    rc, _, err = translate(cli, server, tmp_path / "red.clare")
    assert rc == 1 and "not a chat-completions answer" in err and "Traceback" not in err


def test_json_outcome(serve, cli, tmp_path):
    server = serve([Reply(text=fenced(RED_TASK))])
    rc, out, _ = translate(cli, server, tmp_path / "red.clare", "--json")
    assert rc == 0
    doc = json.loads(out)
    assert doc["ok"] and doc["attempts"] == 1 and doc["output"].endswith("red.clare")


def test_existing_output_is_not_overwritten_without_force(serve, cli, tmp_path):
    out = tmp_path / "red.clare"
    out.write_text("# mine\n")
    server = serve([Reply(text=fenced(RED_TASK))])
    rc, _, err = translate(cli, server, out)
    assert rc == 2 and "--force" in err and out.read_text() == "# mine\n"
    assert server.chat_requests == []
    rc, _, err = translate(cli, server, out, "--force")
    assert rc == 0 and "TASK =" in out.read_text()
