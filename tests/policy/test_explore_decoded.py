"""The exploration policy reading a frozen D_phi's decoding of its prompt (issue 13, thesis 4.2)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from clare.cli import main
from clare.decoder import io
from clare.decoder.model import DPhi
from clare.decoder.predict import probabilities
from clare.errors import SimulationError
from clare.policy.explore_env import ExploreEnv, ExploreEnvConfig, embed, with_decoder
from clare.policy.learned import LearnedPolicy
from clare.policy.ppo import PPOConfig, Trainer

BASE = ExploreEnvConfig(robots=2, n_envs=4, horizon=30, side=1.0, encoder="hash-32", pool=12)
NET = {"hidden": 16, "heads": 2, "critic_hidden": 32, "map_dim": 8, "conv": 4}
NE = "Search the north-east corner for three blue targets."
SW = "Search the south-west corner for three blue targets."
L = BASE.window


@pytest.fixture(scope="module")
def dphi(tmp_path_factory):
    """A small untrained D_phi over hash-32 embeddings, saved as ``clare decoder train`` does."""
    torch.manual_seed(0)
    model = DPhi(32, (16,))
    path = tmp_path_factory.mktemp("dphi") / "dphi"
    io.save(model, path, {"encoder": "hash-32"})
    return model, path


def _decoded(model, text: str) -> dict[str, np.ndarray]:
    return probabilities(model, embed([text], "hash-32").numpy())


def _prompt_channel(obs: torch.Tensor) -> torch.Tensor:
    """The third channel of the flattened (C=3, L, L) window at the observation's end."""
    return obs[..., -3 * L * L:].reshape(*obs.shape[:-1], 3, L, L)[..., 2, :, :]


def test_with_decoder_names_its_path_digest_and_encoder(dphi):
    _, path = dphi
    cfg = with_decoder(replace(BASE, encoder="all-MiniLM-L6-v2"), path)  # D_phi's encoder wins
    assert cfg.decoder == str(path.resolve()) and cfg.encoder == "hash-32"
    assert len(cfg.decoder_digest) == 64 and cfg.map_channels == 3 and BASE.map_channels == 2


def test_the_decoded_input_is_d_phi_reading_of_the_sentence(dphi):
    model, path = dphi
    cfg = with_decoder(BASE, path)
    outs = {}
    for text in (NE, SW):
        env = ExploreEnv(cfg, seed=0, instruction=text)
        out = env.reset()
        p = _decoded(model, text)
        want = torch.as_tensor(np.concatenate([p["roi"], p["colour"], p["count"],
                                               p["confidence"]], -1)[0])
        assert out["h"].shape == (4, 2, 115) and env.h_dim == 115
        assert torch.allclose(out["h"][..., :113], want.expand(4, 2, -1))
        # (a): the grid is the map's third channel, cropped around each robot like the others
        grid = torch.as_tensor(p["roi"][0]).view(10, 10)
        pad = torch.nn.functional.pad(grid, (1, 1, 1, 1))
        cells = env.sc.cells(env.sc.robot_pos())
        for w in range(4):
            for i in range(2):
                r, c = divmod(int(cells[w, i]), 10)
                assert torch.allclose(_prompt_channel(out["observation"])[w, i],
                                      pad[r:r + L, c:c + L])
        outs[text] = out
    assert not torch.allclose(outs[NE]["h"], outs[SW]["h"])
    assert not torch.allclose(_prompt_channel(outs[NE]["observation"]),
                              _prompt_channel(outs[SW]["observation"]))


def test_the_decoded_offset_points_from_each_robot_to_the_decoded_centroid(dphi):
    model, path = dphi
    env = ExploreEnv(with_decoder(BASE, path), seed=1, instruction=NE)
    out = env.reset()
    roi = _decoded(model, NE)["roi"][0].reshape(10, 10)
    centre = -0.5 + (np.arange(10) + 0.5) * 0.1  # the cell centres of a side-1.0 arena
    x = (roi * centre[None, :]).sum() / roi.sum()
    y = (roi * -centre[:, None]).sum() / roi.sum()  # row 0 the north
    want = torch.tensor([x, y], dtype=torch.float32) - env.sc.robot_pos()
    assert torch.allclose(out["h"][..., -2:], want, atol=1e-5)
    nxt = env.step(torch.ones(4, 2, 2))
    assert torch.allclose(nxt["h"][..., -2:], torch.tensor([x, y], dtype=torch.float32)
                          - env.sc.robot_pos(), atol=1e-5)  # follows the robots as they move


