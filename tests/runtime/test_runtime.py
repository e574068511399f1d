"""clare.runtime: the bundle at run time, without torch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from clare.runtime import Bundle, BundleError

ROOT = Path(__file__).resolve().parents[2]



def test_runtime_runs_in_a_process_where_torch_cannot_be_imported(tiny_bundle, no_torch):
    code = no_torch + f"""
import json
from clare.runtime import Bundle
out = {{}}
for engine in ("numpy", "onnx"):
    b = Bundle.load({str(tiny_bundle)!r}, engine=engine)
    b.reset(task="flag_return")
    out[engine] = [b.step(e).state for e in ({{"found_flag"}}, set(), {{"on_base"}})]
out["modules"] = sorted(m for m in sys.modules if m.split(".")[0] in ("torch", "onnx"))
print(json.dumps(out))
"""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["modules"] == []
    assert out["numpy"] == out["onnx"]
    assert len(out["numpy"]) == 3 and all(s in Bundle.load(tiny_bundle).states
                                          for s in out["numpy"])


def test_the_blocker_does_block_torch(no_torch):
    """The no-torch test above means something only if its blocker really stops torch."""
    proc = subprocess.run([sys.executable, "-c", no_torch + "import torch"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "blocked: torch" in proc.stderr


def test_onnx_weight_reader_matches_the_onnx_package(tiny_bundle):
    import onnx
    from onnx import numpy_helper

    from clare.runtime.onnx_weights import initializers

    manifest = json.loads((tiny_bundle / "manifest.json").read_text())
    for name in manifest["graphs"].values():
        data = (tiny_bundle / name).read_bytes()
        ref = {t.name: numpy_helper.to_array(t) for t in onnx.load_from_string(data).graph
               .initializer}
        mine = initializers(data)
        assert mine.keys() == ref.keys()
        for k, v in ref.items():
            assert mine[k].dtype == v.dtype and np.array_equal(mine[k], v), k


@pytest.mark.parametrize("engine", ["numpy", "onnx"])
def test_batched_step_equals_robots_stepped_one_by_one(tiny_bundle, engine):
    rng = np.random.default_rng(1)
    b = Bundle.load(tiny_bundle, engine=engine)
    tasks = ["flag_return", "flag_defend", "flag_defend"]
    inits = [None, "defend_tight", "Explore the environment to find the flag."]
    words = rng.random((3, 12, len(b.events))) < 0.5
    b.reset(task=tasks, init=inits, batch=3)
    batched = [b.step(words[:, t]) for t in range(12)]
    for r in range(3):
        one = Bundle.load(tiny_bundle, engine=engine)
        one.reset(task=tasks[r], init=inits[r])
        for t in range(12):
            s = one.step(words[r, t])
            assert s.state == batched[t].state[r]
            assert s.description == batched[t].description[r]
            np.testing.assert_allclose(s.logits[0], batched[t].logits[r], atol=1e-5)


def test_step_unpacks_to_state_description_action(tiny_bundle):
    b = Bundle.load(tiny_bundle)
    first = b.reset(task="flag_defend")
    state, description, action = b.step({"found_flag"})
    assert first.state in b.states and state in b.states and action is None
    task = b.automata[b.tasks.index("flag_defend")]
    assert description == next(s["description"] for s in task["states"] if s["name"] == state)


def test_a_state_name_as_init_starts_from_its_description(tiny_bundle):
    b = Bundle.load(tiny_bundle)
    by_name = b.reset(task="flag_defend", init="defend_tight")
    desc = next(s["description"] for s in b.automata[1]["states"] if s["name"] == "defend_tight")
    by_text = b.reset(task="flag_defend", init=desc)
    np.testing.assert_array_equal(by_name.logits, by_text.logits)


def test_an_uncached_instruction_needs_an_encoder(tiny_bundle):
    b = Bundle.load(tiny_bundle)
    with pytest.raises(BundleError, match="no encoder"):
        b.reset("Go and sing to the flag.")

    class Encoder:
        calls: list = []

        def encode(self, texts):
            self.calls.append(list(texts))
            return np.ones((len(texts), b.engine_dim), np.float32) / np.sqrt(b.engine_dim)

    enc = Encoder()
    b = Bundle.load(tiny_bundle, encoder=enc)
    assert b.reset("Go and sing to the flag.").state in b.states
    assert enc.calls == [["Go and sing to the flag."]]
    b.reset(task="flag_return")  # cached: the encoder is not called again
    assert len(enc.calls) == 1


def test_bad_calls_are_clear_errors(tiny_bundle):
    b = Bundle.load(tiny_bundle)
    with pytest.raises(BundleError, match="reset"):
        b.step(set())
    with pytest.raises(BundleError, match="no task 'nope'"):
        b.reset(task="nope")
    with pytest.raises(BundleError, match="one of them"):
        b.reset()
    b.reset(task="flag_return")
    with pytest.raises(BundleError, match="unknown event 'dance'"):
        b.step({"dance"})
    with pytest.raises(BundleError, match="shape"):
        b.step(np.zeros((2, len(b.events)), bool))
    with pytest.raises(BundleError, match="not an exported bundle"):
        Bundle.load(tiny_bundle.parent / "nowhere")


def test_robot_loop_example_publishes_one_message_per_tick(tiny_bundle):
    script = ROOT / "examples" / "robot" / "robot_loop.py"
    proc = subprocess.run(
        [sys.executable, str(script), str(tiny_bundle), "--task", "flag_defend"],
        input="found_flag\n\nspotted_enemy\ndance\n", capture_output=True, text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(x) for x in proc.stdout.splitlines()]
    b = Bundle.load(tiny_bundle)
    b.reset(task="flag_defend")
    expected = [b.step(e).state for e in ({"found_flag"}, set(), {"spotted_enemy"})]
    assert [x["state"] for x in lines] == expected
    assert all(x["action"] is None and x["description"] for x in lines)
    assert "unknown event 'dance'" in proc.stderr


def test_blas_threads_sets_and_restores_the_thread_local_count():
    """The numpy engine pins OpenBLAS's pool (~13 ms a step when torch shared the process)."""
    from clare.runtime import blas

    fn = blas._set_local()
    if fn is None:
        pytest.skip("numpy's BLAS here is not OpenBLAS >= 0.3.27")
    before = fn(2)
    fn(before)
    with blas.blas_threads(1):
        inside = fn(1)
    assert inside == 1
    assert fn(before) == before


