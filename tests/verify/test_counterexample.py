"""Counterexample values: round trip and human-readable lines."""

from __future__ import annotations

from clare.verify.counterexample import Counterexample
from clare.verify.sul import Start


def _long(n: int) -> Counterexample:
    word = tuple(frozenset({"a"} if t % 2 else set()) for t in range(n))
    return Counterexample(word=word, step=n, expected="idle", got="home",
                          path=("x",) * (n + 1), start=Start("home"), method="robustness")


def test_describe_of_a_3367_step_robustness_word_stays_short():
    # regression: `clare verify` printed all 3367 steps of a robustness counterexample (60 kB)
    cex = _long(3367)
    line = cex.describe()
    assert len(line) < 400
    assert "after 3367 step(s)" in line and "(3343 more steps)" in line
    assert line.endswith("spec is in 'idle', tracker decodes 'home'")
    # the whole word is kept for machines
    assert Counterexample.from_dict(cex.to_dict()) == cex
    assert cex.describe(max_steps=0).count("{") == 3367


def test_describe_of_a_short_word_shows_every_step():
    line = _long(5).describe()
    assert line.count("{") == 5 and "more steps" not in line


# -- exact texts and the JSON form (mutation survivors of clare.verify.counterexample) ---------


def _cex(word, start=None, step=None, confirmed=False) -> Counterexample:
    word = tuple(frozenset(s) for s in word)
    return Counterexample(word=word, step=len(word) if step is None else step, expected="a",
                          got="b", path=("s",) * (len(word) + 1), start=start,
                          method="exhaustive", confirmed=confirmed)


def test_format_word_writes_each_step_sorted_and_runs_with_their_count():
    from clare.verify.counterexample import format_word

    word = tuple(frozenset(s) for s in [{"b", "a"}, {"a", "b"}, set(), {"c"}, {"c"}, {"c"}])
    assert format_word(word) == ["{a,b}*2", "{}", "{c}*3"]
    assert format_word(()) == []
    assert format_word((frozenset({"x"}),)) == ["{x}"]


def test_describe_names_the_start_and_the_two_outputs_exactly():
    word = [{"a"}, {"a"}, set()]
    assert _cex(word).describe() == (
        "from initial state, after 3 step(s) {a}*2 {}: spec is in 'a', tracker decodes 'b'")
    assert _cex(word, Start("home")).describe().startswith("from NL init at 'home', after 3 ")
    assert _cex(word, Start("home", "Go back.")).describe().startswith(
        "from NL init at 'home' from 'Go back.', after 3 step(s) ")
    assert _cex([], step=0).describe() == (
        "from initial state, after 0 step(s) (empty word): spec is in 'a', tracker decodes 'b'")


def test_describe_of_a_long_word_keeps_two_thirds_of_the_tokens_before_the_gap():
    # 10 tokens alternating {a} and {}: max_steps=6 keeps the first 4 and the last 2
    word = [{"a"} if t % 2 == 0 else set() for t in range(10)]
    line = _cex(word).describe(max_steps=6)
    assert " {a} {} {a} {} ... (4 more steps) ... {a} {}: " in line
    # a hidden run counts its steps, not its token: {b}*5 {} {a} hidden = 7 steps
    runs = [{"a"}] * 3 + [set()] + [{"b"}] * 5 + [set(), {"a"}, set()]
    assert " {a}*3 {} ... (7 more steps) ... {}: " in _cex(runs).describe(max_steps=3)
    assert "more steps" not in _cex(word).describe(max_steps=10)


def test_counterexample_json_round_trips_and_defaults_what_old_files_lack():
    cex = _cex([{"a", "b"}, set()], Start("home", "Go back."), confirmed=True)
    d = cex.to_dict()
    assert d == {"word": [["a", "b"], []], "step": 2, "expected": "a", "got": "b",
                 "path": ["s", "s", "s"], "start": {"state": "home", "sentence": "Go back."},
                 "method": "exhaustive", "confirmed": True}
    assert Counterexample.from_dict(d) == cex
    old = {k: v for k, v in d.items() if k not in ("start", "method", "confirmed")}
    back = Counterexample.from_dict(old)
    assert back.start is None and back.method == "" and back.confirmed is False
    no_sentence = Counterexample.from_dict({**d, "start": {"state": "home"}})
    assert no_sentence.start == Start("home", None)


def test_verdict_passes_exactly_without_a_counterexample_and_says_so_in_json():
    from clare.verify.counterexample import Verdict

    ok = Verdict("statistical", {"epsilon": 0.1}, {"words": 3}, None, "holds")
    bad = Verdict("exhaustive", {}, {}, _cex([set()]), "fails", extra={"note": 1})
    assert ok.passed is True and bad.passed is False
    assert ok.to_dict() == {"method": "statistical", "parameters": {"epsilon": 0.1},
                            "counts": {"words": 3}, "passed": True, "statement": "holds",
                            "counterexample": None}
    d = bad.to_dict()
    assert d["passed"] is False and d["extra"] == {"note": 1}
    assert d["counterexample"] == _cex([set()]).to_dict()
