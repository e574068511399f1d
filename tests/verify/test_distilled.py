"""clare.verify on a real (tiny, deliberately under-trained) tracker from clare.distill."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clare.cli import main
from clare.verify import certificate, exhaustive, statistical
from clare.verify.counterexample import Counterexample
from clare.verify.pair import Pair
from clare.verify.sul import Start

ROOT = Path(__file__).resolve().parents[2]
TASKS = [ROOT / "examples/tasks/flag_return.clare", ROOT / "examples/tasks/flag_defend.clare"]


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    out = tmp_path_factory.mktemp("tiny") / "model"
    distill([load_task(p) for p in TASKS], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=200), val_walks=40),
            train=TrainConfig(max_steps=40, eval_every=20, batch_size=32, decoder_hidden=32,
                              threads=1),
            cache_dir=tmp_path_factory.mktemp("cache"))
    return out


def _replay_high_level(tracker, automaton, cex: Counterexample) -> tuple[str, str]:
    """The last decoded output of the word through Tracker.reset/step (the state, or the task
    when the task head names another one), and the spec's state."""
    init = None
    if cex.start is not None:
        init = cex.start.sentence or automaton.states[
            automaton.state_index(cex.start.state)].description
    _, _, h = tracker.reset(automaton.task, init, batch=1)
    for step in cex.word:
        _, _, h = tracker.step(tracker.vector(step)[None, :])
    out = tracker.outputs(h)
    task = tracker.tasks[int(out.task[0])]
    got = tracker.states[int(out.state[0])] if task == automaton.name else f"<task {task}>"
    start = None if cex.start is None else cex.start.state
    return got, automaton.names(
        automaton.run([set(s) for s in cex.word], start=start))[-1]


def test_verify_command_catches_the_undertrained_tracker(tiny_model, capsys):
    from clare.distill.tracker import Tracker

    code = main(["verify", str(tiny_model), "--depth", "3", "--epsilon", "0.05",
                 "--delta", "0.05", "--robustness-steps", "200", "--extract"])
    assert code == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "(starts snap, stepping snap)" in out  # the modes checked
    cert = certificate.read(tiny_model / "certificate.json")
    assert not cert["passed"]
    assert {c["automaton"]["name"] for c in cert["certificates"]} == {"flag_return",
                                                                       "flag_defend"}
    for doc in cert["certificates"]:
        assert doc["model"] == certificate.model_hash(tiny_model)
        assert doc["encoder"].startswith("hash")
        assert [c["method"] for c in doc["checks"]] == ["closure", "exhaustive",
                                                        "statistical", "robustness", "extract"]
    tracker = Tracker.load(tiny_model)
    automata = {a.name: a for a in tracker.automata()}
    cexs = [(doc["automaton"]["name"], Counterexample.from_dict(c["counterexample"]))
            for doc in cert["certificates"] for c in doc["checks"] if c["counterexample"]]
    assert len(cexs) >= 3
    for name, cex in cexs:
        got, expected = _replay_high_level(tracker, automata[name], cex)
        assert cex.confirmed and got == cex.got != expected == cex.expected


def test_tracker_sul_batched_agrees_with_the_high_level_api(tiny_model):
    from clare.distill.tracker import Tracker
    from clare.verify.tracker import TrackerSUL
    from clare.verify.walks import WalkSampler

    tracker = Tracker.load(tiny_model)
    a = tracker.automata()[0]
    sul = TrackerSUL(tracker, a)
    pair = Pair(a, sul)
    words, _ = WalkSampler(pair).sample(16, 8, np.random.default_rng(0), a.initial,
                                        min_length=8)
    for start in (None, Start("navigate_home")):
        _, _, got = pair.run(words, start)
        for b in range(4):
            assert sul.run_alone(words[b], start) == got[b].tolist()


def test_exhaustive_and_statistical_counterexamples_are_shortest_on_a_real_tracker(tiny_model):
    from clare.distill.tracker import Tracker
    from clare.verify.pair import nl_starts
    from clare.verify.tracker import TrackerSUL

    tracker = Tracker.load(tiny_model)
    for a in tracker.automata():
        pair = Pair(a, TrackerSUL(tracker, a))
        ex = exhaustive.check(pair, 3).counterexample
        st = statistical.check(pair, 0.05, 0.05).counterexample
        # the 40-step tracker is wrong within 3 steps, and sampling finds it too
        assert ex is not None and st is not None
        # the exhaustive one is shortest over every start ...
        assert st.step >= ex.step
        for start in nl_starts(a):
            shorter = exhaustive.counterexample(pair, ex.step - 1, start) if ex.step else None
            assert shorter is None, (start, shorter)
        # ... and, from the sampled one's start, no longer than what sampling found
        own = exhaustive.counterexample(pair, 3, st.start)
        assert own is not None and own.start == st.start and own.step <= st.step
        if st.step > 0:  # the sampled prefix is cut at its first wrong step
            assert exhaustive.counterexample(pair, st.step - 1, st.start) is None


def test_verify_command_usage_errors(tmp_path, capsys):
    assert main(["verify", str(tmp_path / "none")]) == 2
    assert "no such model directory" in capsys.readouterr().err
    assert main(["verify", str(tmp_path)]) == 1  # not a model directory
    assert "not a distilled model" in capsys.readouterr().err


