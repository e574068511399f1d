"""Equivalence and inclusion of two automata, with a shortest counterexample word.

The two alphabets are joined by event name: a joint symbol is a pair (class of ``a``, class of
``b``) that some assignment of the union of the events both read makes true together. Joint
symbols are ordered by their smallest minterm over the union sorted by name, and a step of a
counterexample is that minterm: the set of events true in it.

The search is a breadth-first search of the product automaton from the pair of initial states,
level by level, each level's pairs in the order a sequential BFS with a queue discovers them
(parents in order, symbols in order within a parent). The first pair found that distinguishes
(see below) ends it, so the word is shortest, and ties are broken the same way every run: among
shortest words, the one whose sequence of symbols is first in that BFS order.

What distinguishes a pair, by observation:

- equivalence, ``acceptance``: one accepts and the other does not;
- equivalence, ``labels``: their (description, accepting) outputs differ;
- inclusion (``a`` included in ``b``), ``acceptance``: ``a`` accepts and ``b`` does not
  (L(a) is a subset of L(b));
- inclusion, ``labels``: ``a`` accepts and ``b`` does not, or their descriptions differ.

A word w distinguishes when the states reached after reading all of w do; the empty word
compares the initial states.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Callable

import numpy as np

from clare.automata.automaton import Automaton
from clare.automata.minimize import partition
from clare.automata.table import Table, check_observe
from clare.errors import LimitExceeded

#: Most events in the union of the two alphabets' read events (joint minterms are enumerated).
MAX_JOINT_EVENTS = 22
#: Above this many state pairs, visited pairs are kept in a hash set instead of a bitmap.
BITMAP_PAIRS = 1 << 26

Word = list[frozenset[str]]
Differ = Callable[[np.ndarray, np.ndarray], np.ndarray]


def joint_symbols(a: Automaton, b: Automaton) -> tuple[np.ndarray, np.ndarray, list[frozenset]]:
    """The joint alphabet: class of ``a`` and of ``b`` for each joint symbol, and the step (set
    of true events) that represents it; ordered as in the module docstring."""
    union = tuple(sorted(set(a.alphabet.read) | set(b.alphabet.read)))
    if len(union) > MAX_JOINT_EVENTS:
        raise LimitExceeded(
            f"the two automata read {len(union)} distinct events together; "
            f"at most {MAX_JOINT_EVENTS} are supported"
        )
    m = np.arange(1 << len(union), dtype=np.int64)
    pos = {e: i for i, e in enumerate(union)}

    def classes(x: Automaton) -> np.ndarray:
        own = np.zeros_like(m)
        for bit, e in enumerate(x.alphabet.read):
            own |= ((m >> pos[e]) & 1) << bit
        return x.alphabet.class_of[own].astype(np.int64)

    ca, cb = classes(a), classes(b)
    pair = ca * b.alphabet.size + cb
    _, first = np.unique(pair, return_index=True)
    first = np.sort(first)
    steps = [frozenset(e for i, e in enumerate(union) if (int(r) >> i) & 1) for r in first]
    return ca[first], cb[first], steps


def _outputs(a: Automaton, b: Automaton) -> tuple[np.ndarray, ...]:
    """Per state of a and of b: a description id shared between both, and the accepting bit."""
    ids: dict[str, int] = {}
    da = np.array([ids.setdefault(s.description, len(ids)) for s in a.states], dtype=np.int64)
    db = np.array([ids.setdefault(s.description, len(ids)) for s in b.states], dtype=np.int64)
    fa = np.array([s.accepting for s in a.states], dtype=bool)
    fb = np.array([s.accepting for s in b.states], dtype=bool)
    return da, fa, db, fb


class _Visited:
    """The set of visited state pairs (keys p * nb + q): a bitmap when the product is small,
    else a sorted array plus a set of recent additions (merged when it grows)."""

    def __init__(self, pairs: int) -> None:
        self.bitmap = np.zeros(pairs, dtype=bool) if pairs <= BITMAP_PAIRS else None
        self.big = np.zeros(0, dtype=np.int64)
        self.big_list: list[int] | None = []  # the same as a list, for bisect (built lazily)
        self.small: set[int] = set()
        self.known: set[int] = set()  # some visited keys, a cache for the narrow phase

    def _merge(self) -> None:
        if self.small:
            self.big = np.union1d(self.big, np.fromiter(self.small, np.int64, len(self.small)))
            self.big_list = None
            self.small = set()

    def fresh(self, keys: np.ndarray) -> np.ndarray:
        """Bool mask: which keys have not been visited."""
        if self.bitmap is not None:
            return ~self.bitmap[keys]
        if keys.size > 4096:
            self._merge()
        at = np.searchsorted(self.big, keys)
        at[at == self.big.size] = 0
        out = (self.big[at] != keys) if self.big.size else np.ones(keys.size, dtype=bool)
        if self.small:
            out &= np.fromiter((k not in self.small for k in keys.tolist()), bool, keys.size)
        return out

    def contains(self, key: int) -> bool:
        if self.bitmap is not None:
            return bool(self.bitmap[key])
        if key in self.small:
            return True
        if self.big_list is None:
            self.big_list = self.big.tolist()
        i = bisect_left(self.big_list, key)
        return i < len(self.big_list) and self.big_list[i] == key

    def add(self, new: np.ndarray) -> None:
        if self.bitmap is not None:
            self.bitmap[new] = True
        elif new.size > 4096:
            self._merge()
            self.big = np.union1d(self.big, new)
            self.big_list = None
        else:
            self.small.update(new.tolist())
            if len(self.small) > max(4096, self.big.size):
                self._merge()


class _GaveUp(Exception):
    """The product search hit its level cap."""


#: Levels with at most this many pairs are expanded in plain Python (a numpy call per level
#: costs more than expanding a few pairs by hand: deep, narrow products such as long chains).
NARROW = 32
#: The narrow phase checks ``differ`` on the pairs it found once this many are pending (one
#: vectorised call for many levels; the first distinguishing pair in discovery order is the
#: same as checking each level at once).
NARROW_BATCH = 4096


class _Levels:
    """The BFS tree of the product, level by level: for each pair, the index of its parent in
    the previous level and the symbol that led to it (arrays or lists)."""

    def __init__(self) -> None:
        self.parents: list = []
        self.symbols: list = []

    def __len__(self) -> int:
        return len(self.parents)

    def append(self, parents, symbols) -> None:
        self.parents.append(parents)
        self.symbols.append(symbols)

    def word_to(self, level: int, i: int) -> list[int]:
        """The symbols from the initial pair to pair ``i`` of ``level``."""
        word = []
        for lv in range(level, -1, -1):
            word.append(int(self.symbols[lv][i]))
            i = int(self.parents[lv][i])
        return word[::-1]


def product_search(
    ta: Table, tb: Table, differ: Differ, max_levels: int | None = None
) -> list[int] | None:
    """Shortest word of joint symbol indices (columns of both tables, which must have the same
    number of columns) that leads to a pair of states (p, q) with ``differ(p, q)`` true, or None.

    ``differ`` is vectorised: arrays of states of ``ta`` and ``tb`` -> bool array. The order of
    the search is the one described in the module docstring. Wide levels are expanded with
    numpy (:func:`_wide_level`); narrow ones (at most :data:`NARROW` pairs) in plain Python,
    many levels in a row (:func:`_narrow`). With ``max_levels``, raises ``_GaveUp`` when the
    search would go deeper.
    """
    if ta.num_symbols != tb.num_symbols:
        raise ValueError("the two tables must have the same symbols")
    nb = tb.num_states
    pa = np.array([ta.initial], dtype=np.int64)
    pb = np.array([tb.initial], dtype=np.int64)
    if differ(pa, pb)[0]:
        return []
    seen = _Visited(ta.num_states * nb)
    seen.add(pa * nb + pb)
    levels = _Levels()
    flat: tuple | None = None  # the tables as flat memoryviews, for the narrow phase
    while pa.size:
        if max_levels is not None and len(levels) >= max_levels:
            raise _GaveUp
        if pa.size <= NARROW:
            if flat is None:
                flat = (memoryview(np.ascontiguousarray(ta.delta).reshape(-1)),
                        memoryview(np.ascontiguousarray(tb.delta).reshape(-1)))
            res = _narrow(flat, ta.num_symbols, nb, pa * nb + pb, seen, differ, levels,
                          max_levels)
            if isinstance(res, tuple):
                return levels.word_to(*res)
            if res is None:
                return None
            pa, pb = res // nb, res % nb
            continue
        wide = _wide_level(ta, tb, pa, pb, seen, levels)
        if wide is None:
            return None
        pa, pb = wide
        bad = np.flatnonzero(differ(pa, pb))
        if bad.size:
            return levels.word_to(len(levels) - 1, int(bad[0]))
    return None


def _wide_level(ta: Table, tb: Table, pa: np.ndarray, pb: np.ndarray, seen: _Visited,
                levels: _Levels) -> tuple[np.ndarray, np.ndarray] | None:
    """The next level after the frontier (pa, pb), by numpy: its new pairs in BFS discovery
    order, added to ``seen`` and ``levels``; None when there are none."""
    nb, k = tb.num_states, tb.num_symbols
    sa_all = ta.delta[pa].reshape(-1).astype(np.int64)  # row-major: (parent, symbol)
    sb_all = tb.delta[pb].reshape(-1).astype(np.int64)
    keys = sa_all * nb + sb_all
    fresh = np.flatnonzero(seen.fresh(keys))
    if not fresh.size:
        return None
    _, first = np.unique(keys[fresh], return_index=True)
    fresh = fresh[np.sort(first)]  # first discovery of each new pair, in BFS order
    seen.add(keys[fresh])
    levels.append(fresh // k, fresh % k)
    return sa_all[fresh], sb_all[fresh]


class _Pending:
    """Levels the narrow phase found but has not checked yet, flat: each pair's key, its parent
    index within the previous level and its symbol; level j is ``[starts[j], starts[j + 1])``.
    ``local`` holds the keys, for membership tests."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.keys: list[int] = []
        self.par: list[int] = []
        self.sym: list[int] = []
        self.starts: list[int] = []
        self.local: set[int] = set()

    def flush(self, differ: Differ, nb: int, seen: _Visited,
              levels: _Levels) -> tuple[int, int] | None:
        """Check the pending pairs with one call of ``differ``, move them to ``seen`` and
        ``levels``; (level, index) of the first distinguishing one, else None."""
        if not self.keys:
            return None
        arr = np.array(self.keys, dtype=np.int64)
        bad = np.flatnonzero(differ(arr // nb, arr % nb))
        base = len(levels)
        bounds = self.starts + [len(self.keys)]
        for j in range(len(self.starts)):
            levels.append(self.par[bounds[j]:bounds[j + 1]], self.sym[bounds[j]:bounds[j + 1]])
        seen.add(arr)
        if bad.size:
            i = int(bad[0])
            j = bisect_right(self.starts, i) - 1
            return base + j, i - self.starts[j]
        self.clear()
        return None


def _narrow(flat: tuple, k: int, nb: int, frontier_keys: np.ndarray, seen: _Visited,
            differ: Differ, levels: _Levels, max_levels: int | None):
    """Narrow levels of :func:`product_search` in plain Python, from the frontier's keys
    (p * nb + q).

    Appends each finished level to ``levels``. Returns (level, index) of the first
    distinguishing pair, None when the search is exhausted, or the keys of the current frontier
    (an int64 array) once it is wider than :data:`NARROW` (numpy levels resume).
    """
    frontier = frontier_keys.tolist()
    pending = _Pending()
    cap = float("inf") if max_levels is None else max_levels
    while frontier:
        if len(frontier) > NARROW or len(pending.keys) >= NARROW_BATCH or (
            len(levels) + len(pending.starts) >= cap
        ):
            found = pending.flush(differ, nb, seen, levels)
            if found is not None:
                return found
            if len(frontier) > NARROW:
                return np.array(frontier, dtype=np.int64)
            if len(levels) >= cap:
                raise _GaveUp
        start = len(pending.keys)
        _expand(flat, k, nb, frontier, seen, pending)
        if len(pending.keys) == start:
            break
        pending.starts.append(start)
        frontier = pending.keys[start:]
    return pending.flush(differ, nb, seen, levels)


def _expand(flat: tuple, k: int, nb: int, frontier: list[int], seen: _Visited,
            pending: _Pending) -> None:
    """Append the unvisited successors of the frontier's pairs to ``pending``, in BFS order
    (pairs in order, symbols in order within a pair)."""
    fa, fb = flat
    keys, par, sym, local = pending.keys, pending.par, pending.sym, pending.local
    contains, known = seen.contains, seen.known
    for i, key in enumerate(frontier):
        p, q = divmod(key, nb)
        oa, ob = p * k, q * k
        for c in range(k):
            nk = fa[oa + c] * nb + fb[ob + c]
            if nk in local or nk in known:
                continue
            if contains(nk):
                known.add(nk)
            else:
                local.add(nk)
                keys.append(nk)
                par.append(i)
                sym.append(c)


def _search(a: Automaton, b: Automaton, make_differ: Callable[..., Differ]) -> Word | None:
    ca, cb, steps = joint_symbols(a, b)
    ta = Table(np.asarray(a.table)[:, ca], a.initial, np.zeros(a.num_states, dtype=np.int64))
    tb = Table(np.asarray(b.table)[:, cb], b.initial, np.zeros(b.num_states, dtype=np.int64))
    word = product_search(ta, tb, make_differ(*_outputs(a, b)))
    return None if word is None else [steps[c] for c in word]


def find_counterexample(a: Automaton, b: Automaton, observe: str = "labels") -> Word | None:
    """A shortest word after which ``a`` and ``b`` are observably different, or None when they
    are equivalent under ``observe`` (see module docstring)."""
    check_observe(observe)

    def make(da, fa, db, fb) -> Differ:
        if observe == "acceptance":
            return lambda p, q: fa[p] != fb[q]
        return lambda p, q: (fa[p] != fb[q]) | (da[p] != db[q])

    return _search(a, b, make)


def equivalent(a: Automaton, b: Automaton, observe: str = "labels") -> bool:
    return find_counterexample(a, b, observe) is None


def find_inclusion_counterexample(
    a: Automaton, b: Automaton, observe: str = "acceptance"
) -> Word | None:
    """A shortest word accepted by ``a`` but not by ``b`` (under ``labels``, also a word after
    which their descriptions differ), or None when ``a`` is included in ``b``."""
    check_observe(observe)

    def make(da, fa, db, fb) -> Differ:
        if observe == "acceptance":
            return lambda p, q: fa[p] & ~fb[q]
        return lambda p, q: (fa[p] & ~fb[q]) | (da[p] != db[q])

    return _search(a, b, make)


def included(a: Automaton, b: Automaton, observe: str = "acceptance") -> bool:
    return find_inclusion_counterexample(a, b, observe) is None


def find_counterexample_tables(ta: Table, tb: Table) -> list[int] | None:
    """Equivalence of two tables over the same symbols whose ``outputs`` use the same numbering:
    a shortest distinguishing word of symbol indices, or None.

    The product BFS runs first for up to 64 levels, which settles shallow pairs (random-like
    automata) at once; a deeper pair is decided by Hopcroft's algorithm on the disjoint union of
    the two tables (the initial states are equivalent iff they end in the same block), and only
    when they differ does the product BFS run to the end, to find the shortest word.
    """
    if ta.num_symbols != tb.num_symbols:
        raise ValueError("the two tables must have the same symbols")
    oa, ob = ta.outputs, tb.outputs

    def differ(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return oa[p] != ob[q]

    try:
        return product_search(ta, tb, differ, max_levels=64)
    except _GaveUp:
        pass
    union = Table(
        np.concatenate([ta.delta, tb.delta + ta.num_states]),
        ta.initial,
        np.concatenate([ta.outputs, tb.outputs]),
    )
    block = partition(union)
    if block[ta.initial] == block[ta.num_states + tb.initial]:
        return None
    return product_search(ta, tb, differ)
