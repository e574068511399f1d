"""The learned decentralised policy pi(a_i | z_i, h_i) and its critic (thesis 4.3, 4.7).

Actor, per robot i:

1. a per-robot MLP encoder of the observation, e_i = f(o_i);
2. a graph attention layer over the robots' proximity graph, z_i = GATv2(e)_i (torch_geometric
   ``GATv2Conv``); edges j -> i where ``|p_i - p_j| <= radius`` (``torch.cdist`` of the
   positions ``o[..., :2]``, self-loops included), built per batch (no torch-cluster);
3. concatenated with the tracker's hidden state h_i, *detached* (nothing trains the tracker);
4. an MLP head to the location and scale of a TanhNormal over (force x, force y, grip) in
   [-1, 1]^3.

The grip (``NetConfig.grip``). The scenarios' rule is three-zone (grip > 0.5 picks up or keeps
holding, < -0.5 releases, between keeps the state; :mod:`clare.policy.scenarios.base`), and any
release away from the drop zone resets the flag. A TanhNormal whose grip location starts at 0
(scale 0.69) samples grip > 0.5 in 21% of steps and < -0.5 in another 21%, so a carried flag
survives a 25-step carry with probability 0.79^25 = 0.3%: every exploratory carry ends in a drop
and its regress penalty, and the policy learns to stay out of the pick-up zone (after 516k
frames the deterministic grip sat at 0.19-0.49 and no flag was ever delivered). With
``grip="sign"`` (default) the policy's grip is a *hold* intent thresholded at 0 and sent to the
scenario as +1 / -1 (:func:`env_action`), and the grip location's bias starts at ``grip_bias``
(1.5: P(release) = 1.5% a step at the initial scale), so a robot holds what it touches until
it learns where to let go. ``grip="box"``: the raw value (checkpoints written before this).
``grip="bernoulli"``: the release is its own decision (:mod:`clare.policy.grip_head`): the
grip's location is the logit of a Bernoulli "hold" (sampled +1 / -1), the force a 2-d
TanhNormal, and PPO's entropy bonus on the grip is the Bernoulli's, small at a small
P(release), instead of a TanhNormal scale whose every widening leaks releases. Its grip row of
the head's last layer starts at weight 0 and bias log((1 - p) / p), p = ``release_p``, so a
fresh actor lets go with probability p everywhere. The deterministic action (``tanh(loc)``
thresholded at 0 by :func:`env_action`) is the Bernoulli's mode; ``scale[..., 2]`` is unused.

The map head (``NetConfig.window`` > 0; the exploration policy of thesis 3.4): the last
``C window^2`` observation features are the robot's local C-channel map window u_i (the
``explore`` scenario puts it there; ``C = map_channels``: visited and seen, and with a decoded
prompt D_phi's ROI grid), encoded by :class:`MapHead` (one 3x3 convolution, flatten,
a linear projection: equations 3.10-3.12) into c_i; the encoder of step 1 then reads
x_i = [c_i || o_i] (o_i the other local observations), so the GAT, the concatenation with h
(here the sentence embedding g, or D_phi's reading of it) and the head are the same modules
as the sub-task policy's.
The critic reads the raw observation (window flattened) as before.

Critic: centralised (MAPPO: every robot's value reads all robots' observations and h) or
decentralised (IPPO: its own only). Both are TorchRL TensorDict modules over the group
``robot``: keys ``("robot", "observation")``, ``("robot", "h")`` -> ``("robot", "loc")``,
``("robot", "scale")`` (actor) and ``("robot", "state_value")`` (critic).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

from clare.errors import SimulationError
from clare.policy import scale

GROUP = "robot"


#: the grip's modes (NetConfig.grip, module docstring)
GRIPS = ("sign", "box", "bernoulli")


@dataclass(frozen=True)
class NetConfig:
    """Network sizes (shrink for tests)."""

    obs_dim: int
    h_dim: int = 384
    action_dim: int = 3
    hidden: int = 128
    heads: int = 2
    radius: float = 0.5
    gnn: bool = True
    critic: str = "mappo"  # "mappo" centralised | "ippo" decentralised
    critic_hidden: int = 256
    n_robots: int = 3
    min_scale: float = 1e-3
    #: the TanhNormal's largest scale (pre-tanh): min + (max - min) sigmoid(raw + shift), equal
    #: to the old softplus(raw) + min at raw = 0; None: unbounded softplus (checkpoints before)
    max_scale: float | None = 1.0
    grip: str = "sign"  # "sign": hold intent thresholded at 0 (module docstring) | "box": raw
    grip_bias: float = 1.5  # initial location of the grip dimension ("sign" only)
    #: the initial P(release) per step of the ``grip="bernoulli"`` head (module docstring)
    release_p: float = 0.015
    #: the side L of the local map window at the observation's end (0: no map head)
    window: int = 0
    #: the window's channels: 2 (visited, seen) or 3 with the decoded prompt's ROI grid
    #: (:attr:`clare.policy.explore_env.ExploreEnvConfig.map_channels`)
    map_channels: int = 2
    conv: int = 8  # N_conv of equation 3.10
    map_dim: int = 32  # d_h of equation 3.12

    def __post_init__(self) -> None:
        if self.critic not in ("mappo", "ippo"):
            raise SimulationError(f"critic must be 'mappo' or 'ippo', got {self.critic!r}")
        if self.grip not in GRIPS:
            raise SimulationError(f"grip must be one of {', '.join(GRIPS)}, got {self.grip!r}")
        if self.grip == "bernoulli" and self.action_dim != 3:
            raise SimulationError(f"grip 'bernoulli' needs a 3-d action (force, grip), got "
                                  f"action_dim {self.action_dim}")
        if not 0.0 < self.release_p < 1.0:
            raise SimulationError(f"release_p must be in (0, 1), got {self.release_p}")
        if self.hidden % self.heads:
            raise SimulationError(f"hidden ({self.hidden}) must divide by heads ({self.heads})")
        if self.max_scale is not None and self.max_scale - self.min_scale <= scale.INITIAL:
            raise SimulationError(f"max_scale ({self.max_scale}) must exceed min_scale + log 2, "
                                  "the initial scale")
        if self.map_channels < 1:
            raise SimulationError(f"map_channels must be >= 1, got {self.map_channels}")
        if self.window < 0 or (self.window and self.obs_dim <= self.map_features):
            raise SimulationError(f"a {self.window}x{self.window} {self.map_channels}-channel "
                                  f"map window does not fit a {self.obs_dim}-d observation")

    @property
    def map_features(self) -> int:
        """Observation features that are the map window (C L^2; 0 without a map head)."""
        return self.map_channels * self.window ** 2

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, stored: dict) -> NetConfig:
        """The config a checkpoint's ``net`` record names. A field added after checkpoints were
        first written and missing from ``stored`` takes the value those checkpoints meant
        (:data:`LEGACY`), not today's default; any other missing field takes its default
        (``map_channels``: 2, what every checkpoint before it had). Raises ``TypeError`` on
        an unknown field."""
        return cls(**{**LEGACY, **stored})


#: Fields whose meaning for a checkpoint written before they existed differs from today's
#: default: such a checkpoint sent the raw grip and had an unbounded scale.
LEGACY: dict = {"grip": "box", "max_scale": None}


def action_scale(raw: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """The TanhNormal's scale from the head's raw output (:mod:`clare.policy.scale`):
    min + (max - min) sigmoid(raw + shift), or softplus(raw) + min where ``max_scale`` is None."""
    if cfg.max_scale is None:
        return nn.functional.softplus(raw) + cfg.min_scale
    lo, hi = cfg.min_scale, cfg.max_scale
    return lo + (hi - lo) * torch.sigmoid(raw + scale.shift(lo, hi))


def radius_graph(pos: torch.Tensor, radius: float) -> torch.Tensor:
    """Edge index [2, E] over the flattened (M * N) robots of (M, N, 2) positions: j -> i for
    every pair within ``radius`` in the same environment, self-loops included."""
    m, n, _ = pos.shape
    adj = torch.cdist(pos, pos) <= radius
    adj = adj | torch.eye(n, dtype=torch.bool, device=pos.device)
    env, i, j = adj.nonzero(as_tuple=True)
    return torch.stack([env * n + j, env * n + i])


def env_action(action: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """The command the scenario receives for a policy action (..., 3) in [-1, 1]: with
    ``grip="sign"`` the grip becomes +1 (grip / hold) where it is > 0, else -1 (release);
    the force is unchanged (``grip="bernoulli"`` the same: its sampled grip is already +-1,
    its deterministic tanh(logit) > 0 is the Bernoulli's mode). Log-probabilities stay those
    of the sampled ``action``."""
    if cfg.grip == "box" or action.shape[-1] < 3:
        return action
    grip = torch.where(action[..., 2:3] > 0, 1.0, -1.0).to(action.dtype)
    return torch.cat([action[..., :2], grip, action[..., 3:]], dim=-1)


def release_probability(loc: torch.Tensor, scale: torch.Tensor, cfg: NetConfig) -> torch.Tensor:
    """P(the stochastic policy lets go this step), (..., N), from the head's (loc, scale):
    sigmoid(-logit) for ``grip="bernoulli"``, else the grip's TanhNormal sample below 0,
    Phi(-loc / scale) (with ``grip="box"`` that is below 0, not the scenario's -0.5)."""
    if cfg.grip == "bernoulli":
        return torch.sigmoid(-loc[..., 2])
    normal = torch.distributions.Normal(0.0, 1.0)
    return normal.cdf(-loc[..., 2] / scale[..., 2])


def _mlp(sizes: list[int], act=nn.Tanh) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(a, b), act()]
    return nn.Sequential(*layers[:-1])


class MapHead(nn.Module):
    """The CNN head of thesis 3.4.2: (..., C L^2) flattened ``channels``-channel windows ->
    (..., d_h), by W = Conv3x3(u) (N_conv x L x L, padding 1), w = Flatten(W),
    c = W_lin w + b_lin (equations 3.10-3.12)."""

    def __init__(self, window: int, conv: int, out: int, channels: int) -> None:
        super().__init__()
        self.window = window
        self.channels = channels
        self.conv = nn.Conv2d(channels, conv, kernel_size=3, padding=1)
        self.lin = nn.Linear(conv * window * window, out)

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        lead = u.shape[:-1]
        x = u.reshape(-1, self.channels, self.window, self.window)
        w = self.conv(x).flatten(1)
        return self.lin(w).reshape(*lead, -1)


class ActorNet(nn.Module):
    """(obs (..., N, F), h (..., N, H)) -> (loc, scale), each (..., N, action_dim)."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        from torch_geometric.nn import GATv2Conv

        self.cfg = cfg
        d = cfg.hidden
        self.map = MapHead(cfg.window, cfg.conv, cfg.map_dim, cfg.map_channels) \
            if cfg.window else None
        enc_in = cfg.obs_dim - cfg.map_features + (cfg.map_dim if cfg.window else 0)
        self.encoder = _mlp([enc_in, d, d])
        self.gnn = GATv2Conv(d, d // cfg.heads, heads=cfg.heads, add_self_loops=False) \
            if cfg.gnn else None
        head_in = d + (d if cfg.gnn else 0) + cfg.h_dim
        self.head = _mlp([head_in, d, d, 2 * cfg.action_dim])
        if cfg.grip == "sign" and cfg.action_dim >= 3:
            with torch.no_grad():
                self.head[-1].bias[2] = cfg.grip_bias
        elif cfg.grip == "bernoulli":
            with torch.no_grad():
                self.head[-1].weight[2] = 0.0
                self.head[-1].bias[2] = math.log((1.0 - cfg.release_p) / cfg.release_p)

    def forward(self, obs: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        lead = obs.shape[:-2]
        n = obs.shape[-2]
        x = obs.reshape(-1, n, obs.shape[-1])
        feats = x
        if self.map is not None:  # x_i = [c_i || o_i] (thesis 3.4.3)
            k = self.cfg.map_features
            feats = torch.cat([self.map(x[..., -k:]), x[..., :-k]], -1)
        e = torch.tanh(self.encoder(feats))
        parts = [e]
        if self.gnn is not None:
            edges = radius_graph(x[..., :2], self.cfg.radius)
            z = self.gnn(e.reshape(-1, e.shape[-1]), edges).reshape(e.shape)
            parts.append(torch.tanh(z))
        parts.append(h.reshape(-1, n, h.shape[-1]).detach())
        out = self.head(torch.cat(parts, -1))
        loc, raw = out.chunk(2, -1)
        scale = action_scale(raw, self.cfg)
        return loc.reshape(*lead, n, -1), scale.reshape(*lead, n, -1)


class CriticNet(nn.Module):
    """(obs, h) -> value (..., N, 1); centralised (MAPPO) or per robot (IPPO)."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        per = cfg.obs_dim + cfg.h_dim
        d = cfg.critic_hidden
        if cfg.critic == "mappo":
            self.net = _mlp([per * cfg.n_robots, d, d, cfg.n_robots])
        else:
            self.net = _mlp([per, d, d, 1])

    def forward(self, obs: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, h], -1)
        if self.cfg.critic == "mappo":
            lead = x.shape[:-2]
            v = self.net(x.reshape(*lead, -1))
            return v[..., None]
        return self.net(x)


