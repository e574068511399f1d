import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.automata import hopcroft
from clare.automata.minimize import minimize, minimize_table, partition
from clare.automata.minimize_fast import Tuning
from clare.automata.minimize_fast import partition as fast_partition
from clare.automata.strategies import automata, words
from clare.automata.table import Table, lower

from .helpers import distinguishable, output, reachable, run

OBSERVE = st.sampled_from(("labels", "acceptance"))


@settings(max_examples=60, deadline=None)
@given(automata(), st.lists(words(), min_size=1, max_size=5), OBSERVE)
def test_minimize_preserves_traces(a, ws, observe):
    m = minimize(a, observe)
    for w in ws:
        ta = [output(a, q, observe) for q in run(a, w)]
        tm = [output(m, q, observe) for q in run(m, w)]
        assert ta == tm


@settings(max_examples=60, deadline=None)
@given(automata(), OBSERVE)
def test_minimize_is_idempotent(a, observe):
    m = minimize(a, observe)
    assert minimize(m, observe) == m


@settings(max_examples=60, deadline=None)
@given(automata(max_states=5), OBSERVE)
def test_minimize_leaves_no_equivalent_states(a, observe):
    m = minimize(a, observe)
    diff = distinguishable(m, observe)
    for p, q in itertools.combinations(range(m.num_states), 2):
        assert (p, q) in diff, f"states {p} and {q} of the minimal automaton are equivalent"
    # And it is no smaller than the number of classes of a's reachable states.
    diff_a = distinguishable(a, observe)
    reach = reachable(a)
    classes = []
    for q in reach:
        if not any((q, r) not in diff_a for r in classes):
            classes.append(q)
    assert m.num_states == len(classes)


@settings(max_examples=60, deadline=None)
@given(automata(), OBSERVE)
def test_minimize_keeps_names_of_smallest_representatives(a, observe):
    m = minimize(a, observe)
    names = [s.name for s in a.states]
    kept = [names.index(s.name) for s in m.states]
    assert kept == sorted(kept)
    assert m.events == a.events and m.task == a.task


@st.composite
def tables(draw, max_states=40, max_symbols=4, max_outputs=3):
    n = draw(st.integers(1, max_states))
    k = draw(st.integers(1, max_symbols))
    delta = draw(st.lists(st.lists(st.integers(0, n - 1), min_size=k, max_size=k),
                          min_size=n, max_size=n))
    outputs = draw(st.lists(st.integers(0, max_outputs - 1), min_size=n, max_size=n))
    return Table(np.array(delta), draw(st.integers(0, n - 1)), np.array(outputs))


def _moore_classes(t: Table) -> np.ndarray:
    """Reference: Moore's iterated refinement (1956), plain Python."""
    n, k = t.delta.shape
    cls = [int(o) for o in t.outputs]
    while True:
        sig = {}
        new = [sig.setdefault((cls[q],) + tuple(cls[int(t.delta[q, a])] for a in range(k)),
                              len(sig)) for q in range(n)]
        if len(set(new)) == len(set(cls)):
            return np.array(new)
        cls = new


def _same_partition(x: np.ndarray, y: np.ndarray) -> bool:
    pairs = set(zip(x.tolist(), y.tolist(), strict=True))
    return len(pairs) == len(set(x.tolist())) == len(set(y.tolist()))


@settings(max_examples=50, deadline=None)
@given(tables(), st.sampled_from((0.0, 0.25, float("inf"))))
def test_partition_agrees_with_moore(t, dense_fraction):
    block = fast_partition(t, Tuning(dense_fraction=dense_fraction))
    assert _same_partition(block, _moore_classes(t))
    assert block.tolist() == hopcroft.partition(t).tolist()
    # Blocks are numbered by smallest member.
    firsts = [int(np.flatnonzero(block == b)[0]) for b in range(int(block.max()) + 1)]
    assert firsts == sorted(firsts)


@settings(max_examples=50, deadline=None)
@given(tables())
def test_minimize_table_drops_unreachable_states(t):
    m, block = minimize_table(t)
    seen = {t.initial}
    todo = [t.initial]
    while todo:
        q = todo.pop()
        for r in t.delta[q].tolist():
            if r not in seen:
                seen.add(r)
                todo.append(r)
    assert set(np.flatnonzero(block >= 0).tolist()) == seen
    # The quotient is consistent: block(delta(q, c)) == delta_min(block(q), c).
    for q in seen:
        assert (block[t.delta[q]] == m.delta[block[q]]).all()
        assert m.outputs[block[q]] == t.outputs[q]


