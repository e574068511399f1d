"""Fuzzing model directories (issue 14): hypothesis damages a tiny model's weight bytes, its
tensors and its metadata, and ``clare rollout`` loads and steps the result. Whatever the damage,
it ends with exit 0 (and finite outputs) or 1, never a traceback.

``slow``: 500 cases in CI's smaller form (``CLARE_SLOW_SCALE`` 0.1, the default), 5000 at 1.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shutil
import struct
import tempfile
from pathlib import Path

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.torch import load_file, save_file

from clare.cli import main
from clare.distill.checkpoint import METADATA, WEIGHTS

from .tiny_model import make_model

SCALE = float(os.environ.get("CLARE_SLOW_SCALE", "0.1"))
CASES = max(500, int(5000 * SCALE))
TASK = "Find the flag and bring it back to base."

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-2**70, 2**70) | st.floats() | st.text(max_size=8),
    lambda xs: st.lists(xs, max_size=3) | st.dictionaries(st.text(max_size=6), xs, max_size=3),
    max_leaves=8)


@st.composite
def weight_bytes(draw, good: bytes) -> bytes:
    """The weights file, damaged at the byte level."""
    kind = draw(st.sampled_from(["truncate", "overwrite", "header-length", "header-text",
                                 "empty", "random", "append"]))
    data = bytearray(good)
    if kind == "truncate":
        return bytes(data[: draw(st.integers(0, len(data) - 1))])
    if kind == "overwrite":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[i:i + len(chunk)] = chunk
        return bytes(data)
    if kind == "header-length":
        n = draw(st.sampled_from([0, 1, 7, 2**31, 2**63, 2**64 - 1]) | st.integers(0, 2**64 - 1))
        return struct.pack("<Q", n) + bytes(data[8:])
    if kind == "header-text":
        (n,) = struct.unpack("<Q", data[:8])
        header = data[8:8 + n].decode()
        old = draw(st.sampled_from(['"F32"', '"shape":[', '"data_offsets":[', "48", "16", ",",
                                    '"w_h.weight"']))
        new = draw(st.sampled_from(['"F16"', '"I64"', '"BOOL"', '"shape":[0,', '"shape":[-1,',
                                    '"data_offsets":[9999999,', "47", "0", "", '"w_x"']))
        header = header.replace(old, new, 1).encode()
        return struct.pack("<Q", len(header)) + header + bytes(data[8 + n:])
    if kind == "empty":
        return b""
    if kind == "append":
        return bytes(data) + draw(st.binary(min_size=1, max_size=64))
    return draw(st.binary(max_size=200))


@st.composite
def tensor_edits(draw, good: dict) -> dict:
    """The tensors, damaged at the value level (values, shapes, names, dtypes)."""
    state = {k: v.clone() for k, v in good.items()}
    name = draw(st.sampled_from(sorted(state)))
    kind = draw(st.sampled_from(["value", "fill", "shape", "drop", "extra", "dtype"]))
    t = state[name]
    if kind == "value":
        flat = t.view(-1)
        flat[draw(st.integers(0, flat.numel() - 1))] = draw(
            st.sampled_from([math.nan, math.inf, -math.inf, 3e38, -3e38, 1e-45, 0.0]))
    elif kind == "fill":
        t.fill_(draw(st.sampled_from([1e4, 1e20, 3e38, -3e38, 1e-30])))
    elif kind == "shape":
        state[name] = torch.zeros(draw(st.lists(st.integers(0, 5), max_size=3)))
    elif kind == "drop":
        del state[name]
    elif kind == "extra":
        state[draw(st.text("abc._", min_size=1, max_size=6))] = torch.zeros(2)
    else:
        dtype = draw(st.sampled_from([torch.float16, torch.float64, torch.int64, torch.bool,
                                      torch.uint8, torch.bfloat16]))
        state[name] = t.to(dtype)
    return state


@st.composite
def metadata_text(draw, good: dict) -> bytes:
    """model.json, damaged: a field removed or replaced by any JSON value, or broken text."""
    kind = draw(st.sampled_from(["replace", "replace", "delete", "truncate", "bytes", "deep"]))
    text = json.dumps(good)
    if kind == "truncate":
        return text[: draw(st.integers(0, len(text) - 1))].encode()
    if kind == "bytes":
        return draw(st.binary(max_size=100))
    if kind == "deep":
        n = draw(st.sampled_from([100, 1000, 10_000, 200_000]))
        return ("[" * n + "]" * n).encode()
    meta = json.loads(text)
    paths = [(k,) for k in meta] + [(k, j) for k in ("model", "family", "encoder", "train")
                                    if isinstance(meta.get(k), dict) for j in meta[k]]
    path = draw(st.sampled_from(paths))
    parent = meta if len(path) == 1 else meta[path[0]]
    if kind == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(JSON_VALUES | st.sampled_from([0, -1, 10**6, 2**40, True,
                                                               "16", 16.0, math.nan]))
    return json.dumps(meta).encode()


@pytest.fixture(scope="module")
def good(ctf, tmp_path_factory):
    return make_model(tmp_path_factory.mktemp("tiny-model-fuzz"), ctf)


@st.composite
def damage(draw, good: Path) -> tuple[str, bytes]:
    """(file name, new content) for one damaged file of the model directory."""
    which = draw(st.sampled_from(["bytes", "tensors", "tensors", "metadata", "metadata"]))
    if which == "bytes":
        return WEIGHTS, draw(weight_bytes((good / WEIGHTS).read_bytes()))
    if which == "tensors":
        state = draw(tensor_edits(load_file(str(good / WEIGHTS))))
        with tempfile.TemporaryDirectory() as tmp:
            save_file(state, f"{tmp}/w.safetensors")
            return WEIGHTS, Path(f"{tmp}/w.safetensors").read_bytes()
    return METADATA, draw(metadata_text(json.loads((good / METADATA).read_text())))


def _finite_numbers(doc) -> bool:
    if isinstance(doc, float):
        return math.isfinite(doc)
    if isinstance(doc, dict):
        return all(_finite_numbers(v) for v in doc.values())
    if isinstance(doc, list):
        return all(_finite_numbers(v) for v in doc)
    return True


@pytest.mark.slow
@settings(max_examples=CASES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large])
@given(data=st.data())
def test_any_damaged_model_ends_cleanly(good, data):
    name, content = data.draw(damage(good))
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(shutil.copytree(good, f"{tmp}/model"))
        (model / name).write_bytes(content)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["rollout", str(model), "--task", TASK, "--word",
                       "found_flag;on_base;-", "--cache-dir", f"{tmp}/cache", "--json"])
    assert rc in (0, 1), err.getvalue()
    assert "Traceback" not in err.getvalue()
    if rc == 0:
        doc = json.loads(out.getvalue(), parse_constant=lambda c: math.nan)
        assert _finite_numbers(doc), "exit 0 with non-finite outputs"
    else:
        assert "error:" in err.getvalue()
