"""Suite-wide settings: the scale of slow tests and the Hypothesis budgets.

Slow tests (``@pytest.mark.slow``) take the ``slow_scale`` fixture and size their work by it
(1.0 = the full size their docstring names). They are deselected in a plain run; they run when
a scale is given (``--slow-scale`` or ``CLARE_SLOW_SCALE``; CI gives 0.1, their small form) or
when selected with ``-m slow`` (full size unless a scale is given)::

    pytest -q                          # slow tests deselected
    pytest -q --slow-scale 0.1         # everything, slow tests small (CI: with -n auto)
    pytest -q -m slow                  # only the slow tests, full size

Hypothesis: each property test's ``max_examples`` is sized to what its law needs on the
default ``ci`` profile; ``--hypothesis-profile thorough`` (or ``HYPOTHESIS_PROFILE=thorough``)
runs every one of them ten times longer.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

THOROUGH_FACTOR = 10

settings.register_profile("ci", deadline=None, print_blob=True)
settings.register_profile("thorough", deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow-scale", type=float, default=None,
                     help="run the slow tests at this scale (1.0 = full size; CI: 0.1); "
                          "default: CLARE_SLOW_SCALE, else slow tests are deselected unless "
                          "selected with -m")


def _scale(config: pytest.Config) -> float | None:
    value = config.getoption("--slow-scale")
    if value is None and os.environ.get("CLARE_SLOW_SCALE"):
        value = float(os.environ["CLARE_SLOW_SCALE"])
    if value is not None and not 0 < value <= 1:
        raise pytest.UsageError(f"--slow-scale must be in (0, 1], got {value}")
    return value


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if _scale(config) is None and not config.getoption("-m"):
        slow = [item for item in items if item.get_closest_marker("slow")]
        if slow:
            config.hook.pytest_deselected(items=slow)
            items[:] = [item for item in items if not item.get_closest_marker("slow")]
    if settings._current_profile == "thorough":  # Hypothesis has no public name for it
        # explicit @settings(max_examples=n) win over a profile, so scale them here (the
        # attribute is where @given reads its settings when the test runs)
        for fn in {id(i.obj): i.obj for i in items if hasattr(i, "obj")}.values():
            own = getattr(fn, "_hypothesis_internal_use_settings", None)
            if own is not None:
                fn._hypothesis_internal_use_settings = settings(
                    own, max_examples=own.max_examples * THOROUGH_FACTOR)


@pytest.fixture(scope="session")
def slow_scale(pytestconfig: pytest.Config) -> float:
    """The scale of slow tests: 1.0 (full size) unless ``--slow-scale``/``CLARE_SLOW_SCALE``."""
    scale = _scale(pytestconfig)
    return 1.0 if scale is None else scale


# -- a tiny distilled model (test encoder hash-32) and its exported bundle, per session; the
# export and runtime tests share them ---------------------------------------------------------

EXPORT_TASKS = [Path(__file__).resolve().parents[1] / "examples" / "tasks" / f"{name}.clare"
                for name in ("flag_return", "flag_defend")]


#: the start of a ``python -c`` program in which importing torch, sentence_transformers, onnx or
#: transformers fails (the runtime's "no torch" tests)
NO_TORCH = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "sentence_transformers", "onnx", "transformers"):
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, Block())
"""


@pytest.fixture(scope="session")
def no_torch() -> str:
    """:data:`NO_TORCH` (test modules cannot import conftest)."""
    return NO_TORCH


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory):
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    out = tmp_path_factory.mktemp("tiny") / "model"
    distill([load_task(p) for p in EXPORT_TASKS], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=200), val_walks=40),
            train=TrainConfig(max_steps=60, eval_every=30, batch_size=32, decoder_hidden=32,
                              threads=1),
            cache_dir=tmp_path_factory.mktemp("cache"))
    return out


@pytest.fixture(scope="session")
def small_parity():
    from clare.export import ParityConfig

    return ParityConfig(steps=2000, length=40, depth=3)


@pytest.fixture(scope="session")
def tiny_bundle(tiny_model, small_parity, tmp_path_factory):
    from clare.export import export

    out = tmp_path_factory.mktemp("bundle") / "bundle"
    with pytest.MonkeyPatch.context() as mp:  # session scope: never the user's cache
        mp.setenv("CLARE_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "clare-cache"))
        export(tiny_model, out, small_parity)
    return out