@pytest.mark.parametrize("n,k", [(2000, 4), (3000, 16)])
def test_partition_on_larger_random_tables_agrees_with_moore(n, k):
    rng = np.random.default_rng(n + k)
    # Few distinct targets in places so that blocks merge and split in many rounds.
    delta = rng.integers(0, n, (n, k))
    delta[: n // 2] = delta[: n // 2] % 50
    t = Table(delta, 0, rng.integers(0, 2, n))
    expected = _moore_classes(t)
    for mode in ({"dense_fraction": 0.0, "small_round": 0},
                 {"dense_fraction": float("inf"), "small_round": 0},
                 {"small_round": 10**9}, {"small_round": 500, "sequential_budget": 100}, {}):
        assert _same_partition(fast_partition(t, Tuning(**mode)), expected)


def test_minimize_on_chain_table():
    # A chain 0 -> 1 -> ... -> n-1 (accepting, absorbing): nothing merges, n rounds deep.
    n = 300
    delta = np.minimum(np.arange(n) + 1, n - 1)[:, None].repeat(3, axis=1)
    outputs = np.zeros(n, dtype=np.int64)
    outputs[-1] = 1
    m, _ = minimize_table(Table(delta, 0, outputs))
    assert m.num_states == n
    # Two interleaved copies A, B of the same chain, both reachable: symbol 0 stays in the
    # copy, symbol 1 crosses to the other one. A_i and B_i merge; B_0 is unreachable.
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    a_row = np.stack([nxt, nxt + n, nxt], axis=1)
    b_row = np.stack([nxt + n, nxt, nxt + n], axis=1)
    delta2 = np.concatenate([a_row, b_row])
    m2, block = minimize_table(Table(delta2, 0, np.concatenate([outputs, outputs])))
    assert m2.num_states == n
    assert block[n] == -1 and (block[n + 1:] == block[1:n]).all()
    assert sorted(block[:n].tolist()) == list(range(n))


def test_lower_numbers_outputs_by_observation(flag_return):
    t = lower(flag_return, "labels")
    assert t.outputs.tolist() == [0, 1, 2]
    assert lower(flag_return, "acceptance").outputs.tolist() == [0, 0, 1]


def _moore_numpy(t: Table) -> np.ndarray:
    """Reference for large tables: Moore's refinement, vectorised (few rounds on random DFAs)."""
    cls = np.unique(t.outputs, return_inverse=True)[1].reshape(-1)
    while True:
        rows = np.column_stack([cls, cls[t.delta]])
        new = np.unique(rows, axis=0, return_inverse=True)[1].reshape(-1)
        if new.max() == cls.max():
            return new
        cls = new


@pytest.mark.slow
@pytest.mark.parametrize("family", ["random", "redundant"])
def test_partition_at_scale_agrees_with_moore(family, slow_scale):
    """200 000 states at full size."""
    n, k = max(1000, int(200_000 * slow_scale)), 8
    rng = np.random.default_rng(3)
    if family == "random":
        t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 2, n))
    else:
        m = n // 8
        base, acc = rng.integers(0, m, (m, k)), rng.integers(0, 2, m)
        cls = np.arange(n) % m
        target = base[cls]
        delta = target + m * (rng.integers(0, 1 << 30, (n, k)) % ((n - 1 - target) // m + 1))
        t = Table(delta, 0, acc[cls])
    assert _same_partition(partition(t), _moore_numpy(t))


def test_partition_survives_hash_collisions(monkeypatch):
    # With all multipliers 1 the signature hash collides all the time, so the exact check must
    # catch it and the lexicographic fallback must give the same partition.
    import clare.automata.minimize_fast as mod

    monkeypatch.setattr(mod, "_mult", lambda k: np.ones(k + 1, dtype=np.uint64))
    rng = np.random.default_rng(11)
    for n, k in [(200, 3), (2000, 4)]:
        delta = rng.integers(0, n, (n, k))
        delta[: n // 2] %= 40
        t = Table(delta, 0, rng.integers(0, 3, n))
        assert _same_partition(fast_partition(t, Tuning(small_round=0)), _moore_classes(t))


# Landmark passes (deep automata): forced on small tables in every combination of triggers.
LANDMARK_MODES = (
    {"landmark_min_states": 0, "deep_rounds": 0, "landmark_rounds": 0},
    {"landmark_min_states": 0, "deep_rounds": 1, "landmark_rounds": 1, "landmarks": 1},
    {"landmark_min_states": 0, "deep_rounds": 2, "landmark_rounds": 2, "landmark_passes": 8},
    {"landmark_min_states": 0, "small_round": 0, "landmarks": 2, "dense_fraction": 0.0},
    {"landmark_min_states": 0, "small_round": 10**9, "sequential_budget": 5},
    {"landmark_min_states": 0, "deep_rounds": 1, "landmark_depth": 0.5},  # never deep enough
    {"landmark_passes": 0},
    {"landmark_min_states": 0, "deep_rounds": 0, "landmark_candidates": 1},  # sampled choice
    {"max_handovers": 0, "late_round_divisor": 1, "small_round": 10**9, "sequential_budget": 50},
)


@settings(max_examples=30, deadline=None)
@given(tables(), st.sampled_from(LANDMARK_MODES))
def test_partition_with_landmark_passes_agrees_with_moore(t, mode):
    block = fast_partition(t, Tuning(**mode))
    assert _same_partition(block, _moore_classes(t))
    assert block.tolist() == hopcroft.partition(t).tolist()
    firsts = [int(np.flatnonzero(block == b)[0]) for b in range(int(block.max()) + 1)]
    assert firsts == sorted(firsts)


def _lock(n: int, k: int) -> Table:
    delta = np.zeros((n, k), dtype=np.int64)
    delta[:, 0] = np.minimum(np.arange(n) + 1, n - 1)
    delta[n - 1, :] = n - 1
    out = np.zeros(n, dtype=np.int64)
    out[-1] = 1
    return Table(delta, 0, out)


def _torus(side: int, k: int, accepting=((0, 0),)) -> Table:
    x, y = np.divmod(np.arange(side * side), side)
    steps = [(1, 0), (0, 1), (-1, 0), (0, -1), (2, 0), (0, 2), (3, 0), (0, 3)][:k]
    delta = np.stack([((x + dx) % side) * side + (y + dy) % side for dx, dy in steps], axis=1)
    out = np.zeros(side * side, dtype=np.int64)
    for ax, ay in accepting:
        out[ax * side + ay] = 1
    return Table(delta, 0, out)


def _doubled(t: Table) -> Table:
    """Two interleaved copies of t (state 2q and 2q+1 are copies of q): every class has 2."""
    n = t.num_states
    rng = np.random.default_rng(n)
    delta = 2 * np.repeat(t.delta, 2, axis=0) + rng.integers(0, 2, (2 * n, t.num_symbols))
    return Table(delta, 0, np.repeat(t.outputs, 2))


@pytest.mark.parametrize("table", [
    _lock(300, 3), _lock(200, 1), _doubled(_lock(150, 2)),
    _torus(12, 4), _torus(13, 8), _torus(10, 2), _doubled(_torus(8, 4)),
    _torus(12, 4, accepting=((0, 0), (6, 6))),  # symmetric: states merge
], ids=["lock", "lock-k1", "lock-doubled", "torus", "torus-k8", "torus-k2", "torus-doubled",
        "torus-symmetric"])
def test_partition_on_chains_and_tori_agrees_with_moore(table):
    expected = _moore_classes(table)
    for mode in LANDMARK_MODES + ({},):
        assert _same_partition(fast_partition(table, Tuning(**mode)), expected), mode


def test_landmark_distances_are_shortest_word_lengths():
    from clare.automata.minimize_fast import _distances_to, _Inverse

    rng = np.random.default_rng(5)
    n, k = 60, 3
    delta = rng.integers(0, n, (n, k))
    delta[: n // 2] %= 7  # some states cannot reach the high-numbered ones
    t = Table(delta, 0, np.zeros(n, dtype=np.int64))
    for targets in ([5], [40, 41], [0, 13, 59], [59]):
        got = _distances_to(_Inverse(t), np.array(targets))
        for q in range(n):  # brute force: BFS forwards from q
            dist, frontier, seen = 0, {q}, {q}
            while frontier and not frontier & set(targets):
                frontier = {int(r) for p in frontier for r in delta[p]} - seen
                seen |= frontier
                dist += 1
            assert got[q] == (dist if frontier else -1), (targets, q)


def test_minimize_on_large_lock_and_torus_uses_landmarks_and_stays_exact():
    # Big enough for the default landmark passes; a doubled copy must merge back exactly.
    for t in (_lock(5000, 4), _torus(72, 4), _torus(72, 8)):
        d = _doubled(t)
        assert _same_partition(partition(d),
                               np.repeat(fast_partition(t, Tuning(landmark_passes=0)), 2))
        assert minimize_table(d)[0].num_states == t.num_states


# Plain Hopcroft (clare.automata.hopcroft) is the reference every engine must equal exactly:
# both number blocks by smallest member, so equal partitions are equal arrays.


@settings(max_examples=200, deadline=None)
@given(tables())
def test_hopcroft_agrees_with_moore(t):
    block = hopcroft.partition(t)
    assert _same_partition(block, _moore_classes(t))
    firsts = [int(np.flatnonzero(block == b)[0]) for b in range(int(block.max()) + 1)]
    assert firsts == sorted(firsts)


@settings(max_examples=100, deadline=None)
@given(tables(max_states=80, max_symbols=5), st.sampled_from(LANDMARK_MODES + ({},)))
def test_hopcroft_fast_engine_and_moore_give_one_partition(t, mode):
    plain = hopcroft.partition(t)
    assert fast_partition(t, Tuning(**mode)).tolist() == plain.tolist()
    assert partition(t).tolist() == plain.tolist()
    assert _same_partition(plain, _moore_classes(t))


def test_hopcroft_partition_is_an_int64_array_numbered_by_smallest_member():
    t = Table(np.array([[1], [2], [2], [0]]), 0, np.array([0, 1, 1, 0]))
    block = hopcroft.partition(t)
    assert block.dtype == np.int64 and block.shape == (4,)
    assert block.tolist() == [0, 1, 1, 2]  # 1 and 2 both output 1 then stay in {1, 2}


@pytest.mark.parametrize("family", ["lock", "torus"])
@pytest.mark.parametrize("k", [1, 2])
def test_hopcroft_queues_the_smaller_half_so_its_work_is_within_k_n_log_n(family, k,
                                                                          monkeypatch):
    """Hopcroft's "process the smaller half" rule is what bounds the work by O(k n log n); any
    half gives the same partition, so only the work can show it. The work is counted as the
    states filed into sets (hopcroft.py builds every set with ``set()``: its initial blocks, n
    adds, and the predecessors of each splitter it processes). Measured (n = 1024): at most 0.3
    k n log2 n; queueing always the states that enter the splitter costs 3.2 on the torus,
    always the others 26-38 on the lock."""
    import math

    class CountingSet(set):
        adds = 0

        def add(self, x):
            CountingSet.adds += 1
            super().add(x)

    make, _ = _benchmark_make()
    n = 1024
    t = make(family, n, k, 0)
    monkeypatch.setattr(hopcroft, "set", CountingSet, raising=False)
    block = hopcroft.partition(t)
    monkeypatch.undo()
    assert block.tolist() == hopcroft.partition(t).tolist()
    assert n < CountingSet.adds <= k * n * math.log2(n)


def _benchmark_make():
    """``make`` of benchmarks/automata.py (the benchmark's generators), loaded from its file."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "automata.py"
    spec = importlib.util.spec_from_file_location("clare_bench_automata", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.make, mod.FAMILIES


@pytest.mark.parametrize("k", [1, 2, 4])
def test_hopcroft_fast_engine_and_moore_agree_on_the_benchmark_families(k):
    make, families = _benchmark_make()
    for family in families:
        for n, seed in ((60, 0), (400, 1)):
            t = make(family, n, k, seed)
            plain = hopcroft.partition(t)
            assert _same_partition(plain, _moore_numpy(t)), (family, n)
            assert fast_partition(t, Tuning()).tolist() == plain.tolist(), (family, n)
            assert fast_partition(t, Tuning(**LANDMARK_MODES[0])).tolist() == plain.tolist()
        # Large enough for the default landmark passes (>= 4096 states).
        t = make(family, 4200, k, 2)
        assert fast_partition(t).tolist() == hopcroft.partition(t).tolist(), family


def test_minimize_uses_plain_hopcroft_up_to_the_threshold_and_the_fast_engine_above(
        monkeypatch):
    from clare.automata import minimize as mod

    calls = []
    plain_engine, fast_engine = hopcroft.partition, fast_partition
    monkeypatch.setattr(mod.hopcroft, "partition",
                        lambda t: calls.append("plain") or plain_engine(t))
    monkeypatch.setattr(mod.minimize_fast, "partition",
                        lambda t: calls.append("fast") or fast_engine(t))
    rng = np.random.default_rng(4)
    for n, k, engine in ((5, 3, "plain"), (64, 4, "plain"), (65, 4, "fast"), (300, 4, "fast")):
        delta = rng.integers(0, n, (n, k))
        delta[: n // 2] %= max(1, n // 8)
        t = Table(delta, 0, rng.integers(0, 2, n))
        calls.clear()
        got = mod.partition(t).tolist()
        assert calls == [engine], (n, k)
        assert got == plain_engine(t).tolist() == fast_engine(t).tolist()


# -- the fast engine's parts and its documented strategy (tests/automata: mutation testing) ---


def test_argsort_stable_equals_numpy_stable_argsort_in_every_key_range():
    from clare.automata.minimize_fast import _argsort_stable

    rng = np.random.default_rng(8)
    for top in (1, 1 << 16, (1 << 16) + 1, 1 << 20, 1 << 32, (1 << 32) + 5, 1 << 40):
        keys = rng.integers(0, top, 5000)
        keys[:3] = [0, top - 1, top - 1]  # the range's ends, and a tie
        assert _argsort_stable(keys).tolist() == np.argsort(keys, kind="stable").tolist(), top
    assert _argsort_stable(np.zeros(0, dtype=np.int64)).tolist() == []


def test_ranges_concatenates_aranges():
    from clare.automata.minimize_fast import _ranges

    got = _ranges(np.array([5, 0, 9]), np.array([2, 0, 3]))
    assert got.tolist() == [5, 6, 9, 10, 11]
    assert _ranges(np.array([3]), np.array([0])).tolist() == []


@settings(max_examples=60, deadline=None)
@given(tables(), st.integers(-(10**12), 10**12), st.integers(1, 10**6))
def test_fast_engine_compares_outputs_by_value_whatever_their_range(t, shift, scale):
    # Outputs far apart (not 0..m-1) take the sorting branch of the initial partition.
    far = Table(t.delta, t.initial, t.outputs * scale + shift)
    assert fast_partition(far).tolist() == hopcroft.partition(t).tolist()
    assert fast_partition(far, Tuning(**LANDMARK_MODES[0])).tolist() == (
        hopcroft.partition(t).tolist())


def _spy(monkeypatch, name: str) -> list:
    """Count the calls of minimize_fast's ``name`` (the function still runs)."""
    import clare.automata.minimize_fast as mod

    calls: list = []
    real = getattr(mod, name)

    def wrapper(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(mod, name, wrapper)
    return calls


def test_a_long_chain_is_separated_by_one_landmark_pass(monkeypatch):
    # The documented fast path for a combination lock: one pass, every state alone, no round
    # in plain Python and no further Hopcroft round.
    passes = _spy(monkeypatch, "_landmark_labels")
    plain = _spy(monkeypatch, "_refine_sequential")
    rounds = _spy(monkeypatch, "_split_round")
    t = _lock(5000, 4)
    assert fast_partition(t).tolist() == list(range(5000))
    assert (len(passes), len(plain), len(rounds)) == (1, 0, 0)


def test_no_landmark_pass_below_the_size_threshold_or_when_switched_off(monkeypatch):
    passes = _spy(monkeypatch, "_landmark_labels")
    plain = _spy(monkeypatch, "_refine_sequential")
    small = _lock(Tuning().landmark_min_states - 1, 2)
    assert fast_partition(small).max() == small.num_states - 1
    assert passes == [] and len(plain) >= 1  # a chain's small rounds go to the plain loop
    big = _lock(5000, 2)
    fast_partition(big, Tuning(landmark_passes=0))
    fast_partition(big, Tuning(landmarks=0))
    assert passes == []


def test_shallow_random_tables_never_pause_for_a_landmark_pass(monkeypatch):
    passes = _spy(monkeypatch, "_landmark_labels")
    rng = np.random.default_rng(1)
    n = 6000
    t = Table(rng.integers(0, n, (n, 4)), 0, rng.integers(0, 2, n))
    assert _same_partition(fast_partition(t), _moore_numpy(t))
    assert passes == []


def test_a_large_torus_is_reached_from_everywhere_quickly_so_its_pass_is_dropped(monkeypatch):
    # landmark_depth: the first landmark is within n / 500 steps of every state of a 72 x 72
    # torus (at most 72 steps, n / 500 = 10.4: not within, a pass is taken); with depth 50
    # (n / 50 = 104 > 72) the pass is dropped after its first BFS.
    import clare.automata.minimize_fast as mod

    t = _torus(72, 4)
    labels = []
    real = mod._landmark_labels
    monkeypatch.setattr(mod, "_landmark_labels", lambda *a: labels.append(real(*a)) or labels[-1])
    expected = hopcroft.partition(t).tolist()
    assert fast_partition(t).tolist() == expected
    assert labels and labels[0] is not None
    labels.clear()
    assert fast_partition(t, Tuning(landmark_depth=50)).tolist() == expected
    assert labels == [None]


def test_the_plain_loop_hands_back_to_vectorised_rounds_past_its_budget(monkeypatch):
    plain = _spy(monkeypatch, "_refine_sequential")
    rounds = _spy(monkeypatch, "_split_round")
    t = _doubled(_torus(20, 4))
    expected = hopcroft.partition(t).tolist()
    assert fast_partition(t, Tuning(small_round=10**9, sequential_budget=0)).tolist() == expected
    no_budget = len(plain)
    plain.clear()
    assert fast_partition(t, Tuning(small_round=10**9)).tolist() == expected
    # With no budget every small round goes back and forth; with the default, fewer trips.
    assert no_budget > len(plain) >= 1
    rounds.clear()
    assert fast_partition(t, Tuning(small_round=0)).tolist() == expected
    assert len(rounds) >= 1  # small_round 0: vectorised rounds only
    plain.clear()
    fast_partition(t, Tuning(small_round=0))
    assert plain == []


def test_dense_and_sparse_rounds_compute_the_same_signatures():
    from clare.automata.minimize_fast import (
        _Inverse,
        _Partition,
        _signatures_dense,
        _signatures_sparse,
    )

    rng = np.random.default_rng(2)
    for n, k in ((50, 3), (400, 5)):
        t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 3, n))
        part = _Partition.from_labels(t.outputs)
        members = part.queued_members()
        p1, s1 = _signatures_dense(part, members, t.delta)
        p2, s2 = _signatures_sparse(part, members, _Inverse(t))
        assert p1.tolist() == p2.tolist() and s1.tolist() == s2.tolist()
        # Brute force: state p's signature on c is the queued block delta(p, c) is in, or -1.
        queued = set(part.queue.tolist())
        want = {p: [int(part.block_of[d]) if part.block_of[d] in queued else -1
                    for d in t.delta[p]] for p in range(n)}
        assert {int(p): s.tolist() for p, s in zip(p1, s1, strict=True)} == {
            p: w for p, w in want.items() if max(w) >= 0}


def test_initial_partition_queues_all_label_blocks_but_one_largest():
    from clare.automata.minimize_fast import _Partition

    part = _Partition.from_labels(np.array([7, 3, 7, 9, 7, 3]))
    assert part.block_of.tolist() == [1, 0, 1, 2, 1, 0]  # numbered in label order
    assert part.nb == 3 and sorted(part.queue.tolist()) == [0, 2]
    for b in range(part.nb):  # every block is its range of elems
        members = part.elems[part.first[b]:part.end[b]].tolist()
        assert sorted(members) == np.flatnonzero(part.block_of == b).tolist()
    assert (part.loc[part.elems] == np.arange(6)).all()
    single = _Partition.from_labels(np.array([4, 4, 4]))
    assert single.nb == 1 and single.queue.tolist() == []


def test_one_allowed_landmark_pass_is_taken(monkeypatch):
    passes = _spy(monkeypatch, "_landmark_labels")
    assert fast_partition(_lock(5000, 2), Tuning(landmark_passes=1)).max() == 4999
    assert len(passes) == 1


def test_a_landmark_pass_remembers_each_states_distance_to_the_landmarks():
    # marks.far after a pass: per state, the least distance to a landmark block so far (the
    # next landmark is chosen farthest by it). On a torus whose only accepting state is 0, the
    # first pass has one landmark, {0}: far is the distance to state 0.
    from clare.automata.minimize_fast import (
        _distances_to,
        _Inverse,
        _landmark_labels,
        _Landmarks,
        _Partition,
    )

    t = _torus(30, 4)
    inverse, marks = _Inverse(t), _Landmarks(t.num_states)
    part = _Partition.from_labels(t.outputs)
    labels = _landmark_labels(inverse, part.block_of, part.queue, Tuning(landmark_depth=10**9),
                              marks)
    d0 = _distances_to(inverse, np.array([0]))
    assert marks.used == {0} and marks.depth == int(d0.max()) == 30
    assert marks.far.tolist() == d0.tolist()
    assert _same_partition(labels, d0)  # the partition {0} | rest, split by distance


def _with_lost_and_twin_states():
    """start -x-> one <-x-> two (one and two alike), and "lost" (unreachable, index 1) -> two;
    the last block's smallest reachable member (one, 2) comes after the unreachable state."""
    from clare.automata import guards as g
    from clare.automata.automaton import Automaton, Edge, State

    x, not_x = g.Has("x"), g.NotHas("x")
    states = (State("start", "Begin."), State("lost", "Never reached.", accepting=True),
              State("one", "Pressed.", accepting=True), State("two", "Pressed.", accepting=True))
    edges = ((Edge(x, 2), Edge(not_x, 0)), (Edge(g.TRUE, 3),),
             (Edge(x, 3), Edge(not_x, 2)), (Edge(x, 2), Edge(not_x, 3)))
    return Automaton(events=("x",), states=states, initial=0, edges=edges,
                     task="Press it.", task_paraphrases=("Hit it.",), name="twins")


def test_minimize_keeps_each_blocks_smallest_reachable_state_and_the_tasks_texts():
    a = _with_lost_and_twin_states()
    m = minimize(a)
    assert [s.name for s in m.states] == ["start", "one"]
    assert [sorted(e.target for e in es) for es in m.edges] == [[0, 1], [1]]
    assert (m.name, m.task, m.task_paraphrases) == ("twins", "Press it.", ("Hit it.",))
    assert m.events == a.events and m.initial == 0


def test_minimize_observes_labels_by_default():
    a = _with_lost_and_twin_states()
    # under acceptance alone "start" (not accepting) still differs from one; make the labels
    # matter: give "one" and "two" different descriptions, so only acceptance merges them
    from dataclasses import replace

    b = replace(a, states=a.states[:3] + (replace(a.states[3], description="Pressed again."),))
    assert minimize(b).num_states == 3
    assert minimize(b) == minimize(b, "labels")
    assert minimize(b, "acceptance").num_states == 2


def test_minimize_keeps_a_lone_guard_as_written_so_it_is_idempotent():
    # Found by test_minimize_is_idempotent (Hypothesis, 2026-12-18): a state whose one live
    # edge has a nested disjunction. disjoin flattens one level per call, so folding a lone
    # guard through it changed the guard on every minimisation.
    from clare.automata import guards as g
    from clare.automata.automaton import Automaton, Edge, State

    nested = g.AnyOf((g.AnyOf((g.Has("a"),)),))
    states = (State("s0", "Explore."), State("s1", "Done.", accepting=True))
    a = Automaton(events=("a",), states=states, initial=0,
                  edges=((Edge(nested, 0), Edge(g.Not(nested), 1)), (Edge(g.TRUE, 1),)),
                  task="A task.", name="nested")
    assert minimize(a) == a  # already minimal: every guard as written
    assert minimize(minimize(a)) == a


def test_minimize_table_numbers_unreachable_states_minus_1():
    # 0 <-> 1 reachable; 2 and 3 only reach each other (and 0): block -1 for both
    t = Table(np.array([[1], [0], [3], [0]]), 0, np.array([0, 1, 0, 1]))
    m, block = minimize_table(t)
    assert block.tolist() == [0, 1, -1, -1] and block.dtype == np.int64
    assert m.delta.tolist() == [[1], [0]] and m.initial == 0 and m.outputs.tolist() == [0, 1]


def test_group_rows_falls_back_to_the_lexicographic_sort_only_on_a_hash_collision(monkeypatch):
    # The 64-bit hash is checked exactly; the O(m log m) lexicographic sort is the fallback,
    # taken when two different rows share a hash, and only then.
    import clare.automata.minimize_fast as mod

    rng = np.random.default_rng(3)
    keys = rng.integers(0, 3, 400)
    rows = rng.integers(-1, 3, (400, 2)).astype(np.int32)  # 3 x 16 distinct (key, row): ties
    expected = {(int(key), *map(int, row)) for key, row in zip(keys, rows, strict=True)}
    lexsort, calls = np.lexsort, []
    monkeypatch.setattr(mod.np, "lexsort", lambda *a, **kw: calls.append(1) or lexsort(*a, **kw))

    def groups():
        order, starts = mod._group_rows(keys, rows, 2)
        got = []
        for lo, hi in zip(starts, np.append(starts[1:], order.size), strict=True):
            members = {(int(keys[i]), *map(int, rows[i])) for i in order[lo:hi]}
            assert len(members) == 1  # a group holds one (key, row)
            got.append(members.pop())
        assert len(got) == len(set(got)) and set(got) == expected  # one group each

    groups()
    assert calls == []  # no collision among 48 rows with the seeded multipliers
    monkeypatch.setattr(mod, "_mult", lambda k: np.ones(k + 1, dtype=np.uint64))
    groups()
    assert calls == [1]  # multipliers 1: (0, 1) and (1, 0) collide


def test_a_landmark_pass_counts_states_that_cannot_reach_a_landmark_as_farthest():
    # marks.far holds n + 1 (farther than any distance), not the BFS's -1, for the states that
    # never reach the landmark: 3 -> 2 -> 1 -> 0 (accepting, the landmark), and a ring 4..7
    from clare.automata.minimize_fast import _Inverse, _landmark_labels, _Landmarks, _Partition

    t = Table(np.array([[0], [0], [1], [2], [5], [6], [7], [4]]), 0,
              np.array([1, 0, 0, 0, 0, 0, 0, 0]))
    marks = _Landmarks(8)
    part = _Partition.from_labels(t.outputs)
    labels = _landmark_labels(_Inverse(t), part.block_of, part.queue,
                              Tuning(landmarks=1, landmark_depth=10**9), marks)
    assert marks.used == {0} and marks.depth == 3
    assert marks.far.tolist() == [0, 1, 2, 3, 9, 9, 9, 9]
    assert _same_partition(labels, np.array([0, 1, 2, 3, 4, 4, 4, 4]))


def test_sparse_signatures_are_the_dense_ones_as_int32_arrays():
    from clare.automata.minimize_fast import (
        _Inverse,
        _Partition,
        _signatures_dense,
        _signatures_sparse,
    )

    t = Table(np.random.default_rng(5).integers(0, 60, (60, 3)), 0, np.arange(60) % 3)
    part = _Partition.from_labels(t.outputs)
    members = part.queued_members()
    _, dense = _signatures_dense(part, members, t.delta)
    _, sparse = _signatures_sparse(part, members, _Inverse(t))
    assert dense.dtype == sparse.dtype == np.int32 and (dense == sparse).all()


def test_the_plain_loop_stops_early_only_when_its_queue_exceeds_the_budget():
    # _refine_sequential hands back with blocks still queued only when more than `budget`
    # transitions enter them (its running count must be exact, not an overestimate)
    from clare.automata.minimize_fast import _Inverse, _Partition, _refine_sequential

    def stops_rightly(t: Table, budget: int) -> bool:
        inverse, part = _Inverse(t), _Partition.from_labels(t.outputs)
        nb = part.nb
        _, _, block_of, _, queue = _refine_sequential(
            inverse.k, *inverse.lists, part.elems, part.loc, part.block_of, part.first[:nb],
            part.end[:nb], part.queue, budget)
        entering = inverse.indeg[np.isin(block_of, queue)].sum()
        return queue.size == 0 or entering > budget

    t = Table(np.array([[5], [1], [7], [4], [8], [7], [6], [2], [6]]), 0,
              np.array([0, 1, 0, 1, 0, 1, 0, 1, 1]))
    assert stops_rightly(t, 4)
    rng = np.random.default_rng(0)
    for _ in range(30):
        n, k = int(rng.integers(3, 12)), int(rng.integers(1, 3))
        t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 2, n))
        assert all(stops_rightly(t, budget) for budget in range(12)), t


def test_a_refinement_takes_at_most_landmark_passes_passes(monkeypatch):
    # forced passes (every size, paused after each round) on tori that one or two passes do
    # not finish: exactly the passes allowed are taken, then plain Hopcroft finishes
    for side, allowed in ((20, 1), (30, 2)):
        passes = _spy(monkeypatch, "_landmark_labels")
        tuning = Tuning(landmark_min_states=0, landmark_passes=allowed, deep_rounds=1,
                        landmark_rounds=1, landmarks=1, landmark_depth=10**9)
        t = _torus(side, 4)
        assert fast_partition(t, tuning).tolist() == hopcroft.partition(t).tolist()
        assert len(passes) == allowed, side


def test_a_paused_refinement_pauses_below_small_round_not_at_it():
    # _refine with `deep` pauses (returns False) before a round with fewer than small_round
    # transitions entering the queued blocks; a round with exactly small_round is run
    from clare.automata.minimize_fast import _Inverse, _Partition, _refine

    t = Table(np.random.default_rng(6).integers(0, 50, (50, 3)), 0, np.arange(50) % 3)
    inverse = _Inverse(t)
    first = _Partition.from_labels(t.outputs)
    n_in = int(inverse.indeg[first.queued_members()].sum())
    for small, runs_a_round in ((n_in, True), (n_in + 1, False)):
        part = _Partition.from_labels(t.outputs)
        assert _refine(part, inverse, Tuning(small_round=small), deep=1) is False
        assert (part.nb > first.nb) == runs_a_round, small


def test_the_first_handovers_to_the_plain_loop_use_the_full_small_round(monkeypatch):
    # max_handovers hand-overs at small_round, then only rounds below
    # small_round // late_round_divisor (here 0: none) go to the plain loop
    t = _doubled(_torus(12, 4))
    for most in (1, 2, 10**9):
        plain = _spy(monkeypatch, "_refine_sequential")
        tuning = Tuning(small_round=10**9, sequential_budget=0, max_handovers=most,
                        late_round_divisor=10**10)
        assert fast_partition(t, tuning).tolist() == hopcroft.partition(t).tolist()
        assert len(plain) == min(most, 12), most  # 12: all the hand-overs it takes unlimited


def test_a_paused_refinement_pauses_after_deep_rounds():
    # _refine(deep=d) runs d rounds, then pauses; a lock needs one round per state
    from clare.automata.minimize_fast import _Inverse, _Partition, _refine

    t = _lock(40, 2)
    inverse = _Inverse(t)
    for deep in (1, 2, 3):
        part = _Partition.from_labels(t.outputs)
        assert _refine(part, inverse, Tuning(small_round=0), deep=deep) is False
        assert part.nb == 2 + deep, deep  # each round cuts one state off the lock's end


def test_dense_and_sparse_rounds_refine_alike_round_by_round():
    # both split by the queued blocks only (not by every block: exact too, but more work)
    from clare.automata.minimize_fast import _Inverse, _Partition, _refine

    rng = np.random.default_rng(7)
    for n, k in ((60, 2), (200, 3)):
        delta = rng.integers(0, n, (n, k))
        delta[: n // 2] %= max(2, n // 10)
        t = Table(delta, 0, rng.integers(0, 3, n))
        inverse = _Inverse(t)
        for deep in (1, 2, 3, 4):
            blocks = []
            for dense_fraction in (0.0, float("inf")):
                part = _Partition.from_labels(t.outputs)
                _refine(part, inverse, Tuning(dense_fraction=dense_fraction, small_round=0),
                        deep=deep)
                blocks.append(part.block_of.tolist())
            assert blocks[0] == blocks[1], (n, deep)


def test_a_round_that_splits_nothing_leaves_an_empty_queue_of_block_ids():
    # 0 and 1 loop on themselves: the first round splits nothing and ends the refinement; the
    # partition stays usable (its queue an int64 array of block ids, now empty)
    from clare.automata.minimize_fast import _Inverse, _Partition, _refine

    t = Table(np.array([[0], [1]]), 0, np.array([0, 1]))
    part = _Partition.from_labels(t.outputs)
    assert part.queue.size == 1
    assert _refine(part, _Inverse(t), Tuning(small_round=0), None) is True
    assert part.queue.dtype == np.int64 and part.queued_members().tolist() == []
