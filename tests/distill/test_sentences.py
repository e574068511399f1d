"""The sentence-label data engine: deterministic per seed, held out by lexicon and template."""

from __future__ import annotations

import json

import pytest

from clare.cli import main
from clare.distill import sentences as engine
from clare.distill.paraphrases import from_sentences
from clare.errors import DistillError

from .conftest import TASKS


def test_generator_is_deterministic_per_seed(ctf):
    lab = engine.labels(ctf)[0]
    a = engine.generate(lab, 50, "train", seed=3)
    b = engine.generate(lab, 50, "train", seed=3)
    c = engine.generate(lab, 50, "train", seed=4)
    assert [s.text for s in a] == [s.text for s in b]
    assert [s.text for s in a] != [s.text for s in c]
    assert all(s.seed == 3 and s.generator == engine.GENERATOR for s in a)


def test_splits_share_no_lexicon_entry():
    for seed in (0, 1, 7):
        cut = engine.make_split(seed)
        for name in cut.train:
            train, held = set(cut.train[name]), set(cut.heldout[name])
            assert train and held, name
            assert not train & held, name
        # no phrase is held out under one list and trained under another
        all_train = {x.lower() for v in cut.train.values() for x in v}
        all_held = {x.lower() for v in cut.heldout.values() for x in v}
        assert not all_train & all_held


def test_heldout_sentences_use_no_training_name_or_template(four_flags):
    cut = engine.make_split(0)
    recs = engine.generate_family(four_flags[:2], 60, 32, seed=0)
    train = [r for r in recs if r.split == "train"]
    held = [r for r in recs if r.split == "heldout"]
    # 8 labels, plus a quarter as many off-topic and ambiguous sentences
    assert len(held) == 32 * 8 + 2 * 8 and len(train) == 60 * 8 + 2 * 15
    names = [n for n in engine.LEXICON if n != "then"] + ["role", "adverb"]  # not connectives
    train_only = {engine._words(x) for n in names for x in cut.train[n]}
    for r in held:
        words = f" {engine._words(r.text)} "
        assert not [x for x in train_only if f" {x} " in words], r.text
    t_train = {tuple(r.template.split("/")[:2]) for r in train}
    for r in held:
        a, f, _ = r.template.split("/")
        assert all(a != ta for ta, _ in t_train), r.text
        assert all(f != tf for _, tf in t_train), r.text


def test_slots_find_the_objects_of_a_canonical_sentence():
    skeleton, names = engine.slots("Find the red flag, carry it back to the switch, "
                                   "then navigate to the goal.")
    assert names == ["find", "red", "flag", "carry", "switch", "then", "navigate", "goal"]
    assert skeleton.startswith("{0} the {1} {2},")
    assert engine.slots("Stay idle at base.")[1] == ["stay_idle", "base"]


def test_near_duplicates_are_dropped():
    d = engine.Dedupe()
    assert d.add("Team, find the flag.")
    assert not d.add("team find THE flag!")
    assert not d.add("Find the flag, team.")  # the same words in another order
    assert d.add("Team, find the banner.")
    loose = engine.Dedupe(jaccard=0.7)
    assert loose.add("Team, find the red flag quickly now")
    assert not loose.add("Team, find the red flag quickly")


def test_engine_sentences_make_a_paraphrase_set_with_heldout_apart(ctf):
    recs = engine.generate_family(ctf, 20, 10, seed=0, rejects=False)
    sets = [from_sentences(a, recs, keep_own=False) for a in ctf]
    ret = sets[0]
    assert ret.task_train[0] == ctf[0].task
    assert len(ret.task_train) == 21 and len(ret.task_heldout) == 10
    assert set(ret.states_train) == {"explore", "navigate_home", "idle_at_base"}
    assert not set(ret.task_train) & set(ret.task_heldout)
    with pytest.raises(DistillError, match="unknown states"):
        from_sentences(ctf[0], [engine.Sentence("x", "flag_return", "nope", "train", "h", 0)])


def test_jsonl_round_trip_and_errors(tmp_path, ctf):
    recs = engine.generate_family(ctf[:1], 3, 2, seed=0, rejects=False)
    path = tmp_path / "s.jsonl"
    assert engine.dump_jsonl(recs, path) == len(recs)
    assert engine.load_jsonl(path) == recs
    path.write_text('{"text": "a", "task": "t", "state": null}\nnot json\n')
    with pytest.raises(DistillError, match=r"s.jsonl:2:1"):
        engine.load_jsonl(path)


def test_sentences_command_writes_labelled_jsonl(tmp_path, capsys):
    out = tmp_path / "ctf.jsonl"
    code = main(["sentences", str(TASKS / "flag_return.clare"), str(TASKS / "flag_defend.clare"),
                 "-o", str(out), "--n", "4", "--heldout-n", "2", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["train"] == 4 * 8 + 2 and summary["heldout"] == 2 * 8
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert {(r["task"], r["state"]) for r in rows} >= {("flag_return", None),
                                                        ("flag_defend", "defend_tight")}
    assert all(set(r) == {"text", "task", "state", "split", "generator", "seed", "template"}
               for r in rows)
    assert main(["sentences", str(TASKS / "flag_return.clare"), "-o", str(out),
                 "--heldout-fraction", "1.5"]) == 2
