"""The fast minimisation engine: Hopcroft's partition refinement vectorised with numpy, for
tables of 10^3 to 10^6 states (:func:`clare.automata.minimize.partition` uses it above a size
threshold; :mod:`clare.automata.hopcroft` is the plain algorithm it must agree with).

Hopcroft, "An n log n algorithm for minimizing states in a finite automaton", 1971; the
refinable-partition bookkeeping follows Valmari & Lehtinen, "Efficient minimization of DFAs with
partial transition functions", STACS 2008, and Knuutila, "Re-describing an algorithm by
Hopcroft", TCS 250, 2001 (splitting a block into several pieces at once and queueing all pieces
but one largest).

*The partition* (:class:`_Partition`) is a permutation ``elems`` of the states in which every
block is a contiguous range ``[first[b], end[b])``, with ``loc`` its inverse, and the transitions
are inverted once into a CSR array (:class:`_Inverse`: for each target, the (source, symbol)
pairs entering it).

*A round* takes *all* queued blocks at once with all symbols, instead of one splitter (block,
symbol) at a time: each state with a transition into a queued block gets the signature "for each
symbol, which queued block it enters (or none)", and every block is split by signature; the
states with no such transition stay together. Refining by several splitters at once is the same
as refining by each in turn, and queueing all pieces of a split block but one largest keeps
Hopcroft's invariant (the partition is stable with respect to every block not queued) and his
bound: a state is in a queued block at most log2(n) times, so the work is O(k n log n), in a few
large numpy operations per round rather than one Python step per state. Signatures are grouped
by a 64-bit hash that is checked exactly (a collision falls back to a lexicographic sort).

*Small rounds*: a deep automaton (a long chain needs one round per state) would pay a vectorised
round's fixed cost n times, so once a round is small the queue is handed to Hopcroft's loop in
plain Python (:func:`_refine_sequential`), one block at a time, which hands it back when the
queued work grows again. Both keep the same invariant, so the hand-overs never change the result.

*Landmark passes*: on large tables a refinement that looks deep is paused, every block is split
by each state's distance to a few small blocks (SciPy's compiled BFS on the reversed
transitions), and Hopcroft goes on from that finer partition. Distances to a union of classes of
the minimal DFA are the same for equivalent states, so this never changes the result; on a chain
(a combination lock) one pass separates every state, on a grid a few do.

Every setting in :class:`Tuning` changes only how the partition is computed, never the result
(tests/automata/test_minimize.py runs each trigger against Moore and plain Hopcroft).
"""

from __future__ import annotations

from array import array
from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from clare.automata.table import Table


@dataclass(frozen=True)
class Tuning:
    """How the engine computes the partition (never what: see module docstring). The defaults
    were chosen on ``benchmarks/automata.py``'s families, 10^3 to 10^6 states."""

    #: A round whose queued blocks have at least this fraction of all transitions entering them
    #: gathers over the whole table (one fancy-index of delta is cheaper than following that
    #: many inverse transitions); smaller rounds follow the inverse (CSR) transitions.
    dense_fraction: float = 0.25
    #: A round with fewer transitions than this entering the queued blocks goes to the plain
    #: Python loop, whose cost per popped block is microseconds instead of the vectorised
    #: round's fixed cost of ~0.1 ms ...
    small_round: int = 300
    #: ... which hands the queue back once more transitions than this enter the queued blocks.
    sequential_budget: int = 2000
    #: Each hand-over converts the partition between numpy arrays and lists (O(n)); after this
    #: many, only rounds below ``small_round / late_round_divisor`` are handed over, so that an
    #: automaton alternating between wide and narrow rounds does not pay O(n) per round.
    max_handovers: int = 32
    late_round_divisor: int = 8
    #: Landmark passes: at most this many per refinement ...
    landmark_passes: int = 3
    #: ... each with up to this many landmark blocks (the first separates the most; later ones
    #: split what is equidistant from it, e.g. the rows of a grid) ...
    landmarks: int = 3
    #: ... on tables with at least this many states (below, even n rounds are cheap) ...
    landmark_min_states: int = 4096
    #: ... triggered by a round small enough for the plain loop, or by this many vectorised
    #: rounds before the first pass (random-like automata finish in fewer than 10) ...
    deep_rounds: int = 24
    #: ... or this many after a pass ...
    landmark_rounds: int = 1
    #: ... and never once the partition has this fraction of n blocks (little work is left).
    landmark_max_blocks: float = 0.95
    #: No pass at all when the first landmark is reached from every state within n / this many
    #: steps: the rounds are then few for their size (a large torus) and a pass does not pay.
    landmark_depth: float = 500
    #: Landmark candidates examined per choice at most (an evenly spaced sample beyond), so
    #: that choosing a landmark stays cheap next to the BFS it starts.
    landmark_candidates: int = 1 << 16


