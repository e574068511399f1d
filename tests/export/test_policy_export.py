"""clare export --policy: a tiny random policy's actor exported, parity with torch, the runtime
runs it (also without torch), mismatched policies refused."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from clare.cli import main
from clare.export import ExportError, export
from clare.runtime import Bundle


def _policy_dir(tmp_path, tiny_model, h_dim=32, gnn=True, seed=0, max_scale=1.0, window=0):
    from clare.distill.tracker import Tracker
    from clare.policy.checkpoint import save_policy
    from clare.policy.network import ActorNet, NetConfig
    from clare.policy.ppo import _task_info

    torch.manual_seed(seed)
    automata = Tracker.load(tiny_model).automata()
    cfg = NetConfig(obs_dim=9, h_dim=h_dim, hidden=16, heads=2, n_robots=3, gnn=gnn,
                    radius=0.5, max_scale=max_scale, window=window)
    actor = ActorNet(cfg)
    weights = {f"actor.{k}": v for k, v in actor.state_dict().items()}
    weights |= {f"htab.{k}": torch.randn(a.num_states, h_dim) for k, a in enumerate(automata)}
    out = tmp_path / f"policy-{h_dim}-{gnn}-{max_scale}-{window}"
    save_policy(out, weights, {"scenario": "flag_return", "tasks": _task_info(automata),
                               "net": cfg.to_json()})
    return out, actor


@pytest.fixture(scope="module")
def policy_bundle(tiny_model, small_parity, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("policy")
    pdir, actor = _policy_dir(tmp, tiny_model)
    out = tmp / "bundle"
    export(tiny_model, out, small_parity, policy_dir=pdir)
    return out, actor


def _team(rng, n, cfg):
    obs = rng.standard_normal((n, cfg.obs_dim)).astype(np.float32)
    obs[:, :2] = rng.uniform(-0.8, 0.8, (n, 2))
    return obs


@pytest.mark.parametrize("engine", ["numpy", "onnx"])
def test_exported_policy_acts_as_the_torch_actor(policy_bundle, engine):
    out, actor = policy_bundle
    m = json.loads((out / "manifest.json").read_text())
    assert m["policy"]["graph"] in m["files"] and m["policy"]["config"]["gnn"] is True
    assert all(r["passed"] and r["max_abs_action"] <= 1e-5 for r in m["policy"]["parity"])
    assert {r["engine"] for r in m["policy"]["parity"]} == {"numpy", "onnx"}
    b = Bundle.load(out, engine=engine)
    rng = np.random.default_rng(0)
    for n in (1, 3, 5):  # a team of n robots, some pairs outside the radius
        b.reset(task="flag_return", batch=n)
        obs = _team(rng, n, actor.cfg)
        out_step = b.step(rng.random((n, len(b.events))) < 0.5, obs=obs)
        with torch.no_grad():
            loc, _ = actor(torch.as_tensor(obs)[None], torch.as_tensor(b.hidden.copy())[None])
        want = torch.tanh(loc)[0].numpy()
        assert out_step.action.shape == ((n, 3) if n > 1 else (3,))  # one robot: [A]
        np.testing.assert_allclose(out_step.action.reshape(n, 3), want, atol=1e-5)
        np.testing.assert_allclose(b.act(obs), want, atol=1e-5)


def test_one_robot_step_with_the_team_observations(policy_bundle):
    out, actor = policy_bundle
    b = Bundle.load(out)
    b.reset(task="flag_defend")
    obs = _team(np.random.default_rng(1), 3, actor.cfg)  # this robot is row 0
    state, _, action = b.step({"found_flag"}, obs=obs)
    h = np.zeros((3, actor.cfg.h_dim), np.float32)
    h[0] = b.hidden[0]
    with torch.no_grad():
        loc, _ = actor(torch.as_tensor(obs)[None], torch.as_tensor(h)[None])
    assert state in b.states and action.shape == (3,)
    np.testing.assert_allclose(action, torch.tanh(loc)[0, 0].numpy(), atol=1e-5)
    assert b.step({"found_flag"}).action is None  # no observations, no action


def test_rows_only_actions_equal_the_whole_team_forward(policy_bundle):
    """NumpyPolicy.act_rows (what Bundle.step runs: the first B robots' actions only) equals
    the first B rows of the whole team's forward, for every team size and B, neighbours in
    and out of the radius; and Bundle.step returns exactly it."""
    out, actor = policy_bundle
    b = Bundle.load(out, engine="numpy")
    pol = b.policy
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 6):
        for rows in range(1, n + 1):
            obs = _team(rng, n, actor.cfg)
            h = np.zeros((n, actor.cfg.h_dim), np.float32)
            h[:rows] = rng.standard_normal((rows, actor.cfg.h_dim))
            got = pol.act_rows(obs, h[:rows].copy())
            assert got.shape == (rows, 3)
            np.testing.assert_allclose(got, pol.run(obs, h)[0][:rows], atol=1e-6)
    b.reset(task="flag_return", batch=2)
    obs = _team(rng, 4, actor.cfg)
    action = b.step(np.zeros((2, len(b.events)), bool), obs=obs).action
    np.testing.assert_array_equal(action, pol.act_rows(obs, b.hidden))
    np.testing.assert_allclose(action, b.act(obs)[:2], atol=1e-6)


def test_policy_runs_in_a_process_without_torch(policy_bundle, no_torch):
    out, _ = policy_bundle
    code = no_torch + f"""
import json, numpy as np
from clare.runtime import Bundle
res = {{}}
for engine in ("numpy", "onnx"):
    b = Bundle.load({str(out)!r}, engine=engine)
    b.reset(task="flag_return", batch=2)
    obs = np.zeros((2, 9), np.float32); obs[1, :2] = 0.3
    res[engine] = b.step(np.zeros((2, len(b.events)), bool), obs=obs).action.tolist()
res["torch"] = "torch" in sys.modules
res["clare"] = sorted(m for m in sys.modules if m.startswith("clare"))
print(json.dumps(res))
"""
    got = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                    text=True, check=True).stdout)
    assert got["torch"] is False
    # the files docs/export.md (*Without torch*) tells a robot to copy: nothing else of clare
    assert set(got["clare"]) <= {"clare", "clare.errors", "clare.distill", "clare.distill.starts",
                                 "clare.distill.stepping", "clare.policy",
                                 "clare.policy.scale"} | \
        {m for m in got["clare"] if m.startswith("clare.runtime")}
    np.testing.assert_allclose(got["numpy"], got["onnx"], atol=1e-5)


def test_both_scale_mappings_export_with_the_torch_actors_scale(tiny_model, small_parity,
                                                               tmp_path):
    """The bounded scale (the default) and the unbounded one of older policies: each engine's
    scale equals the torch actor's on the same inputs (not only the action)."""
    rng = np.random.default_rng(1)
    for max_scale in (1.0, None):
        pdir, actor = _policy_dir(tmp_path, tiny_model, max_scale=max_scale)
        with torch.no_grad():  # a head whose raw outputs reach both ends of the bound
            actor.head[-1].bias[3:] = torch.tensor([-8.0, 0.0, 8.0])
        weights = {f"actor.{k}": v for k, v in actor.state_dict().items()}
        from clare.policy.checkpoint import load_policy, save_policy

        old, meta = load_policy(pdir)
        save_policy(pdir, {**old, **weights}, meta)
        out = tmp_path / f"b-{max_scale}"
        export(tiny_model, out, small_parity, policy_dir=pdir)
        obs = _team(rng, 3, actor.cfg)[None]
        h = rng.standard_normal((1, 3, 32)).astype(np.float32)
        with torch.no_grad():
            _, want = actor(torch.as_tensor(obs), torch.as_tensor(h))
        for engine in ("numpy", "onnx"):
            got = Bundle.load(out, engine=engine).policy.run(obs, h)[2]
            np.testing.assert_allclose(got, want.numpy(), atol=1e-5, rtol=1e-5)
        assert (want[..., 2] > 2).all() == (max_scale is None)  # raw 8: beyond the bound


def test_an_exploration_policy_is_refused_clearly(tiny_model, small_parity, tmp_path):
    pdir, _ = _policy_dir(tmp_path, tiny_model, window=1)
    with pytest.raises(ExportError, match="exploration policy"):
        export(tiny_model, tmp_path / "b", small_parity, policy_dir=pdir)
    assert not (tmp_path / "b").exists()


def test_a_policy_of_another_tracker_size_is_refused(tiny_model, small_parity, tmp_path):
    pdir, _ = _policy_dir(tmp_path, tiny_model, h_dim=16)
    with pytest.raises(ExportError, match="reads h of size 16"):
        export(tiny_model, tmp_path / "b", small_parity, policy_dir=pdir)
    assert not (tmp_path / "b").exists()


def test_cli_exports_the_policy_and_an_altered_policy_graph_is_refused(
        tiny_model, tmp_path, capsys):
    pdir, _ = _policy_dir(tmp_path, tiny_model, gnn=False)
    out = tmp_path / "bundle"
    assert main(["export", str(tiny_model), "--policy", str(pdir), "-o", str(out),
                 "--parity-steps", "200", "--parity-length", "20", "--parity-depth", "2"]) == 0
    assert "policy parity with the torch actor:" in capsys.readouterr().out
    graph = out / "policy_actor.onnx"
    graph.write_bytes(graph.read_bytes()[:-1] + b"\0")
    assert main(["verify", str(out)]) == 1
    assert "policy_actor.onnx was altered after export" in capsys.readouterr().err
    assert main(["export", str(tiny_model), "--policy", str(tmp_path / "none"), "-o",
                 str(tmp_path / "x")]) == 2
