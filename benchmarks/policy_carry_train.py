"""Train four flags' carry (``switch`` segments of the four colours) alone and log, every
iteration, what the carriers do and what PPO tells them.

From each iteration's collected batch (stochastic actions, the training environment), over the
robot-steps in which a robot carries the key flag (``observation`` says so: its carried-flag
bits):

* ``carried``: such robot-steps; ``dist``: their mean distance to the switch (the observation's
  switch offset), ``in_zone``: the share within the switch's zone (0.12);
* ``p_release``: the share in which the sampled grip let go (< 0: the world resets the flag
  unless it is in the zone), ``p_release_zone`` the same inside the zone;
* ``toward``: the mean cosine between the sampled force and the direction to the switch,
  ``toward_loc`` the same for the deterministic force tanh(loc);
* ``adv_toward`` / ``adv_away``: the mean GAE advantage of carried steps whose sampled force
  points towards (cosine > 0.5) / away from (< -0.5) the switch; ``adv_release`` /
  ``adv_hold``: of carried steps outside the zone that let go / held on. (Advantages are
  PPO's, before its per-batch normalisation.)
* ``reward_carrier``: the mean reward of the carried steps, ``success``: the segments'.

::

    python benchmarks/policy_carry_train.py --tracker runs/ff-model -o runs/carry-train \\
        --budget 240 [--option carry_start_p=0] [--net grip=bernoulli] [--csv-only]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("blue", "green", "purple", "red")
FIELDS = ("iteration", "frames", "wall_s", "success", "carried", "dist", "in_zone",
          "p_release", "p_release_zone", "toward", "toward_loc", "adv_toward", "adv_away",
          "adv_release", "adv_hold", "reward_carrier")
HELD, SWITCH = slice(4, 8), slice(16, 18)  # four_flags' observation layout


def carry_stats(data, keys: torch.Tensor, zone: float) -> dict[str, float]:
    """The module docstring's numbers from one collected batch ``[worlds, steps]``; ``keys``
    (worlds,) each world's key flag index."""
    from clare.policy.network import GROUP

    obs = data[GROUP, "observation"]
    held = obs[..., HELD]
    w, t, n, _ = held.shape
    k = keys[:, None, None, None].expand(w, t, n, 1)
    carrier = torch.gather(held, -1, k).squeeze(-1) > 0.5
    to_switch = obs[..., SWITCH]
    dist = torch.linalg.vector_norm(to_switch, dim=-1)
    unit = to_switch / dist.clamp(min=1e-6)[..., None]
    act = data[GROUP, "action"]
    force = act[..., :2]
    loc_force = torch.tanh(data[GROUP, "loc"][..., :2])

    def cos(f: torch.Tensor) -> torch.Tensor:
        return (f * unit).sum(-1) / torch.linalg.vector_norm(f, dim=-1).clamp(min=1e-6)

    c_act, c_loc = cos(force), cos(loc_force)
    release = act[..., 2] < 0
    zone_m = dist <= zone
    adv = data["advantage"]
    if adv.dim() == 4:
        adv = adv.squeeze(-1)
    reward = data["next", GROUP, "reward"].squeeze(-1)

    def mean(x: torch.Tensor, m: torch.Tensor) -> float:
        m = m & carrier
        return float(x[m].float().mean()) if bool(m.any()) else float("nan")

    everywhere = torch.ones_like(carrier)
    return {
        "carried": int(carrier.sum()),
        "dist": mean(dist, everywhere),
        "in_zone": mean(zone_m, everywhere),
        "p_release": mean(release, everywhere),
        "p_release_zone": mean(release, zone_m),
        "toward": mean(c_act, everywhere),
        "toward_loc": mean(c_loc, everywhere),
        "adv_toward": mean(adv, c_act > 0.5),
        "adv_away": mean(adv, c_act < -0.5),
        "adv_release": mean(adv, release & ~zone_m),
        "adv_hold": mean(adv, ~release & ~zone_m),
        "reward_carrier": mean(reward, everywhere),
    }


def _value(text: str) -> float | str:
    """A ``--net`` value: a float where it reads as one, else the word."""
    try:
        return float(text)
    except ValueError:
        return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--budget", type=float, default=240.0, help="seconds of training")
    p.add_argument("--envs", type=int, default=16, help="worlds per task")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a four_flags keyword (a float), e.g. carry_start_p=0")
    p.add_argument("--net", action="append", default=[], metavar="KEY=VALUE",
                   help="a NetConfig field (a float or a word), e.g. grip_bias=3, "
                        "grip=bernoulli")
    args = p.parse_args(argv)
    from clare.dsl import load_task
    from clare.policy.ppo import PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    tasks = [load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare") for c in COLOURS]
    tracker = load_tracker(args.tracker)
    options = tuple((k, float(v)) for k, v in (o.split("=", 1) for o in args.option))
    net = {k: _value(v) for k, v in (o.split("=", 1) for o in args.net)}
    cfg = EnvConfig("four_flags", robots=3, n_envs=args.envs, horizon=100,
                    subtasks=("switch",), options=options)
    ppo = PPOConfig(steps=32, epochs=10, minibatch=128, budget_s=args.budget, seed=args.seed,
                    save_every=1000)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(tasks, tracker, cfg, ppo, net_overrides=net, out=out,
                      tracker_dir=args.tracker)
    keys = torch.cat([torch.full((args.envs,), w.sc.key) for w in trainer.env.worlds])
    zone = trainer.env.worlds[0].sc.switch_r
    batches = []
    collect = trainer.collect

    def keep(*a, **kw):  # the batch GAE fills in (same object), read after the update
        got = collect(*a, **kw)
        batches.append(got[0])
        return got

    trainer.collect = keep
    rows = []
    t0 = time.perf_counter()
    with open(out / "carry_train.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=FIELDS)
        wr.writeheader()
        while time.perf_counter() - t0 < args.budget:
            row = trainer.iterate()
            stats = carry_stats(batches.pop(), keys, zone)
            rec = {"iteration": row["iteration"], "frames": row["frames"],
                   "wall_s": row["wall_s"], "success": row["segment_success"], **stats}
            rows.append(rec)
            wr.writerow({k: (round(v, 4) if isinstance(v, float) else v)
                         for k, v in rec.items()})
            f.flush()
    trainer.save(out)
    summary = {"frames": trainer.frames, "iterations": trainer.iteration,
               "wall_s": round(time.perf_counter() - t0, 1), "options": dict(options),
               "net": net, "seed": args.seed}
    for lo, hi in ((0, 10), (len(rows) - 10, len(rows))):
        part = rows[max(lo, 0):hi]
        summary[f"iterations {max(lo, 0) + 1}-{hi}"] = {
            k: round(sum(r[k] * r["carried"] for r in part if r[k] == r[k])
                     / max(1, sum(r["carried"] for r in part if r[k] == r[k])), 4)
            for k in FIELDS[5:]} | {"success": round(
                sum(r["success"] for r in part if r["success"] == r["success"])
                / max(1, len(part)), 4)}
    (out / "carry_train.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
