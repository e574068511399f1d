"""The learned policy's action distribution with the release as its own decision
(``NetConfig.grip = "bernoulli"``).

The action is (force x, force y, grip): the force from a 2-d TanhNormal over [-1, 1]^2 as
before, the grip from a Bernoulli whose logit is the head's third location output, sent as +1
(hold) or -1 (let go). The two parts are independent given the observation, so

    log pi(a) = log TanhNormal(f | loc_f, scale_f) + log Bernoulli(hold | sigmoid(loc_g))
    H(pi)     = H(TanhNormal) + H(Bernoulli).

Why (docs/benchmarks.md, *the release as its own decision*): with the grip as a third
TanhNormal dimension (``grip="sign"``), PPO's entropy bonus widens the grip's scale exactly as
it widens the forces', and every widening is a release leak: a released flag off the switch
resets and the segment is lost. Here the release has its own distribution, whose entropy at a
small P(release) is small and whose gradient is small (dH/dlogit = -logit p (1 - p)), so
holding on stays the default while letting go is still sampled (``NetConfig.release_p`` at
the start).

The TanhNormal's entropy has no closed form; :meth:`ForceAndGrip.entropy` estimates it the
way TorchRL's ``ClipPPOLoss`` does for a bare TanhNormal (one reparameterised sample,
``-log_prob``) and adds the Bernoulli's exact entropy. The deterministic action is
(tanh(loc_f), +1 where loc_g > 0 else -1): the TanhNormal's ``deterministic_sample`` and the
Bernoulli's mode, so ``tanh(loc)`` thresholded at 0 (:func:`clare.policy.network.env_action`,
what ``clare simulate`` and the exported graph run) is the same action. A NaN logit samples a
NaN grip, so the NaN guard before the simulator sees it.
"""

from __future__ import annotations

import torch
from torch import distributions as D

GRIP = 2  # the grip's index in the action (force x, force y, grip)


class ForceAndGrip(D.Distribution):
    """TanhNormal force x Bernoulli grip over actions (..., 3); ``loc`` and ``scale`` (..., 3)
    as the actor head writes them (``scale[..., 2]`` is not used)."""

    has_rsample = False  # the grip is discrete: TorchRL samples with ``sample``
    arg_constraints: dict = {}

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, low: float = -1.0,
                 high: float = 1.0) -> None:
        from torchrl.modules import TanhNormal

        if loc.shape[-1] != 3:
            raise ValueError(f"ForceAndGrip needs a 3-d action, got {loc.shape[-1]}")
        self.loc = loc
        self.force = TanhNormal(loc[..., :GRIP], scale[..., :GRIP], low=low, high=high)
        self.logit = loc[..., GRIP]
        self.grip = D.Bernoulli(logits=self.logit, validate_args=False)
        super().__init__(batch_shape=loc.shape[:-1], event_shape=loc.shape[-1:],
                         validate_args=False)

    def _join(self, force: torch.Tensor, hold: torch.Tensor) -> torch.Tensor:
        return torch.cat([force, (2.0 * hold - 1.0).unsqueeze(-1).to(force.dtype)], -1)

    def sample(self, sample_shape=torch.Size()) -> torch.Tensor:  # noqa: B008 (torch's API)
        with torch.no_grad():
            # rsample, as TorchRL draws a bare TanhNormal: loc + scale eps stays NaN on a NaN
            # scale, where Normal.sample raises (the NaN guard must see it)
            force = self.force.rsample(sample_shape)
            shape = torch.Size(sample_shape) + self.logit.shape
            u = torch.rand(shape, dtype=self.logit.dtype, device=self.logit.device)
            p = torch.sigmoid(self.logit).expand(shape)
            hold = torch.where(torch.isnan(p), p, (u < p).to(p.dtype))  # NaN stays NaN
            return self._join(force, hold)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        """The sum of the force's TanhNormal and the grip's Bernoulli log-probabilities; a
        grip value > 0 is "hold"."""
        hold = (value[..., GRIP] > 0).to(self.logit.dtype)
        return self.force.log_prob(value[..., :GRIP]) + self.grip.log_prob(hold)

    def entropy(self) -> torch.Tensor:
        """One-sample estimate of the force's entropy (what ``ClipPPOLoss`` uses for a bare
        TanhNormal) plus the grip's exact Bernoulli entropy."""
        f = self.force.rsample()
        return -self.force.log_prob(f) + self.grip.entropy()

    @property
    def release_probability(self) -> torch.Tensor:
        """P(grip = let go), (...,)."""
        return torch.sigmoid(-self.logit)

    @property
    def deterministic_sample(self) -> torch.Tensor:
        """(tanh(loc_f), the grip's mode as +-1); a NaN logit gives a NaN grip."""
        hold = torch.where(torch.isnan(self.logit), self.logit,
                           (self.logit > 0).to(self.logit.dtype))
        return self._join(self.force.deterministic_sample, hold)

    @property
    def mode(self) -> torch.Tensor:
        return self.deterministic_sample


__all__ = ["ForceAndGrip", "GRIP"]