@pytest.mark.parametrize("threads", [1, 2])
def test_one_robot_hot_path_equals_the_onnx_graphs_whatever_the_event_input(tiny_bundle,
                                                                            threads):
    """Bundle.step's numpy fast path for one robot (a table row per event vector, buffers
    reused) decodes what onnxruntime decodes from the graphs, for bool arrays, 0/1 float
    arrays, sets of names and lists; and the h it returned stays valid through the next step.
    Both weight layouts: ``x W^T`` (one BLAS thread) and ``W x`` (two)."""
    rng = np.random.default_rng(3)
    fast = Bundle.load(tiny_bundle, engine="numpy", threads=threads)
    left, right = fast.engine._one.p_cat[0]
    assert (left.ndim == 1) == (threads == 1)  # the layout the thread count picks
    ref = Bundle.load(tiny_bundle, engine="onnx")
    word = rng.random((40, len(fast.events))) < 0.4
    for init in (None, "defend_tight"):
        fast.reset(task="flag_defend", init=init)
        ref.reset(task="flag_defend", init=init)
        assert fast._hot is not None
        prev = None
        for t, v in enumerate(word):
            kind = t % 4
            arg = v if kind == 0 else v.astype(np.float32) if kind == 1 else \
                {e for e, x in zip(fast.events, v, strict=True) if x} if kind == 2 else list(v)
            if kind == 3:  # a list of bools takes the general path, then the fast one again
                arg = np.asarray(arg)
            got, want = fast.step(arg), ref.step(v)
            assert (got.state, got.task, got.description) == (want.state, want.task,
                                                                 want.description)
            np.testing.assert_allclose(got.logits, want.logits, atol=1e-4)
            np.testing.assert_allclose(fast.hidden, ref.hidden, atol=1e-5)
            if prev is not None:  # the previous step's h was not overwritten by this step
                np.testing.assert_array_equal(prev[0], prev[1])
            prev = (fast.hidden, fast.hidden.copy())
        with pytest.raises(ValueError):
            fast.hidden[0, 0] = 1.0  # read-only


