"""Write a bundle: a distilled model's tracker as ONNX graphs plus ``manifest.json``.

Layout of ``BUNDLE/`` (docs/export.md)::

    manifest.json            format clare.bundle/1 (clare.runtime.manifest)
    tracker_context.onnx     c = W_y y + b        (clare.export.graphs)
    tracker_start.onnx       start step + decode
    tracker_step.onnx        event step + decode
    tracker_decode.onnx      decode

The manifest carries the event order, labels, tasks with their sentences, every automaton (content
hash, states with descriptions, IR), the embeddings of every sentence a robot may need for a fixed
instruction (task sentences and paraphrases, state descriptions and paraphrases), the
verification certificate of the model it was exported from (when its model hash matches), the
parity results of the export (:mod:`clare.export.parity`), the versions that produced it, the sha256
of every file and its own content hash. An export whose parity checks fail is not written.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from clare.errors import ClareError, UsageError
from clare.export.graphs import IR_VERSION, OPSET, build
from clare.export.parity import ParityConfig, ParityResult, check
from clare.runtime.engines import NumpyEngine, OnnxEngine
from clare.runtime.manifest import FORMAT, MANIFEST, content_hash, sha256_bytes

GRAPH_FILES = {k: f"tracker_{k}.onnx" for k in ("context", "start", "step", "decode")}


class ExportError(ClareError):
    """An export cannot be made as asked: a stale certificate, failed parity."""


def _versions() -> dict[str, str]:
    import onnx
    import onnxruntime
    import torch

    from clare import __version__

    return {"clare": __version__, "torch": torch.__version__, "onnx": onnx.__version__,
            "onnxruntime": onnxruntime.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def _sentences(tracker: Any) -> list[str]:
    """Every sentence a robot may reset with for the family's fixed instructions."""
    out: list[str] = []
    for a in tracker.automata():
        out.append(a.task)
        out.extend(getattr(a, "task_paraphrases", ()) or ())
        for s in a.states:
            out.append(s.description)
            out.extend(s.paraphrases or ())
    return [t for t in dict.fromkeys(out) if t]


def _certificate(model_dir: Path) -> tuple[dict[str, Any] | None, str]:
    """The model's certificate if it certifies these weights; and a one-line status. It is
    ``MODEL_DIR/certificate.json`` (``clare verify MODEL_DIR``) or, for the ``model`` of a
    ``clare pipeline`` run, the run's own ``certificate.json`` beside it."""
    from clare.verify import certificate

    path = model_dir / "certificate.json"
    run = model_dir.parent
    if not path.is_file() and (run / "stages.json").is_file():
        path = run / "certificate.json"
    if not path.is_file():
        return None, "none: the model was not verified (run `clare verify MODEL_DIR` first)"
    cert = certificate.read(path)
    weights = certificate.model_hash(model_dir)
    models = {c.get("model") for c in cert.get("certificates", [cert])}
    if models != {weights}:
        raise ExportError(
            f"{path} certifies other weights than {model_dir}'s ({sorted(map(str, models))} vs "
            f"{weights})", hint="run `clare verify MODEL_DIR` again, or pass --no-certificate")
    return cert, ("passed" if cert.get("passed") else "FAILED") + f" (model {weights})"


POLICY_FILE = "policy_actor.onnx"


