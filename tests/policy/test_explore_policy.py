"""The exploration policy (thesis 3.4): the map head, the explore adapter, PPO, checkpoints, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from ppo_loss import descend, rollout_loss

from clare.cli import main
from clare.policy.explore_env import ExploreEnv, ExploreEnvConfig, embed
from clare.policy.learned import LearnedPolicy
from clare.policy.network import ActorNet, MapHead, NetConfig
from clare.policy.ppo import PPOConfig, Trainer

ENV = ExploreEnvConfig(robots=2, n_envs=4, horizon=30, side=1.0, encoder="hash-32", pool=12)
NET = {"hidden": 16, "heads": 2, "critic_hidden": 32, "map_dim": 8, "conv": 4}
INSTRUCTION = "Search the north-west corner for two red targets."


def _ppo(**kw):
    base = {"steps": 8, "epochs": 1, "minibatch": 32, "iterations": 1, "seed": 0}
    return PPOConfig(**{**base, **kw})


def test_map_head_follows_equations_3_10_to_3_12():
    head = MapHead(window=5, conv=6, out=7, channels=2)
    u = torch.randn(4, 3, 2 * 25)
    assert head(u).shape == (4, 3, 7)
    w = head.conv(u.reshape(-1, 2, 5, 5))
    assert w.shape == (12, 6, 5, 5)  # N_conv x L' x L' (3.10)
    assert head.lin.in_features == 6 * 25  # the flattened W_i (3.11)


def test_explore_actor_shapes_and_its_map_head_reads_the_window():
    cfg = NetConfig(obs_dim=12 + 18, h_dim=32, action_dim=2, grip="box", window=3, n_robots=3,
                    radius=0.6, **{k: NET[k] for k in ("hidden", "heads", "map_dim", "conv")})
    actor = ActorNet(cfg)
    obs, h = torch.randn(5, 3, 30), torch.randn(5, 3, 32)
    loc, scale = actor(obs, h)
    assert loc.shape == scale.shape == (5, 3, 2) and bool((scale > 0).all())
    seen = []
    actor.map.register_forward_hook(lambda m, args, out: seen.append(args[0]))
    actor(obs, h)
    assert torch.equal(seen[0], obs[..., -18:])  # u_i: the last 2 L^2 features
    assert actor.encoder[0].in_features == 12 + cfg.map_dim  # x_i = [c_i || o_i]


def test_a_window_that_does_not_fit_is_refused():
    from clare.errors import SimulationError

    with pytest.raises(SimulationError, match="window"):
        NetConfig(obs_dim=18, h_dim=4, window=3)


def test_adapter_gives_each_world_its_label_sentence_and_truncates_at_the_horizon():
    env = ExploreEnv(ExploreEnvConfig(**{**ENV.__dict__, "horizon": 2}), seed=0)
    out = env.reset()
    assert out["observation"].shape == (4, 2, env.obs_dim) and env.obs_dim == 12 + 18
    assert out["h"].shape == (4, 2, 32)
    want = embed([env.records[int(i)].text for i in env.sc.label_idx], "hash-32")
    assert torch.allclose(out["h"][:, 0], want) and torch.equal(out["h"][:, 0], out["h"][:, 1])
    nxt = env.step(torch.zeros(4, 2, 2))
    assert nxt["reward"].shape == (4, 2) and not bool(nxt["truncated"].any())
    nxt = env.step(torch.zeros(4, 2, 2))
    assert bool((nxt["terminated"] | nxt["truncated"]).all())
    assert nxt["length"].tolist() == [2, 2, 2, 2] and env.t.tolist() == [0, 0, 0, 0]


def test_heldout_episodes_are_the_training_episodes_in_other_words():
    train = ExploreEnv(ENV, seed=3)
    held = ExploreEnv(ExploreEnvConfig(**{**ENV.__dict__, "split": "heldout"}), seed=5)
    assert [r.label for r in held.records] == [r.label for r in train.records]
    assert all(a.text != b.text for a, b in zip(held.records, train.records, strict=True))
    held.reset()  # any history before the reseed (spawn and label draws)
    held.step(torch.ones(4, 2, 2))
    train.reseed(7)
    a = train.reset()
    held.reseed(7)
    b = held.reset()
    assert torch.equal(train.sc.label_idx, held.sc.label_idx)
    assert torch.equal(train.sc.target_pos, held.sc.target_pos)  # the same worlds
    assert torch.equal(a["observation"], b["observation"])
    assert not torch.allclose(a["h"], b["h"])  # read in other words
    train.reseed(8)
    assert not torch.equal(train.reset()["observation"], a["observation"])


def test_without_language_the_policy_reads_no_sentence():
    env = ExploreEnv(ExploreEnvConfig(**{**ENV.__dict__, "language": False}), seed=0)
    out = env.reset()
    assert not bool(out["h"].any()) and env.sc.language is False


def test_tiny_ppo_on_explore_lowers_the_loss_and_trains_the_map_head():
    trainer = Trainer([], None, ENV, _ppo(lr=3e-3), net_overrides=NET)
    assert trainer.net_cfg.window == 3 and trainer.net_cfg.action_dim == 2
    total = rollout_loss(trainer)
    before = float(total())
    conv = trainer.actor.module[0].module.map.conv.weight
    trainer.opt.zero_grad()
    total().backward()
    assert conv.grad is not None and float(conv.grad.abs().sum()) > 0
    descend(trainer, total)
    assert float(total()) < before - 0.1 * abs(before)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    out = tmp_path_factory.mktemp("explore_policy")
    trainer = Trainer([], None, ENV, _ppo(iterations=2), net_overrides=NET, out=out)
    trainer.iterate()
    trainer.iterate()
    trainer.save(out)
    return trainer, out


def test_explore_checkpoint_reloads_bit_for_bit_and_resumes(saved):
    trainer, out = saved
    policy = LearnedPolicy.load(out)
    net = trainer.actor.module[0].module
    for k, v in net.state_dict().items():
        assert torch.equal(v, policy.actor.state_dict()[k]), k
    assert any(k.startswith("map.") for k in net.state_dict())
    obs, h = torch.randn(5, 2, 30), torch.randn(5, 2, 32)
    assert torch.equal(policy.act(obs, h), torch.tanh(net(obs, h)[0]))
    again = Trainer([], None, ENV, _ppo(iterations=3), net_overrides=NET, out=out)
    again.resume(out)
    for k, v in again.actor.module[0].module.state_dict().items():
        assert torch.equal(v, net.state_dict()[k]), k
    assert again.iteration == 2 and again.frames == trainer.frames


def test_a_run_saved_before_map_channels_existed_resumes(saved, tmp_path):
    import shutil

    _, out = saved
    old = tmp_path / "old"
    shutil.copytree(out, old)
    meta = json.loads((old / "policy.json").read_text())
    del meta["net"]["map_channels"]  # as written before the decoded prompt's third channel
    (old / "policy.json").write_text(json.dumps(meta))
    again = Trainer([], None, ENV, _ppo(iterations=3), net_overrides=NET, out=old)
    again.resume(old)
    assert again.iteration == 2
    assert LearnedPolicy.load(old).config.map_channels == 2


def test_resuming_with_another_network_names_the_field(saved):
    from clare.errors import SerializationError

    _, out = saved
    other = Trainer([], None, ENV, _ppo(iterations=3), net_overrides={**NET, "hidden": 24},
                    out=out)
    with pytest.raises(SerializationError, match="hidden 16 -> 24"):
        other.resume(out)


def test_evaluation_counts_every_episode_once(saved):
    from clare.policy.explore_sim import evaluate

    _, out = saved
    res = evaluate(LearnedPolicy.load(out), episodes=5, batch=2, horizon=12)
    assert len(res.lengths) == 5 and ((res.lengths >= 1) & (res.lengths <= 12)).all()
    # every counted robot-step lands in one cell: coverage sums to robots x mean length
    assert res.coverage.sum() == pytest.approx(2 * res.lengths.mean())
    assert (res.lengths[~res.found] == 12).all()  # an unfinished episode runs to the horizon


def test_a_true_instruction_spawns_every_world_from_its_label():
    from clare.errors import SimulationError
    from clare.explore.labels import ExploreLabel

    grid = np.zeros((10, 10), dtype=int)
    grid[0:2, 8:10] = 1  # a tiny area on the top right
    label = ExploreLabel.make(grid, "blue", 3, "high")
    env = ExploreEnv(ENV, seed=0, instruction=INSTRUCTION, label=label)
    env.reset()
    sc = env.sc
    assert all(lab == label for lab in sc.labels)
    cells = sc.cells(sc.target_pos[:, :3])  # the instructed targets: high confidence, on the ROI
    assert set(cells.flatten().tolist()) <= {8, 9, 18, 19}
    with pytest.raises(SimulationError, match="give both"):
        ExploreEnv(ENV, seed=0, label=label)


def test_the_spread_is_the_teams_variance_per_step(saved):
    from clare.policy.explore_sim import evaluate

    _, out = saved
    policy = LearnedPolicy.load(out)
    res = evaluate(policy, episodes=4, batch=4, horizon=12)
    assert res.spread.shape == (12,) and np.isfinite(res.spread[0]) and res.spread[0] > 0
    ran = np.isfinite(res.spread)
    assert ran.sum() == int(res.lengths.max())  # a value for every step some episode ran
    assert [int((res.lengths > t).sum()) for t in range(12)] == res.running.tolist()
    # step 0 by hand: the robots' mean squared distance from their centroid, in cells
    env = ExploreEnv(ExploreEnvConfig(**{**ENV.__dict__, "horizon": 12}), seed=0)
    env.reseed(0)
    env.reset()
    pos = env.sc.robot_pos() / (env.sc.side / env.sc.grid)
    want = (pos - pos.mean(1, keepdim=True)).pow(2).sum(-1).mean(1).mean()
    assert res.spread[0] == pytest.approx(float(want), rel=1e-5)
    alone = evaluate(policy, episodes=2, batch=2, horizon=6, robots=1)
    assert np.nanmax(np.abs(alone.spread)) == 0.0  # one robot has no spread


def test_cli_trains_explore_and_simulate_writes_the_heat_map(tmp_path, capsys):
    pol = tmp_path / "pol"
    rc = main(["train-policy", "explore", "--side", "1.0", "--robots", "2", "--envs", "4",
               "--steps", "8", "--epochs", "1", "--minibatch", "32", "--encoder", "hash-32",
               "--pool", "8", "--horizon", "20", "-o", str(pol), "--iterations", "2", "-q",
               "--hidden", "16"])
    assert rc == 0
    assert (pol / "curve.csv").is_file() and (pol / "curve.png").is_file()
    meta = json.loads((pol / "policy.json").read_text())
    assert meta["env"]["side"] == 1.0 and meta["net"]["hidden"] == 16
    capsys.readouterr()
    png = tmp_path / "cov.png"
    rc = main(["simulate", "explore", "--policy", str(pol), "--instruction", INSTRUCTION,
               "--episodes", "3", "--heatmap", str(png), "--json"])
    assert rc == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 3 and 1 <= out["length_mean"] <= 20
    assert out["instruction"] == INSTRUCTION and np.asarray(out["coverage"]).shape == (10, 10)


@pytest.mark.parametrize("argv", [
    ["train-policy", "explore", "--task", "x.clare", "-o", "o", "--iterations", "1"],
    ["train-policy", "explore", "-o", "o"],
    ["train-policy", "explore", "-o", "o", "--iterations", "1", "--window", "4"],
    ["train-policy", "explore", "-o", "o", "--iterations", "1", "--side", "0.1"],
    ["train-policy", "four_flags", "-o", "o", "--iterations", "1"],
    ["simulate", "explore", "--episodes", "1"],
    ["simulate", "explore", "--policy", "p", "--heatmap", "out.jpg"],
    ["simulate", "explore", "--policy", "p", "--episodes", "0"],
    ["simulate", "four_flags", "--episodes", "1"],
])
def test_explore_bad_usage_exits_2(argv, capsys):
    assert main(argv) == 2
    assert "error" in capsys.readouterr().err.lower()


def test_resuming_on_another_environment_exits_2(saved, tmp_path, capsys):
    import shutil

    _, out = saved
    run = tmp_path / "run"
    shutil.copytree(out, run)
    base = ["train-policy", "explore", "--robots", "2", "--envs", "4", "--encoder", "hash-32",
            "--pool", "12", "--horizon", "30", "-o", str(run), "--iterations", "3", "--resume",
            "-q"]
    assert main(base + ["--side", "2.0"]) == 2
    assert "side 1.0 -> 2.0" in capsys.readouterr().err


def test_simulating_a_policy_of_another_scenario_is_refused(saved, tmp_path, capsys):
    import shutil

    _, out = saved
    other = tmp_path / "other"
    shutil.copytree(out, other)
    meta = json.loads((other / "policy.json").read_text())
    (other / "policy.json").write_text(json.dumps({**meta, "scenario": "four_flags"}))
    rc = main(["simulate", "explore", "--policy", str(other), "--episodes", "1",
               "--heatmap", str(tmp_path / "h.png")])
    assert rc == 1 and "not on 'explore'" in capsys.readouterr().err


def test_simulating_a_missing_policy_is_a_clear_error(tmp_path, capsys):
    rc = main(["simulate", "explore", "--policy", str(tmp_path / "none"), "--episodes", "1",
               "--heatmap", str(tmp_path / "h.png")])
    assert rc != 0 and "no policy directory" in capsys.readouterr().err
