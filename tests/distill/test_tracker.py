"""End to end on the capture-the-flag pair with the hashing encoder (seconds): the distilled
tracker agrees with its automata, reproduces the thesis figures 4.8 and 4.9, and serves the
batched API, the ``clare.verify`` protocol and the two commands."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from clare.cli import main
from clare.distill.dataset import DataConfig
from clare.distill.paraphrases import find_file, load
from clare.distill.runner import distill
from clare.distill.tracker import Tracker
from clare.distill.train import TrainConfig
from clare.distill.walks import WalkConfig

from .conftest import TASKS

RETURN = "Team, look for the target in the top-right corner, then navigate home."
DEFEND = "Ok agents, find the flag in the bottom-right corner and defend it as best you can."


@pytest.fixture(scope="module")
def model_dir(ctf, tmp_path_factory):
    out = tmp_path_factory.mktemp("ctf-model")
    sets = [load(a, find_file(TASKS / f"{a.name}.clare")) for a in ctf]
    result = distill(
        ctf, out, encoder="hash-64", paraphrases=sets,
        data=DataConfig(walks=WalkConfig(walks=300, max_length=10, long=0.0), val_walks=100),
        train=TrainConfig(max_steps=700, batch_size=64, decoder_hidden=64, lr=5e-3,
                          eval_every=100, patience=3),
        cache_dir=out / "cache", progress=False,
    )
    assert result.metrics["final"]["val"]["state_acc"] == 1.0, result.metrics["final"]
    return out


@pytest.fixture(scope="module")
def tracker(model_dir):
    return Tracker.load(model_dir, cache_dir=model_dir / "cache")


def _word(tracker, steps):
    return [tracker.vector(s) for s in steps]


def test_tracker_agrees_with_its_automata_on_random_words(tracker, ctf):
    """An independent check: fair-coin words (not the training distribution), stepped one robot
    at a time through the high-level API, against Automaton.run."""
    rng = np.random.default_rng(123)
    for a in ctf:
        for _ in range(30):
            word = rng.random((int(rng.integers(1, 12)), len(tracker.events))) < 0.3
            expected = a.names(a.run(list(word[:, : len(a.events)])))
            state, probs, _ = tracker.reset(a.task)
            got = [tracker.states[int(state[0])]]
            assert tracker.tasks[int(probs[0, :2].argmax())] == a.name
            for v in word:
                state, _, _ = tracker.step(v[None])
                got.append(tracker.states[int(state[0])])
            assert got == expected, (a.name, word.astype(int).tolist())


# Thesis figure 4.8 (return) and 4.9 (defend): vectors (Found Flag, Spotted Enemy, On Base),
# flag_dropped false; two initialisations each; the expected decoded states per step.
# No row is constant (a tracker that never moves fails every row).
FIGURES = [
    (RETURN, "Start exploring the top-right corner.", [[1, 0, 1], [0, 0, 1]],
     ["explore", "navigate_home", "idle_at_base"]),
    (RETURN, "Agents, return to the home base.", [[1, 0, 1], [0, 0, 1]],
     ["navigate_home", "idle_at_base", "idle_at_base"]),
    # the figure's two steps leave "explore"; one step more (the flag found) leaves it, so a
    # tracker that never moves cannot pass this row
    (DEFEND, "Look for the target.", [[0, 0, 0], [0, 1, 0], [1, 0, 0]],
     ["explore", "explore", "explore", "defend_wide"]),
    (DEFEND, "You found the target, defend it in a wide formation.", [[0, 0, 0], [0, 1, 0]],
     ["defend_wide", "defend_wide", "defend_tight"]),
]


@pytest.mark.parametrize("task,init,vectors,states", FIGURES)
def test_thesis_figures_4_8_and_4_9_are_reproduced(tracker, task, init, vectors, states):
    from clare.commands.rollout import rollout

    names = ("found_flag", "spotted_enemy", "on_base")
    word = [frozenset(n for n, bit in zip(names, v, strict=True) if bit) for v in vectors]
    doc = rollout(tracker, task, init, word, step_snap=False)  # the network's own outputs
    assert [s["state"] for s in doc["steps"]] == states
    expected_task = "flag_return" if task == RETURN else "flag_defend"
    assert doc["task"] == expected_task
    assert all(s["task"] == expected_task for s in doc["steps"])
    for s in doc["steps"]:
        assert s["outputs"][s["state"]] > 0.5


def test_batched_low_level_api_matches_one_robot_at_a_time(tracker, ctf):
    rng = np.random.default_rng(5)
    tasks = [ctf[k % 2].task for k in range(6)]
    inits = [None, "Carry the flag back home.", None, "Circle the flag at a distance.", None,
             None]
    ctx = tracker.context(tasks)
    h = tracker.start(ctx, inits)
    words = rng.random((4, 6, len(tracker.events))) < 0.4
    for t in range(4):
        h = tracker.advance(h, words[t], ctx)
    batched = tracker.outputs(h)
    # chunked stepping of big batches (per-row contexts) gives the same hidden states
    tracker.chunk = 4
    try:
        h_chunked = tracker.advance(h, words[0], ctx)
    finally:
        tracker.chunk = 128
    expected = tracker.net.step(h, torch.as_tensor(words[0]).float(), ctx)
    torch.testing.assert_close(h_chunked, expected, rtol=1e-5, atol=1e-6)
    for k in range(6):
        # the raw start and raw steps of the low-level API
        tracker.reset(tasks[k], inits[k], snap=False, step_snap=False)
        for t in range(4):
            state, probs, h1 = tracker.step(words[t, k][None])
        assert int(batched.state[k]) == int(state[0])
        np.testing.assert_allclose(batched.probs[k].numpy(), probs[0], rtol=1e-5, atol=1e-6)
    # one context row broadcasts over many hidden states
    many = tracker.start(tracker.context(ctf[0].task), batch=1000)
    assert many.shape == (1000, tracker.dim)
    stepped = tracker.advance(many, np.zeros((1000, len(tracker.events)), bool),
                              tracker.context(ctf[0].task))
    assert (tracker.outputs(stepped).state == tracker.states.index("explore")).all()


@pytest.mark.parametrize("step_snap", [True, False])
def test_a_step_returns_the_decoding_of_the_hidden_state_it_returns(tracker, ctf, step_snap):
    """Law: ``step`` = advance, then (snapped) the canonical state of the decoded state, and its
    outputs are those of the hidden state it returns (a snapped step decodes once and reuses
    the canonical states' memoised outputs)."""
    rng = np.random.default_rng(11)
    tasks = [ctf[k % 2].task for k in range(8)]
    tracker.reset(tasks, None, len(tasks), snap=True, step_snap=step_snap)
    task_idx = torch.as_tensor([tracker.tasks.index(d.task) for d in tracker.decisions])
    for _ in range(6):
        before, ctx = tracker._h.clone(), tracker._ctx  # noqa: SLF001
        ev = rng.random((len(tasks), len(tracker.events))) < 0.4
        state, probs, h = tracker.step(ev)
        want = tracker.advance(before, ev, ctx)
        if step_snap:
            want = tracker.snap_hidden(want, task_idx)
        torch.testing.assert_close(h, want)
        dec = tracker.outputs(h)
        np.testing.assert_array_equal(state, dec.state.numpy())
        np.testing.assert_allclose(probs, dec.probs.numpy(), rtol=1e-5, atol=1e-6)


def test_bound_tracker_serves_the_verify_protocol(tracker, ctf):
    sul_mod = pytest.importorskip("clare.verify.sul")
    bound = tracker.bind(ctf[1].task)
    assert bound.task_index == 1
    sul = sul_mod.TorchSUL(bound, bound.events, bound.labels, bound.descriptions)
    spec = sul_mod.DFASUL(ctf[1], events=bound.events)
    rng = np.random.default_rng(9)
    h, q = sul.initial(64), spec.initial(64)
    for _ in range(8):
        ev = rng.random((64, len(bound.events))) < 0.4
        h, q = sul.step(h, ev), spec.step(q, ev)
        got = [sul.labels[i] for i in sul.output(h)]
        assert got == [spec.labels[i] for i in spec.output(q)]
    start = sul.initial(3, sul_mod.Start("defend_tight"))
    assert [sul.labels[i] for i in sul.output(start)] == ["defend_tight"] * 3


def test_rollout_command_json(model_dir, capsys):
    code = main(["rollout", str(model_dir), "--task", RETURN, "--word", "found_flag,on_base;-",
                 "--json", "--cache-dir", str(model_dir / "cache")])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["task"] == "flag_return"
    assert [s["state"] for s in doc["steps"]] == ["explore", "navigate_home", "navigate_home"]
    labels = ["flag_return", "flag_defend", "explore", "navigate_home", "idle_at_base",
              "defend_wide", "defend_tight"]
    for s in doc["steps"]:
        assert list(s["outputs"]) == labels
        assert all(0.0 <= p <= 1.0 for p in s["outputs"].values())


def test_rollout_command_table_and_bad_usage(model_dir, capsys):
    cache = ["--cache-dir", str(model_dir / "cache")]
    assert main(["rollout", str(model_dir), "--task", DEFEND, "--word", "found_flag",
                 *cache]) == 0
    out = capsys.readouterr().out
    assert "flag_defend / defend_wide: Defend the flag in a wide formation." in out
    assert main(["rollout", str(model_dir), "--task", DEFEND, "--word", "found_flagg",
                 *cache]) == 2
    assert "did you mean" in capsys.readouterr().err.lower()
    assert main(["rollout", str(model_dir / "nope"), "--task", DEFEND, "--word", "-"]) == 2


def test_model_directory_metadata(model_dir, ctf, tracker):
    from clare.automata.canonical import content_hash

    # the model directory is self-contained: the family's automata come back from its IR
    assert [content_hash(a) for a in tracker.automata()] == [content_hash(a) for a in ctf]

    meta = json.loads((model_dir / "model.json").read_text())
    assert meta["format"] == "clare.tracker/1"
    assert [a["hash"] for a in meta["automata"]] == [content_hash(a) for a in ctf]
    assert meta["encoder"] == {"id": "hash-64", "dim": 64}
    assert meta["model"]["dim"] == 64 and meta["seed"] == 0
    assert meta["train"]["grounding"] == 0.25
    assert meta["metrics"]["final"]["val"]["state_acc"] == 1.0
    cov = meta["data"]["coverage"]
    assert all(c["state_class_pairs"][0] == c["state_class_pairs"][1] for c in cov)
    assert (model_dir / "checkpoint" / "train_state.safetensors").exists()


def test_distill_command_trains_resumes_and_rejects_bad_usage(tmp_path, capsys):
    out = tmp_path / "m"
    files = [str(TASKS / "hit_the_switch.clare")]
    tiny = ["--encoder", "hash-16", "--walks", "30", "--val-walks", "10", "--batch-size", "8",
            "--decoder-hidden", "8", "--eval-every", "5", "--max-length", "5", "-q",
            "--cache-dir", str(tmp_path / "cache"), "--refine-rounds", "0"]
    assert main(["distill", *files, "-o", str(out), "--steps", "5", *tiny]) == 0
    assert json.loads((out / "model.json").read_text())["metrics"]["steps"] == 5
    capsys.readouterr()
    assert main(["distill", *files, "-o", str(out), "--steps", "10", "--json", *tiny]) == 0
    assert json.loads(capsys.readouterr().out)["steps"] == 10
    assert main(["distill", *files, "-o", str(out), "--steps", "10", "--grounding", "0.5",
                 *tiny]) == 1  # a checkpoint of another run: refused, --restart overrides
    assert main(["distill", str(tmp_path / "missing.clare"), "-o", str(out)]) == 2
    assert main(["distill", *files, "-o", str(tmp_path / "m2"), "--encoder",
                 "no-such-org/no-such-model", "--cache-dir", str(tmp_path / "cache")]) == 1
    assert "not present locally" in capsys.readouterr().err
    assert main(["distill", *files, "-o", str(out), "--paraphrases",
                 str(tmp_path / "nowhere")]) == 2
    assert main(["distill", *files, "-o", str(out), "--budget", "0"]) == 2


def test_distill_command_trains_the_thesis_start_step_with_no_start_cell(tmp_path):
    """`--no-start-cell --init-weight 0 --weight-decay 0` is the thesis's training: the model has
    no W_s and records it, and the saved model loads and tracks like any other."""
    files = [str(TASKS / "hit_the_switch.clare")]
    tiny = ["--encoder", "hash-16", "--walks", "30", "--val-walks", "10", "--batch-size", "8",
            "--decoder-hidden", "8", "--eval-every", "5", "--max-length", "5", "-q",
            "--cache-dir", str(tmp_path / "cache"), "--refine-rounds", "0", "--steps", "5"]
    for flags, own in (([], True), (["--no-start-cell", "--init-weight", "0",
                                     "--weight-decay", "0"], False)):
        out = tmp_path / ("own" if own else "thesis")
        assert main(["distill", *files, "-o", str(out), *tiny, *flags]) == 0
        meta = json.loads((out / "model.json").read_text())
        assert meta["model"]["start_cell"] is own
        assert meta["train"]["init_weight"] == (2.0 if own else 0.0)
        tracker = Tracker.load(out)
        assert (tracker.net.w_s is not None) is own
        states, _, _ = tracker.reset(meta["automata"][0]["task"])
        assert states.shape == (1,)
    # a model saved before the option existed has no "start_cell" key: it loads as shared W_h
    del meta["model"]["start_cell"]
    (out / "model.json").write_text(json.dumps(meta))
    old = Tracker.load(out)
    assert old.net.w_s is None
    assert np.array_equal(old.reset(meta["automata"][0]["task"])[0], states)


def test_reset_reports_the_decoded_task_and_start_state_with_probabilities(tracker):
    tracker.reset(RETURN, "Carry the flag back home.", batch=2, snap=False)
    assert len(tracker.decisions) == 2
    d = tracker.decisions[0]
    assert (d.task, d.state) == ("flag_return", "navigate_home")
    assert d.task_second == "flag_defend" and d.task_p > d.task_second_p
    assert 0.0 < d.task_confidence <= d.task_p <= 1.0 and not d.snapped
    assert set(d.to_dict()) >= {"task", "task_p", "state", "state_p", "task_second"}


def test_reset_below_the_threshold_refuses_naming_the_two_best_and_runs_nothing(tracker):
    from clare.distill.tracker import StartRefused

    tracker.reset(DEFEND)
    before = tracker._h.clone()
    with pytest.raises(StartRefused) as err:
        tracker.reset(RETURN, threshold=1.0)  # no decision is that certain
    msg = str(err.value)
    assert "'flag_return'" in msg and "'flag_defend'" in msg  # the two best candidates
    assert err.value.decision.task == "flag_return"
    assert torch.equal(tracker._h, before)  # the refused start replaced nothing
    tracker.reset(RETURN, threshold=0.0)  # never refuses


def test_snap_starts_from_the_verified_canonical_hidden_state(tracker):
    """Snapped, what runs is exactly what clare verify checks: the task's own sentence and the
    start step from h0 = 0 (initial state) or from the state's description."""
    _, _, h = tracker.reset(RETURN, ["Carry the flag back home.", None], batch=2, snap=True)
    ctx_home, h_home = tracker.canonical("flag_return", "navigate_home")
    ctx0 = tracker.context("Find the flag and bring it back to base.")
    assert torch.equal(h[0], h_home[0])
    assert torch.equal(h[1], tracker.start(ctx0, None, 1)[0])
    assert torch.equal(tracker._ctx[0], ctx_home[0]) and torch.equal(tracker._ctx[1], ctx0[0])
    assert all(d.snapped for d in tracker.decisions)
    bound = tracker.bind("Find the flag and bring it back to base.")
    desc = tracker.description("flag_return", "navigate_home")
    assert torch.equal(h_home, bound.initial_hidden(1, desc))
    raw = tracker.reset(RETURN, "Carry the flag back home.", snap=False)[2]
    assert not torch.equal(raw[0], h[0])  # the sentence's own start differs from the snap
    # snapping is the default (clare.distill.starts.START_MODE): what clare verify checks
    default = tracker.reset(RETURN, "Carry the flag back home.")[2]
    assert torch.equal(default[0], h[0]) and tracker.decisions[0].snapped


def test_rollout_command_refuses_below_the_threshold_and_snaps(model_dir, capsys):
    cache = ["--cache-dir", str(model_dir / "cache")]
    code = main(["rollout", str(model_dir), "--task", RETURN, "--word", "found_flag",
                 "--threshold", "1", *cache])
    assert code == 1
    err = capsys.readouterr().err
    assert "matches no task clearly" in err and "flag_defend" in err
    assert main(["rollout", str(model_dir), "--task", RETURN, "--word", "found_flag",
                 "--threshold", "0", "--snap", "--json", *cache]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["start"]["snapped"] and doc["start"]["task"] == "flag_return"
    assert main(["rollout", str(model_dir), "--task", RETURN, "--word", "-",
                 "--threshold", "2", *cache]) == 2