def test_clare_check_fixture_takes_a_distilled_tracker(tiny_model, clare_check):
    from clare.distill.tracker import Tracker

    tracker = Tracker.load(tiny_model)
    a = tracker.automata()[0]
    with pytest.raises(pytest.fail.Exception, match="clare found counterexamples"):
        clare_check(tracker, a, depth=3, epsilon=0.05, robustness_steps=500)


def test_verify_command_reads_init_sentences_and_prints_json(tiny_model, tmp_path, capsys):
    import json

    sentences = tmp_path / "s.txt"
    sentences.write_text("navigate_home: Bring the flag home now.\n")
    cert_path = tmp_path / "cert.json"
    code = main(["verify", str(tiny_model), "--depth", "1", "--epsilon", "0", "--task",
                 "flag_return", "--robustness-steps", "20", "--init-sentences", str(sentences),
                 "--certificate", str(cert_path), "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(cert_path.read_text())
    (doc,) = printed["certificates"]
    # the under-trained tracker already fails at depth <= 1; the exit code says so
    assert [c["passed"] for c in doc["checks"]][0] is False
    assert printed["passed"] is False and doc["passed"] is False and code == 1
    robust = next(c for c in doc["checks"] if c["method"] == "robustness")
    assert {"state": "navigate_home", "sentence": "Bring the flag home now."} in \
        robust["parameters"]["starts"]
    assert [c["method"] for c in doc["checks"]] == ["closure", "exhaustive", "robustness"]
    assert main(["verify", str(tiny_model), "--task", "nope"]) == 2


def test_verify_command_checks_on_one_thread_and_restores_the_pool(tiny_model, monkeypatch,
                                                                     capsys):
    """Regression: on torch's default pool a busy 2-core machine made the exhaustive check 20x
    slower (docs/verify.md, *Threads*); the checks now run on --threads (default 1) and the
    caller's thread count is restored."""
    import torch

    from clare.verify import verify_model

    seen = []
    real = verify_model.verify_tracker

    def spy(*args, **kw):  # noqa: ANN002, ANN003, ANN202
        seen.append(torch.get_num_threads())
        return real(*args, **kw)

    monkeypatch.setattr(verify_model, "verify_tracker", spy)
    before = torch.get_num_threads()
    quick = ["--depth", "1", "--epsilon", "0", "--robustness-steps", "0", "--task", "flag_return"]
    main(["verify", str(tiny_model), *quick])
    main(["verify", str(tiny_model), *quick, "--threads", "2"])
    assert seen == [1, 2]
    assert torch.get_num_threads() == before
    capsys.readouterr()
    assert main(["verify", str(tiny_model), *quick, "--threads", "0"]) == 2
    assert "--threads must be >= 1" in capsys.readouterr().err


def test_snapped_sentence_starts_go_on_from_the_decoded_states_canonical_start(tiny_model):
    """--starts snap checks what Tracker.reset runs by default: a sentence decoded to a state of
    the task goes on from that state's canonical hidden state (bit for bit), one decoded
    elsewhere from its own; the confirming path (reset/step) agrees with the batched one."""
    import torch

    from clare.distill.tracker import Tracker
    from clare.verify.tracker import TrackerSUL
    from clare.verify.walks import WalkSampler

    tracker = Tracker.load(tiny_model)
    a = tracker.automata()[0]
    raw, snap = TrackerSUL(tracker, a, snap=False), TrackerSUL(tracker, a, snap=True)
    names = {s.name for s in a.states}
    sentences = ["Carry the flag back home.", "Return to base with the flag.", "Wait at home.",
                 "Search the area for the flag.", "Guard the flag closely."]
    snapped = 0
    for text in sentences:
        start = Start("navigate_home", text)
        h_raw, h_snap = raw.initial(2, start), snap.initial(2, start)
        d = tracker.decide(h_raw[:1])[0]
        if d.task == a.name and d.state in names:
            assert torch.equal(h_snap, tracker.canonical(a.name, d.state)[1].expand(2, -1))
            snapped += int(not torch.equal(h_snap, h_raw))
        else:
            assert torch.equal(h_snap, h_raw)
    assert snapped >= 2  # the snap moved real starts, not only fixed points
    pair = Pair(a, snap)
    words, _ = WalkSampler(pair).sample(4, 6, np.random.default_rng(1), a.initial, min_length=6)
    start = Start("navigate_home", sentences[0])
    _, _, got = pair.run(words, start)
    for b in range(4):
        assert snap.run_alone(words[b], start) == got[b].tolist()


def test_the_certificate_records_how_sentence_starts_ran(tiny_model):
    from clare.distill.tracker import Tracker
    from clare.verify.settings import SuiteConfig
    from clare.verify.verify_model import verify_tracker

    tracker = Tracker.load(tiny_model)
    quick = SuiteConfig(depth=2, epsilon=None, robustness_steps=None)
    sentences = {"navigate_home": ["Carry the flag back home."]}
    for mode in ("snap", "raw"):
        bundle, _ = verify_tracker(tracker, tiny_model, quick, sentences,
                                   tasks=[tracker.tasks[0]], starts=mode, progress=False)
        assert [c.extra["starts"] for c in bundle.certificates] == [mode]
