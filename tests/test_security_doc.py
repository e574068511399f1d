"""docs/security.md states the limits the code enforces (a drifting number fails here)."""

from __future__ import annotations

from pathlib import Path

from clare.automata import words
from clare.distill import checkpoint
from clare.dsl.limits import DEFAULT_LIMITS
from clare.dsl.llm import openai_compat
from clare.dsl.llm.openai_compat import OpenAIConfig

DOC = " ".join((Path(__file__).resolve().parents[1] / "docs" / "security.md").read_text().split())


def _n(x: int) -> str:
    return f"{x:,}"


def test_documented_http_limits_are_the_code_s():
    cfg = OpenAIConfig(base_url="http://127.0.0.1:1/v1")
    assert cfg.max_response_bytes == 8 << 20 and "8 MiB" in DOC
    assert f"`usage` cut to {openai_compat.MAX_JSON_DEPTH_KEPT} levels, 64 entries" in DOC
    assert cfg.max_backoff_s == 30 and "up to 30 s" in DOC
    assert cfg.max_retry_after_s == 120 and "up to 120 s" in DOC
    assert f"every piece of it of {openai_compat.MIN_SECRET_PART} characters" in DOC


def test_documented_input_limits_are_the_code_s():
    d = DEFAULT_LIMITS
    assert d.max_bytes == 1 << 20 and "1 MiB" in DOC
    assert f"{_n(d.max_states)} states, {d.max_events} events, guard depth " \
           f"{d.max_guard_depth}" in DOC
    assert f"{_n(words.MAX_WORD_STEPS)} steps" in DOC and words.MAX_WORD_CHARS == 1 << 20
    assert checkpoint.MAX_METADATA_BYTES == 64 << 20 and "64 MiB" in DOC
    s = checkpoint.MAX_SIZES
    assert f"{_n(s['n_events'])} events, dimension and decoder {_n(s['dim'])}, " \
           f"{_n(s['n_tasks'])} tasks, {_n(s['n_states'])} states" in DOC
    assert s["decoder_hidden"] == s["dim"]