def test_snapped_reset_runs_the_canonical_start_the_tracker_runs(tiny_model, tiny_bundle):
    """Bundle.reset snaps as Tracker.reset does (by default), and runs raw with snap=False:
    the same hidden state and decoded state either way, and a refusal where the tracker
    refuses."""
    from clare.distill.encoders import get_encoder
    from clare.distill.tracker import StartRefused, Tracker

    tracker = Tracker.load(tiny_model)
    b = Bundle.load(tiny_bundle, encoder=get_encoder(tracker.meta["encoder"]["id"]))
    moved = 0
    for a in tracker.automata():
        for text in ("Carry the flag back home.", "Wait at the base.", "Search for the flag.",
                     "Close in around the flag.", "Hold position at home."):
            for snap in (None, False):
                try:
                    state, _, h = tracker.reset(a.task, text, snap=snap)
                except StartRefused:
                    with pytest.raises(BundleError, match="cannot snap"):
                        b.reset(a.task, init=text, snap=snap)
                    continue
                out = b.reset(a.task, init=text, snap=snap)
                np.testing.assert_allclose(b.hidden, h.numpy(), atol=1e-5)
                assert out.state == tracker.states[int(state[0])]
            raw = tracker.reset(a.task, text, snap=False)[2]
            try:
                moved += not np.allclose(tracker.reset(a.task, text)[2].numpy(), raw.numpy())
            except StartRefused:
                pass
    assert moved >= 3  # snapping moved real starts


@pytest.mark.parametrize("engine", ["numpy", "onnx"])
def test_snapped_steps_run_the_canonical_states_the_tracker_runs(tiny_model, tiny_bundle,
                                                                 engine):
    """Bundle.step snaps as Tracker.step does (by default): after every step, one robot (the
    numpy engine's hot path) or a batch is at the canonical hidden state of the decoded state,
    the tracker's to float precision; with step_snap=False both run the raw network."""
    from clare.distill.encoders import get_encoder
    from clare.distill.tracker import Tracker

    tracker = Tracker.load(tiny_model)
    b = Bundle.load(tiny_bundle, engine=engine,
                    encoder=get_encoder(tracker.meta["encoder"]["id"]))
    rng = np.random.default_rng(3)
    words = rng.random((40, 3, len(b.events))) < 0.35
    differ = 0
    for a in tracker.automata():
        for step_snap in (None, False):
            for batch in (1, 3):
                tracker.reset(a.task, batch=batch, step_snap=step_snap)
                b.reset(a.task, batch=batch, step_snap=step_snap)
                for t in range(len(words)):
                    ev = words[t, :batch]
                    state, _, h = tracker.step(ev)
                    out = b.step(ev[0] if batch == 1 else ev)
                    np.testing.assert_allclose(b.hidden, h.numpy(), atol=2e-5)
                    got = [out.index] if batch == 1 else list(out.index)
                    assert got == state.tolist()
                    if step_snap is None:  # a snapped state is one of the task's canonical
                        table, mask = tracker.canonical_table(tracker.tasks.index(a.name))
                        assert torch.equal(h, table[torch.as_tensor(state)])
                        assert mask[torch.as_tensor(state)].all()
                    else:
                        table, _ = tracker.canonical_table(tracker.tasks.index(a.name))
                        differ += int(not torch.equal(h, table[torch.as_tensor(state)]))
    assert differ > 0  # raw steps leave the canonical states
