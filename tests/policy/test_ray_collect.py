"""``clare train-policy --workers N`` (clare.policy.ray_collect): the usage errors without Ray,
and a tiny two-iteration run on a local Ray with two workers: the batch's shape and keys, the
workers' different worlds, the current weights in every worker, the frames, the checkpoint."""

from __future__ import annotations

import sys

import pytest
import test_learned_policy as learned
import torch
from handmade import TASKS
from test_learned_policy import COLOURS, NET, _ppo

from clare.cli import main
from clare.errors import SimulationError
from clare.policy.ppo import Trainer
from clare.policy.ray_collect import RayCollection, worker_seed
from clare.policy.rl_env import EnvConfig

# the tiny four-flags tracker and tasks of test_learned_policy (module-scoped fixtures)
tracker_dir, tracker, tasks = learned.tracker_dir, learned.tracker, learned.tasks


def _argv(tracker_dir, out, *extra):
    files = [str(TASKS / f"four_flags_{c}.clare") for c in COLOURS]
    return ["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
            "-o", str(out), "--iterations", "2", "--envs", "2", "--steps", "4", "--quiet",
            *extra]


@pytest.mark.parametrize("extra, says", [
    (["--workers", "0"], "--workers must be >= 1"),
    (["--workers", "-2"], "--workers must be >= 1"),
    (["--workers", "3"], "--envs 2 does not split over 3 workers"),
    (["--address", "auto"], "--address needs --workers"),
])
def test_bad_workers_are_usage_errors(tmp_path, capsys, extra, says):
    out = tmp_path / "p"
    assert main(_argv(tmp_path / "no-tracker", out, *extra)) == 2
    assert says in capsys.readouterr().err
    assert not out.exists()


def test_missing_ray_is_a_usage_error_with_the_install_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    out = tmp_path / "p"
    assert main(_argv(tmp_path / "no-tracker", out, "--workers", "2")) == 2
    err = capsys.readouterr().err
    assert "--workers collects on Ray, which is not installed" in err
    assert "pip install 'clare[sweep]'" in err and not out.exists()


def test_worker_seeds_differ_from_each_other_and_from_the_run_seed():
    seeds = [worker_seed(s, k) for s in (0, 1) for k in range(4)]
    assert len(set(seeds)) == 8 and not {0, 1} & set(seeds)


def test_the_workers_must_split_the_worlds(tracker, tasks):
    with pytest.raises(SimulationError, match="do not split over 3 workers"):
        Trainer(tasks, tracker, EnvConfig("four_flags", n_envs=4), _ppo(workers=3),
                net_overrides=NET)


def test_a_workers_clare_error_reaches_the_cli_unwrapped():
    """Ray wraps a worker's exception (RayTaskError, the original as ``cause``); the NaN guard's
    SimulationError must reach the CLI as itself (exit 1, no traceback)."""

    class Wrapped(Exception):
        def __init__(self, cause):
            super().__init__("ray.exceptions.RayTaskError(SimulationError)")
            self.cause = cause

    def batches():
        raise Wrapped(SimulationError("non-finite action from the policy (NaN guard)"))
        yield

    def other():
        raise Wrapped(ValueError("not clare's"))
        yield

    collection = RayCollection.__new__(RayCollection)
    collection._iter = batches()
    with pytest.raises(SimulationError, match="NaN guard"):
        collection.collect()
    collection._iter = other()
    with pytest.raises(Wrapped):
        collection.collect()


@pytest.fixture
def local_ray():
    """A local Ray with 2 CPUs, as the sweep tests start it (the command then uses it)."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_two_workers_train_two_iterations_and_checkpoint(local_ray, tracker_dir, tmp_path,
                                                         capsys, monkeypatch):
    """About a minute on the shared 2-core machine (two Ray workers import torch and VMAS)."""
    seen = []
    real = RayCollection.collect

    def spy(self):
        data, ended, succeeded = real(self)
        with torch.no_grad():  # the learner's actor now: the weights the workers were sent
            loc = self.actor.module[0](data.select(("robot", "observation"), ("robot", "h"))
                                       .clone())["robot", "loc"]
        weights = torch.cat([p.detach().flatten() for p in self.actor.parameters()]).clone()
        # GAE later writes into the batch: keep its keys and a copy as collected
        seen.append((data.clone(), set(data.keys(True, True)), ended, succeeded, loc, weights))
        return data, ended, succeeded

    monkeypatch.setattr(RayCollection, "collect", spy)
    out = tmp_path / "pol"
    code = main(_argv(tracker_dir, out, "--workers", "2", "--horizon", "3"))
    assert code == 0, capsys.readouterr().err
    # 4 tasks x 2 worlds (one per worker and task) x 4 steps x 2 iterations
    assert "trained 2 iterations, 64 frames" in capsys.readouterr().out
    for name in ("policy.safetensors", "policy.json", "train_state.safetensors", "curve.csv"):
        assert (out / name).is_file(), name
    assert len(seen) == 2
    keys = {("robot", k) for k in ("observation", "h", "loc", "scale", "action",
                                   "action_log_prob")} | \
        {("next", "robot", k) for k in ("observation", "h", "reward", "done", "terminated")}
    for data, collected, ended, succeeded, loc, _ in seen:
        assert data.batch_size == torch.Size([8, 4])  # [worlds, steps], both workers' shares
        assert collected == keys
        assert data["robot", "observation"].shape == (8, 4, 3, 28)
        assert data["next", "robot", "done"].shape == (8, 4, 3, 1)
        assert ended == int(data["next", "robot", "done"][..., 0, 0].sum()) >= 8  # horizon 3
        assert 0 <= succeeded <= ended
        assert torch.allclose(loc, data["robot", "loc"], atol=1e-5)
    first = seen[0][0]
    # worker 0 holds worlds 0-3 (one per task), worker 1 worlds 4-7: same tasks, other seeds
    a, b = first["robot", "observation"][:4, 0], first["robot", "observation"][4:, 0]
    assert not torch.equal(a, b)
    # PPO changed the actor between the iterations, so the loc check above saw the workers
    # act with the weights of each iteration, not the first ones
    assert not torch.equal(seen[0][5], seen[1][5])
