"""The runtime tests' cache directory; the tiny model and bundle are in tests/conftest.py."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _cache_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("CLARE_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "clare-cache"))
