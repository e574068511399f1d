"""`clare sentences --toml` is the one route that `clare paraphrase` (now a deprecated alias)
was: LLM sentences into a TOML paraphrase file's train lists, never its held-out lists."""

from __future__ import annotations

import json
import shutil
import tomllib

from chat_server import Reply
from llm_support import ROOT

TASK = ROOT / "examples" / "tasks" / "hit_the_switch.clare"


def _answer(task, states):
    return json.dumps({"task": task, "states": states})


def _run(serve, cli, folder, command):
    folder.mkdir()
    path = folder / "hit_the_switch.clare"
    shutil.copy(TASK, path)
    reply = _answer(["Push the button and then drive to your goal.",
                     "Team, hit the switch so the gate opens, then move to the goals."],
                    {"find_switch": ["Locate the button and push it."],
                     "goal": ["Drive to your goal."]})
    server = serve([Reply(text=reply)])
    rc, _, err = cli(*command(path), "--base-url", server.base_url, "--model", "m")
    data = tomllib.loads((folder / "hit_the_switch.paraphrases.toml").read_text())
    return rc, err, data


def test_sentences_toml_writes_what_paraphrase_wrote(serve, cli, tmp_path):
    rc, err, new = _run(serve, cli, tmp_path / "a",
                        lambda p: ("sentences", p, "--toml", "--llm", "2", "--state-n", "1"))
    assert rc == 0, err
    rc, err, old = _run(serve, cli, tmp_path / "b",
                        lambda p: ("paraphrase", p, "--n", "2", "--state-n", "1"))
    assert rc == 0, err
    assert "deprecated" in err and "clare sentences" in err
    assert new == old
    assert new["task"]["train"] == [
        "Push the button and then drive to your goal.",
        "Team, hit the switch so the gate opens, then move to the goals."]
    assert "heldout" not in new["task"]


def test_sentences_toml_takes_one_task_file_and_needs_llm(cli, tmp_path):
    rc, _, err = cli("sentences", TASK, TASK, "--toml", "--llm", "2")
    assert rc == 2 and "one task file" in err
    rc, _, err = cli("sentences", TASK, "--toml")
    assert rc == 2 and "--llm" in err
    rc, _, err = cli("sentences", TASK)
    assert rc == 2 and "-o OUT.jsonl" in err
