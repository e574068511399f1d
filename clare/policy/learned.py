"""Running a trained policy in ``clare simulate`` (thesis 4.3): the learned skills controller.

:class:`LearnedPolicy` loads a ``clare train-policy`` directory (:mod:`clare.policy.checkpoint`)
and maps (observations (B, N, F), hidden states (B, N, H)) to deterministic actions: the
TanhNormal's location squashed, tanh(loc) in [-1, 1]^3, its grip as the scenario receives it
(:func:`~clare.policy.network.env_action`).

:class:`LearnedSkills` has the interface of :class:`~clare.policy.skills.OracleSkills`
(``act(states)``): each robot's h is the distilled tracker's current hidden state when the
runner tracks with the tracker, or the canonical hidden state of the robot's DFA state (the
policy directory stores that table) when it tracks with the exact DFA.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from clare.errors import SerializationError, SimulationError
from clare.policy.checkpoint import WEIGHTS, load_into, load_policy
from clare.policy.network import ActorNet, NetConfig, env_action


class LearnedPolicy:
    """A trained actor plus its metadata."""

    def __init__(self, actor: ActorNet, meta: dict, htab: list[torch.Tensor],
                 directory: Path) -> None:
        self.actor = actor.eval()
        self.meta = meta
        self.htab = htab
        self.directory = directory

    @classmethod
    def load(cls, directory: str | Path, device: str = "cpu") -> LearnedPolicy:
        directory = Path(directory)
        weights, meta = load_policy(directory)
        path = directory / WEIGHTS
        try:
            cfg = NetConfig.from_json(meta["net"])
        except (KeyError, TypeError) as err:
            raise SerializationError(f"{directory / 'policy.json'}: bad network config ({err})") \
                from None
        actor = ActorNet(cfg)
        load_into(actor, weights, "actor", path)
        n_tasks = len(meta.get("tasks", []))
        htab = []
        for k in range(n_tasks):
            t = weights.get(f"htab.{k}")
            if t is None or t.shape[-1] != cfg.h_dim:
                raise SerializationError(f"{path}: no hidden-state table for task {k}")
            htab.append(t.to(device))
        return cls(actor.to(device), meta, htab, directory)

    @property
    def config(self) -> NetConfig:
        return self.actor.cfg

    def task_index(self, automaton) -> int:
        from clare.automata.canonical import content_hash

        want = content_hash(automaton)
        for k, t in enumerate(self.meta.get("tasks", [])):
            if t.get("hash") == want:
                return k
        names = [t.get("name") for t in self.meta.get("tasks", [])]
        raise SimulationError(
            f"the policy in {self.directory} was not trained on task {automaton.name!r}",
            hint=f"it was trained on {names}")

    @torch.no_grad()
    def act(self, obs: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        loc, _scale = self.actor(obs, h)
        return env_action(torch.tanh(loc), self.actor.cfg)


class LearnedSkills:
    """The runner's controller backed by a :class:`LearnedPolicy` (module docstring)."""

    def __init__(self, policy: LearnedPolicy, scenario, automaton, layer) -> None:
        if policy.meta.get("scenario") != scenario.NAME:
            raise SimulationError(
                f"the policy in {policy.directory} was trained on scenario "
                f"{policy.meta.get('scenario')!r}, not {scenario.NAME!r}")
        self.policy = policy
        self.sc = scenario
        self.layer = layer
        self.task = policy.task_index(automaton)
        obs = scenario.observation(scenario.robots[0])
        if obs.shape[-1] != policy.config.obs_dim:
            raise SimulationError(
                f"the policy reads {policy.config.obs_dim}-d observations, scenario "
                f"{scenario.NAME!r} gives {obs.shape[-1]}-d")

    @property
    def sentence(self) -> bool:
        return self.policy.meta.get("env", {}).get("conditioning") == "sentence"

    def reset(self) -> None:
        """Nothing to reset (the policy is memoryless; h lives in the automaton layer)."""

    def act(self, states: np.ndarray) -> torch.Tensor:
        sc = self.sc
        q = torch.as_tensor(np.asarray(states), dtype=torch.long)
        b, n = q.shape
        obs = torch.stack([sc.observation(r) for r in sc.robots], dim=1)
        h = getattr(self.layer, "h", None)
        table = self.policy.htab[self.task]
        if self.sentence or h is None:  # a baseline reads the sentence, never the tracker
            h = table[q.clamp(min=0)]
        else:
            h = h.reshape(b, n, -1)
        dev = next(self.policy.actor.parameters()).device
        actions = self.policy.act(obs.to(dev), h.to(dev)).to(sc.world.device)
        return actions
