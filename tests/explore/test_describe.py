"""The offline exploration generator: the split's property, the words match the label, JSONL."""

from __future__ import annotations

import json

import pytest

from clare.distill import sentences as engine
from clare.errors import DistillError
from clare.explore import describe
from clare.explore.describe import LEXICON, make_split, position_form, position_slots


@pytest.fixture(scope="module")
def data():
    return describe.generate_dataset(600, 300, seed=0)


def test_split_cuts_every_list_into_two_disjoint_nonempty_parts():
    cut = make_split(seed=4)
    for name, items in LEXICON.items():
        tr, ho = set(cut.train[name]), set(cut.heldout[name])
        assert tr and ho and not tr & ho and tr | ho == set(items), name
        assert items[0] in tr, name


def test_heldout_and_train_sentences_share_no_template_and_no_lexicon_entry(data):
    used = {"train": set(), "heldout": set()}
    templates = {"train": set(), "heldout": set()}
    for r in data:
        used[r.split].update(r.lexicon)
        templates[r.split].add(r.template.split("/")[0])
    assert used["train"] and used["heldout"]
    assert not used["train"] & used["heldout"]
    assert not templates["train"] & templates["heldout"]


def test_rephrase_keeps_every_label_and_uses_only_the_heldout_words():
    train = describe.generate(200, "train", seed=0)
    held = describe.rephrase(train, "heldout", seed=0)
    assert [r.label for r in held] == [r.label for r in train]
    assert all(r.split == "heldout" for r in held)
    used_train = {x for r in train for x in r.lexicon}
    used_held = {x for r in held for x in r.lexicon}
    assert used_held and not used_train & used_held
    assert not {r.template.split("/")[0] for r in train} & \
        {r.template.split("/")[0] for r in held}
    assert [r.text for r in describe.rephrase(train, "heldout", seed=0)] == \
        [r.text for r in held]  # deterministic


def test_split_differs_by_seed_and_is_deterministic():
    assert make_split(1) == make_split(1)
    assert make_split(1).heldout != make_split(2).heldout


def test_every_position_form_is_used_and_each_phrase_names_its_side(data):
    forms = {r.template.split("/")[1] for r in data}
    assert forms == {"corner", "quadrant", "edge", "inner", "centre", "edge_side", "axes"}
    for r in data:
        lab = r.explore_label
        v, h = lab.position
        form = r.template.split("/")[1]
        if form == "corner":
            want = ("north" if v == 0 else "south", "west" if h == 0 else "east",
                    "top" if v == 0 else "bottom", "left" if h == 0 else "right",
                    "upper" if v == 0 else "lower")
            assert any(w in r.text for w in want), r.text
        if form == "centre":
            assert (v, h) == (2, 2)


def test_sentences_state_the_labels_percent_colour_and_confidence_family(data):
    conf = {q: set(describe._CONF_WORDS[q]) | set(describe._CONF_SHORT[q])
            for q in describe._CONF_WORDS}
    for r in data[:200]:
        lab = r.explore_label
        assert f"{lab.percent}" in r.text
        assert any(c.lower() in r.text.lower() for c in conf[lab.confidence]), r.text
        colour_words = describe._COLOUR_WORDS[lab.colour]
        assert any(w in r.text for w in colour_words), r.text


def test_position_forms_partition_the_25_bins():
    forms = [position_form(v, h) for v in range(5) for h in range(5)]
    assert forms.count("corner") == 4 and forms.count("centre") == 1
    assert forms.count("quadrant") == 4 and forms.count("edge") == 4
    assert forms.count("inner") == 4 and forms.count("edge_side") == 8
    assert position_slots(0, 1)["eg"] == "top" and position_slots(0, 1)["sc"] == "west"
    assert position_slots(3, 4)["eg"] == "right" and position_slots(3, 4)["sc"] == "south"


def test_at_least_3000_pairs_without_duplicates():
    recs = describe.generate_dataset(3000, 600, seed=0)
    assert sum(r.split == "train" for r in recs) == 3000
    assert sum(r.split == "heldout" for r in recs) == 600
    assert len({engine.near_key(r.text) for r in recs}) == len(recs)


def test_jsonl_round_trip_and_the_engine_reads_the_same_file(tmp_path, data):
    path = tmp_path / "x.jsonl"
    assert describe.write_jsonl(data, path) == len(data)
    back = describe.load_jsonl(path)
    assert back == data
    line = json.loads(path.read_text().splitlines()[0])
    assert {"text", "label", "generator", "seed", "split", "template"} <= set(line)
    plain = engine.load_jsonl(path)
    assert [s.text for s in plain] == [r.text for r in data]
    assert {s.task for s in plain} == {"explore"}


def test_load_jsonl_names_the_bad_line(tmp_path, data):
    path = tmp_path / "bad.jsonl"
    path.write_text(data[0].to_json() + "\n" + '{"text": "x"}\n')
    with pytest.raises(DistillError, match=r"bad.jsonl:2:1"):
        describe.load_jsonl(path)
    with pytest.raises(DistillError, match="cannot read"):
        describe.load_jsonl(tmp_path / "missing.jsonl")


def test_validation_split_is_held_out_from_training_and_leaves_the_test_split_alone():
    recs = describe.generate_dataset(400, 100, seed=0, n_val=100)
    assert [sum(r.split == s for r in recs) for s in ("train", "val", "heldout")] == [400, 100,
                                                                                      100]
    used = {s: set() for s in ("train", "val", "heldout")}
    templates = {s: set() for s in used}
    for r in recs:
        used[r.split].update(r.lexicon)
        templates[r.split].add(r.template.split("/")[0])
    for a, b in (("train", "val"), ("train", "heldout"), ("val", "heldout")):
        assert not used[a] & used[b], (a, b)
        assert not templates[a] & templates[b], (a, b)
    plain = describe.generate_dataset(0, 100, seed=0)
    assert [r.text for r in recs if r.split == "heldout"] == [r.text for r in plain]
    vcut = describe.validation_split(make_split(0))
    assert set(vcut.train["template"]) | set(vcut.heldout["template"]) == set(
        make_split(0).train["template"])


def test_role_addresses_and_unrelated_clauses_are_added_from_the_lists(data):
    roles = set(describe.ROLES) | set(describe.CLAUSES)
    with_role = [r for r in data if any(x.startswith(("role=", "clause=")) for x in r.lexicon)]
    assert 0.3 * len(data) < len(with_role) < 0.95 * len(data)
    for r in with_role:
        for x in r.lexicon:
            if x.startswith(("role=", "clause=")):
                word = x.split("=", 1)[1]
                assert word in roles and word in r.text, r.text
    assert not any(" you is " in f" {r.text.lower()} " for r in data)
