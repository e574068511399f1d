"""Why a trained four-flags policy's ``switch`` (carry) segments regress (deterministic actions).

Runs the training environment (:class:`clare.policy.rl_env.SubtaskEnv`) with tanh(location)
actions and, at every regress of a ``switch`` segment, asks who held the key flag just before
the step and with which grip intent: *held, grip hold* means the flag stayed carried and the
regress is some robot losing ``found_<key>`` (out of sight of the flag and out of the carrier's
connected component, since team events are ``any`` over it); *nobody held it* means it had
already been dropped or never picked up; *released* is the carrier letting go. (Since the
segment rule of 3bf037d a lone robot's regress no longer ends the segment: the probe counts
those robot-steps apart, and the segments in which the key flag reached the switch)::

    python benchmarks/policy_carry_probe.py --policy runs/ff-policy --tracker runs/ff-model \\
        [--option drop_prob=0]
"""

from __future__ import annotations

import argparse
from collections import Counter

import torch
from policy_subtasks import arguments, training_env  # a script beside this one


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arguments(p)
    args = p.parse_args(argv)
    pol, env = training_env(args, need="four_flags")
    out = env.reset()
    ends: Counter = Counter()
    placed = [w.sc.flags.placed[:, w.sc.key].clone() for w in env.worlds]
    for _ in range(args.steps):
        action = pol.act(out["observation"], out["h"])  # the grip as the world gets it, +-1
        before = [(w.names[int(w.which[e])], int(w.sc.flags.carrier[e, w.sc.key]))
                  for w in env.worlds for e in range(len(w.which))]
        d_before = [w.dist_t[w.q].clone() for w in env.worlds]
        out = env.step(action)
        # robots whose automaton moved away from acceptance while their world's segment went
        # on (an escort out of the carrier's component; since the segment rule of 3bf037d
        # such a step no longer ends the segment), and segments in which the key flag reached
        # the switch (a finished world restarts within the step: read before, count at the end)
        b = len(env.worlds[0].which)
        for k, w in enumerate(env.worlds):
            done = (out["terminated"] | out["truncated"])[k * b:(k + 1) * b]
            back = (w.dist_t[w.q] > d_before[k]).sum(-1)
            for e in range(b):
                if before[k * b + e][0] != "switch":
                    continue
                if not bool(done[e]):
                    ends["a robot regressed, the segment went on (robot-steps)"] += int(back[e])
                elif bool(placed[k][e]):
                    ends["segments that put the key flag on the switch"] += 1
            now = w.sc.flags.placed[:, w.sc.key]
            placed[k] = torch.where(done, now, placed[k] | now)
        for i, (sub, carrier) in enumerate(before):
            if sub != "switch":
                continue
            if out["success"][i]:
                ends["forward"] += 1
            elif out["terminated"][i]:
                if carrier < 0:
                    ends["regress: nobody held the key flag"] += 1
                elif float(action[i, carrier, 2]) > 0:
                    ends["regress: the carrier held it (lost sight, or a random drop)"] += 1
                else:
                    ends["regress: the carrier released it"] += 1
            elif out["truncated"][i]:
                ends["timeout"] += 1
    for k, v in sorted(ends.items()):
        print(f"{k:<72} {v:5d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