def build(cfg: NetConfig):
    """(actor, critic) as TorchRL modules: a ``ProbabilisticActor`` with a TanhNormal over the
    action box [-1, 1]^3 (``grip="bernoulli"``: :class:`~clare.policy.grip_head.ForceAndGrip`,
    a 2-d TanhNormal force and a Bernoulli grip; log-probabilities at
    ``("robot", "action_log_prob")``) and a ``TensorDictModule`` critic."""
    from tensordict.nn import TensorDictModule
    from torchrl.modules import ProbabilisticActor, TanhNormal

    from clare.policy.grip_head import ForceAndGrip

    obs, h = (GROUP, "observation"), (GROUP, "h")
    actor_td = TensorDictModule(ActorNet(cfg), in_keys=[obs, h],
                                out_keys=[(GROUP, "loc"), (GROUP, "scale")])
    actor = ProbabilisticActor(
        actor_td,
        in_keys=[(GROUP, "loc"), (GROUP, "scale")],
        out_keys=[(GROUP, "action")],
        distribution_class=ForceAndGrip if cfg.grip == "bernoulli" else TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
        log_prob_key=(GROUP, "action_log_prob"),
    )
    critic = TensorDictModule(CriticNet(cfg), in_keys=[obs, h],
                              out_keys=[(GROUP, "state_value")])
    return actor, critic
