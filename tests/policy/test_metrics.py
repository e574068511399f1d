"""Episode metrics (clare.policy.metrics) on hand-built episodes: when an episode ends, what
counts as a success, a milestone and a counter, and what the summary makes of them."""

from __future__ import annotations

import numpy as np

from clare.policy.metrics import EpisodeBatch, accepting_mask, full_task_success, summarize


def _b(*bits: int) -> np.ndarray:
    return np.array(bits, dtype=bool)


def _i(*counts: int) -> np.ndarray:
    return np.array(counts, dtype=np.int64)


def test_episode_ends_at_its_first_full_success_with_that_length():
    rec = EpisodeBatch(3, horizon=5)
    script = [_b(0, 0, 0), _b(0, 1, 0), _b(1, 0, 0), _b(1, 1, 0), _b(0, 0, 0)]
    for t, full in enumerate(script, start=1):
        rec.update(t, full, {}, {})
    assert rec.success.tolist() == [True, True, False]
    # env 1 succeeded at t=2 (its later success and failure do not count), env 0 at t=3
    assert rec.length.tolist() == [3, 2, 5]
    assert rec.ended.all() and rec.all_ended


def test_no_episode_ends_before_the_horizon_without_a_success():
    rec = EpisodeBatch(2, horizon=3)
    rec.update(1, _b(0, 1), {}, {})
    assert rec.ended.tolist() == [False, True] and not rec.all_ended
    rec.update(2, _b(0, 0), {}, {})
    assert not rec.all_ended
    rec.update(3, _b(0, 0), {}, {})
    assert rec.all_ended and rec.success.tolist() == [False, True]
    assert rec.length.tolist() == [3, 1]


def test_milestones_count_if_they_ever_held_before_the_episode_ended():
    rec = EpisodeBatch(3, horizon=4)
    rec.update(1, _b(0, 1, 0), {"m": _b(0, 0, 0)}, {})
    rec.update(2, _b(0, 0, 0), {"m": _b(1, 1, 0)}, {})  # env 1 had ended: not counted
    rec.update(3, _b(0, 0, 0), {"m": _b(0, 0, 0)}, {})  # held once, then no more: counted
    rec.update(4, _b(0, 0, 0), {"m": _b(0, 0, 1)}, {})  # on the last step: counted
    assert rec.milestones["m"].tolist() == [True, False, True]


def test_counters_sum_over_the_steps_before_the_episode_ended():
    rec = EpisodeBatch(2, horizon=4)
    rec.update(1, _b(0, 0), {}, {"c": _i(1, 2)})
    rec.update(2, _b(0, 1), {}, {"c": _i(3, 4)})  # env 1 ends here; this step counts
    rec.update(3, _b(0, 0), {}, {"c": _i(5, 100)})
    rec.update(4, _b(0, 0), {}, {"c": _i(0, 100)})
    assert rec.counts["c"].tolist() == [9, 6]


def test_continuing_episode_is_judged_at_the_horizon_only():
    rec = EpisodeBatch(3, horizon=3, continuing=True)
    rec.update(1, _b(1, 1, 0), {"m": _b(0, 1, 0)}, {"c": _i(1, 1, 1)})
    rec.update(2, _b(0, 1, 0), {}, {"c": _i(1, 1, 1)})
    assert not rec.ended.any() and not rec.success.any()
    rec.update(3, _b(0, 1, 1), {}, {"c": _i(1, 1, 1)})
    assert rec.success.tolist() == [False, True, True]
    assert rec.length.tolist() == [3, 3, 3] and rec.all_ended
    assert rec.counts["c"].tolist() == [3, 3, 3]
    assert rec.milestones["m"].tolist() == [False, True, False]


def _batch(n, horizon, successes, continuing=False, milestones=None, counts=None):
    """An EpisodeBatch whose env k succeeds at step successes[k] (None: never)."""
    rec = EpisodeBatch(n, horizon, continuing=continuing)
    for t in range(1, horizon + 1):
        full = np.array([s is not None and t >= s for s in successes], dtype=bool)
        rec.update(t, full, milestones or {}, counts or {})
    return rec


