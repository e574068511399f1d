"""`clare sentences --llm`: the sentence engine's LLM route against the scripted loopback server."""

from __future__ import annotations

import json

from chat_server import Reply
from llm_support import ROOT

from clare.distill import sentences as engine
from clare.dsl.llm import transcript as tr

TASK = ROOT / "examples" / "tasks" / "hit_the_switch.clare"


def answer(sentences):
    return "Sure:\n```json\n" + json.dumps({"sentences": sentences}) + "\n```"


def test_llm_route_writes_deduplicated_labelled_sentences(serve, cli, tmp_path):
    cut = engine.make_split(0)
    held_name = cut.heldout["switch"][0]  # a held-out object name must not leak into training
    assert "lever" in cut.train["switch"] and "exit" in cut.train["goal"]
    server = serve([
        # the task: a duplicate, a near duplicate, the canonical sentence and a held-out name
        Reply(text=answer(["Hit the lever, then drive to the exit.",
                           "hit the lever, then drive to the exit!",
                           "Press the switch to open the gate, then go to the goal.",
                           f"Team, press the {held_name} and go to the goal.",
                           "Squad: pull the lever so the door opens, then steer to the end."])),
        Reply(text="not json at all"),  # find_switch, first try: nothing usable
        Reply(text=answer(["Seek out the lever and hit it.", "Find and press the toggle."])),
        Reply(text=answer(["Drive to the exit.", "Head for the finish."])),
    ])
    out = tmp_path / "s.jsonl"
    rc, stdout, err = cli("sentences", TASK, "-o", out, "--n", "0", "--heldout-n", "0",
                          "--llm", "2", "--per-request", "2", "--max-requests", "2",
                          "--base-url", server.base_url, "--model", "m", "--json")
    assert rc == 0, err
    summary = json.loads(stdout)
    assert summary["llm"] == 6 and summary["llm_dropped"]["heldout_term"] == 1
    rows = engine.load_jsonl(out)
    by = {}
    for r in rows:
        by.setdefault(r.state, []).append(r.text)
    assert by[None] == ["Hit the lever, then drive to the exit.",
                        "Squad: pull the lever so the door opens, then steer to the end."]
    assert by["find_switch"] == ["Seek out the lever and hit it.", "Find and press the toggle."]
    assert by["goal"] == ["Drive to the exit.", "Head for the finish."]
    assert all(r.split == "train" and r.generator == "llm:openai" for r in rows)
    # the randomised prompt slots are recorded and asked for
    assert all(r.template.startswith("tone=") for r in rows)
    prompts = [q["json"]["messages"][-1]["content"] for q in server.chat_requests]
    assert len(prompts) == 4 and all("Tone:" in p and "You are" in p for p in prompts)
    assert "Find the switch and press it." in prompts[1]
    recs = list(tr.read(tmp_path / "s.transcript.jsonl"))
    assert [r["type"] for r in recs][0] == "session" and recs[-1]["type"] == "result"


def test_llm_route_reports_labels_that_came_up_short(serve, cli, tmp_path):
    server = serve([Reply(text=answer(["Only one."]))] + [Reply(text="{}")] * 5)
    rc, _, err = cli("sentences", TASK, "-o", tmp_path / "s.jsonl", "--n", "0",
                     "--heldout-n", "0", "--llm", "2", "--max-requests", "2",
                     "--base-url", server.base_url, "--model", "m")
    assert rc == 1
    assert "short: hit_the_switch (llm): 1" in err
