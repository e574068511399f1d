"""The front end's checks on one answer (no backend): T301-T308, strict mode, positions."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from llm_support import FOUR_FLAGS, RED_INSTRUCTION, RED_TASK, fenced

from clare.dsl.llm import check_answer, load_environment
from clare.dsl.llm.paraphrasing import read_answer
from clare.dsl.llm.semantic import code_name, describe

ENV = load_environment(FOUR_FLAGS)


def codes(check, severity=None):
    return [d.code for d in check.diagnostics if severity is None or d.severity == severity]


def test_the_reference_answer_passes():
    c = check_answer(fenced(RED_TASK), ENV, instruction=RED_INSTRUCTION)
    assert c.ok and c.automaton is not None
    assert codes(c, "error") == [] and codes(c, "warning") == []


def test_a_state_that_is_not_executable_is_an_error_at_its_description():
    answer = fenced(RED_TASK.replace('"goal": "Navigate to the goal."', '"goal": "Celebrate."'))
    c = check_answer(answer, ENV)
    assert not c.ok
    (d,) = [d for d in c.diagnostics if d.code == "T302"]
    assert "'goal'" in d.message and "names no object" in d.message
    assert (d.line, d.column) == (9, 13)  # the description's string, in the answer
    assert "navigate" in d.hint and "carry" in d.hint


def test_undeclared_environment_events_are_a_warning():
    answer = RED_TASK.replace('"found_green", "found_blue", "found_purple", ', "")
    c = check_answer(answer, ENV)
    assert c.ok and codes(c, "warning") == ["T306"]
    assert not check_answer(answer, ENV, strict=True).ok


def test_task_text_must_be_the_instruction_when_given():
    c = check_answer(RED_TASK, ENV, instruction="Fetch the red flag and so on.")
    assert c.ok and "T307" in codes(c, "warning")


def test_missing_paraphrases_are_a_warning():
    c = check_answer(RED_TASK, ENV, task_paraphrases=2, state_paraphrases=1)
    assert c.ok and codes(c, "warning") == ["T308", "T308"]


def test_prose_only_answer():
    c = check_answer("I think the robots should find the flag first.", ENV)
    assert not c.ok and codes(c) == ["T305"]


def test_oversized_answer():
    c = check_answer("TASK = 'x'\n" * 10, ENV, max_answer_chars=50)
    assert not c.ok and codes(c) == ["T304"]


def test_language_errors_come_first_and_stop_the_world_checks():
    c = check_answer(fenced(RED_TASK.replace('INITIAL = "red"', 'INITIAL = "rde"')), ENV)
    assert codes(c, "error") == ["E041"]
    assert "T302" not in codes(c)


def test_describe_gives_position_code_name_and_hint():
    c = check_answer(fenced(RED_TASK.replace('INITIAL = "red"', 'INITIAL = "rde"')), ENV)
    (d,) = [d for d in c.diagnostics if d.code == "E041"]
    text = describe(d)
    assert text.startswith(f"line {d.line}, column {d.column}: error E041 (unknown-state): ")
    assert "(hint: " in text and "red" in text
    assert code_name("T303") == "expectation-failed" and code_name("E001") == "syntax-error"

_PIECES = st.sampled_from([
    "TASK = ", "EVENTS = [", "STATES = {", "DELTA = {", "INITIAL = ", "ACCEPTING = [",
    "```python\n", "```\n", "has(", "not_has(", "advance_if(", "advance_case(", "default=",
    '"red"', "found_red", "found_zzz", ", ", ")", "]", "}", ": ", "\n", "# note\n",
    "__import__('os')", "'", '"""',
])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(_PIECES, st.text(max_size=8)), max_size=60))
def test_any_answer_gives_diagnostics_never_an_exception(pieces):
    c = check_answer("".join(pieces), ENV)
    assert c.ok or c.errors


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=300))
def test_any_paraphrase_answer_gives_clean_sentences_of_known_states_or_a_diagnostic(text):
    task, states, problems = read_answer(text, ["red", "switch"])
    assert set(states) <= {"red", "switch"}
    for sentence in task + [x for v in states.values() for x in v]:
        assert sentence and sentence == " ".join(sentence.split()), sentence
    assert all(d.code.startswith("T3") and d.message for d in problems)
    if "{" not in text:  # no JSON object anywhere: nothing read, and said so
        assert (task, states) == ([], {}) and [d.code for d in problems] in (["T310"],
                                                                             ["T311"])


_SENTENCE = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Zs",
                                                                      "Zl", "Zp")),
                    min_size=1, max_size=12)
_SENTENCES = st.lists(st.lists(_SENTENCE, min_size=1, max_size=3).map(" ".join), max_size=4)


@settings(max_examples=100, deadline=None)
@given(_SENTENCES, st.dictionaries(st.sampled_from(["red", "switch"]), _SENTENCES),
       st.booleans())
def test_paraphrase_answer_reads_back_what_was_written(task, states, fence):
    import json

    body = json.dumps({"task": task, "states": states}, ensure_ascii=False)
    answer = f"Here you are:\n```json\n{body}\n```\n" if fence else body
    assert read_answer(answer, ["red", "switch"]) == (task, states, [])