def test_the_decoded_input_reads_the_words_never_the_labels(dphi):
    _, path = dphi
    cfg = with_decoder(BASE, path)
    a = ExploreEnv(cfg, seed=0, instruction=NE).reset()
    other_labels = ExploreEnv(replace(cfg, sentence_seed=5), seed=0, instruction=NE).reset()
    assert torch.allclose(a["h"][..., :113], other_labels["h"][..., :113])
    own = ExploreEnv(cfg, seed=0)  # each world its own label's sentence
    out = own.reset()
    texts = [own.records[int(k)].text for k in own.sc.label_idx]
    held = ExploreEnv(replace(cfg, split="heldout"), seed=0)  # the same labels, other words
    held_out = held.reset()
    assert torch.equal(held.sc.label_idx, own.sc.label_idx)
    assert not torch.allclose(out["h"], held_out["h"])
    model, _ = io.load(path)
    for w, text in enumerate(texts):
        assert torch.allclose(out["h"][w, 0, :100],
                              torch.as_tensor(_decoded(model, text)["roi"][0]))


def test_without_language_the_decoded_input_is_zero(dphi):
    _, path = dphi
    cfg = replace(with_decoder(BASE, path), language=False)
    env = ExploreEnv(cfg, seed=0, instruction=NE)
    out = env.reset()
    with_lang = ExploreEnv(replace(cfg, language=True), seed=0, instruction=NE)
    assert env.obs_dim == with_lang.obs_dim == 12 + 3 * L * L and env.h_dim == with_lang.h_dim
    assert not bool(out["h"].any()) and not bool(_prompt_channel(out["observation"]).any())
    nxt = env.step(torch.ones(4, 2, 2))
    assert not bool(nxt["h"].any()) and not bool(_prompt_channel(nxt["observation"]).any())


@pytest.fixture(scope="module")
def saved(dphi, tmp_path_factory):
    _, path = dphi
    out = tmp_path_factory.mktemp("decoded_policy")
    cfg = with_decoder(BASE, path)
    ppo = PPOConfig(steps=8, epochs=1, minibatch=32, iterations=1, seed=0)
    trainer = Trainer([], None, cfg, ppo, net_overrides=NET, out=out)
    trainer.iterate()
    trainer.save(out)
    return trainer, out, cfg


def test_a_decoded_policy_checkpoint_rebuilds_the_same_input(saved):
    from clare.policy.explore_sim import env_config, evaluate

    trainer, out, cfg = saved
    policy = LearnedPolicy.load(out)
    assert env_config(policy.meta) == cfg
    assert policy.config.map_channels == 3 and policy.actor.map.conv.in_channels == 3
    assert policy.config.h_dim == 115
    res = evaluate(policy, episodes=3, batch=3, horizon=10, instruction=NE)
    assert len(res.lengths) == 3


def test_a_changed_decoder_is_refused(saved, tmp_path):
    from clare.policy.explore_sim import evaluate

    _, out, cfg = saved
    torch.manual_seed(1)
    other = tmp_path / "dphi"
    io.save(DPhi(32, (16,)), other, {"encoder": "hash-32"})
    policy = LearnedPolicy.load(out)
    policy.meta["env"]["decoder"] = str(other)  # the same place, other weights
    with pytest.raises(SimulationError, match="not the one"):
        evaluate(policy, episodes=1, batch=1, horizon=5)


def test_an_embedding_checkpoint_without_the_new_fields_loads_as_before(tmp_path):
    from clare.policy.explore_sim import evaluate

    out = tmp_path / "old"
    ppo = PPOConfig(steps=8, epochs=1, minibatch=32, iterations=1, seed=0)
    trainer = Trainer([], None, BASE, ppo, net_overrides=NET, out=out)
    trainer.iterate()
    trainer.save(out)
    meta = json.loads((out / "policy.json").read_text())
    for key in ("decoder", "decoder_digest"):
        del meta["env"][key]
    del meta["net"]["map_channels"]  # written before the field existed
    (out / "policy.json").write_text(json.dumps(meta))
    policy = LearnedPolicy.load(out)
    assert policy.config.map_channels == 2 and policy.config.h_dim == 32
    assert len(evaluate(policy, episodes=2, batch=2, horizon=5).lengths) == 2


