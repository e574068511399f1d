"""``clare train-policy --workers N``: collection in N Ray workers with TorchRL's ``RayCollector``.

Each worker builds its own :class:`~clare.policy.rl_env.SubtaskEnv` (wrapped by
:mod:`clare.policy.torchrl_env`) with ``envs / N`` worlds per task and its own seed
(:func:`worker_seed`), and a copy of the actor. ``RayCollector`` (``sync=True``,
``update_after_each_batch=True``) sends the learner's current actor weights before every batch;
each worker steps its worlds ``steps`` times and returns ``[its worlds, steps]``. The learner
gets them stacked ``[N, worlds / N, steps]``; :meth:`RayCollection.collect` flattens that into
``[worlds, steps]`` (worker 0's worlds first), copies the per-world dones into the group, and
drops the root-level per-world keys, which leaves the keys and shapes of the in-process
:meth:`clare.policy.ppo.Trainer.collect`. GAE and PPO run on the learner as without workers.

The split keeps an iteration's batch (frames, minibatches, Adam steps) the same as in-process:
only the worlds' seeds (and so the samples) differ. Workers collect on CPU.
"""

from __future__ import annotations

from contextlib import ExitStack
from typing import TYPE_CHECKING

from clare.errors import ClareError

if TYPE_CHECKING:
    from clare.policy.torchrl_env import EnvSpec

#: seeds of worker k's worlds: far from the run seed's own (SubtaskEnv adds 1000 per task)
SEED_STRIDE = 100_003
#: the per-world keys of the TorchRL env that the in-process batch does not have
_ROOT_KEYS = ("collector", "done", "terminated", "truncated", "success",
              ("next", "done"), ("next", "terminated"), ("next", "truncated"),
              ("next", "success"))


def worker_seed(seed: int, k: int) -> int:
    """The seed of worker ``k`` (0-based) of a run seeded ``seed``."""
    return seed + SEED_STRIDE * (k + 1)


def require_ray():
    from clare.ray_runtime import require_ray as _require

    return _require("clare train-policy --workers collects",
                    "without --workers the policy collects in this process")


class RayCollection:
    """N remote collectors for one training run; :meth:`collect` per iteration, then
    :meth:`close`. ``address``: a Ray cluster to join (else a local Ray with N CPUs; a Ray
    already initialised is used as it is)."""

    def __init__(self, specs: list[EnvSpec], actor, steps: int,
                 address: str | None = None) -> None:
        from torchrl.collectors import Collector
        from torchrl.collectors.distributed import RayCollector

        from clare.ray_runtime import session

        self.actor = actor
        self.steps = steps
        self.workers = len(specs)
        self._stack = ExitStack()
        self._stack.enter_context(session(require_ray(), address, self.workers))
        worlds = specs[0].env.n_envs * len(specs[0].automata)
        try:
            self.collector = RayCollector(
                list(specs), actor, frames_per_batch=self.workers * worlds * steps,
                total_frames=2 ** 62, collector_class=Collector, sync=True,
                update_after_each_batch=True,
                # the actor is no recurrent module: no InitTracker/primer transforms to add
                collector_kwargs={"auto_register_policy_transforms": False},
                remote_configs={"num_cpus": 1, "num_gpus": None, "memory": None})
        except BaseException:
            self._stack.close()
            raise
        self._stack.callback(self.collector.shutdown)
        self.collector.update_policy_weights_(actor)  # the sync iterator sends them again
        self._iter = iter(self.collector)

    def collect(self):
        """One batch from every worker -> ``(TensorDict [worlds, steps], segments ended,
        segments that succeeded)``, as :meth:`clare.policy.ppo.Trainer.collect`."""
        from clare.policy.torchrl_env import group_dones

        try:
            data = next(self._iter)  # [workers, worlds / workers, steps]
        except Exception as err:  # a worker's ClareError (the NaN guard) comes back wrapped
            cause = getattr(err, "cause", None)
            if isinstance(cause, ClareError):
                raise cause from None
            raise
        data = data.reshape(-1, data.shape[-1]).contiguous() if data.batch_dims == 3 else data
        ended = int(data["next", "done"].sum())
        succeeded = int(data["next", "success"].sum())
        group_dones(data)
        return data.exclude(*_ROOT_KEYS), ended, succeeded

    def close(self) -> None:
        self._stack.close()


__all__ = ["RayCollection", "require_ray", "worker_seed"]
