"""The learned policy (clare.policy.network, rl_env, ppo, checkpoint, learned) on tiny sizes:
shapes, PPO lowering its loss, checkpoints that reload bit for bit and fail clearly, the NaN
guard, and the two commands. A four-flags tracker with the hashing encoder is distilled once
(seconds; its accuracy does not matter here, the exact DFA pays the rewards)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from handmade import TASKS, task
from ppo_loss import descend, rollout_loss

from clare.cli import main
from clare.errors import SerializationError, SimulationError
from clare.policy.learned import LearnedPolicy
from clare.policy.network import NetConfig, build, env_action, radius_graph
from clare.policy.ppo import PPOConfig, Trainer, train
from clare.policy.rl_env import EnvConfig, SubtaskEnv

COLOURS = ("red", "green", "blue", "purple")
NET = {"hidden": 16, "heads": 2, "critic_hidden": 32}


@pytest.fixture(scope="module")
def tracker_dir(tmp_path_factory):
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    out = tmp_path_factory.mktemp("tiny-ff")
    distill([task(f"four_flags_{c}") for c in COLOURS], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=60, max_length=6, long=0.0), val_walks=10),
            train=TrainConfig(max_steps=10, batch_size=16, decoder_hidden=16, eval_every=10,
                              patience=1),
            cache_dir=out / "cache", progress=False)
    return out


@pytest.fixture(scope="module")
def tracker(tracker_dir):
    from clare.distill.tracker import Tracker

    return Tracker.load(tracker_dir, cache_dir=tracker_dir / "cache")


@pytest.fixture(scope="module")
def tasks():
    return [task(f"four_flags_{c}") for c in COLOURS]


def _ppo(**kw):
    base = dict(steps=6, epochs=2, minibatch=64, iterations=1, seed=0)
    base.update(kw)
    return PPOConfig(**base)


ENV = EnvConfig("four_flags", robots=3, n_envs=2, horizon=20)


def test_radius_graph_has_self_loops_and_respects_the_radius():
    pos = torch.tensor([[[0.0, 0.0], [0.3, 0.0], [1.0, 0.0]]])
    edges = {tuple(e) for e in radius_graph(pos, 0.5).T.tolist()}
    assert {(0, 0), (1, 1), (2, 2), (0, 1), (1, 0)} == edges
    two = torch.cat([pos, pos])  # a second environment: node ids offset by 3, no cross edges
    edges = radius_graph(two, 0.5)
    assert edges.shape[1] == 10 and ((edges[0] >= 3) == (edges[1] >= 3)).all()


def test_actor_and_critic_shapes_and_the_centralised_critic():
    from tensordict import TensorDict

    def td():
        return TensorDict({"robot": TensorDict(
            {"observation": obs.clone(), "h": torch.randn(4, 3, 8, generator=g)},
            batch_size=[4, 3])}, batch_size=[4])

    g = torch.Generator().manual_seed(0)
    obs = torch.randn(4, 3, 28, generator=g)
    for critic in ("mappo", "ippo"):
        torch.manual_seed(0)
        actor, crit = build(NetConfig(obs_dim=28, h_dim=8, critic=critic, **NET))
        g.manual_seed(1)
        out = actor(td())
        a = out["robot", "action"]
        assert a.shape == (4, 3, 3) and (a.abs() <= 1).all()
        assert out["robot", "action_log_prob"].shape == (4, 3)
        g.manual_seed(1)
        t1 = td()
        v1 = crit(t1)["robot", "state_value"]
        assert v1.shape == (4, 3, 1)
        g.manual_seed(1)
        t2 = td()
        t2["robot", "observation"][:, 2] += 1.0  # change robot 2 only
        v2 = crit(t2)["robot", "state_value"]
        moved = not torch.allclose(v1[:, 0], v2[:, 0])
        assert moved == (critic == "mappo")  # robot 0's value reads robot 2 only in MAPPO


def test_actor_detaches_the_tracker_state():
    from clare.policy.network import ActorNet

    net = ActorNet(NetConfig(obs_dim=5, h_dim=4, **NET))
    h = torch.randn(2, 3, 4, requires_grad=True)
    loc, scale = net(torch.randn(2, 3, 5), h)
    (loc.sum() + scale.sum()).backward()
    assert h.grad is None and (scale > 0).all()


def test_env_steps_segments_with_h_and_rewards(tracker, tasks):
    env = SubtaskEnv(ENV, tasks, tracker, seed=0)
    out = env.reset()
    w = 2 * len(tasks)
    assert out["observation"].shape == (w, 3, 28)
    assert out["h"].shape == (w, 3, tracker.dim)
    for _ in range(3):
        out = env.step(torch.zeros(w, 3, 3))
    assert out["reward"].shape == (w, 3) and torch.isfinite(out["reward"]).all()
    assert out["terminated"].shape == (w,) and out["truncated"].dtype == torch.bool


def test_env_pays_the_bonus_when_the_segment_sub_task_is_done(tracker, tasks):
    """The team put by its task's flag in a flag-finding segment: every robot's automaton
    moves forward, the segment terminates as a success and that step pays more than an idle
    step."""
    from clare.policy.rewards import all_costs

    env = SubtaskEnv(ENV, tasks, tracker, seed=3)
    env.reset()
    w = env.worlds[0]  # the red task's worlds

    def fresh_red_segments():
        w.env.reset(return_observations=False)  # the initial layout: nobody by a flag
        w.which[:] = 0
        w.q[:] = 0
        w.t[:] = 0

    fresh_red_segments()
    w.costs = all_costs(w.sc, w.names)
    idle = env.step(torch.zeros(env.n_worlds, 3, 3))
    fresh_red_segments()
    for i, robot in enumerate(w.sc.robots):
        robot.set_pos(w.sc.flags.pos[:, 0] + 0.1 * (i - 1), batch_index=None)
    w.sc._compute_events()
    w.costs = all_costs(w.sc, w.names)
    done = env.step(torch.zeros(env.n_worlds, 3, 3))
    b = ENV.n_envs
    assert not idle["terminated"][:b].any()
    assert done["terminated"][:b].all() and done["success"][:b].all()
    assert (done["reward"][:b].mean(-1) > idle["reward"][:b].mean(-1) + 1.0).all()


def test_segment_goes_on_until_every_robot_has_left_its_sub_task(tracker, tasks):
    """Per-robot automata move on at different steps (a team event reaches only the robot's
    connected component). The first version ended the segment at the first robot's step, so
    the team was never trained past it: a flag_return carrier was never trained to bring the
    flag once a team-mate stepped on the base. Now the segment ends when every robot has left
    the segment's state; meanwhile each robot is paid on its own sub-task."""
    env, w, flag = _robot_0_at_the_red_flag(tracker, tasks)
    b = ENV.n_envs
    first = env.step(torch.zeros(env.n_worlds, 3, 3))
    assert w.q[:, 0].eq(1).all() and w.q[:, 1:].eq(0).all()  # only robot 0 moved on
    assert not first["terminated"][:b].any() and not first["success"][:b].any()
    for i in (1, 2):
        w.sc.robots[i].set_pos(flag + 0.05 * i, batch_index=None)
    w.sc._compute_events()
    second = env.step(torch.zeros(env.n_worlds, 3, 3))
    assert second["terminated"][:b].all() and second["success"][:b].all()