def _policy(policy_dir: Path, manifest: dict[str, Any], tolerance: float,
            seed: int) -> tuple[bytes, dict[str, Any]]:
    """The policy's actor graph and its manifest entry, parity checked (ExportError if not)."""
    from clare.export import policy_graph
    from clare.policy.checkpoint import WEIGHTS
    from clare.policy.learned import LearnedPolicy
    from clare.runtime.policy import NumpyPolicy, OnnxPolicy

    pol = LearnedPolicy.load(policy_dir)
    cfg = pol.config.to_json()
    if cfg.get("window"):
        raise ExportError(f"{policy_dir}: an exploration policy (its map head, thesis 3.4) "
                          "cannot be exported yet; only sub-task policies can",
                          hint="run it with `clare simulate explore --policy`")
    if int(cfg["h_dim"]) != int(manifest["model"]["dim"]):
        raise ExportError(f"{policy_dir}: the policy reads h of size {cfg['h_dim']}, the "
                          f"tracker's is {manifest['model']['dim']}",
                          hint="export the tracker the policy was trained with")
    known = {a["hash"] for a in manifest["automata"]}
    other = [t.get("name") for t in pol.meta.get("tasks", []) if t.get("hash") not in known]
    if other:
        raise ExportError(f"{policy_dir}: the policy was trained on tasks the tracker does not "
                          f"track ({other})", hint="export the tracker the policy was "
                          "trained with")
    state = {k: v.detach().cpu().numpy() for k, v in pol.actor.state_dict().items()}
    data = policy_graph.build(state, cfg, producer=f"clare {_versions()['clare']}")
    results = policy_graph.check(pol.actor, [NumpyPolicy(data, cfg), OnnxPolicy(data)],
                                 tolerance=tolerance, seed=seed)
    if not all(r.passed for r in results):
        raise ExportError("the exported policy disagrees with the torch actor:\n" + "\n".join(
            f"  {r.engine}: max |diff| action {r.max_abs_action:.1e}, scale "
            f"{r.max_abs_scale:.1e}" for r in results))
    from clare.runtime.manifest import sha256_bytes as _sha

    entry = {"graph": POLICY_FILE, "config": cfg, "source": str(policy_dir),
             "weights": _sha((policy_dir / WEIGHTS).read_bytes()),
             "scenario": pol.meta.get("scenario"), "tasks": pol.meta.get("tasks"),
             "inputs": policy_graph.INPUTS, "outputs": policy_graph.OUTPUTS,
             "action": "tanh(loc), the TanhNormal's location squashed into [-1, 1]",
             "parity": [r.to_dict() for r in results]}
    return data, entry


ENCODER_FILE = "encoder.onnx"
TOKENIZER_FILE = "tokenizer.json"


def _encoder(tracker: Any, sentences: list[str], tolerance: float) -> tuple[dict[str, bytes],
                                                                           dict[str, Any]]:
    """The tracker's sentence encoder as ONNX + its tokenizer, and their manifest entry, parity
    checked against the torch encoder (ExportError if not)."""
    from clare.distill.encoders import ProjectedEncoder, SentenceTransformerEncoder, get_encoder
    from clare.export import encoder_graph
    from clare.runtime.encoder import OnnxSentenceEncoder

    info = tracker.meta.get("encoder", {})
    ref = get_encoder(info.get("id"), cache=False)
    base, proj = (ref.inner, ref.matrix) if isinstance(ref, ProjectedEncoder) else (ref, None)
    if not isinstance(base, SentenceTransformerEncoder):
        raise ExportError(f"the model's sentence encoder {info.get('id')!r} is not a "
                          "sentence-transformers model, so it cannot be exported",
                          hint="leave out --encoder (the bundle still caches the embeddings of "
                          "its task and sub-task sentences)")
    data, cfg = encoder_graph.build(base.path, producer=f"clare {_versions()['clare']}",
                                    projection=proj)
    if cfg["dim"] != int(info.get("dim", cfg["dim"])):
        raise ExportError(f"the encoder at {base.path} gives {cfg['dim']}-d embeddings, the "
                          f"model was trained on {info.get('dim')}-d ones")
    tok = (base.path / "tokenizer.json").read_bytes()
    cfg = {**cfg, "id": ref.id}
    res = encoder_graph.check(ref, OnnxSentenceEncoder(data, tok, cfg), sentences, tolerance)
    if not res.passed:
        raise ExportError(f"the exported sentence encoder disagrees with {ref.id}: max |diff| "
                          f"{res.max_abs_diff:.1e} > {tolerance:.0e} (min cosine "
                          f"{res.min_cosine:.7f}) on {res.count} sentences")
    entry = {"graph": ENCODER_FILE, "tokenizer": TOKENIZER_FILE, "config": cfg,
             "source": str(base.path), "inputs": encoder_graph.INPUTS,
             "outputs": encoder_graph.OUTPUTS,
             "tokenization": "tokenizers (tokenizer.json), text stripped, [CLS] text [SEP], "
             f"truncated to {cfg['max_seq_length']} tokens, a batch padded with 0",
             "parity": res.to_dict()}
    return {ENCODER_FILE: data, TOKENIZER_FILE: tok}, entry


