"""Numba kernel of the ILS: one descent of 2-opt, Or-opt and Lin-Kernighan moves, kicks, undo.

A tour is an array ``t`` of nodes with its inverse ``pos``; both change in place. Every change
is one of two array operations, each journalled so that a rejected kick is undone at the cost
of the work it caused, not of the tour's length:

* a reversal of a stretch of positions (a 2-opt flip), of the shorter side of the tour (a
  reversed complement is the same cyclic tour);
* a rotation that swaps two adjacent blocks (a segment insertion), of the two shortest of the
  three paths the move cuts the tour into.

Both keep ``w`` (the length of the tour edge after each position) up to date, so the moves read
tour edges from this small array; only the new edges are looked up in the leg matrix.

The descent takes active nodes from a FIFO queue ("don't-look bits", Bentley 1992), so after a
local kick only the kicked neighbourhood is searched again, and tries at each node, cheapest
first:

* 2-opt over the node's candidate neighbours;
* Or-opt (``or_opt``): move a segment of 1-3 nodes with the node at one end next to one of its
  candidates, in either orientation (Or 1976);
* a Lin-Kernighan move (``depth`` >= 1) whose basis step is a sequential 3-opt move (the
  pure segment insertion of any length, "or-3opt", among them), as in LKH (Helsgaun 2000):
  a step that does not close into a shorter tour applies its best open move (largest partial
  gain, still positive) and continues from the new open edge, up to ``depth`` steps; an edge
  the move added is not removed again and a removed one not added back. ``depth`` 1 is plain
  3-opt.

:func:`iterated_local_search` runs the kicks: a double bridge of three consecutive blocks
(x B C D y -> x D C B y, four new edges no single 2-opt or 3-opt move undoes, Martin, Otto &
Felten 1991), a swap of two blocks, or a double bridge between nodes found by random walks on
the candidate graph; the kicked tour is re-optimised around its end nodes and
kept when it is no longer than the best tour of the current walk plus a slack
("record-to-record travel", Dueck 1993), else undone. A walk that has not improved its record
for ``restart_after`` kicks restarts from the best tour under several block double bridges. The
kernel reads no clock and draws no random numbers: the caller passes the kicks, so the same
kicks give the same tour.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from weldpath.sequencing.length import route_length

#: journal entry kinds: reversal of ``len`` positions from ``start``; rotation of ``a + b``
#: positions from ``start`` (block of ``a`` then block of ``b`` -> ``b`` then ``a``)
_REV = 0
_ROT = 1


@njit(cache=True)
def neighbour_lists(d: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """The ``k`` nearest other nodes of every node, nearest first (ties: lowest index).

    One pass over each row keeping the ``k`` best in insertion order: O(n k) per row instead
    of a full sort, with the same lists as a stable argsort.
    """
    n = d.shape[0]
    k = min(k, n - 1)
    out = np.empty((n, k), dtype=np.int64)
    best = np.empty(k, dtype=np.float64)
    for a in range(n):
        m = 0
        for j in range(n):
            if j == a:
                continue
            x = d[a, j]
            if m == k and x >= best[k - 1]:
                continue
            q = m if m < k else k - 1  # the slot freed (or the last one, pushed out)
            while q > 0 and best[q - 1] > x:  # after any equal one: stable
                best[q] = best[q - 1]
                out[a, q] = out[a, q - 1]
                q -= 1
            best[q] = x
            out[a, q] = j
            if m < k:
                m += 1
    return out


@njit(cache=True)
def candidate_lengths(d: np.ndarray, nb: np.ndarray) -> np.ndarray:  # pragma: no cover
    """``d[a, nb[a, i]]``: the candidate legs in one small array, read far more often than the
    rest of the matrix."""
    out = np.empty(nb.shape, dtype=np.float64)
    for a in range(nb.shape[0]):
        for i in range(nb.shape[1]):
            out[a, i] = d[a, nb[a, i]]
    return out


@njit(cache=True)
def nearest_neighbour_tour(d: np.ndarray, first: int) -> np.ndarray:  # pragma: no cover
    """Greedy nearest-neighbour tour from ``first`` (ties: lowest index)."""
    n = d.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    t = np.empty(n, dtype=np.int64)
    cur = first
    seen[cur] = True
    t[0] = cur
    for s in range(1, n):
        best = -1
        bd = np.inf
        for j in range(n):
            if not seen[j] and (best < 0 or d[cur, j] < bd):
                bd = d[cur, j]
                best = j
        seen[best] = True
        t[s] = best
        cur = best
    return t


# --- array operations (raw, then journalled) ---------------------------------------------
#
# ``w[q]`` is the length of the tour edge between positions q and q + 1 (cyclically), kept
# up to date by the two raw operations: the moves read a tour edge's length from this small
# array instead of from the (large, randomly accessed) leg matrix.


@njit(cache=True)
def edge_lengths(d: np.ndarray, t: np.ndarray, w: np.ndarray) -> None:  # pragma: no cover
    """Fill ``w`` with the tour's edge lengths by position, and nothing else."""
    n = t.shape[0]
    for q in range(n - 1):
        w[q] = d[t[q], t[q + 1]]
    w[n - 1] = d[t[n - 1], t[0]]


