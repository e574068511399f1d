"""A tiny, untrained model directory written the way ``clare distill`` writes one (hashing
encoder, random weights), for tests of reading, damaging and stepping model files in
milliseconds."""

from __future__ import annotations

from pathlib import Path

import torch

from clare.distill.checkpoint import describe_family, save_model
from clare.distill.model import ModelConfig, TrackerNet

DIM = 16
HIDDEN = 8


def make_model(directory: Path, automata: list, seed: int = 0) -> Path:
    """Write ``directory/model.{safetensors,json}`` for ``automata`` (a family)."""
    events = list(dict.fromkeys(e for a in automata for e in a.events))
    states = list(dict.fromkeys(s.name for a in automata for s in a.states))
    tasks = [a.name for a in automata]
    config = ModelConfig(n_events=len(events), dim=DIM, n_tasks=len(tasks),
                         n_states=len(states), decoder_hidden=HIDDEN)
    torch.manual_seed(seed)
    net = TrackerNet(config)
    meta = {
        "encoder": {"id": f"hash-{DIM}", "dim": DIM},
        "family": {"events": events, "states": states, "tasks": tasks},
        "automata": describe_family(automata, [None] * len(automata)),
        "model": config.to_dict(),
        "train": {"loss": "bce"},
    }
    save_model(Path(directory), net.state_dict(), meta)
    return Path(directory)
