import json
from pathlib import Path

import pytest

from clare.automata import io_json
from clare.cli import main

TASKS = Path(__file__).resolve().parents[2] / "examples" / "tasks"


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_equiv_of_ir_files(flag_return, tmp_path, capsys):
    a = tmp_path / "a.json"
    io_json.dump(flag_return, a)
    assert main(["equiv", str(a), str(a), "--json"]) == 0
    assert _json(capsys) == {"equivalent": True, "counterexample": None, "observe": "labels"}


def test_equiv_differs_with_counterexample(flag_return, tmp_path, capsys):
    from clare.automata.automaton import Automaton, State

    states = list(flag_return.states)
    states[2] = State("idle_at_base", "Stay idle at base.", accepting=False)
    other = Automaton(flag_return.events, tuple(states), 0, flag_return.edges)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    io_json.dump(flag_return, a)
    io_json.dump(other, b)
    assert main(["equiv", str(a), str(b), "--json", "--observe", "acceptance"]) == 1
    out = _json(capsys)
    assert out["equivalent"] is False
    assert out["counterexample"] == [["found_flag"], ["on_base"]]
    assert main(["equiv", str(a), str(b)]) == 1
    text = capsys.readouterr().out
    assert "counterexample: found_flag;on_base" in text


@pytest.mark.skipif(not (TASKS / "flag_return.clare").exists(), reason="no example tasks")
def test_equiv_of_task_files(capsys):
    red, blue = TASKS / "four_flags_red.clare", TASKS / "four_flags_blue.clare"
    assert main(["equiv", str(red), str(red), "--json"]) == 0
    assert _json(capsys)["equivalent"] is True
    assert main(["equiv", str(red), str(blue), "--json", "--observe", "acceptance"]) == 1
    word = _json(capsys)["counterexample"]
    assert word and all(isinstance(step, list) for step in word)


def test_equiv_missing_file_is_usage_error(tmp_path, capsys):
    assert main(["equiv", str(tmp_path / "nope.json"), str(tmp_path / "nope.json")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_equiv_bad_json_exits_1_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["equiv", str(bad), str(bad)]) == 1
    err = capsys.readouterr().err
    assert "not JSON" in err and "Traceback" not in err


def test_show_writes_dot_and_hoa(flag_return, tmp_path, capsys):
    a = tmp_path / "a.json"
    io_json.dump(flag_return, a)
    assert main(["show", str(a)]) == 0
    assert capsys.readouterr().out.startswith("digraph")
    assert main(["show", str(a), "-o", str(tmp_path / "a.dot")]) == 0
    assert (tmp_path / "a.dot").read_text().startswith("digraph")
    assert main(["show", str(a), "-o", str(tmp_path / "a.hoa")]) == 0
    assert (tmp_path / "a.hoa").read_text().startswith("HOA: v1")
    assert main(["show", str(a), "-o", str(tmp_path / "a.pdf")]) == 2


def test_show_renders_svg(flag_return, tmp_path):
    a = tmp_path / "a.json"
    io_json.dump(flag_return, a)
    assert main(["show", str(a), "--minimize", "-o", str(tmp_path / "a.svg")]) == 0
    assert "Stay idle at base." in (tmp_path / "a.svg").read_text()