#: The settings :func:`partition` uses unless told otherwise.
DEFAULT = Tuning()


def partition(t: Table, tuning: Tuning = DEFAULT) -> np.ndarray:
    """The coarsest partition of ``t``'s states that respects outputs and transitions:
    ``block[q]``, numbered by smallest member (block 0 holds state 0). Works on all states,
    reachable or not; the same result as :func:`clare.automata.hopcroft.partition`.

    Refinement runs in stages: Hopcroft (:func:`_refine`) until it looks deep, then a landmark
    pass (:func:`_landmark_labels`, exact because a queued block is a union of classes of the
    minimal DFA and equivalent states reach it by the same words) splits every block by
    distances, its pieces queued as a round would queue them (:func:`_split_by_labels`), and
    Hopcroft goes on; at most ``tuning.landmark_passes`` times.
    """
    n = t.num_states
    inverse = _Inverse(t)
    marks = _Landmarks(n)
    passes = tuning.landmark_passes if (n >= tuning.landmark_min_states
                                        and tuning.landmarks > 0) else 0
    part = _Partition.from_labels(t.outputs)
    while True:
        deep = (None if passes <= 0
                else tuning.deep_rounds if passes == tuning.landmark_passes
                else tuning.landmark_rounds)
        if _refine(part, inverse, tuning, deep):
            block_of = part.block_of
            break
        passes -= 1
        labels = _landmark_labels(inverse, part.block_of, part.queue, tuning, marks)
        if labels is None:  # not deep after all: plain Hopcroft goes on from here
            passes = 0
            continue
        if int(labels.max(initial=0)) == n - 1:  # every state alone: nothing left to split
            block_of = labels
            break
        part = _Partition(*_split_by_labels(part.block_of, part.nb, part.queue, labels))
    return _number_by_smallest_member(block_of)


def _number_by_smallest_member(block_of: np.ndarray) -> np.ndarray:
    ids, smallest = np.unique(block_of, return_index=True)
    rank = np.full(int(ids[-1]) + 1, -1, dtype=np.int64)
    rank[ids[np.argsort(smallest, kind="stable")]] = np.arange(ids.size)
    return rank[block_of]


# -- array helpers --------------------------------------------------------------------------

#: Odd 64-bit multipliers for the signature hash, per alphabet size (exactness is checked).
_MULT_CACHE: dict[int, np.ndarray] = {}


def _mult(k: int) -> np.ndarray:
    if k not in _MULT_CACHE:
        _MULT_CACHE[k] = np.random.default_rng(k + 0x5EED).integers(
            0, 2**62, size=k + 1, dtype=np.int64
        ).astype(np.uint64) * np.uint64(2) + np.uint64(1)
    return _MULT_CACHE[k]