def test_a_move_on_that_the_world_does_not_back_ends_the_segment_as_a_regress(tracker, tasks,
                                                                             monkeypatch):
    """The environment asks the scenario (``subtask_done``) whether each robot's sub-task is
    done when its automaton moves on; when not, the step is a regress: the segment ends, failed,
    and the robot is charged instead of paid."""
    env, w, _ = _robot_0_at_the_red_flag(tracker, tasks)
    b = ENV.n_envs
    backed = env.step(torch.zeros(env.n_worlds, 3, 3))
    env, w, _ = _robot_0_at_the_red_flag(tracker, tasks)
    monkeypatch.setattr(w.sc, "subtask_done", lambda state: torch.zeros(b, 3, dtype=torch.bool))
    hollow = env.step(torch.zeros(env.n_worlds, 3, 3))
    assert w.q[:, 0].eq(1).all()  # the automaton moved on all the same
    assert hollow["terminated"][:b].all() and not hollow["success"][:b].any()
    assert (hollow["reward"][:b] < backed["reward"][:b]).all()


def test_an_escort_that_falls_behind_does_not_end_the_carry_segment(tracker, tasks):
    """Regression (docs/benchmarks.md, the bounded action scale re-run): every four-flags carry
    segment ended in a regress, because an escort out of the carrier's connected component
    loses the team event ``found_red``, its automaton goes back to ``red``, and one robot's
    regress ended the segment. Now the straggler is charged the team's regress penalty and the
    segment goes on; it is lost (terminated, failed) when the whole team has fallen behind the
    sub-task, here when the carrier lets the flag go off the switch and it returns to its
    corner."""
    env, w = _red_carry_in_flight(tracker, tasks)
    b = ENV.n_envs
    hold = torch.zeros(env.n_worlds, 3, 3)  # grip 0: the carrier keeps the flag
    stray = env.step(hold)
    assert not stray["terminated"][:b].any() and not stray["truncated"][:b].any()
    assert w.q[:, :2].eq(1).all() and w.q[:, 2].eq(0).all()  # only the straggler regressed
    env2, w2 = _red_carry_in_flight(tracker, tasks, straggler=False)
    together = env2.step(hold)
    assert w2.q.eq(1).all()
    assert (stray["reward"][:b] < together["reward"][:b] - 1.0).all()  # charged to the team
    release = hold.clone()
    release[:b, 0, 2] = -1.0  # the carrier lets go far from the switch: the flag goes home
    lost = env.step(release)
    assert lost["terminated"][:b].all() and not lost["success"][:b].any()