def export(model_dir: str | Path, out: str | Path, parity: ParityConfig | None = None,
           force: bool = False, use_certificate: bool = True,
           policy_dir: str | Path | None = None, encoder: bool = False) -> dict[str, Any]:
    """Export ``model_dir`` (and the learned policy of ``policy_dir``; with ``encoder``, the
    sentence encoder, for new instructions) to the bundle directory ``out``; returns the
    manifest."""
    parity = ParityConfig() if parity is None else parity
    from clare.distill.tracker import Tracker
    from clare.verify.certificate import model_hash

    model_dir, out = Path(model_dir), Path(out)
    if out.exists() and not force:
        raise UsageError(f"{out} exists", hint="pass --force to replace it")
    tracker = Tracker.load(model_dir)
    cert, cert_status = _certificate(model_dir) if use_certificate else (None, "not included")
    state = {k: v.detach().cpu().numpy() for k, v in tracker.net.state_dict().items()}
    config = tracker.net.config.to_dict()
    graphs = build(state, config, producer=f"clare {_versions()['clare']}")
    sentences = _sentences(tracker)
    vecs = tracker.embed(sentences).numpy().astype(np.float32)
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "onnx": {"opset": OPSET, "ir_version": IR_VERSION,
                 "inputs": {"context": ["y"], "start": ["h0", "ctx"],
                            "step": ["h", "events", "ctx"], "decode": ["h"]},
                 "outputs": {"context": ["ctx"], "start": ["h_next", "logits"],
                             "step": ["h_next", "logits"], "decode": ["logits"]}},
        "graphs": dict(GRAPH_FILES),
        "events": list(tracker.events),
        "states": list(tracker.states),
        "tasks": list(tracker.tasks),
        "labels": list(tracker.labels),
        "loss": tracker.loss_kind,
        "model": {**config, "hash": model_hash(model_dir), "source": str(model_dir)},
        "encoder": dict(tracker.meta.get("encoder", {})),
        "automata": [{k: info.get(k) for k in ("name", "hash", "task", "initial", "states", "ir")}
                     for info in tracker.automata_info],
        # float32 values written as the shortest decimal that reads back to the same float32
        "embeddings": {t: [float(x) for x in v] for t, v in zip(sentences, vecs, strict=True)},
        "certificate": cert,
        "certificate_status": cert_status,
        "policy": None,
        # the sentence encoder as ONNX (clare export --encoder), for new instructions
        "sentence_encoder": None,
        # the engine a robot runs by default (Bundle.load(engine=None)); both engines pass the
        # parity checks below and are both checked by `clare verify BUNDLE`
        "runtime": {"engine": "numpy", "engines": ["numpy", "onnx"]},
        "versions": _versions(),
    }
    files = {GRAPH_FILES[k]: b for k, b in graphs.items()}
    named = {k: files[GRAPH_FILES[k]] for k in GRAPH_FILES}
    results = check(tracker.net, [NumpyEngine(named), OnnxEngine(named)], manifest,
                    tracker.automata(), parity)
    manifest["parity"] = {"config": {"steps": parity.steps, "length": parity.length,
                                     "depth": parity.depth, "seed": parity.seed,
                                     "tolerance": parity.tolerance},
                          "passed": all(r.passed for r in results),
                          "results": [r.to_dict() for r in results]}
    if not manifest["parity"]["passed"]:
        raise ExportError("the exported graphs disagree with the torch model:\n" +
                          "\n".join(describe(r) for r in results))
    if policy_dir is not None:
        data, manifest["policy"] = _policy(Path(policy_dir), manifest, parity.tolerance,
                                           parity.seed)
        files[POLICY_FILE] = data
    if encoder:
        enc_files, manifest["sentence_encoder"] = _encoder(tracker, sentences, parity.tolerance)
        files.update(enc_files)
    manifest["files"] = {name: sha256_bytes(data) for name, data in sorted(files.items())}
    manifest["content_hash"] = content_hash(manifest)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        if out.exists():
            shutil.rmtree(out)
        tmp.replace(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return manifest


def describe(r: ParityResult | dict[str, Any]) -> str:
    d = r.to_dict() if isinstance(r, ParityResult) else r
    ok = "ok  " if d["passed"] else "FAIL"
    return (f"  {ok} {d['engine']:<6} {d['words']:<20} {d['count']:>8} words "
            f"{d['steps']:>9} steps  {d['mismatches']} decoded differently, max |diff| outputs "
            f"{d['max_abs_outputs']:.1e}, logits {d['max_abs_logits']:.1e}, h "
            f"{d['max_abs_hidden']:.2e} [{d['seconds']:.1f} s]")