def _argsort_stable(keys: np.ndarray) -> np.ndarray:
    """Stable argsort of non-negative integer keys: LSD radix sort on 16-bit digits for keys
    below 2^32 (numpy's stable sort is a radix sort only for 16-bit types), else timsort."""
    keys = np.asarray(keys)
    top = int(keys.max()) if keys.size else 0
    if top < 1 << 16:
        return np.argsort(keys.astype(np.uint16), kind="stable")
    if top >= 1 << 32 or int(keys.min()) < 0:
        return np.argsort(keys, kind="stable")
    order = np.argsort((keys & 0xFFFF).astype(np.uint16), kind="stable")
    return order[np.argsort((keys[order] >> 16).astype(np.uint16), kind="stable")]


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(s, s + l)`` for each (s, l), as one int64 array."""
    lengths = lengths.astype(np.int64)
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(lengths) - lengths
    return np.repeat(starts.astype(np.int64) - offsets, lengths) + np.arange(total, dtype=np.int64)


def _starts(sorted_keys: np.ndarray) -> np.ndarray:
    """Offsets where a new run of equal values begins in ``sorted_keys``."""
    return np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])


def _group_rows(keys: np.ndarray, rows: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Sort rows (with a leading key) into groups of equal (key, row).

    Returns ``order`` (a permutation of the rows) and ``starts`` (group start offsets into it).
    Uses a 64-bit hash, checks it exactly, and falls back to a lexicographic sort on collision.
    """
    mult = _mult(k)
    h = keys.astype(np.uint64) * mult[0]
    with np.errstate(over="ignore"):
        for j in range(k):
            h += rows[:, j].astype(np.uint64) * mult[j + 1]
    order = np.argsort(h)
    hs = h[order]
    new = np.empty(hs.size, dtype=bool)
    new[:1] = True
    np.not_equal(hs[1:], hs[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    # Exactness: every row equals the first row of its hash group.
    dup = np.flatnonzero(~new)
    if not dup.size:
        return order, starts
    head = order[starts[np.searchsorted(starts, dup, side="right") - 1]]
    if (keys[order[dup]] == keys[head]).all() and (rows[order[dup]] == rows[head]).all():
        return order, starts
    order = np.lexsort(tuple(rows[:, j] for j in range(rows.shape[1] - 1, -1, -1)) + (keys,))
    ks, rs = keys[order], rows[order]
    new = np.empty(order.size, dtype=bool)
    new[:1] = True
    new[1:] = (ks[1:] != ks[:-1]) | (rs[1:] != rs[:-1]).any(axis=1)
    return order, np.flatnonzero(new)


# -- the table read backwards ---------------------------------------------------------------


class _Inverse:
    """The transitions of a table read backwards, each form built on first use and kept for
    the whole refinement (a refinement may need none of them)."""

    def __init__(self, t: Table) -> None:
        self.t = t
        self.n, self.k = t.delta.shape

    @cached_property
    def indeg(self) -> np.ndarray:
        """Number of transitions entering each state."""
        return np.bincount(self.t.delta.reshape(-1), minlength=self.n).astype(np.int64)

    @cached_property
    def ptr(self) -> np.ndarray:
        """CSR row pointers: the transitions entering q are ``edges[ptr[q]:ptr[q + 1]]``."""
        ptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(self.indeg, out=ptr[1:])
        return ptr

    @cached_property
    def edges(self) -> np.ndarray:
        """The transitions ``src * k + sym`` sorted by target (stable)."""
        return _argsort_stable(self.t.delta.reshape(-1)).astype(np.int64)

    @cached_property
    def lists(self) -> tuple[array, list[int], list[int]]:
        """``edges``, ``ptr`` and ``indeg`` as Python containers, for the plain loop."""
        edges = array("q")
        edges.frombytes(np.ascontiguousarray(self.edges).tobytes())
        return edges, self.ptr.tolist(), self.indeg.tolist()

    @cached_property
    def sources(self) -> np.ndarray:
        """The source state of each of ``edges`` (int32, for SciPy's graphs)."""
        return (self.edges // self.k).astype(np.int32)

    @cached_property
    def graph(self):
        """The reversed transitions as a SciPy CSR graph (q -> its predecessors)."""
        from scipy.sparse import csr_matrix

        return csr_matrix((np.ones(self.sources.size), self.sources, self.ptr),
                          shape=(self.n, self.n))


# -- Hopcroft's refinement, vectorised --------------------------------------------------------


@dataclass
class _Partition:
    """The refinable partition (Valmari & Lehtinen): block ids ``block_of`` (0..nb-1), the
    states ordered so that every block is the range ``elems[first[b]:end[b]]`` (``loc`` is the
    inverse permutation), and the queued blocks. Arrays hold room for n + 1 blocks."""

    block_of: np.ndarray
    nb: int
    queue: np.ndarray
    elems: np.ndarray = field(init=False)
    loc: np.ndarray = field(init=False)
    first: np.ndarray = field(init=False)
    end: np.ndarray = field(init=False)
    marked: np.ndarray = field(init=False)  # all False between rounds (scratch space)

    def __post_init__(self) -> None:
        n = self.block_of.size
        self.elems = _argsort_stable(self.block_of).astype(np.int64)
        self.loc = np.empty(n, dtype=np.int64)
        self.loc[self.elems] = np.arange(n)
        counts = np.bincount(self.block_of, minlength=self.nb)
        self.first = np.zeros(n + 1, dtype=np.int64)
        self.end = np.zeros(n + 1, dtype=np.int64)
        self.end[: self.nb] = np.cumsum(counts)
        self.first[: self.nb] = self.end[: self.nb] - counts
        self.marked = np.zeros(n, dtype=bool)

    @classmethod
    def from_labels(cls, labels: np.ndarray) -> _Partition:
        """One block per label (numbered in label order), all but one largest queued."""
        labels = labels - labels.min()
        if labels.max() < 2 * labels.size:  # small labels (the usual case): rank by counting
            present = np.bincount(labels) > 0
            block_of = (np.cumsum(present) - 1)[labels]
            nb = int(present.sum())
        else:
            values, block_of = np.unique(labels, return_inverse=True)
            nb = values.size
        sizes = np.bincount(block_of, minlength=nb)
        queue = (np.delete(np.arange(nb), int(np.argmax(sizes))) if nb > 1
                 else np.zeros(0, np.int64))
        return cls(block_of.reshape(-1).astype(np.int64), nb, queue)

    def queued_members(self) -> np.ndarray:
        """The states of the queued blocks."""
        q = self.queue
        return self.elems[_ranges(self.first[q], self.end[q] - self.first[q])]


def _refine(part: _Partition, inverse: _Inverse, tuning: Tuning, deep: int | None) -> bool:
    """Hopcroft's refinement of ``part`` in place, by rounds (module docstring). Returns True
    when the partition is stable; with ``deep``, returns False (a pause) as soon as a round is
    small or ``deep`` rounds have run, unless the partition is nearly discrete."""
    n, k = inverse.n, inverse.k
    indeg = inverse.indeg
    handed_back = False
    handovers = 0
    rounds = 0
    while part.queue.size:
        members = part.queued_members()
        n_in = int(indeg[members].sum())  # transitions entering the queued blocks
        if n_in == 0:
            return True
        small = tuning.small_round if handovers < tuning.max_handovers else (
            tuning.small_round // tuning.late_round_divisor)
        if deep is not None and (rounds >= deep or n_in < small) and (
            part.nb < tuning.landmark_max_blocks * n
        ):
            return False
        rounds += 1
        if n_in < small and not handed_back:
            _hand_to_sequential(part, inverse, tuning.sequential_budget)
            handovers += 1
            handed_back = True
            continue
        handed_back = False
        if n_in >= tuning.dense_fraction * n * k:
            p, sig = _signatures_dense(part, members, inverse.t.delta)
        else:
            p, sig = _signatures_sparse(part, members, inverse)
        if not _split_round(part, p, sig, k):
            part.queue = np.zeros(0, dtype=np.int64)
            return True
    return True


def _signatures_dense(part: _Partition, members: np.ndarray, delta: np.ndarray):
    """The states entering a queued block and their signatures (the queued block entered on
    each symbol, -1: none), by one gather over the whole table."""
    sid = np.full(part.block_of.size, -1, dtype=np.int32)
    sid[members] = part.block_of[members]
    sig_all = sid[delta]
    p = np.flatnonzero(sig_all.max(axis=1) >= 0)
    return p, sig_all[p]


def _signatures_sparse(part: _Partition, members: np.ndarray, inverse: _Inverse):
    """As :func:`_signatures_dense`, following only the transitions into the queued blocks."""
    k = inverse.k
    edges = inverse.edges[_ranges(inverse.ptr[members], inverse.indeg[members])]
    src = edges // k
    sym = edges - src * k
    tgt_block = np.repeat(part.block_of[members], inverse.indeg[members]).astype(np.int32)
    p, pos = np.unique(src, return_inverse=True)
    sig = np.full((p.size, k), -1, dtype=np.int32)
    sig[pos, sym] = tgt_block
    return p, sig


def _split_round(part: _Partition, p: np.ndarray, sig: np.ndarray, k: int) -> bool:
    """Split every block touched by the marked states ``p`` by signature ``sig``: the unmarked
    rest keeps the block's range head, each group of equal signatures gets a range at its tail
    and (but for the first group of a block with no rest) a fresh id; then queue the pieces.
    Returns False when no block splits."""
    states, gcount, gblk = _group_by_block(part.block_of[p], p, sig, k)
    bnew = _starts(gblk)
    tblocks = gblk[bnew]  # the touched blocks
    ngroups = np.diff(np.append(bnew, gblk.size))
    mcount = np.add.reduceat(gcount, bnew)  # marked states per touched block
    rest = part.end[tblocks] - part.first[tblocks] - mcount
    if not ((rest > 0) | (ngroups > 1)).any():
        return False
    thr = part.end[tblocks] - mcount  # where each block's marked tail begins
    _move_to_tails(part, states, thr, mcount)

    # Fresh ids for every group but the first group of a block with no unmarked rest.
    keeps = np.zeros(gblk.size, dtype=bool)
    keeps[bnew] = True
    keeps &= np.repeat(rest, ngroups) == 0
    fresh = ~keeps
    ids = np.repeat(tblocks, ngroups)
    nfresh = int(fresh.sum())
    ids[fresh] = np.arange(part.nb, part.nb + nfresh)
    part.nb += nfresh
    gpos = np.repeat(thr, ngroups) + (np.cumsum(gcount) - gcount) - np.repeat(
        np.cumsum(mcount) - mcount, ngroups
    )
    part.end[tblocks] = thr  # the unmarked rest keeps [first, thr)
    part.first[ids] = gpos
    part.end[ids] = gpos + gcount
    part.block_of[states] = np.repeat(ids, gcount)
    part.queue = _pieces_to_queue(tblocks, rest, ids, gcount, ngroups)
    return True


def _group_by_block(pblock: np.ndarray, p: np.ndarray, sig: np.ndarray, k: int):
    """The marked states sorted by (block, signature group), each group's size and block."""
    m = p.size
    order, gstarts = _group_rows(pblock, sig, k)
    gid = np.zeros(m, dtype=np.int64)
    gid[gstarts[1:]] = 1
    gid = np.cumsum(gid)  # group index of each element of `order`
    by_block = _argsort_stable(pblock[order])  # stable: groups stay contiguous
    order = order[by_block]
    gid = gid[by_block]
    gnew = _starts(gid)
    gcount = np.diff(np.append(gnew, m))
    return p[order], gcount, pblock[order][gnew]


def _move_to_tails(part: _Partition, states: np.ndarray, thr: np.ndarray,
                   mcount: np.ndarray) -> None:
    """Place the marked ``states`` (sorted by block, grouped) at the tails ``[thr, end)`` of
    their blocks, moving the unmarked states found there into the slots they vacate."""
    elems, loc, marked = part.elems, part.loc, part.marked
    marked[states] = True
    cur = loc[states]
    vacated = np.sort(cur[cur < np.repeat(thr, mcount)])
    tail = _ranges(thr, mcount)
    moved = elems[np.sort(tail[~marked[elems[tail]]])]
    elems[vacated] = moved
    loc[moved] = vacated
    elems[tail] = states
    loc[states] = tail
    marked[states] = False


def _pieces_to_queue(tblocks, rest, ids, gcount, ngroups) -> np.ndarray:
    """Every piece of a split block except one largest (the first largest on ties): the
    unmarked rest (it kept the block's id) and the groups."""
    origin = np.concatenate([tblocks[rest > 0], np.repeat(tblocks, ngroups)])
    piece = np.concatenate([tblocks[rest > 0], ids])
    size = np.concatenate([rest[rest > 0], gcount])
    srt = _argsort_stable(origin)
    origin, piece, size = origin[srt], piece[srt], size[srt]
    ostart = _starts(origin)
    npieces = np.diff(np.append(ostart, origin.size))
    big = np.repeat(np.maximum.reduceat(size, ostart), npieces)
    is_max = np.flatnonzero(size == big)
    first_max = is_max[np.r_[True, origin[is_max[1:]] != origin[is_max[:-1]]]]
    take = np.ones(piece.size, dtype=bool)
    take[first_max] = False
    take &= np.repeat(npieces > 1, npieces)
    return piece[take]


# -- Hopcroft's loop in plain Python, for small rounds -------------------------------------


def _hand_to_sequential(part: _Partition, inverse: _Inverse, budget: int) -> None:
    """Run :func:`_refine_sequential` on ``part`` (converted to lists and back)."""
    nb = part.nb
    elems, loc, block_of, fe, queue = _refine_sequential(
        inverse.k, *inverse.lists, part.elems, part.loc, part.block_of,
        part.first[:nb], part.end[:nb], part.queue, budget,
    )
    part.elems, part.loc, part.block_of, part.queue = elems, loc, block_of, queue
    part.nb = nb = fe.shape[1]
    part.first[:nb], part.end[:nb] = fe


def _refine_sequential(
    k: int,
    inv_arr: array,
    ptr: list[int],
    indeg: list[int],
    elems_np: np.ndarray,
    loc_np: np.ndarray,
    block_np: np.ndarray,
    first_np: np.ndarray,
    end_np: np.ndarray,
    queue_np: np.ndarray,
    budget: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hopcroft's loop in plain Python, one queued block at a time, on the partition as lists.

    A popped block C splits every block by "the set of symbols on which a state enters C"
    (:func:`_split_sequential`). Stops when the queue is empty or the transitions entering the
    queued blocks exceed ``budget``. Returns elems, loc, block_of, (first, end) and the queue.
    """
    s = _Lists(elems_np.tolist(), loc_np.tolist(), block_np.tolist(), first_np.tolist(),
               end_np.tolist(), _block_in(block_np, indeg, first_np.size), indeg)
    queue = deque(queue_np.tolist())
    queued = [False] * len(s.first)
    pending = 0  # transitions entering the queued blocks
    for b in queue:
        queued[b] = True
        pending += s.blk_in[b]
    while queue and pending <= budget:
        c = queue.popleft()
        queued[c] = False
        pending -= s.blk_in[c]
        sig: dict[int, int] = {}  # state -> bit mask of the symbols on which it enters C
        for q in s.elems[s.first[c]:s.end[c]]:
            for e in inv_arr[ptr[q]:ptr[q + 1]]:
                p, a = divmod(e, k)
                sig[p] = sig.get(p, 0) | (1 << a)
        touched: dict[int, dict[int, list[int]]] = {}  # block -> mask -> states
        block_of = s.block_of
        for p, mask in sig.items():
            groups = touched.get(block_of[p])
            if groups is None:
                touched[block_of[p]] = {mask: [p]}
            elif mask in groups:
                groups[mask].append(p)
            else:
                groups[mask] = [p]
        for b, groups in touched.items():
            pending += _split_sequential(s, b, groups, queue, queued)
    return (
        np.array(s.elems, dtype=np.int64),
        np.array(s.loc, dtype=np.int64),
        np.array(s.block_of, dtype=np.int64),
        np.array([s.first, s.end], dtype=np.int64),
        np.array(list(queue), dtype=np.int64),
    )


@dataclass
class _Lists:
    """The partition of :class:`_Partition` as Python lists, and per block the number of
    transitions entering it (``blk_in``)."""

    elems: list[int]
    loc: list[int]
    block_of: list[int]
    first: list[int]
    end: list[int]
    blk_in: list[int]
    indeg: list[int]


def _split_sequential(s: _Lists, b: int, groups: dict[int, list[int]], queue: deque,
                      queued: list[bool]) -> int:
    """Split block ``b`` into its unmarked rest and ``groups`` (marked states by mask); a split
    block that is still queued has all its pieces queued, any other all but one largest
    (Hopcroft's rule). Returns the change in the transitions entering queued blocks."""
    first, end, blk_in, indeg = s.first, s.end, s.blk_in, s.indeg
    if len(groups) == 1:
        (marked,) = groups.values()
        if len(marked) == end[b] - first[b]:
            return 0  # b lies inside the splitter's preimage on one mask: not cut
    else:
        marked = [p for g in groups.values() for p in g]
    rest = end[b] - first[b] - len(marked)
    # Move the marked states to the tail of b, grouped (each swap places one for good).
    elems, loc = s.elems, s.loc
    thr = end[b] - len(marked)
    t = thr
    for p in marked:
        x = elems[t]
        at = loc[p]
        elems[at] = x
        loc[x] = at
        elems[t] = p
        loc[p] = t
        t += 1
    was_queued = queued[b]
    change = -blk_in[b] if was_queued else 0
    pieces = [b] if rest else []
    sizes = [rest] if rest else []
    pos = thr
    end[b] = thr
    for g in groups.values():
        g_in = 0
        for p in g:
            g_in += indeg[p]
        if not pieces:  # no unmarked rest: the first group keeps b's id (and its share of
            nid = b  # blk_in[b], which the other groups' shares leave below)
        else:
            nid = len(first)
            first.append(0)
            end.append(0)
            queued.append(False)
            blk_in.append(g_in)
            blk_in[b] -= g_in
            for p in g:
                s.block_of[p] = nid
        first[nid] = pos
        pos += len(g)
        end[nid] = pos
        pieces.append(nid)
        sizes.append(len(g))
    return change + _queue_pieces(blk_in, b, pieces, sizes, was_queued, queue, queued)


def _queue_pieces(blk_in: list[int], b: int, pieces: list[int], sizes: list[int],
                  was_queued: bool, queue: deque, queued: list[bool]) -> int:
    """Hopcroft's rule for the pieces of a split block ``b``: all of them queued if ``b`` was
    (it still is), else all but one largest. Returns the transitions entering the pieces that
    are queued now."""
    change = 0
    if was_queued:
        for nid in pieces:
            change += blk_in[nid]
            if nid != b:
                queued[nid] = True
                queue.append(nid)
    else:
        largest = sizes.index(max(sizes))
        for i, nid in enumerate(pieces):
            if i != largest:
                queued[nid] = True
                queue.append(nid)
                change += blk_in[nid]
    return change


def _block_in(block_of: np.ndarray, indeg: list[int], nb: int) -> list[int]:
    """Per block, the number of transitions entering its states."""
    weights = np.asarray(indeg, dtype=np.float64)
    return np.bincount(block_of, weights=weights, minlength=nb).astype(np.int64).tolist()


# -- landmark passes ---------------------------------------------------------------------------


class _Landmarks:
    """What the landmark passes of one refinement remember: every state's distance to the
    nearest landmark so far (``far``), the landmarks used, and the first landmark's depth."""

    def __init__(self, n: int) -> None:
        self.far = np.full(n, n + 1, dtype=np.int64)
        self.used: set[int] = set()
        self.depth: int | None = None


def _split_by_labels(
    block_of: np.ndarray, nb: int, queue: np.ndarray, labels: np.ndarray
) -> tuple[np.ndarray, int, np.ndarray]:
    """Split every block by ``labels`` (0..m-1, each label inside one block) in Hopcroft's way:
    one largest piece of each block keeps its id, the others get fresh ids and are queued (a
    block that was queued stays queued, so all its pieces are). Returns block_of, nb, queue."""
    m = int(labels.max()) + 1
    blk = np.empty(m, dtype=np.int64)
    blk[labels] = block_of
    size = np.bincount(labels, minlength=m)
    order = np.lexsort((np.arange(m), -size, blk))  # by block, then largest first
    keep = np.r_[True, blk[order][1:] != blk[order][:-1]]
    ids = np.empty(m, dtype=np.int64)
    ids[order[keep]] = blk[order[keep]]
    fresh = order[~keep]
    ids[fresh] = nb + np.arange(fresh.size)
    return ids[labels], nb + fresh.size, np.concatenate([queue, ids[fresh]])


def _landmark_labels(
    inverse: _Inverse, block_of: np.ndarray, queue: np.ndarray, tuning: Tuning,
    marks: _Landmarks,
) -> np.ndarray | None:
    """The current partition split by every state's distance to each of up to
    ``tuning.landmarks`` landmark blocks (-1: cannot reach it), as labels 0..m-1; None when
    this is the first pass and the first landmark is reached from everywhere within
    n / ``tuning.landmark_depth`` steps.

    The first landmark is a smallest queued block (the newest information), the others
    smallest blocks; each is chosen farthest (by the distances computed so far) from the
    landmarks of this and earlier passes. Any choice is exact; a spread-out one separates more.
    """
    n = inverse.n
    sizes = np.bincount(block_of)
    queued = np.unique(queue)
    pools = [queued[sizes[queued] == sizes[queued].min()],
             np.flatnonzero(sizes == sizes[sizes > 0].min())]
    cols = [block_of]
    for i in range(tuning.landmarks):
        rep = _landmark_candidates(block_of, pools[min(i, 1)], tuning.landmark_candidates)
        score = np.where(np.isin(rep, list(marks.used)), -1, marks.far[rep])
        best = int(np.argmax(score))
        if score[best] < 0:
            if i == 0:
                continue
            break
        marks.used.add(int(rep[best]))
        d = _distances_to(inverse, np.flatnonzero(block_of == block_of[rep[best]]))
        cols.append(d)
        if marks.depth is None:
            marks.depth = int(d.max(initial=0))
            if marks.depth < n / tuning.landmark_depth:
                return None
        np.minimum(marks.far, np.where(d < 0, n + 1, d), out=marks.far)
    order = np.lexsort(cols[::-1])
    rows = np.stack([c[order] for c in cols], axis=1)
    new = np.r_[True, (rows[1:] != rows[:-1]).any(axis=1)]
    labels = np.empty(n, dtype=np.int64)
    labels[order] = np.cumsum(new) - 1
    return labels


def _landmark_candidates(block_of: np.ndarray, cand: np.ndarray, most: int) -> np.ndarray:
    """The smallest member of each candidate block (of an evenly spaced sample of at most
    about ``most`` of them)."""
    if cand.size > most:
        cand = cand[:: cand.size // most + 1]
    hit = np.flatnonzero(np.isin(block_of, cand))
    _, firsts = np.unique(block_of[hit], return_index=True)
    return hit[firsts]


def _distances_to(inverse: _Inverse, targets: np.ndarray) -> np.ndarray:
    """Length of a shortest word from every state into ``targets`` (-1: none): SciPy's compiled
    BFS on the reversed transitions from a virtual source entering every target, then depths
    in the BFS tree by pointer jumping (log2(depth) numpy passes)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = inverse.n
    if targets.size == 1:  # one target: BFS from it on the reversed graph, built once
        graph, root, size = inverse.graph, int(targets[0]), n
    else:
        indices = np.concatenate([inverse.sources, targets.astype(np.int32)])
        indptr = np.append(inverse.ptr, inverse.ptr[-1] + targets.size)
        graph = csr_matrix((np.ones(indices.size), indices, indptr), shape=(n + 1, n + 1))
        root, size = n, n + 1
    order, pred = breadth_first_order(graph, root, directed=True, return_predecessors=True)
    # Positions in BFS order; par[i] is the position of the parent of order[i] (root: itself).
    pos = np.empty(size, dtype=np.int64)
    pos[order] = np.arange(order.size)
    par = np.zeros(order.size, dtype=np.int64)
    par[1:] = pos[pred[order[1:]]]
    depth = np.ones(order.size, dtype=np.int64)
    depth[0] = 0
    while par.any():
        depth += depth[par]
        par = par[par]
    dist = np.full(size, -1, dtype=np.int64)
    dist[order] = depth - (size - n)
    return dist[:n]
