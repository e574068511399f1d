"""The sentence-conditioned GRU tracker h' = F(e, h | y) and its decoder D (thesis 4.2).

**Cell.** A GRU whose hidden size equals the embedding size d, so that h can be grounded (replaced
by a sub-task embedding g) and initialised from a sentence (h0 = E(w), thesis 4.5). The input of
the thesis cell is the concatenation [e || y]; since y is constant within an episode, its share of
the input projection is computed once per sequence,

    c   = W_y y + b_i                                  (3d,  once per sequence: ``context``)
    a_t = W_e x_t + c,    b_t = W_h h_t + b_h           (3d each, per step)
    r = sigma(a_r + b_r),   z = sigma(a_z + b_z),   n = tanh(a_n + r * b_n)
    h_{t+1} = (1 - z) * n + z * h_t

which is exactly ``torch.nn.GRUCell`` on [x_t || y] with W_i = [W_e | W_y]: a per-step cost of
one d x 3d product (W_h h) instead of two. The step input x_t is the family's event vector e_t with
one extra *start* bit, 0 on every event step.

**Start step.** Every rollout begins with one step on x = (0, ..., 0, 1): ``start(h0, c)``. It
reads h0 (0 for the automaton's initial state, or E(sub-task sentence)) together with the task
context and is trained not to transition, so the first decoded output already names the task and
the start state (the initial row of the thesis figures 4.8/4.9), and NL initialisation gets one
learned step to pull a raw sentence embedding onto the tracker's own trajectory.

With ``start_cell`` the start step has recurrent weights of its own, W_s in place of W_h (d x 3d
more parameters): the map from a sentence embedding h0 to the start state (thesis 4.5) is then
learned apart from the event dynamics, instead of through the W_h that must also carry every
transition. Without it the start step shares W_h, as in the thesis's single cell; that is
``ModelConfig``'s default, so models saved before the option load unchanged, while training
turns it on by default (:class:`clare.distill.train.TrainConfig`).

**Decoder.** D_theta: d -> ``decoder_hidden`` (ReLU) -> [task logits | state logits over the
family's union of state names] (thesis 4.1.3, u = [alpha || q]); deliberately one hidden layer.

Grounding and the auxiliary frozen-decoder pathway live in the training loop
(:mod:`clare.distill.train`), which calls :meth:`TrackerNet.unroll`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of a :class:`TrackerNet`. ``dim`` is both the embedding and the hidden size."""

    n_events: int
    dim: int
    n_tasks: int
    n_states: int
    decoder_hidden: int = 256
    start_cell: bool = False

    def to_dict(self) -> dict[str, int]:
        return asdict(self)


class TrackerNet(nn.Module):
    """The GRU F_theta with the task context folded into the input bias, and the decoder D."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        d = config.dim
        self.w_e = nn.Linear(config.n_events + 1, 3 * d, bias=False)
        self.w_y = nn.Linear(d, 3 * d)
        self.w_h = nn.Linear(d, 3 * d)
        self.decoder = nn.Sequential(
            nn.Linear(d, config.decoder_hidden),
            nn.ReLU(),
            nn.Linear(config.decoder_hidden, config.n_tasks + config.n_states),
        )
        bound = d**-0.5
        for p in (self.w_e.weight, self.w_y.weight, self.w_h.weight, self.w_y.bias, self.w_h.bias):
            nn.init.uniform_(p, -bound, bound)
        #: the start step's own recurrent weights (``start_cell``); None: it shares W_h.
        #: Drawn last, so every other initial weight is the shared-W_h model's.
        self.w_s: nn.Linear | None = None
        if config.start_cell:
            self.w_s = nn.Linear(d, 3 * d)
            for p in (self.w_s.weight, self.w_s.bias):
                nn.init.uniform_(p, -bound, bound)

    @property
    def dim(self) -> int:
        return self.config.dim

    def context(self, y: torch.Tensor) -> torch.Tensor:
        """c = W_y y + b_i, ``[B, 3d]`` from task embeddings ``[B, d]`` (once per sequence)."""
        return self.w_y(y)

    def cell(self, a: torch.Tensor, h: torch.Tensor, w_h: nn.Linear | None = None) -> torch.Tensor:
        """One GRU update given the input pre-activation a = W_e x + c (recurrent weights
        ``w_h``, by default W_h)."""
        b = (self.w_h if w_h is None else w_h)(h)
        a_r, a_z, a_n = a.chunk(3, dim=-1)
        b_r, b_z, b_n = b.chunk(3, dim=-1)
        r = torch.sigmoid(a_r + b_r)
        z = torch.sigmoid(a_z + b_z)
        n = torch.tanh(a_n + r * b_n)
        return n + z * (h - n)

    def start(self, h0: torch.Tensor, ctx: torch.Tensor) -> torch.Tensor:
        """The start step: x = start bit only, recurrent weights W_s or W_h (module docstring)."""
        a = ctx + self.w_e.weight[:, -1]
        return self.cell(a.expand(h0.shape[0], -1), h0, self.w_s)

    def step(self, h: torch.Tensor, events: torch.Tensor, ctx: torch.Tensor) -> torch.Tensor:
        """One event step; ``events`` ``[B, n_events]`` (bool or float), ``ctx`` ``[B|1, 3d]``."""
        a = events.to(h.dtype) @ self.w_e.weight[:, :-1].T + ctx
        return self.cell(a, h)

    def decode(self, h: torch.Tensor) -> torch.Tensor:
        """Logits ``[..., n_tasks + n_states]``."""
        return self.decoder(h)

    def unroll(
        self,
        y: torch.Tensor,
        h0: torch.Tensor,
        events: torch.Tensor,
        ground: torch.Tensor | None = None,
        g: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Start step then T event steps: hidden states ``[B, T+1, d]`` and logits.

        Latent grounding (thesis 4.2): where ``ground[B, T]`` is true, h_t (the state before
        event t) is replaced by ``g[B, T, d]`` (the embedding of sub-task q_t) before the
        step is taken. The start step's input h0 is the caller's business (0 or E(w)).
        """
        ctx = self.context(y)
        a_all = events.to(y.dtype) @ self.w_e.weight[:, :-1].T + ctx[:, None, :]
        h = self.start(h0, ctx)
        hs = [h]
        for t in range(events.shape[1]):
            if ground is not None and g is not None:
                h = torch.where(ground[:, t, None], g[:, t], h)
            h = self.cell(a_all[:, t], h)
            hs.append(h)
        hidden = torch.stack(hs, dim=1)
        return hidden, self.decode(hidden)
