"""The PPO loss of one rollout, for tests that check that training lowers it."""

from __future__ import annotations

import torch


def rollout_loss(trainer):
    """Collect one rollout of ``trainer`` (a :class:`clare.policy.ppo.Trainer`), estimate its
    advantages once, and return a function that evaluates the total PPO loss (objective,
    critic, entropy) of that fixed batch under the current weights."""
    data, _, _ = trainer.collect()
    with torch.no_grad():
        trainer.loss.value_estimator(data, params=trainer.loss.critic_network_params,
                                     target_params=trainer.loss.target_critic_network_params)
    flat = data.reshape(-1)

    def total() -> torch.Tensor:
        p = trainer.loss(flat)
        return p["loss_objective"] + p["loss_critic"] + p["loss_entropy"]

    return total


def descend(trainer, total, steps: int = 30) -> None:
    """``steps`` optimiser steps of ``trainer`` on ``total``."""
    for _ in range(steps):
        trainer.opt.zero_grad()
        total().backward()
        trainer.opt.step()
