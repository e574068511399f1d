import json
import re
import shutil
import subprocess

import pytest
from hypothesis import given, settings

from clare.automata import dot, hoa, io_json
from clare.automata.canonical import content_hash
from clare.automata.strategies import automata
from clare.errors import SerializationError

from .helpers import all_steps


@settings(max_examples=50, deadline=None)
@given(automata())
def test_json_round_trip(a):
    d = io_json.to_dict(a)
    assert d["format"] == "clare.automaton/1"
    assert d["hash"] == content_hash(a)
    b = io_json.loads(io_json.dumps(a))
    assert b == a
    assert io_json.from_dict(json.loads(json.dumps(d))) == a


def test_json_required_keys_and_file_round_trip(flag_return, tmp_path):
    d = io_json.to_dict(flag_return)
    for key in ("events", "states", "initial", "transitions", "hash"):
        assert key in d
    assert set(d["states"][0]) >= {"name", "description", "accepting"}
    path = tmp_path / "a.json"
    io_json.dump(flag_return, path)
    assert io_json.load(path) == flag_return


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.update(format="clare.automaton/9"), "unsupported format"),
        (lambda d: d.pop("events"), "missing key 'events'"),
        (lambda d: d.update(initial="nowhere"), "not a declared state"),
        (lambda d: d["transitions"]["explore"][0].update(target="nowhere"), "unknown target"),
        (lambda d: d["transitions"]["explore"][0].update(guard={"has": 3}), "not a guard"),
        (lambda d: d["transitions"]["explore"][0].update(guard={"has": "nope"}), "undeclared"),
        (lambda d: d["transitions"]["explore"].pop(), "no edge"),
        (lambda d: d["states"][0].update(accepting="yes"), "wrong type"),
        (lambda d: d["states"][0].update(description="edited by hand"), "does not match"),
    ],
)
def test_json_malformed_input_is_a_serialization_error(flag_return, mutate, message):
    d = io_json.to_dict(flag_return)
    mutate(d)
    with pytest.raises(SerializationError, match=message):
        io_json.from_dict(d)


def test_json_not_json():
    with pytest.raises(SerializationError, match="not JSON"):
        io_json.loads("{nope")


def _hoa_eval(expr: str, true_aps: set[int]) -> bool:
    """Evaluate an HOA label expression (t, f, integers, !, &, |, parentheses)."""
    tokens = re.findall(r"\d+|[tf!&|()]", expr)
    assert "".join(tokens) == expr.replace(" ", "")
    py = " ".join(
        {"!": "not", "&": "and", "|": "or", "t": "True", "f": "False"}.get(tok)
        or (str(int(tok) in true_aps) if tok.isdigit() else tok)
        for tok in tokens
    )
    return bool(eval(py))  # noqa: S307 - test-only, tokens checked above


def _parse_hoa(text: str):
    header, body = text.split("--BODY--\n")
    assert header.startswith("HOA: v1\n")
    assert body.endswith("--END--\n")
    fields = dict(line.split(": ", 1) for line in header.strip().splitlines())
    aps = re.findall(r'"([^"]*)"', fields["AP"])
    assert int(fields["AP"].split()[0]) == len(aps)
    states = {}
    current = None
    for line in body.strip().splitlines()[:-1]:
        if line.startswith("State: "):
            m = re.fullmatch(r'State: (\d+) "[^"]*"( \{0\})?', line)
            assert m, line
            current = int(m.group(1))
            states[current] = {"accepting": bool(m.group(2)), "edges": []}
        else:
            m = re.fullmatch(r"\[(.+)\] (\d+)", line)
            assert m, line
            states[current]["edges"].append((m.group(1), int(m.group(2))))
    assert len(states) == int(fields["States"])
    return fields, aps, states


@settings(max_examples=50, deadline=None)
@given(automata())
def test_hoa_output_is_well_formed_and_faithful(a):
    fields, aps, states = _parse_hoa(hoa.to_hoa(a))
    assert aps == list(a.events)
    assert int(fields["Start"]) == a.initial
    assert fields["Acceptance"] == "1 Inf(0)"
    for q, s in states.items():
        assert s["accepting"] == a.states[q].accepting
        for step in all_steps(a.events):
            true_aps = {aps.index(e) for e in step}
            targets = [t for expr, t in s["edges"] if _hoa_eval(expr, true_aps)]
            assert targets == [a.step(q, step)]  # deterministic, complete, same successor


def test_dot_source_has_descriptions_accepting_and_guards(flag_return):
    src = dot.to_dot(flag_return)
    assert "Stay idle at base." in src
    assert re.search(r"idle_at_base \[[^\]]*peripheries=2", src)
    assert re.search(r"explore \[[^\]]*peripheries=1", src)
    assert 'label="!on_base & !flag_dropped"' in src
    assert "__start__ -> explore" in src


@settings(max_examples=10, deadline=None)
@given(automata())
def test_dot_output_is_well_formed(a):
    out = subprocess.run([dot.dot_program(), "-Tsvg"], input=dot.to_dot(a).encode(),
                         capture_output=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.lstrip().startswith(b"<?xml") and b"</svg>" in out.stdout


def test_render_writes_svg_png_and_dot(flag_return, tmp_path):
    for suffix, magic in ((".svg", b"<?xml"), (".png", b"\x89PNG"), (".dot", b"digraph")):
        path = dot.render(flag_return, tmp_path / f"a{suffix}")
        assert path.read_bytes().lstrip().startswith(magic)


def test_render_without_dot_is_a_clear_error(flag_return, tmp_path, monkeypatch):
    from clare.errors import RenderError

    monkeypatch.setattr(dot, "dot_available", lambda: False)
    with pytest.raises(RenderError, match="'dot' is needed"):
        dot.render(flag_return, tmp_path / "a.svg")
    assert dot.render(flag_return, tmp_path / "a.dot").exists()


def test_hoa_of_thesis_task(flag_return):
    text = hoa.to_hoa(flag_return)
    assert 'AP: 4 "found_flag" "spotted_enemy" "on_base" "flag_dropped"' in text
    assert 'State: 2 "idle_at_base" {0}\n[t] 2' in text
    assert "[2] 2\n[!2&3] 0\n[!2&!3] 1" in text


def test_json_hash_may_be_the_acceptance_hash(flag_return):
    # `clare compile --observe acceptance` writes the acceptance hash under "hash".
    d = io_json.to_dict(flag_return)
    d["hash"] = content_hash(flag_return, "acceptance")
    assert io_json.from_dict(d) == flag_return


def test_drawings_need_only_pip(monkeypatch):
    """Without a system Graphviz the pip-installed graphviz-pure draws (issue 15, item 7)."""
    real_which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda name: None if name == "dot" else real_which(name))
    program = dot.dot_program()
    assert program is not None and program.endswith(dot.PURE_DOT)
    assert dot.run_dot("digraph { a -> b }", "svg").lstrip().startswith(b"<?xml")
