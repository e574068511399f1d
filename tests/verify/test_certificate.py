"""Certificates: JSON with hashes, parameters, counts and counterexamples; a readable summary."""

from __future__ import annotations

import json

import pytest

from clare.automata.canonical import content_hash
from clare.errors import SerializationError
from clare.verify import certificate, exhaustive, statistical
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL


def test_certificate_round_trips_and_names_its_automaton(tmp_path, flag_return_automaton):
    a = flag_return_automaton
    bad = Pair(a, DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"}))
    verdicts = [exhaustive.check(bad, 3), statistical.check(Pair(a, DFASUL(a)), 0.05, 0.05)]
    (tmp_path / "model.safetensors").write_bytes(b"weights")
    cert = certificate.certificate(a, verdicts, model=certificate.model_hash(tmp_path),
                                   encoder="hash-64")
    path = tmp_path / "certificate.json"
    certificate.write(certificate.bundle([cert]), path)
    back = certificate.read(path)
    assert back["passed"] is False
    doc = back["certificates"][0]
    assert doc["automaton"]["hash"] == content_hash(a, observe="labels")
    assert doc["model"].startswith("sha256:")
    assert [c["method"] for c in doc["checks"]] == ["exhaustive", "statistical"]
    assert doc["checks"][0]["parameters"]["depth"] == 3
    assert doc["checks"][1]["counts"]["words"] >= statistical.sample_size(0.05, 0.05)
    (cex,) = certificate.counterexamples(back)
    assert cex == verdicts[0].counterexample
    text = certificate.summary(back)
    assert "FAILED" in text and "FAIL  exhaustive" in text and "ok    statistical" in text
    json.dumps(back)  # plain JSON throughout


def test_model_hash_changes_with_the_weights(tmp_path):
    (tmp_path / "model.safetensors").write_bytes(b"a")
    h1 = certificate.model_hash(tmp_path)
    (tmp_path / "model.safetensors").write_bytes(b"b")
    assert certificate.model_hash(tmp_path) != h1
    with pytest.raises(SerializationError):
        certificate.model_hash(tmp_path / "nowhere")


def test_reading_a_non_certificate_is_a_clear_error(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"schema": "other"}')
    with pytest.raises(SerializationError, match="not a clare.certificate/1"):
        certificate.read(p)


# -- the document, field by field ---------------------------------------------------------------

def _verdicts(a):
    bad = Pair(a, DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"}))
    return [exhaustive.check(bad, 3), exhaustive.check(Pair(a, DFASUL(a)), 2)]


def test_certificate_document_has_every_documented_field(flag_return_automaton):
    import datetime as dt

    from clare import __version__

    a = flag_return_automaton
    verdicts = _verdicts(a)
    cert = certificate.certificate(a, verdicts, model="sha256:m", encoder="hash-8",
                                   extra={"note": 1})
    assert set(cert) == {"schema", "created", "clare_version", "automaton", "model",
                         "encoder", "passed", "checks", "starts", "extra"}
    # one row per start; a start fails when any method's verdict failed there
    assert cert["starts"] == certificate.per_start(verdicts)
    assert [r["passed"] for r in cert["starts"]] == [False, False, False, True]
    assert cert["schema"] == "clare.certificate/1" and cert["clare_version"] == __version__
    created = dt.datetime.fromisoformat(cert["created"])
    assert created.utcoffset() == dt.timedelta(0)  # UTC, explicitly
    assert abs((dt.datetime.now(dt.UTC) - created).total_seconds()) < 3600
    assert cert["automaton"] == {"name": "flag_return", "hash": content_hash(a, "labels"),
                                 "states": ["explore", "navigate_home", "idle_at_base"],
                                 "task": a.task}
    assert (cert["model"], cert["encoder"], cert["extra"]) == ("sha256:m", "hash-8", {"note": 1})
    assert cert["passed"] is False
    assert cert["checks"] == [v.to_dict() for v in verdicts]
    # the caller's task sentence wins over the automaton's; no "extra" key unless given
    other = certificate.certificate(a, verdicts[1:], task="Bring it home.")
    assert other["automaton"]["task"] == "Bring it home." and "extra" not in other
    assert other["passed"] is True and other["model"] is None and other["encoder"] is None


def test_bundle_passes_exactly_when_every_certificate_passes(flag_return_automaton):
    a = flag_return_automaton
    ok = certificate.certificate(a, _verdicts(a)[1:])
    bad = certificate.certificate(a, _verdicts(a))
    assert certificate.bundle([ok, ok]) == {"schema": "clare.certificate/1+bundle",
                                            "passed": True, "certificates": [ok, ok]}
    assert certificate.bundle([ok, bad])["passed"] is False
    assert certificate.bundle([])["passed"] is True  # nothing failed


def test_single_certificate_counterexamples_and_summary(flag_return_automaton):
    a = flag_return_automaton
    verdicts = _verdicts(a)
    verdicts[0].counts["seconds"] = 0.5
    verdicts[1].counts.pop("seconds", None)
    cert = certificate.certificate(a, verdicts)
    assert certificate.counterexamples(cert) == [verdicts[0].counterexample]
    lines = certificate.summary(cert).splitlines()
    h = content_hash(a, "labels")
    assert lines[0] == f"flag_return ({h[:19]}...): FAILED"
    assert lines[1] == f"  FAIL  exhaustive: {verdicts[0].counterexample.describe()} [0.50 s]"
    assert lines[2] == f"  ok    exhaustive: {verdicts[1].statement}"
    # the per-start table: the failing verdict's step survives the passing verdict of the same
    # method (a row reads "at step N", never an empty reason)
    assert lines[3:] == ["  3 of 4 start(s) failed:",
                         "    initial state: exhaustive at step 2",
                         "    'explore' from None: exhaustive at step 2",
                         "    'navigate_home' from None: exhaustive at step 1"]
    passed = certificate.certificate(a, verdicts[1:])
    passed["automaton"]["name"] = ""
    assert certificate.summary(passed).splitlines()[0] == f"automaton ({h[:19]}...): PASSED"


def test_written_certificate_is_indented_json_ending_in_a_newline(tmp_path,
                                                                 flag_return_automaton):
    a = flag_return_automaton
    cert = certificate.bundle([certificate.certificate(a, _verdicts(a))])
    path = tmp_path / "c.json"
    certificate.write(cert, path)
    assert path.read_text(encoding="utf-8") == json.dumps(cert, indent=2) + "\n"
    assert certificate.read(path) == cert


def test_model_hash_is_sha256_over_names_and_bytes_of_the_weight_files(tmp_path):
    import hashlib

    (tmp_path / "b.safetensors").write_bytes(b"B")
    (tmp_path / "a.safetensors").write_bytes(b"A")
    (tmp_path / "model.json").write_text("{}")  # not weights: not hashed
    expected = hashlib.sha256(b"a.safetensors\0A" + b"b.safetensors\0B").hexdigest()
    assert certificate.model_hash(tmp_path) == "sha256:" + expected
    (tmp_path / "b.safetensors").rename(tmp_path / "c.safetensors")  # same bytes, new name
    assert certificate.model_hash(tmp_path) != "sha256:" + expected
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SerializationError, match="empty: no .safetensors weights to hash"):
        certificate.model_hash(empty)


def test_reading_what_is_not_json_or_has_no_schema_is_a_clear_error(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(SerializationError, match=r"x.json: cannot read certificate \("):
        certificate.read(p)
    with pytest.raises(SerializationError, match="cannot read certificate"):
        certificate.read(tmp_path / "missing.json")
    p.write_text("{}")
    with pytest.raises(SerializationError, match="x.json: not a clare.certificate/1 document"):
        certificate.read(p)


# -- typed values, and files of earlier versions (issue 15, item 1) -----------------------------

DATA = __import__("pathlib").Path(__file__).parent / "data"


def test_a_certificate_file_written_before_the_typed_values_loads_and_writes_back_the_same(
        tmp_path):
    """certificate_418aaef.json was written by clare at 418aaef (dict-built certificates): it
    loads as a typed Bundle, and writing that Bundle gives the same JSON document."""
    path = DATA / "certificate_418aaef.json"
    old = json.loads(path.read_text(encoding="utf-8"))
    typed = certificate.load(path)
    assert isinstance(typed, certificate.Bundle) and typed.passed is old["passed"] is False
    assert [c.automaton.name for c in typed.certificates] == ["flag_return", "flag_defend"]
    assert typed.to_dict() == old
    assert certificate.summary(typed) == certificate.summary(old)
    first = typed.certificates[0]
    assert first.counterexample is not None and first.counterexample.step == min(
        c["counterexample"]["step"] for c in old["certificates"][0]["checks"]
        if c["counterexample"])
    certificate.write(typed, tmp_path / "again.json")
    assert json.loads((tmp_path / "again.json").read_text()) == old


def test_typed_certificate_equals_the_dict_one(flag_return_automaton):
    a = flag_return_automaton
    verdicts = _verdicts(a)
    typed = certificate.make(a, verdicts, model="sha256:m", encoder="hash-8")
    as_dict = typed.to_dict()
    assert certificate.Certificate.from_dict(as_dict) == typed
    assert as_dict["starts"] == certificate.per_start(verdicts)
    assert certificate.Bundle((typed,)).to_dict() == certificate.bundle([as_dict])
    assert certificate.counterexamples(typed) == [verdicts[0].counterexample]


def test_loading_a_malformed_certificate_is_a_clear_error(tmp_path):
    p = tmp_path / "c.json"
    p.write_text('{"schema": "clare.certificate/1+bundle", "certificates": [{"checks": 3}]}')
    with pytest.raises(SerializationError, match="malformed certificate"):
        certificate.load(p)


# -- the per-start table and its summary, on hand-built verdicts (mutation survivors) ----------


def _v(method: str, rows: list[dict] | None, failed: bool = False):
    from clare.verify.counterexample import Counterexample, Verdict

    counts = {} if rows is None else {"per_start": rows}
    cex = Counterexample((), 0, "s0", "s1", ("s0",), method=method) if failed else None
    return Verdict(method, {}, counts, cex, f"{method} statement")


def test_per_start_merges_one_start_however_its_keys_are_ordered():
    a = {"state": "explore", "sentence": "Look around."}
    b = {"sentence": "Look around.", "state": "explore"}  # the same start, keys reordered
    rows = certificate.per_start([_v("exhaustive", [{"start": a, "passed": True}]),
                                  _v("statistical", [{"start": b, "passed": True}])])
    assert rows == [{"start": a, "passed": True, "exhaustive": True, "statistical": True}]


def test_per_start_of_a_failing_row_without_a_step_is_false_not_passed():
    rows = certificate.per_start([_v("robustness", [{"start": None, "passed": False}])])
    assert rows == [{"start": None, "passed": False, "robustness": False}]
    assert rows[0]["robustness"] is False


def test_per_start_skips_verdicts_without_a_per_start_table():
    rows = certificate.per_start([_v("extraction", None),
                                  _v("exhaustive", [{"start": None, "passed": True}])])
    assert rows == [{"start": None, "passed": True, "exhaustive": True}]
    assert certificate.per_start([_v("extraction", None)]) == []


def test_summary_lists_only_the_failing_methods_of_a_start_comma_separated(
        flag_return_automaton):
    start = {"state": "explore", "sentence": "Look around."}
    verdicts = [_v("exhaustive", [{"start": start, "passed": False, "step": 2}], failed=True),
                _v("statistical", [{"start": start, "passed": True}]),
                _v("robustness", [{"start": start, "passed": False, "step": 7}], failed=True)]
    cert = certificate.certificate(flag_return_automaton, verdicts)
    assert certificate.summary(cert).splitlines()[-2:] == [
        "  1 of 1 start(s) failed:",
        "    'explore' from 'Look around.': exhaustive at step 2, robustness at step 7"]


def test_summary_of_a_certificate_without_a_starts_table(flag_return_automaton):
    cert = certificate.certificate(flag_return_automaton, [_v("exhaustive", None)])
    del cert["starts"]  # certificates written before the table existed
    assert certificate.summary(cert).splitlines()[1:] == [
        "  ok    exhaustive: exhaustive statement"]


def test_a_certificate_that_cannot_be_written_says_so(tmp_path):
    from clare.errors import UsageError

    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    with pytest.raises(UsageError, match=r"^cannot write the certificate "):
        certificate.write({"schema": certificate.SCHEMA}, blocker / "c.json")