def test_letting_go_on_the_switch_pays_more_than_holding_on(tracker, tasks):
    """The carry's last step: the carrier on the switch with the team around it. Letting go
    places the flag, the team's automata move on to ``goal`` (progress bonus) and the segment
    goes on in that accepting state; holding on pays about nothing. A trained carrier that
    never let go there (docs/benchmarks.md, "the carry segment") is then an exploration
    problem, not a reward that forgets the release."""
    def at_switch(grip: float):
        env, w = _red_carry_in_flight(tracker, tasks, straggler=False)
        b = ENV.n_envs
        centre = w.sc.switch_pos
        for i, robot in enumerate(w.sc.robots):
            robot.set_pos(centre + torch.tensor([[0.0, 0.0], [0.15, 0.0], [0.0, 0.15]])[i],
                          batch_index=None)
        w.sc.flags._follow(w.sc.robot_pos())
        w.sc._compute_events()
        from clare.policy.rewards import all_costs

        w.costs = all_costs(w.sc, w.names)
        act = torch.zeros(env.n_worlds, 3, 3)
        act[:b, 0, 2] = grip
        return env.step(act), w

    hold, _ = at_switch(0.0)
    release, w = at_switch(-1.0)
    b = ENV.n_envs
    assert bool(w.sc.flags.placed[:, w.sc.key].all()) and w.q.eq(2).all()
    assert not release["terminated"][:b].any()
    assert (release["reward"][:b] > hold["reward"][:b] + 2.0).all()


def test_a_lost_carry_pays_the_same_wherever_the_flag_was_lost(tracker, tasks):
    """Regression: four flags' carriers learned to walk the key flag *away* from the switch
    (docs/benchmarks.md, "fifth session"). A dropped flag goes back to its corner and the
    segment is lost; the shaping then paid the potential of that reset world, in which each
    robot's distance to the flag (now at its corner) counts, so a carry lost after going
    towards the switch returned less than one lost where it started. With the potential of a
    terminal state 0 (Ng et al. 1999) a lost segment's return does not depend on where it was
    lost: the carrier is paid for carrying only by delivering."""
    from clare.policy.rewards import RewardConfig

    def carry_then_drop(towards: bool) -> float:
        torch.manual_seed(0)  # the same world both times
        env, w = _red_carry_in_flight(tracker, tasks, straggler=False)
        env.reward_cfg = RewardConfig(action_cost=0.0, collision_cost=0.0)  # shaping alone
        b = ENV.n_envs
        total = torch.zeros(b)
        for _ in range(6):  # about 0.14 towards the switch (or standing), holding on
            act = torch.zeros(env.n_worlds, 3, 3)
            act[:b, :, 2] = 1.0
            if towards:
                to = w.sc.switch_pos - w.sc.robot_pos()[:, 0]
                act[:b, 0, :2] = to / torch.linalg.vector_norm(to, dim=-1, keepdim=True)
            out = env.step(act)
            assert not out["terminated"][:b].any()
            total += out["reward"][:b, 0]
        act = torch.zeros(env.n_worlds, 3, 3)
        act[:b, 0, 2] = -1.0  # let go off the switch: the flag goes home, the team loses it
        out = env.step(act)
        assert out["terminated"][:b].all() and not out["success"][:b].any()
        assert not bool(w.sc.flags.placed[:, w.sc.key].any())
        return total + out["reward"][:b, 0]

    went, stood = carry_then_drop(True), carry_then_drop(False)
    assert torch.allclose(went, stood, atol=1e-4), (went, stood)