def test_summary_rates_lengths_and_counters_over_batches():
    a = _batch(3, 10, [2, None, 4], milestones={"m": _b(1, 0, 0)}, counts={"c": _i(1, 0, 2)})
    b = _batch(1, 10, [None], counts={"c": _i(1)})
    out = summarize([a, b])
    assert out["episodes"] == 4 and out["successes"] == 2
    assert out["success_rate"] == 0.5
    assert out["terminated"] == 2 and out["truncated"] == 2
    assert out["length_mean"] == (2 + 10 + 4 + 10) / 4
    assert out["length_median"] == 7.0
    assert out["length_success_median"] == 3.0
    # milestone "m" never appears in batch b: it counts as not reached there
    assert out["milestones"] == {"m": 0.25}
    # env 0 ends at t=2 (2 counts), env 2 at t=4 (8), env 1 runs 10 steps (0), b's env 10
    assert out["counters"] == {"c": {"mean": 5.0, "median": 5.0, "total": 20}}


def test_summary_of_a_continuing_scenario_terminates_nothing():
    out = summarize([_batch(2, 5, [1, None], continuing=True)])
    assert out["successes"] == 1 and out["terminated"] == 0 and out["truncated"] == 2
    assert out["length_success_median"] == 5.0


def test_summary_without_a_success_has_no_success_length():
    out = summarize([_batch(2, 3, [None, None])])
    assert out["success_rate"] == 0.0 and out["length_success_median"] is None
    assert out["length_median"] == 3.0


def test_summary_of_no_episodes_is_zero_not_nan():
    out = summarize([EpisodeBatch(0, 5)])
    assert out["episodes"] == 0 and out["successes"] == 0
    assert (out["success_rate"], out["length_mean"], out["length_median"]) == (0.0, 0.0, 0.0)
    assert out["length_success_median"] is None


def test_counter_a_batch_never_reported_counts_zero_there():
    a = _batch(2, 4, [None, None], counts={"c": _i(1, 2)})
    b = _batch(2, 4, [None, None])
    out = summarize([a, b])
    assert out["counters"] == {"c": {"mean": 3.0, "median": 2.0, "total": 12}}


# -- full-task success: the world's goal AND every robot accepting (the runner's definition) ----


def test_accepting_mask_marks_exactly_the_accepting_states_and_never_the_unknown_one():
    mask = accepting_mask(4, [1, 3])
    assert mask.dtype == bool and mask.tolist() == [False, True, False, True, False]
    assert not mask[-1]  # a tracker's unknown state, index -1
    assert accepting_mask(2, []).tolist() == [False, False, False]


def test_full_task_success_needs_the_world_goal_and_every_robot_accepting():
    accepting = accepting_mask(3, [2])
    world = _b(1, 1, 0, 1, 1)
    states = np.array([[2, 2], [2, 0], [2, 2], [0, 0], [2, -1]])
    # env 0: goal, both accept; env 1: one robot not accepting; env 2: no goal;
    # env 3: nobody accepting; env 4: one robot in the unknown state
    assert full_task_success(world, states, accepting).tolist() == [True, False, False, False,
                                                                    False]


def test_full_task_success_of_hand_built_episodes_gives_their_lengths():
    """Runner -> metrics on a hand-built 2-env, 2-robot episode: the success step is the first
    step where the goal holds while both robots accept, not when either holds alone."""
    accepting = accepting_mask(2, [1])
    world = [_b(1, 0), _b(0, 0), _b(1, 1), _b(1, 1)]
    states = [np.array([[0, 1], [1, 1]]), np.array([[1, 1], [1, 1]]),
              np.array([[1, 1], [1, 0]]), np.array([[1, 1], [1, 1]])]
    rec = EpisodeBatch(2, horizon=4)
    for t, (w, q) in enumerate(zip(world, states, strict=True), start=1):
        rec.update(t, full_task_success(w, q, accepting), {}, {})
    assert rec.success.tolist() == [True, True]
    assert rec.length.tolist() == [3, 4]


def test_full_task_success_of_a_0_1_goal_is_a_bool_mask_not_an_index():
    # a world whose goal comes as 0/1 integers: the result must stay a mask, because the batch
    # indexes lengths with it (an int array would index positions 0 and 1 instead)
    accepting = accepting_mask(1, [0])
    full = full_task_success(np.array([0, 1, 1]), np.zeros((3, 2), dtype=np.int64), accepting)
    assert full.dtype == bool and full.tolist() == [False, True, True]
    rec = EpisodeBatch(3, horizon=9)
    rec.update(4, full, {}, {})
    assert rec.length.tolist() == [9, 4, 4]
