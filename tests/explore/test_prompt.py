"""The LLM route: the thesis template filled from a label, answers kept, transcript written."""

from __future__ import annotations

import json

from clare.dsl.llm.backends import Completion
from clare.dsl.llm.transcript import Transcript
from clare.explore import prompt
from clare.explore.labels import sample_labels


class Echo:
    """A backend with canned answers, the last a near duplicate of the first."""

    name = "echo"

    def __init__(self) -> None:
        self.prompts: list[str] = []

    def complete(self, messages):
        self.prompts.append(messages[-1].content)
        answers = ("Search the north-east corner for two red targets, I am sure.",
                   "Blue beacons, three of them, sit in the tiny centre patch.",
                   "Sweep the western edge quickly; maybe one green crate is there.",
                   "Search the north-east corner for two red targets. I am sure!")
        return Completion(answers[len(self.prompts) - 1], model="echo-1")

    def describe(self):
        return {"backend": "echo"}


def test_prompt_fills_every_slot_of_the_thesis_template():
    lab = sample_labels(1, seed=2)[0]
    text = prompt.fill_prompt(lab, "urgent")
    assert f"finding {lab.count} targets" in text
    assert f"highlights a {lab.colour} region" in text
    assert f"~{lab.percent}% of the map, i.e. it is {lab.size}" in text
    assert "respond in a urgent tone" in text
    assert f"You are {lab.confidence}ly confident" in text
    assert "{" not in text
    assert prompt.ascii_map(lab).count("#") == lab.cells


def test_generate_keeps_distinct_answers_as_training_pairs(tmp_path):
    labs = sample_labels(4, seed=0)
    backend = Echo()
    path = tmp_path / "t.jsonl"
    with Transcript(path, []) as log:
        res = prompt.generate(labs, backend, seed=0, transcript=log)
    assert res.requests == 4 and len(backend.prompts) == 4
    assert len(res.sentences) == 3 and all(s.split == "train" for s in res.sentences)
    assert res.dropped == {"duplicate": 1, "unreadable": 0}
    assert [s.label for s in res.sentences] == [lab.to_dict() for lab in labs[:3]]
    kinds = [json.loads(x)["type"] for x in path.read_text().splitlines()]
    assert kinds[0] == "session" and kinds.count("exchange") == 4 and kinds[-1] == "result"


def test_read_answer_refuses_empty_and_overlong_text():
    assert prompt.read_answer("  \n ") is None
    assert prompt.read_answer("x" * 5000) is None
    assert prompt.read_answer("Go  north.\n") == "Go north."