def _red_carry_in_flight(tracker, tasks, straggler: bool = True):
    """SubtaskEnv (no random drops) on the red task's ``switch`` sub-task: robot 0 carries the
    red flag in the middle of room A, robot 1 beside it, robot 2 beside it too or, with
    ``straggler``, out of their component (> 0.5 away) and out of sight of every flag."""
    from dataclasses import replace

    from clare.policy.rewards import all_costs

    env = SubtaskEnv(replace(ENV, options=(("drop_prob", 0.0),)), tasks, tracker, seed=3)
    env.reset()
    w = env.worlds[0]
    b = ENV.n_envs
    w.env.reset(return_observations=False)
    w.which[:] = 1
    w.q[:] = 1
    w.t[:] = 0
    pos = torch.tensor([[-0.7, 0.45], [-0.5, 0.45],
                        [-0.7, -0.5] if straggler else [-0.6, 0.35]])
    for i, robot in enumerate(w.sc.robots):
        robot.set_pos(pos[i].expand(b, 2).clone(), batch_index=None)
        robot.set_vel(torch.zeros(b, 2), batch_index=None)
    w.sc.flags.carrier[:, w.sc.key] = 0
    w.sc.flags._follow(w.sc.robot_pos())
    w.sc._sync()
    w.sc._compute_events()
    w.costs = all_costs(w.sc, w.names)
    return env, w


def _robot_0_at_the_red_flag(tracker, tasks):
    """SubtaskEnv on the red task's first sub-task with robot 0 on the red flag (found_red
    fires) and the others far from every flag: (env, the red worlds, the flag positions)."""
    from clare.policy.rewards import all_costs

    env = SubtaskEnv(ENV, tasks, tracker, seed=3)
    env.reset()
    w = env.worlds[0]  # the red task: red -> switch on found_red
    b = ENV.n_envs
    w.env.reset(return_observations=False)
    w.which[:] = 0
    w.q[:] = 0
    w.t[:] = 0
    flag = w.sc.flags.pos[:, 0].clone()
    far = torch.tensor([[-0.75, -0.05], [-0.75, 0.1]])  # > 0.5 from every corner's flag
    w.sc.robots[0].set_pos(flag, batch_index=None)
    for i in (1, 2):
        w.sc.robots[i].set_pos(far[i - 1].expand(b, 2), batch_index=None)
    w.sc._compute_events()
    w.costs = all_costs(w.sc, w.names)
    return env, w, flag


