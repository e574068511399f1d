"""Regression tests and fuzzing of issue 14 (hardening), words side: a comma must separate two
event names, words are bounded in steps and characters before they are built, and no word, as an
argument or in a words file, ends in a traceback.

The fuzz test is ``slow``: 500 cases in CI's smaller form (``CLARE_SLOW_SCALE`` 0.1), 5000 at 1.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import tracemalloc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clare.automata import words
from clare.cli import main
from clare.errors import LimitExceeded, UsageError

TASK = Path(__file__).resolve().parents[2] / "examples" / "tasks" / "flag_return.clare"
EVENTS = ("found_flag", "spotted_enemy", "on_base", "flag_dropped")
SCALE = float(os.environ.get("CLARE_SLOW_SCALE", "0.1"))
CASES = max(500, int(5000 * SCALE))


@pytest.mark.parametrize("word", [",,,", ",", "found_flag,", ",found_flag",
                                  "found_flag,,on_base", "on_base;,;on_base", " , "])
def test_trace_rejects_commas_without_event_names(word, capsys):
    rc = main(["trace", str(TASK), word])
    err = capsys.readouterr().err
    assert rc == 2 and "empty event name" in err and "Traceback" not in err
    with pytest.raises(UsageError, match="empty event name"):
        words.parse_word(word, EVENTS)


def test_dash_mixed_with_events_is_an_error():
    with pytest.raises(UsageError, match="mixes '-'"):
        words.parse_word("found_flag,-", EVENTS)


def test_empty_steps_are_still_spelled_dash_or_nothing():
    assert words.parse_word("found_flag;;-; - ;on_base", EVENTS) == [
        {"found_flag"}, set(), set(), set(), {"on_base"}]
    assert words.parse_word("  ", EVENTS) == []


def test_a_million_step_word_is_refused_before_it_is_built(capsys):
    """The issue: a 10^6-step word peaked at 706 MB. Refused now, in a few megabytes."""
    word = ";" * 10**6  # 10^6 + 1 empty steps, within the character limit
    tracemalloc.start()
    try:
        with pytest.raises(LimitExceeded, match="at most 10000"):
            words.parse_word(word, EVENTS)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20, f"peak {peak / 2**20:.0f} MiB"
    rc = main(["trace", str(TASK), word])
    err = capsys.readouterr().err
    assert rc == 1 and "--max-word-steps" in err and "Traceback" not in err


def test_word_over_the_character_limit_is_refused():
    with pytest.raises(LimitExceeded, match="characters"):
        words.parse_word("a" * (words.MAX_WORD_CHARS + 1))


def test_max_word_steps_raises_the_limit(capsys):
    word = ";" * 20_000  # 20001 empty steps
    assert main(["trace", str(TASK), word, "--json"]) == 1
    capsys.readouterr()
    assert main(["trace", str(TASK), word, "--json", "--max-word-steps", "30000"]) == 0
    (states,) = json.loads(capsys.readouterr().out)
    assert len(states) == 20_002
    assert main(["trace", str(TASK), "found_flag", "--max-word-steps", "0"]) == 2


def test_long_bad_word_is_shown_shortened_in_the_error():
    with pytest.raises(UsageError) as info:
        words.parse_word("x" * 5000 + ";found_flag,,", EVENTS)
    assert len(str(info.value)) < 400


# -- fuzzing ------------------------------------------------------------------------------

PIECES = st.sampled_from([*EVENTS, "found_flg", "-", "", " ", ",", ";", ",,", ";;", "\t",
                          "é", "\x00", "\udcff", "1abc", "-x", "--json", "a" * 300])
WORDS = st.one_of(
    st.lists(PIECES, max_size=12).map("".join),
    st.text(alphabet=st.sampled_from(";,- _abfgnd\n"), max_size=40),
    st.text(max_size=30),
)


@pytest.mark.slow
@settings(max_examples=CASES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(ws=st.lists(WORDS, min_size=1, max_size=3), as_file=st.booleans(),
       raw=st.binary(max_size=40))
def test_any_word_ends_cleanly(ws, as_file, raw):
    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        if as_file or any(w.startswith("-") for w in ws):  # argparse reads those as options
            path = Path(tmp) / "words.txt"
            path.write_bytes("\n".join(ws).encode("utf-8", "surrogatepass") + raw)
            argv = ["trace", str(TASK), "--json", "--words", str(path)]
        else:
            argv = ["trace", str(TASK), *ws, "--json"]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    assert rc in (0, 1, 2), err.getvalue()
    assert "Traceback" not in err.getvalue()
    if rc == 0:
        traces = json.loads(out.getvalue())
        assert all(t and t[0] == "explore" for t in traces)
    else:
        assert "error" in err.getvalue()
