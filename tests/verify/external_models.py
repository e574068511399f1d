"""Recurrent models clare did not train, as a user brings them: a plain ``nn.GRUCell`` and a
linear decoder, trained on flag_return by a script of their own (here, in seconds), in three
versions: ``good``; ``short`` (only walks of <= 4 steps: it drifts on long dwells); ``missing``
(never saw ``flag_dropped`` right after ``found_flag``). Each is the raw ``nn.Module`` with the
API clare checks (``initial_hidden(batch)``, ``step_hidden``, ``decode``), no sentence input."""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import nn

from clare.automata.automaton import Automaton

EVENTS = ("found_flag", "spotted_enemy", "on_base", "flag_dropped")
FOUND, ENEMY, BASE, DROPPED = range(4)


class FlagRNN(nn.Module):
    """GRUCell(4 -> hidden) + Linear(hidden -> 3 states)."""

    def __init__(self, hidden: int = 16) -> None:
        super().__init__()
        self.cell = nn.GRUCell(len(EVENTS), hidden)
        self.head = nn.Linear(hidden, 3)

    def initial_hidden(self, batch: int) -> torch.Tensor:
        return torch.zeros(batch, self.cell.hidden_size)

    def step_hidden(self, h: torch.Tensor, events: torch.Tensor) -> torch.Tensor:
        return self.cell(events.float(), h)

    def decode(self, h: torch.Tensor) -> torch.Tensor:
        return self.head(h).argmax(dim=1)

    def forward(self, x: torch.Tensor, noise: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
        """Logits and hidden states at every step of x [B, T, 4] (h perturbed by ``noise``)."""
        h = self.initial_hidden(x.shape[0])
        hs = []
        for t in range(x.shape[1]):
            h = self.step_hidden(h, x[:, t])
            if noise:
                h = h + noise * torch.randn_like(h)
            hs.append(h)
        hs = torch.stack(hs, 1)
        return self.head(hs), hs


def label(x: np.ndarray) -> np.ndarray:
    """flag_return's state (0 explore, 1 navigate_home, 2 idle_at_base) after every step."""
    q = np.zeros(x.shape[0], dtype=np.int64)
    out = np.zeros(x.shape[:2], dtype=np.int64)
    for t in range(x.shape[1]):
        e = x[:, t]
        q = np.where(q == 0, np.where(e[:, FOUND], 1, 0),
                     np.where(q == 1, np.where(e[:, BASE], 2, np.where(e[:, DROPPED], 0, 1)), 2))
        out[:, t] = q
    return out


def walks(rng: np.random.Generator, n: int, length: int, variant: str) -> np.ndarray:
    """n event words of ``length`` steps: coverage walks of flag_return (every transition early,
    event values uniform), half of them in runs of one vector (mean 8 steps: a robot's dwells);
    ``missing`` never has flag_dropped right after found_flag."""
    from clare.verify.pair import Pair
    from clare.verify.sul import DFASUL
    from clare.verify.walks import WalkSampler

    a = flag_return()
    sampler = WalkSampler(Pair(a, DFASUL(a)))
    half = n // 2
    x = np.concatenate([
        sampler.sample(n - half, length, rng, a.initial, min_length=length)[0],
        sampler.sample(half, length, rng, a.initial, min_length=length, run_mean=8.0)[0],
    ])
    if variant == "missing":
        after = np.zeros_like(x[:, :, DROPPED])
        after[:, 1:] = x[:, :-1, FOUND]
        x[:, :, DROPPED] &= ~after
    return x


def train(variant: str = "good", hidden: int = 32, steps: int = 600, seed: int = 0) -> FlagRNN:
    """Adam (lr 0.01) on cross-entropy at every step of batches of 64 walks; ``short``: walks of
    1..4 steps, else 8..40 steps."""
    from clare.threads import torch_threads

    with torch_threads(1):  # tiny ops: a thread pool only spins on a busy machine
        return _train(variant, hidden, steps, seed)


def _train(variant: str, hidden: int, steps: int, seed: int) -> FlagRNN:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = FlagRNN(hidden)
    opt = torch.optim.Adam(model.parameters(), lr=0.01)
    for _ in range(steps):
        length = int(rng.integers(1, 5)) if variant == "short" else int(rng.integers(8, 41))
        x = walks(rng, 64, length, variant)
        y = torch.as_tensor(label(x))
        logits, _ = model(torch.as_tensor(x, dtype=torch.float32))
        loss = nn.functional.cross_entropy(logits.reshape(-1, 3), y.reshape(-1))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval()


def flag_return() -> Automaton:
    from pathlib import Path

    from clare.dsl import load_task

    return load_task(Path(__file__).parents[2] / "examples" / "tasks" / "flag_return.clare")


# factories for `clare verify --model external_models:NAME` (trained once per process)
@functools.cache
def good() -> FlagRNN:
    return train("good")


@functools.cache
def short() -> FlagRNN:
    return train("short", steps=300)


@functools.cache
def missing() -> FlagRNN:
    return train("missing", steps=400)


class OffManifold:
    """flag_return's exact emulator with NL initialisation, except that the sentences it was
    never given (not a state's description) land h0 off the trained manifold: the one-hot of the
    right state plus 0.6 on each other state. It decodes the right state at step 0, and leaves
    it on the next event that any of those other states would take (from idle_at_base, the
    absorbing state, on found_flag)."""

    takes_sentences = True

    def __init__(self) -> None:
        from clare.verify.emulator import DFAEmulator

        self.a = flag_return()
        self.emulator = DFAEmulator(self.a)
        self.grounded = {s.description: i for i, s in enumerate(self.a.states)}
        self.unseen = {text: i for i, s in enumerate(self.a.states) for text in s.paraphrases}

    def initial_hidden(self, batch: int, sentence: str | None = None) -> torch.Tensor:
        if sentence is None or sentence in self.grounded:
            return self.emulator.initial_hidden(batch, sentence)
        h = torch.full((batch, self.a.num_states), 0.6)
        h[:, self.unseen[sentence]] = 1.0
        return h

    def step_hidden(self, h: torch.Tensor, events: torch.Tensor) -> torch.Tensor:
        return self.emulator.step_hidden(h, events)

    def decode(self, h: torch.Tensor) -> torch.Tensor:
        return self.emulator.decode(h)


def off_manifold() -> OffManifold:
    return OffManifold()