def test_train_policy_defaults_take_enough_gradient_steps():
    """The first defaults (minibatch 2,048 of 8,192 frames, 10 epochs) took 4.9 Adam steps per
    1,000 frames: 720 in a 147k-frame run, and nothing but finding a flag was learned. A
    single go-to-the-goal sub-task needs about 100k frames at 78 steps per 1,000 frames
    (docs/benchmarks.md, third round)."""
    import argparse

    from clare.commands import train_policy

    p = argparse.ArgumentParser()
    train_policy.add_arguments(p)
    a = p.parse_args(["four_flags", "--task", "t", "--tracker", "m", "-o", "o"])
    frames = a.envs * 4 * a.steps  # four tasks
    steps = a.epochs * (frames // a.minibatch)
    assert steps / frames * 1000 >= 30


@pytest.mark.parametrize("grip", ["sign", "bernoulli"])
def test_tiny_ppo_lowers_the_loss(tracker, tasks, grip):
    trainer = Trainer(tasks, tracker, ENV, _ppo(lr=3e-3), net_overrides={**NET, "grip": grip})
    total = rollout_loss(trainer)
    before = float(total())
    descend(trainer, total)
    assert float(total()) < before - 0.1 * abs(before)


def test_same_seed_same_weights_other_seed_other_weights(tracker, tasks, tmp_path):
    def run(seed, name):
        r = train(tasks, tracker, tmp_path / name, ENV, _ppo(iterations=2, seed=seed),
                  net_overrides=NET, progress=False)
        return LearnedPolicy.load(r.directory).actor.state_dict()

    a, b, c = run(0, "a"), run(0, "b"), run(1, "c")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


@pytest.fixture(scope="module")
def saved(tracker, tasks, tmp_path_factory):
    out = tmp_path_factory.mktemp("policy")
    trainer = Trainer(tasks, tracker, ENV, _ppo(), net_overrides=NET, out=out)
    trainer.iterate()
    trainer.save(out)
    return trainer, out


def test_saved_policy_reloads_bit_for_bit(saved):
    trainer, out = saved
    policy = LearnedPolicy.load(out)
    net = trainer.actor.module[0].module
    for k, v in net.state_dict().items():
        assert torch.equal(v, policy.actor.state_dict()[k]), k
    obs, h = torch.randn(5, 3, 28), torch.randn(5, 3, trainer.env.h_dim)
    with torch.no_grad():
        assert torch.equal(env_action(torch.tanh(net(obs, h)[0]), net.cfg), policy.act(obs, h))
    for k, t in enumerate(trainer.env.htab):
        assert torch.equal(t, policy.htab[k])
    rows = (out / "curve.csv").read_text().splitlines()
    assert rows[0].startswith("iteration,frames") and len(rows) == 2
    assert (out / "curve.png").stat().st_size > 0


def test_resume_restores_weights_optimiser_and_counters(saved, tracker, tasks):
    trainer, out = saved
    again = Trainer(tasks, tracker, ENV, _ppo(), net_overrides=NET, out=out)
    again.resume(out)
    assert again.iteration == trainer.iteration and again.frames == trainer.frames
    for p, q in zip(trainer.loss.parameters(), again.loss.parameters(), strict=True):
        assert torch.equal(p, q)
    s1, s2 = trainer.opt.state_dict()["state"], again.opt.state_dict()["state"]
    assert s1.keys() == s2.keys()
    assert all(torch.equal(s1[k]["exp_avg"], s2[k]["exp_avg"]) for k in s1)


def test_windowed_success_pools_the_segments_of_the_last_iterations():
    from clare.policy.ppo import windowed_success

    rows = [{"segments": 10, "segment_success": 0.5}, {"segments": 30, "segment_success": 0.1},
            {"segments": 0, "segment_success": float("nan")}]
    assert windowed_success(rows, 3) == pytest.approx((5 + 3) / 40)
    assert windowed_success(rows, 4) is None  # not yet a whole window
    assert windowed_success(rows[2:], 1) is None  # no segment ended


def test_best_checkpoint_keeps_the_peak_not_the_last(saved, tmp_path):
    """A run that peaks and declines: best/ holds the weights of the peak's checkpoint."""
    from clare.policy.ppo import BEST, BEST_WINDOW

    trainer, _ = saved
    curve, best = trainer.curve, trainer.best
    net = trainer.actor.module[0].module
    start = {k: v.clone() for k, v in net.state_dict().items()}
    try:
        peak = None
        for success in (0.2, 0.6, 0.3):  # windows of BEST_WINDOW iterations each
            trainer.curve = [dict(curve[-1], segments=20, segment_success=success)] * BEST_WINDOW
            if success == 0.6:
                peak = {k: v.clone() for k, v in net.state_dict().items()}
            trainer.save(tmp_path)
            with torch.no_grad():  # the weights move on after every checkpoint
                for p in net.parameters():
                    p.add_(0.01)
        kept = LearnedPolicy.load(tmp_path / BEST)
        assert kept.meta["best"]["success"] == pytest.approx(0.6)
        assert all(torch.equal(peak[k], v) for k, v in kept.actor.state_dict().items())
        assert json.loads((tmp_path / "policy.json").read_text())["best"]["success"] == \
            pytest.approx(0.6)
    finally:
        net.load_state_dict(start)
        trainer.curve, trainer.best = curve, best


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_corrupted_weights_give_an_error_naming_the_file(saved, tmp_path):
    _, out = saved
    bad = _copy(out, tmp_path / "bad")
    (bad / "policy.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(SerializationError, match="policy.safetensors"):
        LearnedPolicy.load(bad)


def test_bad_metadata_gives_an_error_naming_the_file(saved, tmp_path):
    _, out = saved
    bad = _copy(out, tmp_path / "json")
    (bad / "policy.json").write_text("{ truncated")
    with pytest.raises(SerializationError, match="policy.json"):
        LearnedPolicy.load(bad)
    with pytest.raises(SerializationError, match="no policy directory"):
        LearnedPolicy.load(tmp_path / "nowhere")


def test_mismatched_checkpoint_gives_an_error_naming_the_file(saved, tmp_path):
    _, out = saved
    bad = _copy(out, tmp_path / "mismatch")
    meta = json.loads((bad / "policy.json").read_text())
    meta["net"]["hidden"] = 32  # weights are for 16
    (bad / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(SerializationError, match=r"policy\.safetensors.*do not match"):
        LearnedPolicy.load(bad)


@pytest.mark.parametrize("grip", ["sign", "bernoulli"])
def test_nan_guard_stops_before_the_simulator(tracker, tasks, grip):
    trainer = Trainer(tasks, tracker, ENV, _ppo(), net_overrides={**NET, "grip": grip})
    with torch.no_grad():
        for p in trainer.actor.parameters():
            p.fill_(float("nan"))
    calls = []
    for w in trainer.env.worlds:
        real = w.env.step
        w.env.step = lambda a, real=real: calls.append(1) or real(a)
    trainer.obs = trainer.env.reset()
    with pytest.raises(SimulationError, match="training stopped"):
        trainer.collect()
    assert calls == []
    with pytest.raises(SimulationError, match="NaN guard"):
        trainer.env.step(torch.full((trainer.env.n_worlds, 3, 3), float("nan")))
    assert calls == []


def test_train_policy_and_simulate_with_it(tracker_dir, tmp_path, capsys):
    out = tmp_path / "pol"
    files = [str(TASKS / f"four_flags_{c}.clare") for c in COLOURS]
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(out), "--iterations", "1", "--envs", "2", "--steps", "4", "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert "trained 1 iterations" in capsys.readouterr().out
    for name in ("policy.safetensors", "policy.json", "train_state.safetensors", "curve.csv",
                 "curve.png"):
        assert (out / name).is_file(), name
    # a second run into the same directory without --resume is refused (exit 2)
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(out), "--iterations", "1", "--quiet"])
    assert code == 2 and "--resume" in capsys.readouterr().err
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(tmp_path / "odd"), "--iterations", "1", "--hidden", "33"])
    assert code == 2 and "attention heads" in capsys.readouterr().err
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(out), "--iterations", "2", "--envs", "2", "--steps", "4", "--quiet",
                 "--resume"])
    printed = capsys.readouterr().out
    # a resumed run reports its own frames (and speed), not the total's
    assert code == 0 and "trained 2 iterations, 64 frames (32 in this run)" in printed
    red = str(TASKS / "four_flags_red.clare")
    for layer in (["--tracker", str(tracker_dir)], ["--dfa"]):
        code = main(["simulate", "four_flags", "--task", red, *layer, "--policy", str(out),
                     "--episodes", "3", "--horizon", "10", "--json"])
        assert code == 0
        res = json.loads(capsys.readouterr().out)
        assert res["skills"] == "learned" and res["episodes"] == 3
        assert set(res["milestones"]) == {"correct_flag_found", "flag_on_switch",
                                          "team_at_goals"}


