"""clare export --encoder: a tiny random BERT sentence-transformers encoder (MiniLM's tokenizer,
hidden 32) exported to ONNX, parity with sentence-transformers, ``reset(instruction=...)`` on a
new sentence without torch, and an encoder that cannot be exported refused."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from clare.export import ExportError, export
from clare.runtime import Bundle

NEW = ["Carry the yellow crate to the north door.", "  Wait here!  ", "defend   the FLAG"]


@pytest.fixture(scope="module")
def tiny_bert(tmp_path_factory):
    """A sentence-transformers directory: BERT hidden 32, 2 layers, 4 heads, random weights,
    MiniLM's tokenizer, mean pooling + Normalize."""
    pytest.importorskip("sentence_transformers")
    import torch
    from safetensors.torch import save_file
    from transformers import BertConfig, BertModel

    from clare.distill.encoders import _minilm_dir

    src = _minilm_dir()
    out = tmp_path_factory.mktemp("bert") / "tiny-bert"
    out.mkdir()
    torch.manual_seed(0)
    cfg = BertConfig(vocab_size=30522, hidden_size=32, num_hidden_layers=2,
                     num_attention_heads=4, intermediate_size=64, max_position_embeddings=64)
    model = BertModel(cfg, add_pooling_layer=False)
    save_file({k: v.contiguous() for k, v in model.state_dict().items()},
              str(out / "model.safetensors"))
    cfg.to_json_file(str(out / "config.json"))
    for name in ("tokenizer.json", "tokenizer_config.json", "special_tokens_map.json",
                 "vocab.txt", "modules.json"):
        shutil.copy(src / name, out / name)
    (out / "1_Pooling").mkdir()
    (out / "1_Pooling" / "config.json").write_text(json.dumps({
        "word_embedding_dimension": 32, "pooling_mode_mean_tokens": True}))
    (out / "sentence_bert_config.json").write_text(json.dumps(
        {"max_seq_length": 16, "do_lower_case": False}))
    return out


@pytest.fixture(scope="module")
def encoder_bundle(tiny_bert, small_parity, tmp_path_factory):
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    tasks = Path(__file__).resolve().parents[2] / "examples" / "tasks"

    tmp = tmp_path_factory.mktemp("enc")
    model = tmp / "model"
    family = [load_task(tasks / f"{n}.clare") for n in ("flag_return", "flag_defend")]
    distill(family, model, encoder=str(tiny_bert),
            data=DataConfig(walks=WalkConfig(walks=100), val_walks=20),
            train=TrainConfig(max_steps=10, eval_every=10, batch_size=16, decoder_hidden=16,
                              threads=1),
            cache_dir=tmp / "cache")
    out = tmp / "bundle"
    export(model, out, small_parity, encoder=True)
    return out, tiny_bert


def test_exported_encoder_embeds_as_sentence_transformers(encoder_bundle):
    out, bert = encoder_bundle
    from sentence_transformers import SentenceTransformer

    m = json.loads((out / "manifest.json").read_text())
    entry = m["sentence_encoder"]
    assert {entry["graph"], entry["tokenizer"]} <= set(m["files"])
    assert entry["parity"]["passed"] and entry["parity"]["max_abs_diff"] <= 1e-5
    b = Bundle.load(out)
    # a text longer than max_seq_length (16 tokens) is truncated as sentence-transformers does
    texts = [*NEW, "go " * 40, "Find the flag."]
    want = SentenceTransformer(str(bert), device="cpu").encode(
        texts, normalize_embeddings=True, convert_to_numpy=True)
    for got in (b.encoder.encode(texts), np.concatenate([b.encoder.encode([t]) for t in texts])):
        assert got.shape == (len(texts), 32)
        np.testing.assert_allclose(got, want, atol=1e-5)
        assert (got * want).sum(-1).min() > 1 - 1e-6


def test_reset_from_a_new_instruction_without_torch(encoder_bundle, no_torch):
    out, _ = encoder_bundle
    b = Bundle.load(out)
    assert NEW[0] not in b.sentences
    ref = b.reset(NEW[0])
    ref_states = [ref.state] + [b.step({"found_flag"}).state for _ in range(3)]
    code = no_torch + f"""
import json
from clare.runtime import Bundle
b = Bundle.load({str(out)!r})
first = b.reset({NEW[0]!r})
states = [first.state] + [b.step({{"found_flag"}}).state for _ in range(3)]
print(json.dumps({{"states": states, "h": b.hidden.tolist(), "torch": "torch" in sys.modules,
                  "tokenizers": "tokenizers" in sys.modules}}))
"""
    got = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                    text=True, check=True).stdout)
    assert got["torch"] is False and got["tokenizers"] is True
    assert got["states"] == ref_states
    np.testing.assert_allclose(got["h"], b.hidden, atol=1e-6)


def test_an_encoder_that_is_not_sentence_transformers_is_refused(tiny_model, small_parity,
                                                                 tmp_path):
    with pytest.raises(ExportError, match="not a sentence-transformers model"):
        export(tiny_model, tmp_path / "b", small_parity, encoder=True)
    assert not (tmp_path / "b").exists()


def test_a_bundle_without_encoder_names_the_option(tiny_bundle):
    from clare.runtime import BundleError

    b = Bundle.load(tiny_bundle)
    with pytest.raises(BundleError) as info:
        b.reset("A sentence no bundle caches.")
    assert "--encoder" in info.value.hint


def test_a_projected_encoder_exports_with_its_projection(tiny_bert, small_parity, tmp_path):
    """``NAME@D``: the graph ends in the fixed projection and renormalisation, so the robot's
    new instructions land where the model's training sentences did."""
    from clare.distill.dataset import DataConfig
    from clare.distill.encoders import get_encoder
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    tasks = Path(__file__).resolve().parents[2] / "examples" / "tasks"
    name = f"{tiny_bert}@12"
    distill([load_task(tasks / "hit_the_switch.clare")], tmp_path / "m", encoder=name,
            data=DataConfig(walks=WalkConfig(walks=40), val_walks=8),
            train=TrainConfig(max_steps=4, eval_every=4, batch_size=8, decoder_hidden=8,
                              threads=1),
            cache_dir=tmp_path / "cache")
    export(tmp_path / "m", tmp_path / "b", small_parity, encoder=True)
    b = Bundle.load(tmp_path / "b")
    assert b.manifest["sentence_encoder"]["config"]["dim"] == 12
    want = get_encoder(name, cache=False).encode(NEW)
    np.testing.assert_allclose(b.encoder.encode(NEW), want, atol=1e-5)
    assert b.reset(NEW[0]).state in b.states