@njit(cache=True)
def _reverse_raw(
    d: np.ndarray, t: np.ndarray, pos: np.ndarray, w: np.ndarray, s: int, length: int
) -> None:  # pragma: no cover
    """Reverse the ``length`` positions from ``s`` (cyclically)."""
    n = t.shape[0]
    i = s
    j = s + length - 1
    if j >= n:
        j -= n
    for _ in range(length // 2):
        a = t[i]
        b = t[j]
        t[i] = b
        pos[b] = i
        t[j] = a
        pos[a] = j
        i += 1
        if i == n:
            i = 0
        j -= 1
        if j < 0:
            j = n - 1
    # the inner edges s .. s+length-2 reverse their order; the two boundary edges are new
    i = s
    j = s + length - 2
    if j >= n:
        j -= n
    for _ in range((length - 1) // 2):
        x = w[i]
        w[i] = w[j]
        w[j] = x
        i += 1
        if i == n:
            i = 0
        j -= 1
        if j < 0:
            j = n - 1
    before = s - 1 if s > 0 else n - 1
    last = (s + length - 1) % n
    w[before] = d[t[before], t[s]]
    w[last] = d[t[last], t[(last + 1) % n]]


@njit(cache=True)
def _rotate_raw(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    s: int,
    a: int,
    b: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
) -> None:  # pragma: no cover
    """Positions ``s..s+a+b-1`` hold block A (``a``) then B (``b``); make them B then A.

    The shorter block goes through ``buf`` (its inner edge lengths through ``wbuf``), the
    longer one shifts in place with its inner edges; the three boundary edges are new.
    """
    n = t.shape[0]
    if a <= b:
        x = s
        for q in range(a):
            buf[q] = t[x]
            wbuf[q] = w[x]
            x = x + 1 if x + 1 < n else 0
        y = s  # write position; x: read position (a ahead)
        for _ in range(b):
            node = t[x]
            t[y] = node
            pos[node] = y
            w[y] = w[x]
            x = x + 1 if x + 1 < n else 0
            y = y + 1 if y + 1 < n else 0
        for q in range(a):
            t[y] = buf[q]
            pos[buf[q]] = y
            w[y] = wbuf[q]
            y = y + 1 if y + 1 < n else 0
    else:
        x = (s + a) % n
        for q in range(b):
            buf[q] = t[x]
            wbuf[q] = w[x]
            x = x + 1 if x + 1 < n else 0
        x = (s + a - 1) % n  # read position, walking back; y: write position (b ahead)
        y = (s + a + b - 1) % n
        for _ in range(a):
            node = t[x]
            t[y] = node
            pos[node] = y
            w[y] = w[x]
            x = x - 1 if x > 0 else n - 1
            y = y - 1 if y > 0 else n - 1
        y = s
        for q in range(b):
            t[y] = buf[q]
            pos[buf[q]] = y
            w[y] = wbuf[q]
            y = y + 1 if y + 1 < n else 0
    # w moved with its node (the edge to the next position): the last node of each block and
    # the node before the range have a new next node
    before = s - 1 if s > 0 else n - 1
    mid = (s + b - 1) % n
    last = (s + a + b - 1) % n
    w[before] = d[t[before], t[s]]
    w[mid] = d[t[mid], t[(mid + 1) % n]]
    w[last] = d[t[last], t[(last + 1) % n]]


@njit(cache=True)
def _log(
    jour: np.ndarray, jn: np.ndarray, kind: int, s: int, a: int, b: int
) -> None:  # pragma: no cover
    """Append an operation to the journal (counted even when it no longer fits)."""
    k = jn[0]
    if k < jour.shape[0]:
        jour[k, 0] = kind
        jour[k, 1] = s
        jour[k, 2] = a
        jour[k, 3] = b
    jn[0] = k + 1


@njit(cache=True)
def _reverse(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    i: int,
    j: int,
    jour: np.ndarray,
    jn: np.ndarray,
) -> None:  # pragma: no cover
    """Reverse the forward stretch of positions i..j, or its shorter complement; journalled."""
    n = t.shape[0]
    length = (j - i) % n + 1
    if 2 * length > n:
        i = (j + 1) % n
        length = n - length
    if length < 2:
        return
    _reverse_raw(d, t, pos, w, i, length)
    _log(jour, jn, _REV, i, length, 0)


@njit(cache=True)
def _swap_paths(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    s: int,
    l1: int,
    l2: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
) -> None:  # pragma: no cover
    """Cut the cycle into P1 (``l1`` positions from ``s``), P2 (``l2``) and P3 (the rest) and
    make it P2 P1 P3, by swapping the two shortest (P2 P1 P3, P1 P3 P2 and P3 P2 P1 are the
    same cyclic tour); journalled."""
    n = t.shape[0]
    l3 = n - l1 - l2
    if l3 >= l1 and l3 >= l2:
        s, a, b = s, l1, l2
    elif l1 >= l2:
        s, a, b = (s + l1) % n, l2, l3
    else:
        s, a, b = (s + l1 + l2) % n, l3, l1
    if a == 0 or b == 0:
        return
    _rotate_raw(d, t, pos, w, s, a, b, buf, wbuf)
    _log(jour, jn, _ROT, s, a, b)


@njit(cache=True)
def undo(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    mark: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
) -> None:  # pragma: no cover
    """Undo the journalled operations after the first ``mark``, newest first."""
    for k in range(jn[0] - 1, mark - 1, -1):
        if jour[k, 0] == _REV:
            _reverse_raw(d, t, pos, w, jour[k, 1], jour[k, 2])
        else:
            _rotate_raw(d, t, pos, w, jour[k, 1], jour[k, 3], jour[k, 2], buf, wbuf)
    jn[0] = mark


@njit(cache=True)
def _step(t: np.ndarray, pos: np.ndarray, x: int, direction: int) -> int:  # pragma: no cover
    """The node after ``x`` walking the tour forward (direction 0) or backward (1)."""
    n = t.shape[0]
    if direction == 0:
        q = pos[x] + 1
        return t[0] if q == n else t[q]
    q = pos[x] - 1
    return t[n - 1] if q < 0 else t[q]


@njit(cache=True)
def _edge(w: np.ndarray, pos: np.ndarray, x: int, direction: int) -> float:  # pragma: no cover
    """Length of the tour edge from ``x`` to the next node in ``direction``."""
    if direction == 0:
        return w[pos[x]]
    q = pos[x] - 1
    return w[w.shape[0] - 1] if q < 0 else w[q]


@njit(cache=True)
def _steps(pos: np.ndarray, a: int, x: int, direction: int) -> int:  # pragma: no cover
    """How many steps from ``a`` to ``x`` walking in ``direction``."""
    r = pos[x] - pos[a] if direction == 0 else pos[a] - pos[x]
    return r + pos.shape[0] if r < 0 else r


@njit(cache=True)
def flip(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    a: int,
    b: int,
    c: int,
    e: int,
    jour: np.ndarray,
    jn: np.ndarray,
) -> None:  # pragma: no cover
    """2-opt: replace tour edges (a, b) and (c, e) by (a, c) and (b, e).

    ``b`` must follow ``a`` and ``e`` follow ``c`` in the same walking direction (either one).
    """
    if _step(t, pos, a, 0) == b:
        _reverse(d, t, pos, w, pos[b], pos[c], jour, jn)
    else:
        _reverse(d, t, pos, w, pos[c], pos[b], jour, jn)


@njit(cache=True)
def move_segment(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    f: int,
    k: int,
    u: int,
    rev: bool,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
) -> None:  # pragma: no cover
    """Move the forward segment of ``k`` nodes from ``f`` into the tour edge after ``u``
    (``u`` outside it): u f .. v, or reversed (u .. f v) with ``rev``."""
    n = t.shape[0]
    i = pos[f]
    stretch = (pos[u] - i - k) % n + 1  # the nodes after the segment, up to u
    _swap_paths(d, t, pos, w, i, k, stretch, buf, wbuf, jour, jn)  # keeps the orientation
    if rev:
        a = pos[f]
        _reverse(d, t, pos, w, a, (a + k - 1) % n, jour, jn)


@njit(cache=True)
def segment_kick(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    i: int,
    l1: int,
    l2: int,
    l3: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    out: np.ndarray,
) -> float:  # pragma: no cover
    """Kick after position ``i``: blocks B, C, D of ``l1``, ``l2``, ``l3`` nodes become D C B
    (a double bridge; with ``l3 = 0`` B and C swap, a 3-change). Needs ``l1, l2 >= 1``,
    ``l3 >= 0`` and ``l1 + l2 + l3 + 2 <= n`` (the callers check it; longer blocks overlap and
    the journal could not undo the kick). Returns the length change; the end nodes of the
    changed edges go into ``out[:8]``."""
    n = t.shape[0]
    o = out
    o[0] = t[i % n]
    o[1] = t[(i + 1) % n]
    o[2] = t[(i + l1) % n]
    o[3] = t[(i + l1 + 1) % n]
    o[4] = t[(i + l1 + l2) % n]
    o[5] = t[(i + l1 + l2 + 1) % n]
    o[6] = t[(i + l1 + l2 + l3) % n]
    o[7] = t[(i + l1 + l2 + l3 + 1) % n]
    if l3 == 0:
        delta = d[o[0], o[3]] + d[o[4], o[1]] + d[o[2], o[5]]
        delta -= d[o[0], o[1]] + d[o[2], o[3]] + d[o[4], o[5]]
        _swap_paths(d, t, pos, w, (i + 1) % n, l1, l2, buf, wbuf, jour, jn)
        return delta
    delta = d[o[0], o[5]] + d[o[6], o[3]] + d[o[4], o[1]] + d[o[2], o[7]]
    delta -= d[o[0], o[1]] + d[o[2], o[3]] + d[o[4], o[5]] + d[o[6], o[7]]
    _swap_paths(d, t, pos, w, (i + 1) % n, l1, l2 + l3, buf, wbuf, jour, jn)  # BCD -> CDB
    _swap_paths(d, t, pos, w, pos[o[3]], l2, l3, buf, wbuf, jour, jn)  # CDB -> DCB
    return delta


# --- moves -------------------------------------------------------------------------------


@njit(cache=True)
def _has(edges: np.ndarray, m: int, a: int, b: int) -> bool:  # pragma: no cover
    """Whether the undirected edge (a, b) is among the first ``m`` rows of ``edges``."""
    for s in range(m):
        u = edges[s, 0]
        v = edges[s, 1]
        if (u == a and v == b) or (u == b and v == a):
            return True
    return False


@njit(cache=True)
def try_two_opt(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    a: int,
    eps: float,
    jour: np.ndarray,
    jn: np.ndarray,
    out: np.ndarray,
) -> float:  # pragma: no cover
    """First improving 2-opt move at ``a``; returns the gain (0 if none), its 4 nodes in out."""
    for direction in range(2):
        b = _step(t, pos, a, direction)
        dab = _edge(w, pos, a, direction)
        for kk in range(nb.shape[1]):
            c = nb[a, kk]
            g1 = dab - nbd[a, kk]
            if g1 <= eps:
                break
            e = _step(t, pos, c, direction)
            if c == b or e == a:
                continue
            gain = g1 + _edge(w, pos, c, direction) - d[b, e]
            if gain > eps:
                flip(d, t, pos, w, a, b, c, e, jour, jn)
                out[0] = a
                out[1] = b
                out[2] = c
                out[3] = e
                return gain
    return 0.0


@njit(cache=True)
def try_or_opt(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    a: int,
    eps: float,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    out: np.ndarray,
) -> float:  # pragma: no cover
    """First improving Or-opt move of a 1-3 node segment with ``a`` at one end; the gain.

    The segment a .. s1 (``sl`` nodes walking in ``direction``) leaves p -> a and s1 -> nx
    (joined p -> nx) and goes between a candidate ``c`` of ``a`` and either tour neighbour
    ``c2`` of ``c``, with a next to c and s1 next to c2 (so both orientations are tried).
    Writes the six end nodes into ``out``.
    """
    n = t.shape[0]
    if n < 8:
        return 0.0
    k = nb.shape[1]
    pa = pos[a]
    for direction in range(2):
        sgn = 1 if direction == 0 else -1
        p = _step(t, pos, a, 1 - direction)
        dpa = _edge(w, pos, a, 1 - direction)
        s1 = a
        for sl in range(1, 4):
            if sl > 1:
                s1 = t[(pa + sgn * (sl - 1)) % n]
            nx = t[(pa + sgn * sl) % n]
            g0 = dpa + _edge(w, pos, s1, direction) - d[p, nx]
            if g0 <= eps:
                continue
            for kk in range(k):
                c = nb[a, kk]
                g1 = g0 - nbd[a, kk]
                if g1 <= eps:
                    break
                if _steps(pos, a, c, direction) < sl:  # c inside the segment
                    continue
                for side in range(2):
                    c2 = _step(t, pos, c, side)
                    if _steps(pos, a, c2, direction) < sl:  # (c, c2) touches the segment
                        continue
                    gain = g1 + _edge(w, pos, c, side) - d[s1, c2]
                    if gain > eps:
                        f = a if direction == 0 else s1  # the segment's first node, forward
                        if side == 0:  # edge c -> c2, a next to c
                            move_segment(d, t, pos, w, f, sl, c, f != a, buf, wbuf, jour, jn)
                        else:  # edge c2 -> c, s1 next to c2
                            move_segment(d, t, pos, w, f, sl, c2, f != s1, buf, wbuf, jour, jn)
                        out[0] = p
                        out[1] = nx
                        out[2] = a
                        out[3] = s1
                        out[4] = c
                        out[5] = c2
                        return gain
    return 0.0


@njit(cache=True)
def _apply3(
    d: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    case: int,
    direction: int,
    t1: int,
    t2: int,
    t3: int,
    t4: int,
    t5: int,
    t6: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
) -> None:  # pragma: no cover
    """Apply a sequential 3-opt move of :func:`lk_move` (``case`` 1-3; 0: its 2-opt close)."""
    if case == 0:  # t1 t2 .. t4 t3 -> t1 t4 .. t2 t3
        flip(d, t, pos, w, t1, t2, t4, t3, jour, jn)
    elif case == 1:  # two sequential 2-opt flips
        flip(d, t, pos, w, t1, t2, t4, t3, jour, jn)
        flip(d, t, pos, w, t1, t4, t6, t5, jour, jn)
    elif case == 2:  # t1 [t2..t5][t6..t3] t4 -> t1 [t6..t3][t2..t5] t4: a block swap
        r5 = _steps(pos, t2, t5, direction)
        r3 = _steps(pos, t2, t3, direction)
        if direction == 0:
            _swap_paths(d, t, pos, w, pos[t2], r5 + 1, r3 - r5, buf, wbuf, jour, jn)
        else:
            _swap_paths(d, t, pos, w, pos[t3], r3 - r5, r5 + 1, buf, wbuf, jour, jn)
    else:  # t1 [t2..t6][t5..t3] t4 -> t1 [t6..t2][t3..t5] t4: both blocks reversed
        flip(d, t, pos, w, t1, t2, t6, t5, jour, jn)
        flip(d, t, pos, w, t2, t5, t3, t4, jour, jn)


@njit(cache=True)
def lk_move(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    t1: int,
    eps: float,
    depth: int,
    width: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    rem: np.ndarray,
    add: np.ndarray,
    out: np.ndarray,
    cnt: np.ndarray,
) -> float:  # pragma: no cover
    """A Lin-Kernighan move from ``t1`` of up to ``depth`` sequential 3-opt steps; the gain.

    Each step breaks the open edge (t1, t2), joins t2 to a candidate t3, breaks (t3, t4) with
    t4 either tour neighbour of t3, and either closes (t4, t1) (a 2-opt move) or joins t4 to a
    candidate t5 and breaks (t5, t6), closing (t6, t1): with t4 before t3 two sequential
    flips; with t4 after t3, t5 must lie on t2 .. t3, and t6 after t5 swaps the blocks
    t2 .. t5 and t6 .. t3 (segment insertion of any length) while t6 before t5 reverses both
    in place. Every partial gain must stay positive (the gain criterion). The first step that
    closes into a shorter tour is applied and ends the move. Otherwise the step with the
    largest open gain is applied, provided that gain exceeds the edge from t6 to its nearest
    candidate (else no next step can keep it positive), and the move continues from
    (t1, t6); a continuation breaks no edge the move added and adds none it broke. Steps after
    the first scan the ``width`` nearest candidates only. A move that ends without a gain is
    undone through the journal, so the tour improves by the gain returned or is unchanged
    (0). The nodes of the changed edges go into ``out[:cnt[0]]``.
    """
    n = t.shape[0]
    if n < 8:
        return 0.0
    k = nb.shape[1]
    d1 = d[t1]  # closing legs all end at t1: one row of the matrix
    for first in range(2):
        t2 = _step(t, pos, t1, first)
        mark = jn[0]
        g = _edge(w, pos, t1, first)
        rem[0, 0] = t1
        rem[0, 1] = t2
        nr = 1
        na = 0
        out[0] = t1
        out[1] = t2
        m = 2
        for level in range(depth):
            direction = 0 if _step(t, pos, t1, 0) == t2 else 1
            back = 1 - direction
            succ2 = _step(t, pos, t2, direction)
            deeper = level + 1 < depth
            kw = k if level == 0 else min(k, width)
            bg = -np.inf
            bcase = -1
            b3 = b4 = b5 = b6 = -1
            p2 = pos[t2]
            for i3 in range(kw):
                t3 = nb[t2, i3]
                g1 = g - nbd[t2, i3]
                if g1 <= eps:
                    break
                if t3 == t1 or t3 == succ2:  # noqa: SIM109 (Numba)
                    continue
                p3 = pos[t3]
                r3 = p3 - p2 if direction == 0 else p2 - p3
                if r3 < 0:
                    r3 += n
                for side in range(2):
                    # side 0: t4 before t3 (t1 t2 .. t4 t3); side 1: after (t1 t2 .. t3 t4)
                    d4 = back if side == 0 else direction
                    if d4 == 0:
                        q4 = p3 + 1 if p3 + 1 < n else 0
                        e34 = w[p3]
                        o4 = q4 + 1 if q4 + 1 < n else 0
                    else:
                        q4 = p3 - 1 if p3 > 0 else n - 1
                        e34 = w[q4]
                        o4 = q4 - 1 if q4 > 0 else n - 1
                    t4 = t[q4]
                    other4 = t[o4]  # t4's other tour neighbour
                    if side == 1 and t4 == t1:
                        continue
                    g2 = g1 + e34
                    if side == 0:
                        gain = g2 - d1[t4]
                        if gain > eps:
                            _apply3(
                                d,
                                t,
                                pos,
                                w,
                                0,
                                direction,
                                t1,
                                t2,
                                t3,
                                t4,
                                t4,
                                t4,
                                buf,
                                wbuf,
                                jour,
                                jn,
                            )
                            out[m] = t3
                            out[m + 1] = t4
                            cnt[0] = m + 2
                            return gain
                    for i5 in range(kw):
                        t5 = nb[t4, i5]
                        g3 = g2 - nbd[t4, i5]
                        if g3 <= eps:
                            break
                        if t5 == t3 or t5 == other4 or t5 == t1:  # noqa: SIM109 (Numba)
                            continue
                        p5 = pos[t5]
                        r5 = p5 - p2 if direction == 0 else p2 - p5
                        if r5 < 0:
                            r5 += n
                        if side == 1 and r5 > r3:
                            continue
                        for opt in range(2):
                            if side == 0:
                                if opt == 1:
                                    break
                                case = 1
                                # t5 inside the block t2 .. t4 that the first flip reverses?
                                d6 = direction if r5 < r3 else back
                            elif opt == 0:
                                case = 2
                                d6 = direction
                            else:
                                if r5 == 0:
                                    continue
                                case = 3
                                d6 = back
                            if d6 == 0:
                                q6 = p5 + 1 if p5 + 1 < n else 0
                                e56 = w[p5]
                            else:
                                q6 = p5 - 1 if p5 > 0 else n - 1
                                e56 = w[q6]
                            t6 = t[q6]
                            g4 = g3 + e56
                            gain = g4 - d1[t6]
                            if gain > eps:
                                _apply3(
                                    d,
                                    t,
                                    pos,
                                    w,
                                    case,
                                    direction,
                                    t1,
                                    t2,
                                    t3,
                                    t4,
                                    t5,
                                    t6,
                                    buf,
                                    wbuf,
                                    jour,
                                    jn,
                                )
                                out[m] = t3
                                out[m + 1] = t4
                                out[m + 2] = t5
                                out[m + 3] = t6
                                cnt[0] = m + 4
                                return gain
                            if (
                                deeper
                                and g4 > bg
                                and g4 - nbd[t6, 0] > eps
                                and not (
                                    nr > 1 and (_has(rem, nr, t2, t3) or _has(rem, nr, t4, t5))
                                )
                                and not (
                                    na > 0 and (_has(add, na, t3, t4) or _has(add, na, t5, t6))
                                )
                            ):
                                bg = g4
                                bcase = case
                                b3 = t3
                                b4 = t4
                                b5 = t5
                                b6 = t6
            if bcase < 0:
                break
            _apply3(d, t, pos, w, bcase, direction, t1, t2, b3, b4, b5, b6, buf, wbuf, jour, jn)
            rem[nr, 0] = b3
            rem[nr, 1] = b4
            rem[nr + 1, 0] = b5
            rem[nr + 1, 1] = b6
            nr += 2
            add[na, 0] = t2
            add[na, 1] = b3
            add[na + 1, 0] = b4
            add[na + 1, 1] = b5
            na += 2
            out[m] = b3
            out[m + 1] = b4
            out[m + 2] = b5
            out[m + 3] = b6
            m += 4
            g = bg
            t2 = b6
        undo(d, t, pos, w, jour, jn, mark, buf, wbuf)
    return 0.0


# --- descent, kicks, the ILS loop ----------------------------------------------------------


@njit(cache=True)
def _push(
    queue: np.ndarray, inq: np.ndarray, ht: np.ndarray, node: int
) -> None:  # pragma: no cover
    """Append ``node`` to the circular active queue unless it is already there."""
    if inq[node]:
        return
    inq[node] = True
    queue[ht[1] % queue.shape[0]] = node
    ht[1] += 1


@njit(cache=True)
def _checkpoint(
    d: np.ndarray,
    t: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    saved: np.ndarray,
    spos: np.ndarray,
    sw: np.ndarray,
    ck: np.ndarray,
    buf: np.ndarray,
    wbuf: np.ndarray,
) -> None:  # pragma: no cover
    """The journal is nearly full: during a kick (``ck[0]``) keep the accepted tour in
    ``saved`` (the tour with the journal undone), then start the journal afresh."""
    if ck[0] and not ck[1]:
        saved[:] = t
        undo(d, saved, spos, sw, jour, jn, 0, buf, wbuf)
        ck[1] = 1
    jn[0] = 0


@njit(cache=True)
def local_search(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    w: np.ndarray,
    queue: np.ndarray,
    inq: np.ndarray,
    ht: np.ndarray,
    eps: float,
    or_opt: bool,
    depth: int,
    width: int,
    buf: np.ndarray,
    wbuf: np.ndarray,
    jour: np.ndarray,
    jn: np.ndarray,
    saved: np.ndarray,
    spos: np.ndarray,
    sw: np.ndarray,
    ck: np.ndarray,
) -> float:  # pragma: no cover
    """Improve until no queued node has an improving move; return the total gain.

    Moves tried at each node, cheapest first: 2-opt, Or-opt (with ``or_opt``), a
    Lin-Kernighan move of up to ``depth`` 3-opt steps (``depth`` 0: none). The ends of the
    edges a move changed are queued again.
    """
    n = t.shape[0]
    total = 0.0
    dep = max(depth, 1)
    out = np.empty(4 * dep + 8, dtype=np.int64)
    cnt = np.zeros(1, dtype=np.int64)
    rem = np.empty((2 * dep + 2, 2), dtype=np.int64)
    add = np.empty((2 * dep + 2, 2), dtype=np.int64)
    room = jour.shape[0] - (2 * dep + 4)  # one move journals at most 2 * depth + 2 operations
    while ht[0] < ht[1]:
        a = queue[ht[0] % n]
        ht[0] += 1
        inq[a] = False
        while True:
            if jn[0] > room:
                _checkpoint(d, t, jour, jn, saved, spos, sw, ck, buf, wbuf)
            gain = try_two_opt(d, nb, nbd, t, pos, w, a, eps, jour, jn, out)
            m = 4
            if gain <= 0.0 and or_opt:
                gain = try_or_opt(d, nb, nbd, t, pos, w, a, eps, buf, wbuf, jour, jn, out)
                m = 6
            if gain <= 0.0 and depth > 0:
                gain = lk_move(
                    d,
                    nb,
                    nbd,
                    t,
                    pos,
                    w,
                    a,
                    eps,
                    depth,
                    width,
                    buf,
                    wbuf,
                    jour,
                    jn,
                    rem,
                    add,
                    out,
                    cnt,
                )
                m = cnt[0]
            if gain <= 0.0:
                break
            total += gain
            for s in range(m):
                _push(queue, inq, ht, out[s])
    return total


@njit(cache=True)
def _walk_blocks(
    t: np.ndarray, pos: np.ndarray, nb: np.ndarray, row: np.ndarray, walk: int, blk: np.ndarray
) -> bool:  # pragma: no cover
    """Cut nodes by random walks on the candidate graph (Applegate, Cook & Rohe 2003) turned
    into a block kick: ``blk`` = (i, l1, l2, l3) of the three segments besides the longest."""
    n = t.shape[0]
    p = np.empty(4, dtype=np.int64)
    node = row[0]
    p[0] = pos[node]
    col = 1
    for c in range(1, 4):
        for _ in range(walk):
            node = nb[node, row[col] % nb.shape[1]]
            col += 1
        p[c] = pos[node]
    p.sort()
    for s in range(3):
        if p[s] == p[s + 1]:
            return False
    best = 0
    best_len = -1
    for s in range(4):
        seg = (p[(s + 1) % 4] - p[s]) % n
        if seg > best_len:
            best_len = seg
            best = s
    q0 = p[(best + 1) % 4]
    q1 = p[(best + 2) % 4]
    q2 = p[(best + 3) % 4]
    q3 = p[(best + 4) % 4]
    blk[0] = q0
    blk[1] = (q1 - q0) % n
    blk[2] = (q2 - q1) % n
    blk[3] = (q3 - q2) % n
    return blk[1] + blk[2] + blk[3] + 2 <= n


@njit(cache=True)
def local_optimum(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    eps: float,
    or_opt: bool,
    depth: int,
    width: int,
) -> float:  # pragma: no cover
    """Descend from tour ``t`` (every node active) in place until the queue is empty; its
    length. With don't-look bits this is a local optimum of the moves tried from the nodes
    whose edges changed: a move only an untouched node starts can remain (rarely; the
    tests repeat the descent to reach a true local optimum)."""
    n = t.shape[0]
    pos = np.empty(n, dtype=np.int64)
    for s in range(n):
        pos[t[s]] = s
    w = np.empty(n, dtype=d.dtype)
    edge_lengths(d, t, w)
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    for s in range(n):
        _push(queue, inq, ht, t[s])
    buf = np.empty(n, dtype=np.int64)
    wbuf = np.empty(n, dtype=d.dtype)
    jour = np.empty((4 * max(depth, 1) + 64, 4), dtype=np.int64)
    jn = np.zeros(1, dtype=np.int64)
    ck = np.zeros(2, dtype=np.int64)
    local_search(
        d,
        nb,
        nbd,
        t,
        pos,
        w,
        queue,
        inq,
        ht,
        eps,
        or_opt,
        depth,
        width,
        buf,
        wbuf,
        jour,
        jn,
        t,
        pos,
        w,
        ck,
    )
    return route_length(d, t, True)


@njit(cache=True)
def iterated_local_search(
    d: np.ndarray,
    nb: np.ndarray,
    nbd: np.ndarray,
    t: np.ndarray,
    best_t: np.ndarray,
    fs: np.ndarray,
    ist: np.ndarray,
    kicks: np.ndarray,
    spare: np.ndarray,
    eps: float,
    or_opt: bool,
    depth: int,
    width: int,
    walk: int,
    slack: float,
    restart_after: int,
    restart_kicks: int,
) -> int:  # pragma: no cover
    """Run one chunk of kicks from the walk's tour ``t``; return the number of new best tours.

    ``t`` (locally optimal) is the walk's current tour and ``best_t`` the best tour found;
    ``fs`` = (best length, the walk's record) and ``ist`` = (kicks since the walk's record
    last improved, spare rows used, restarts) carry the state from chunk to chunk. A kick row is
    ``(i, l1, l2, l3)`` for :func:`segment_kick` (or, with ``walk`` > 0, a start node and the
    random-walk choices of :func:`_walk_blocks`). A kicked tour is re-optimised from the
    kick's end nodes and kept if it is at most ``slack`` longer than the walk's record, else
    undone. After ``restart_after`` kicks (0: never) without a better record the walk restarts
    from ``best_t`` kicked by ``restart_kicks`` rows of ``spare``.
    """
    n = t.shape[0]
    better = 0
    if n < 8:
        return better
    pos = np.empty(n, dtype=np.int64)
    for s in range(n):
        pos[t[s]] = s
    w = np.empty(n, dtype=d.dtype)
    edge_lengths(d, t, w)
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    buf = np.empty(n, dtype=np.int64)
    wbuf = np.empty(n, dtype=d.dtype)
    jour = np.empty((4 * max(depth, 1) + 2 * n + 64, 4), dtype=np.int64)
    jn = np.zeros(1, dtype=np.int64)
    ck = np.zeros(2, dtype=np.int64)
    saved = np.empty(n, dtype=np.int64)
    spos = np.empty(n, dtype=np.int64)
    sw = np.empty(n, dtype=d.dtype)
    out = np.empty(8, dtype=np.int64)
    blk = np.empty(4, dtype=np.int64)
    cur = route_length(d, t, True)
    best = fs[0]
    record = fs[1]
    for r in range(kicks.shape[0]):
        if restart_after > 0 and ist[0] >= restart_after:
            if ist[1] + restart_kicks <= spare.shape[0]:
                t[:] = best_t
                for s in range(n):
                    pos[t[s]] = s
                edge_lengths(d, t, w)
                ck[0] = 0
                jn[0] = 0
                for _ in range(restart_kicks):
                    row = spare[ist[1]]
                    ist[1] += 1
                    if row[1] + row[2] + row[3] + 2 > n:
                        continue
                    segment_kick(
                        d, t, pos, w, row[0], row[1], row[2], row[3], buf, wbuf, jour, jn, out
                    )
                    jn[0] = 0
                    for s in range(8):
                        _push(queue, inq, ht, out[s])
                local_search(
                    d,
                    nb,
                    nbd,
                    t,
                    pos,
                    w,
                    queue,
                    inq,
                    ht,
                    eps,
                    or_opt,
                    depth,
                    width,
                    buf,
                    wbuf,
                    jour,
                    jn,
                    saved,
                    spos,
                    sw,
                    ck,
                )
                cur = route_length(d, t, True)
                record = cur
                ist[2] += 1
                if cur < best - eps:
                    best = cur
                    best_t[:] = t
                    better += 1
            ist[0] = 0
        if walk > 0:
            if not _walk_blocks(t, pos, nb, kicks[r], walk, blk):
                continue
        else:
            blk[0] = kicks[r, 0]
            blk[1] = kicks[r, 1]
            blk[2] = kicks[r, 2]
            blk[3] = kicks[r, 3]
            if blk[1] < 1 or blk[2] < 1 or blk[3] < 0 or blk[1] + blk[2] + blk[3] + 2 > n:
                continue
        jn[0] = 0
        ck[0] = 1
        ck[1] = 0
        delta = segment_kick(d, t, pos, w, blk[0], blk[1], blk[2], blk[3], buf, wbuf, jour, jn, out)
        for s in range(8):
            _push(queue, inq, ht, out[s])
        gain = local_search(
            d,
            nb,
            nbd,
            t,
            pos,
            w,
            queue,
            inq,
            ht,
            eps,
            or_opt,
            depth,
            width,
            buf,
            wbuf,
            jour,
            jn,
            saved,
            spos,
            sw,
            ck,
        )
        new = cur + delta - gain
        if new < record - eps:
            record = new
            ist[0] = 0
        else:
            ist[0] += 1
        if new < best - eps:
            best = new
            best_t[:] = t
            better += 1
        if new <= record + slack + eps:
            cur = new
        elif ck[1]:
            t[:] = saved
            for s in range(n):
                pos[t[s]] = s
            edge_lengths(d, t, w)
        else:
            undo(d, t, pos, w, jour, jn, 0, buf, wbuf)
    fs[0] = best
    fs[1] = record
    return better