def test_train_policy_with_the_bernoulli_grip_records_it_and_simulates(tracker_dir, tmp_path,
                                                                       capsys):
    out = tmp_path / "bern"
    files = [str(TASKS / f"four_flags_{c}.clare") for c in COLOURS]
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(out), "--iterations", "1", "--envs", "2", "--steps", "4",
                 "--grip", "bernoulli", "--quiet"])
    assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    net = json.loads((out / "policy.json").read_text())["net"]
    assert net["grip"] == "bernoulli" and net["release_p"] == 0.015
    policy = LearnedPolicy.load(out)
    assert policy.config.grip == "bernoulli"
    code = main(["simulate", "four_flags", "--task", str(TASKS / "four_flags_red.clare"),
                 "--tracker", str(tracker_dir), "--policy", str(out), "--episodes", "3",
                 "--horizon", "10", "--json"])
    assert code == 0
    assert json.loads(capsys.readouterr().out)["skills"] == "learned"


def test_simulate_policy_errors_are_clear(saved, tmp_path, capsys):
    _, out = saved
    red = str(TASKS / "four_flags_red.clare")
    code = main(["simulate", "four_flags", "--task", red, "--skills", "learned",
                 "--episodes", "1"])
    assert code == 2 and "--policy" in capsys.readouterr().err
    bad = _copy(out, tmp_path / "bad")
    (bad / "policy.safetensors").write_bytes(b"\x00" * 10)
    code = main(["simulate", "four_flags", "--task", red, "--policy", str(bad),
                 "--episodes", "1"])
    err = capsys.readouterr().err
    assert code == 1 and "policy.safetensors" in err and "Traceback" not in err
    ht = str(TASKS / "hit_the_switch.clare")
    code = main(["simulate", "hit_the_switch", "--task", ht, "--policy", str(out),
                 "--episodes", "1"])
    assert code == 1 and "four_flags" in capsys.readouterr().err


