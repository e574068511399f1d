"""clare.dsl.compiler: name resolution's exact diagnostics (E040-E043: message, position,
hint) and lowering's defaults."""

from __future__ import annotations

import pytest

from clare.dsl import check_text

BASE = '''TASK = "Press it."
EVENTS = ["pressed", "seen"]
STATES = {{"find": "Find it.", "done": "Done."}}
INITIAL = {initial}
ACCEPTING = [{accepting}]
DELTA = {{
    "find": advance_if(has({event}), {target}, "find"),
    "done": "done",{extra}
}}
{more}'''


def task(initial='"find"', accepting='"done"', event='"pressed"', target='"done"', extra="",
         more=""):
    return BASE.format(initial=initial, accepting=accepting, event=event, target=target,
                       extra=extra, more=more)


def errors(text):
    result = check_text(text, "t.clare")
    return [(d.code, d.message, d.line, d.column, d.hint) for d in result.diagnostics
            if d.severity == "error"]


HINT_NEAR = 'did you mean "find"?'


@pytest.mark.parametrize("where,text,line,column", [
    ("INITIAL", task(initial='"@@"'), 4, 11),
    ("ACCEPTING", task(accepting='"@@"'), 5, 14),
    ('the transition of "find"', task(target='"@@"'), 7, 40),
    ("STATE_PARAPHRASES", task(more='STATE_PARAPHRASES = {"@@": ["Hunt for it."]}\n'), 10, 22),
])
def test_unknown_state_names_where_it_was_used_with_the_right_hint(where, text, line, column):
    def one(name):
        (e,) = errors(text.replace("@@", name))
        assert e[:4] == ("E041", f'unknown state "{name}" in {where}', line, column), e
        return e[4]

    assert HINT_NEAR in one("fnd")  # a near state name
    assert one("seen") == f'"seen" is an event; {where} names a state from STATES'
    assert one("zzzzzz") == "declare it in STATES"


def test_transition_for_an_undeclared_state_is_e043_with_a_hint():
    (e,) = errors(task(extra='\n    "fnd": "find",'))
    assert e[:4] == ("E043", 'DELTA has a transition for "fnd", which STATES does not '
                             'declare', 9, 5)
    assert HINT_NEAR in e[4]
    (e,) = errors(task(extra='\n    "zzzzzz": "find",'))
    assert e[0] == "E043" and e[4] == "declare it in STATES"


def test_unknown_event_hints_at_a_state_of_that_name():
    (e,) = errors(task(event='"done"'))
    assert e == ("E040", 'unknown event "done"', 7, 28,
                 '"done" is a state; guards read events from EVENTS')
    (e,) = errors(task(event='"zzzzzz"'))
    assert e[:2] == ("E040", 'unknown event "zzzzzz"') and e[4] == "declare it in EVENTS"
    (e,) = errors(task(event='"presed"'))
    assert 'did you mean "pressed"?' in e[4]


def test_lowering_keeps_descriptions_and_gives_unparaphrased_states_an_empty_tuple():
    text = task(more='STATE_PARAPHRASES = {"done": ["All finished."]}\n')
    a = check_text(text).automaton
    assert [(s.name, s.description, s.accepting, s.paraphrases) for s in a.states] == [
        ("find", "Find it.", False, ()), ("done", "Done.", True, ("All finished.",))]
