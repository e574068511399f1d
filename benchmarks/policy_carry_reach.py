"""How far a trained four-flags policy carries the key flag in its ``switch`` segments, and
whether the carrier lets go on the switch (deterministic actions, the training environment).

Per ``switch`` segment: the key flag's distance to the switch at the segment's first step and
the least distance reached, whether the flag came within the switch's zone (``switch_r``, where
a release places it) or within 0.3, and whether the carrier ever chose to let go (grip < 0)
while holding the flag inside the zone; and, over the steps a carrier held the flag (anywhere,
and inside the zone), the chance that the *stochastic* policy of training would let go (the grip's
TanhNormal sample is below 0 with probability Phi(-loc / scale); a ``grip="bernoulli"`` policy's
sigmoid(-logit): :func:`clare.policy.network.release_probability`)::

    python benchmarks/policy_carry_reach.py --policy runs/ff-carry/best --tracker runs/ff-model \\
        --envs 16 --steps 300 [--option drop_prob=0] [--option carry_start_p=0]
"""

from __future__ import annotations

import argparse
import statistics

import torch
from policy_subtasks import arguments, training_env  # a script beside this one

from clare.policy.network import release_probability


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arguments(p)
    args = p.parse_args(argv)
    pol, env = training_env(args, need="four_flags")
    out = env.reset()
    b = len(env.worlds[0].which)
    n = len(env.worlds) * b
    start: list[float | None] = [None] * n
    least = [float("inf")] * n
    let_go = [False] * n
    ended = []
    p_release: list[float] = []
    p_carry: list[float] = []  # every step a carrier held the flag in a switch segment
    for _ in range(args.steps):
        action = pol.act(out["observation"], out["h"])
        with torch.no_grad():
            loc, scale = pol.actor(out["observation"], out["h"])
        p_let_go = release_probability(loc, scale, pol.config)
        subs = [w.names[int(x)] for w in env.worlds for x in w.which]
        for k, w in enumerate(env.worlds):
            sc = w.sc
            d = torch.linalg.vector_norm(sc.flags.pos[:, sc.key] - sc.switch_pos, dim=-1)
            carrier = sc.flags.carrier[:, sc.key]
            for e in range(b):
                i = k * b + e
                if subs[i] != "switch":
                    continue
                if start[i] is None:
                    start[i] = float(d[e])
                least[i] = min(least[i], float(d[e]))
                c = int(carrier[e])
                if c >= 0:
                    p_carry.append(float(p_let_go[i, c]))
                if c >= 0 and float(d[e]) <= sc.switch_r:
                    p_release.append(float(p_let_go[i, c]))
                    if float(action[i, c, 2]) < 0:
                        let_go[i] = True
        out = env.step(action)
        done = out["terminated"] | out["truncated"]
        for i in range(n):
            if subs[i] == "switch" and bool(done[i]) and start[i] is not None:
                ended.append((start[i], least[i], let_go[i], bool(out["success"][i])))
                start[i], least[i], let_go[i] = None, float("inf"), False
    zone = env.worlds[0].sc.switch_r
    print(f"switch segments ended: {len(ended)}")
    if ended:
        print(f"flag to switch at the start, median: {statistics.median(s[0] for s in ended):.3f}")
        print(f"closest the flag came, median:        {statistics.median(s[1] for s in ended):.3f}")
        print(f"flag within the zone ({zone}):          {sum(s[1] <= zone for s in ended)}")
        print(f"flag within 0.3:                      {sum(s[1] <= 0.3 for s in ended)}")
        print(f"carrier let go inside the zone:       {sum(s[2] for s in ended)}")
        print(f"segments succeeded:                   {sum(s[3] for s in ended)}")
    if p_carry:
        print(f"carrier-steps anywhere: {len(p_carry)}; stochastic P(let go) per step: "
              f"median {statistics.median(p_carry):.4f}, mean {statistics.fmean(p_carry):.4f}")
    if p_release:
        print(f"carrier-steps in the zone: {len(p_release)}; stochastic P(let go) per step: "
              f"median {statistics.median(p_release):.4f}, mean "
              f"{statistics.fmean(p_release):.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