def test_single_stage_baseline_env_reads_the_sentence_and_pays_only_success(tracker, tasks):
    from clare.policy.rewards import RewardConfig

    cfg = EnvConfig("four_flags", robots=3, n_envs=2, horizon=5, mode="full",
                    conditioning="sentence")
    env = SubtaskEnv(cfg, tasks, tracker, RewardConfig(sparse=True), seed=0)
    out = env.reset()
    emb = tracker.embed([a.task for a in tasks])
    assert torch.equal(out["h"], emb.repeat_interleave(2, 0)[:, None].expand(-1, 3, -1))
    assert all((w.q == w.automaton.initial).all() for w in env.worlds)
    for t in range(5):
        out = env.step(torch.rand(env.n_worlds, 3, 3) * 2 - 1)
        assert (out["reward"] == 0).all()  # nobody reaches the goals in 5 steps
        # whole-task episodes: only the horizon ends them (as truncations), never a sub-task
        assert not out["terminated"].any() and bool(out["truncated"].all()) == (t == 4)


def test_train_policy_baseline_runs_and_simulates(tracker_dir, tmp_path, capsys):
    out = tmp_path / "vanilla"
    files = [str(TASKS / f"four_flags_{c}.clare") for c in COLOURS]
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(out), "--iterations", "1", "--envs", "2", "--steps", "4", "--quiet",
                 "--baseline", "vanilla", "--hidden", "32"])
    assert code == 0, capsys.readouterr().err
    meta = json.loads((out / "policy.json").read_text())
    assert meta["net"]["hidden"] == 32  # --hidden: a smaller actor for the robot
    assert meta["env"]["mode"] == "full" and meta["env"]["conditioning"] == "sentence"
    assert meta["reward"]["sparse"] and meta["env"]["horizon"] == 400
    capsys.readouterr()
    code = main(["simulate", "four_flags", "--task", str(TASKS / "four_flags_red.clare"),
                 "--tracker", str(tracker_dir), "--policy", str(out), "--episodes", "2",
                 "--horizon", "5", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["skills"] == "learned"


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_cuda_without_a_gpu_is_a_clear_error(tracker_dir, tmp_path, capsys):
    files = [str(TASKS / f"four_flags_{c}.clare") for c in COLOURS]
    code = main(["train-policy", "four_flags", "--task", *files, "--tracker", str(tracker_dir),
                 "-o", str(tmp_path / "p"), "--iterations", "1", "--envs", "2", "--quiet",
                 "--device", "cuda"])
    err = capsys.readouterr().err
    assert code == 1 and "no CUDA device" in err and "Traceback" not in err


def test_trainer_puts_networks_and_worlds_on_its_device(tracker, tasks):
    trainer = Trainer(tasks, tracker, ENV, _ppo(device="cpu"), net_overrides=NET)
    assert {p.device.type for p in trainer.loss.parameters()} == {"cpu"}
    assert all(w.sc.world.device.type == "cpu" for w in trainer.env.worlds)
    data, _, _ = trainer.collect()
    assert data.device.type == "cpu" and data["next", "robot", "reward"].device.type == "cpu"


def test_env_trains_only_the_chosen_sub_tasks(tracker, tasks):
    """``EnvConfig.subtasks`` restricts the segments drawn (benchmarks/policy_grip.py)."""
    from dataclasses import replace

    env = SubtaskEnv(replace(ENV, subtasks=("switch",)), tasks, tracker, seed=0)
    env.reset()
    for _ in range(25):  # past the horizon: segments restart with fresh draws
        env.step(torch.zeros(env.n_worlds, 3, 3))
        for w in env.worlds:
            assert all(w.names[int(k)] == "switch" for k in w.which)
    assert {w.names[s] for k, s in env.pairs for w in [env.worlds[k]]} == {"switch"}
    with pytest.raises(SimulationError, match="none of the sub-tasks"):
        SubtaskEnv(replace(ENV, subtasks=("nowhere",)), tasks, tracker, seed=0)