def test_cli_trains_on_the_decoded_prompt_and_simulates_it(dphi, tmp_path, capsys):
    _, path = dphi
    pol = tmp_path / "pol"
    rc = main(["train-policy", "explore", "--side", "1.0", "--robots", "2", "--envs", "4",
               "--steps", "8", "--epochs", "1", "--minibatch", "32", "--decoder", str(path),
               "--pool", "8", "--horizon", "20", "-o", str(pol), "--iterations", "1", "-q",
               "--hidden", "16"])
    assert rc == 0
    meta = json.loads((pol / "policy.json").read_text())
    assert meta["env"]["decoder"] == str(path.resolve()) and meta["net"]["map_channels"] == 3
    capsys.readouterr()
    rc = main(["simulate", "explore", "--policy", str(pol), "--instruction", SW,
               "--episodes", "2", "--heatmap", str(tmp_path / "h.png"), "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["episodes"] == 2


def test_cli_simulates_a_policy_whose_decoder_moved(dphi, tmp_path, capsys):
    import shutil

    _, path = dphi
    home = tmp_path / "models"
    home.mkdir()
    for f in io.paths(path):
        shutil.copy(f, home / f.name)
    pol = tmp_path / "pol"
    rc = main(["train-policy", "explore", "--side", "1.0", "--robots", "2", "--envs", "4",
               "--steps", "8", "--epochs", "1", "--minibatch", "32",
               "--decoder", str(home / path.name), "--pool", "8", "--horizon", "20",
               "-o", str(pol), "--iterations", "1", "-q", "--hidden", "16"])
    assert rc == 0
    moved = tmp_path / "elsewhere"
    shutil.move(home, moved)
    sim = ["simulate", "explore", "--policy", str(pol), "--instruction", SW, "--episodes", "2",
           "--heatmap", str(tmp_path / "h.png"), "--json"]
    capsys.readouterr()
    assert main(sim) == 1
    err = capsys.readouterr().err
    assert "is not there" in err and "--decoder" in err
    assert main([*sim, "--decoder", str(moved / path.name)]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2
    torch.manual_seed(2)
    io.save(DPhi(32, (16,)), tmp_path / "impostor", {"encoder": "hash-32"})
    assert main([*sim, "--decoder", str(tmp_path / "impostor")]) == 1
    assert "not the one" in capsys.readouterr().err
    train = ["train-policy", "explore", "--side", "1.0", "--robots", "2", "--envs", "4",
             "--steps", "8", "--epochs", "1", "--minibatch", "32", "--pool", "8",
             "--horizon", "20", "-o", str(pol), "--iterations", "2", "-q", "--hidden", "16",
             "--resume", "--decoder"]
    assert main([*train, str(moved / path.name)]) == 0  # the same D_phi at its new place
    assert json.loads((pol / "policy.json").read_text())["env"]["decoder"] == \
        str((moved / path.name).resolve())
    assert main([*train, str(tmp_path / "impostor")]) == 2  # another D_phi: another run


def test_cli_simulate_decoder_for_a_policy_without_one_exits_2(saved, tmp_path, capsys):
    from clare.policy.explore_env import decoder_path

    _, out, cfg = saved
    plain = tmp_path / "plain"
    trainer = Trainer([], None, BASE, PPOConfig(steps=8, epochs=1, minibatch=32, iterations=1,
                                                seed=0), net_overrides=NET, out=plain)
    trainer.iterate()
    trainer.save(plain)
    rc = main(["simulate", "explore", "--policy", str(plain), "--decoder",
               decoder_path(cfg.decoder), "--episodes", "1",
               "--heatmap", str(tmp_path / "h.png")])
    assert rc == 2 and "without a decoder" in capsys.readouterr().err


@pytest.mark.parametrize("extra", [["--encoder", "hash-32"], ["--pool", "4"]])
def test_cli_decoder_bad_usage_exits_2(dphi, tmp_path, capsys, extra):
    _, path = dphi
    if extra[0] == "--pool":  # a decoder that is not there
        path = tmp_path / "none"
    rc = main(["train-policy", "explore", "--decoder", str(path), "-o", str(tmp_path / "o"),
               "--iterations", "1", *extra])
    assert rc == 2 and "error" in capsys.readouterr().err.lower()


def test_cli_decoder_is_refused_for_the_task_scenarios(tmp_path, capsys):
    rc = main(["train-policy", "four_flags", "--decoder", "x", "-o", str(tmp_path / "o"),
               "--iterations", "1"])
    assert rc == 2 and "--decoder" in capsys.readouterr().err
