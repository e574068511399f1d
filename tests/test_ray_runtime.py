"""clare.ray_runtime: a Ray that does not start is a ClareError, and a session shuts down only
the Ray it started (with a stand-in for the ray module: no Ray is started here)."""

from __future__ import annotations

import pytest

from clare.errors import ClareError
from clare.ray_runtime import session


class FakeRay:
    def __init__(self, initialized=False, fails=False):
        self.initialized, self.fails, self.calls = initialized, fails, []

    def is_initialized(self):
        return self.initialized

    def init(self, **kw):
        self.calls.append(("init", kw))
        if self.fails:
            raise Exception("The current node timed out during startup.")
        self.initialized = True

    def shutdown(self):
        self.calls.append(("shutdown", {}))
        self.initialized = False


def test_a_ray_that_does_not_start_is_a_clare_error_naming_it():
    with pytest.raises(ClareError, match="could not start a local Ray: The current node timed"):
        with session(FakeRay(fails=True), cpus=2):
            pass
    with pytest.raises(ClareError, match="the Ray cluster at h:1"):
        with session(FakeRay(fails=True), address="h:1"):
            pass


def test_a_session_shuts_down_only_the_ray_it_started():
    ray = FakeRay()
    with session(ray, cpus=2):
        assert ray.calls[0][1]["num_cpus"] == 2 and ray.initialized
    assert [c[0] for c in ray.calls] == ["init", "shutdown"]
    running = FakeRay(initialized=True)
    with session(running, address="auto"):
        pass
    assert running.calls == [] and running.initialized
