"""clare export: round trip, manifest hashes, altered bundles refused, parity that bites."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from clare.cli import main
from clare.runtime import Bundle, BundleError
from clare.runtime.manifest import content_hash, sha256_bytes


def test_round_trip_decodes_what_the_torch_tracker_decodes(tiny_model, tiny_bundle):
    from clare.distill.tracker import Tracker

    tracker = Tracker.load(tiny_model)
    rng = np.random.default_rng(0)
    words = rng.random((6, 20, len(tracker.events))) < 0.4
    for engine in ("numpy", "onnx"):
        bundle = Bundle.load(tiny_bundle, engine=engine)
        for i, word in enumerate(words):
            a = tracker.automata()[i % 2]
            init = None if i < 2 else a.states[i % a.num_states].description
            state, probs, _ = tracker.reset(a.task, init)
            out = bundle.reset(a.task, init=init)
            for v in [None, *word]:
                if v is not None:
                    state, probs, _ = tracker.step(v[None])
                    out = bundle.step(v)
                assert out.state == tracker.states[int(state[0])]
                got = 1 / (1 + np.exp(-out.logits.astype(np.float64)))
                assert np.abs(got - probs).max() < 1e-5


def test_manifest_names_the_model_its_automata_and_every_file_by_hash(tiny_model, tiny_bundle):
    from clare.automata import canonical
    from clare.distill.tracker import Tracker
    from clare.verify.certificate import model_hash

    m = json.loads((tiny_bundle / "manifest.json").read_text())
    tracker = Tracker.load(tiny_model)
    assert m["format"] == "clare.bundle/1" and m["onnx"]["opset"] == 17
    assert m["events"] == list(tracker.events) and m["labels"] == list(tracker.labels)
    assert m["model"]["hash"] == model_hash(tiny_model)
    assert m["encoder"]["id"] == "hash-32"
    assert set(m["versions"]) >= {"clare", "torch", "onnx", "onnxruntime", "numpy"}
    for info, a in zip(m["automata"], tracker.automata(), strict=True):
        assert info["hash"] == canonical.content_hash(a) and info["task"] == a.task
        assert a.task in m["embeddings"]
        assert all(s.description in m["embeddings"] for s in a.states)
    sentences = list(m["embeddings"])
    np.testing.assert_array_equal(np.asarray(list(m["embeddings"].values()), np.float32),
                                  tracker.embed(sentences).numpy())
    files = sorted(p.name for p in tiny_bundle.iterdir() if p.name != "manifest.json")
    assert files == sorted(m["files"])
    for name, digest in m["files"].items():
        assert sha256_bytes((tiny_bundle / name).read_bytes()) == digest
    assert m["content_hash"] == content_hash(m) == Bundle.load(tiny_bundle).hash
    assert m["parity"]["passed"] and {r["engine"] for r in m["parity"]["results"]} == {
        "numpy", "onnx", "numpy/onnx"}  # each against torch, and numpy against the graphs
    assert m["runtime"]["engine"] == "numpy" == Bundle.load(tiny_bundle).engine.name


def _copy(bundle, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(bundle, out)
    return out


def test_a_bundle_with_an_altered_graph_is_refused(tiny_bundle, tmp_path, capsys):
    b = _copy(tiny_bundle, tmp_path)
    path = b / "tracker_step.onnx"
    data = bytearray(path.read_bytes())
    data[-10] ^= 0x01  # one bit of one weight
    path.write_bytes(bytes(data))
    with pytest.raises(BundleError, match="tracker_step.onnx was altered"):
        Bundle.load(b)
    assert main(["verify", str(b), "--depth", "1", "--epsilon", "0",
                 "--robustness-steps", "0"]) == 1
    err = capsys.readouterr().err
    assert "tracker_step.onnx was altered" in err and "Traceback" not in err


def test_a_bundle_with_an_edited_manifest_or_a_missing_file_is_refused(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path)
    m = json.loads((b / "manifest.json").read_text())
    m["states"][0], m["states"][1] = m["states"][1], m["states"][0]
    (b / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(BundleError, match="manifest was altered"):
        Bundle.load(b)
    c = _copy(tiny_bundle, tmp_path / "c")
    (c / "tracker_decode.onnx").unlink()
    with pytest.raises(BundleError, match="tracker_decode.onnx is missing"):
        Bundle.load(c)


def test_parity_refuses_an_export_whose_graph_is_wrong(tiny_model, small_parity, tmp_path,
                                                       monkeypatch, capsys):
    """A graph builder with one gate wrong (z and r swapped) must not produce a bundle."""
    import clare.export.bundle as exporter
    from clare.export import graphs

    real = graphs.build

    def wrong(state, config, producer):
        state = dict(state)
        d = config["dim"]
        w = state["w_h.weight"].copy()
        w[: d], w[d : 2 * d] = state["w_h.weight"][d : 2 * d], state["w_h.weight"][:d]
        state["w_h.weight"] = w
        return real(state, config, producer)

    monkeypatch.setattr(exporter, "build", wrong)
    out = tmp_path / "bad"
    assert main(["export", str(tiny_model), "-o", str(out), "--parity-steps", "400",
                 "--parity-length", "20", "--parity-depth", "2"]) == 1
    err = capsys.readouterr().err
    assert "disagree with the torch model" in err and "FAIL" in err
    assert not out.exists()


def test_export_includes_a_matching_certificate_and_refuses_a_stale_one(
        tiny_model, tmp_path, capsys):
    model = tmp_path / "model"
    shutil.copytree(tiny_model, model)
    main(["verify", str(model), "--depth", "2", "--epsilon", "0", "--robustness-steps", "0"])
    cert = json.loads((model / "certificate.json").read_text())
    args = ["--parity-steps", "200", "--parity-length", "10", "--parity-depth", "1"]
    assert main(["export", str(model), "-o", str(tmp_path / "b1"), *args]) == 0
    m = json.loads((tmp_path / "b1" / "manifest.json").read_text())
    assert m["certificate"] == cert
    doc = cert["certificates"][0]
    doc["model"] = "sha256:" + "0" * 64
    (model / "certificate.json").write_text(json.dumps(cert))
    capsys.readouterr()
    assert main(["export", str(model), "-o", str(tmp_path / "b2"), *args]) == 1
    assert "certifies other weights" in capsys.readouterr().err
    assert not (tmp_path / "b2").exists()


def test_export_of_a_pipeline_model_includes_the_run_certificate(tiny_model, tmp_path):
    """``clare pipeline`` writes RUN/certificate.json beside RUN/model: the export of RUN/model
    carries it (it certifies those weights)."""
    run = tmp_path / "run"
    shutil.copytree(tiny_model, run / "model")
    (run / "stages.json").write_text("{}")
    main(["verify", str(run / "model"), "--depth", "2", "--epsilon", "0",
          "--robustness-steps", "0", "--certificate", str(run / "certificate.json")])
    args = ["--parity-steps", "200", "--parity-length", "10", "--parity-depth", "1"]
    assert main(["export", str(run / "model"), "-o", str(tmp_path / "b"), *args]) == 0
    m = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert m["certificate"] == json.loads((run / "certificate.json").read_text())


def test_export_usage_errors_exit_2(tiny_model, tiny_bundle, tmp_path, capsys):
    assert main(["export", str(tmp_path / "none"), "-o", str(tmp_path / "b")]) == 2
    assert main(["export", str(tiny_model), "-o", str(tiny_bundle)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["export", str(tiny_model), "-o", str(tmp_path / "b"),
                 "--parity-steps", "-1"]) == 2


@pytest.mark.parametrize("stepping", ["snap", "raw"])
def test_verify_bundle_reaches_the_verdicts_of_verify_model(tiny_model, tiny_bundle, tmp_path,
                                                            stepping):
    """The same checks, same seed: on the artefact (both engines) as on the torch model, with
    snapped steps (closure first) and raw ones."""
    from clare.verify import certificate

    args = ["--depth", "3", "--epsilon", "0.05", "--delta", "0.05", "--robustness-steps", "200",
            "--stepping", stepping]
    model_cert = tmp_path / "model.json"
    bundle_cert = tmp_path / "bundle.json"
    code_model = main(["verify", str(tiny_model), *args, "--certificate", str(model_cert)])
    code_bundle = main(["verify", str(tiny_bundle), *args, "--certificate", str(bundle_cert)])
    assert code_model == code_bundle
    m, b = certificate.read(model_cert), certificate.read(bundle_cert)
    bundle_hash = Bundle.load(tiny_bundle).hash
    engines = [c["extra"]["engine"] for c in b["certificates"]]
    assert engines == ["numpy", "numpy", "onnx", "onnx"]
    for doc in b["certificates"]:
        assert doc["model"] == bundle_hash
        assert doc["extra"]["exported_from"] == certificate.model_hash(tiny_model)
        assert doc["extra"]["stepping"] == stepping
        assert (doc["checks"][0]["method"] == "closure") == (stepping == "snap")
        ref = next(c for c in m["certificates"] if c["automaton"] == doc["automaton"])
        assert [(c["method"], c["passed"], c["counterexample"]) for c in doc["checks"]] == \
            [(c["method"], c["passed"], c["counterexample"]) for c in ref["checks"]]


def test_bundle_sul_reports_a_confused_task_as_its_own_label(tiny_bundle):
    """As TrackerSUL: where the task head names another task, the output is '<task NAME>',
    so a tracker that confuses tasks disagrees with the spec even where state names coincide."""
    from clare.verify.bundle import BundleSUL, automata

    bundle = Bundle.load(tiny_bundle)
    spec = automata(bundle)[0]
    sul = BundleSUL(bundle, spec)
    nt, ns = len(bundle.tasks), len(bundle.states)
    logits = np.zeros((2, nt + ns), np.float32)
    logits[:, nt] = 5.0  # both decode the first state
    logits[0, 0] = logits[1, 1] = 5.0  # row 0: this task; row 1: the other task
    h = np.zeros((2, bundle.engine_dim), np.float32)
    out = sul.output((h, logits))
    assert sul.labels[out[0]] == bundle.states[0]
    assert sul.labels[out[1]] == f"<task {bundle.tasks[1]}>"
