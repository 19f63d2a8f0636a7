"""Fill-reducing node ordering for the stiffness factorisation: geometric nested dissection.

The stiffness graph of a surface mesh is a planar-like graph with coordinates (the solver
passes the flat start, a planar embedding).  Cutting it recursively in half and numbering
each cut (the separator) after both halves gives the O(n log n) fill of nested dissection
(George 1973; the geometric variant of Miller, Teng, Thurston and Vavasis).  Here the cuts
halve the bounding box's cells, always across their longest side, so a vertex's place in
the dissection tree is a bit code of its coordinates and the whole ordering is a few
vectorised passes, without a sort per level (a median split needs one).  Its fill is lower
than that of CHOLMOD's AMD order on large meshes (the numbers are in benchmarks/RESULTS.md,
"Facts behind the code").

The separator of a cut is the set of vertices on the low side with a neighbour on the high
side: removing it leaves no edge between the two halves.
"""

from __future__ import annotations

import numpy as np

#: Target number of vertices per uncut cell (the depth is ceil(log2(n / leaf))).
LEAF_SIZE = 16
#: Deepest level (a safeguard; 2^40 parts is never reached).
MAX_LEVELS = 40


def nested_dissection(xyz: np.ndarray, pairs: np.ndarray, leaf: int = LEAF_SIZE) -> np.ndarray:
    """Permutation ``perm`` (new position -> old vertex id) by geometric nested dissection.

    The bounding box is cut in half ``depth`` times (about ``log2(n / leaf)``), each time
    across the axis along which the cells are longest; a vertex's cell is a binary code
    whose bits say on which side of each cut it lies.  A coupled pair first separated by
    the cut of level ``l`` (the leading bit in which their codes differ) puts its low-side
    vertex into the separator of level ``l`` (the coarsest such level wins).  The order is
    the post-order of this dissection tree: both halves of a cell, then its separator.
    All of it is a handful of vectorised passes over the vertices and pairs.

    Parameters
    ----------
    xyz : (n, d) float
        Vertex coordinates (any dimension; surface meshes use their 3D positions).
    pairs : (e, 2) int
        Coupled vertex pairs (the graph of the matrix: element edges, quad diagonals).
        Duplicates and either direction are allowed.
    leaf : int
        Target number of vertices per uncut cell.

    Returns
    -------
    perm : (n,) int64
        ``A[perm][:, perm]`` is the reordered matrix; every vertex appears once.
    """
    xyz = np.asarray(xyz, dtype=float)
    n = len(xyz)
    if n <= leaf:
        return np.arange(n, dtype=np.int64)
    depth = int(min(MAX_LEVELS, np.ceil(np.log2(n / leaf))))
    lo = xyz.min(axis=0)
    ext = xyz.max(axis=0) - lo
    ext = np.where(ext > 0, ext, 0.0)
    # the axis of every cut: always the one along which the cells are longest
    cell = ext.copy()
    axes = []
    for _ in range(depth):  # over the levels (at most MAX_LEVELS)
        a = int(np.argmax(cell))
        axes.append(a)
        cell[a] /= 2.0
    bits = np.bincount(np.array(axes, dtype=np.int64), minlength=xyz.shape[1])
    # integer cell coordinates per axis, then their bits interleaved in cut order
    safe = np.where(ext > 0, ext, 1.0)
    q = np.minimum(((xyz - lo) / safe * (2.0 ** bits)).astype(np.int64), (2 ** bits) - 1)
    code = np.zeros(n, dtype=np.int64)
    used = np.zeros(xyz.shape[1], dtype=np.int64)
    for a in axes:  # over the levels
        used[a] += 1
        code = (code << 1) | ((q[:, a] >> (bits[a] - used[a])) & 1)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    ci, cj = code[pairs[:, 0]], code[pairs[:, 1]]
    differ = ci != cj
    ci, cj, pv = ci[differ], cj[differ], pairs[differ]
    # level of the cut that first separates the pair: depth - bit length of ci ^ cj
    lev = depth - np.frexp((ci ^ cj).astype(np.float64))[1].astype(np.int64)
    low = np.where(ci < cj, pv[:, 0], pv[:, 1])
    high = np.where(ci < cj, pv[:, 1], pv[:, 0])
    sep = np.full(n, depth, dtype=np.int64)  # depth: not a separator (a leaf)
    np.minimum.at(sep, low, lev)
    # a pair whose high vertex already left at a coarser cut no longer couples the halves
    live = sep[high] >= lev
    sep = np.full(n, depth, dtype=np.int64)
    np.minimum.at(sep, low[live], lev[live])
    # post-order position of tree node (level l, cell d) in the complete binary tree of
    # depth L: both subtrees first, then the node (its separator, or its leaf cell).  With
    # R = (d + 1) 2^(L - l) leaves up to the end of its subtree, the nodes before it are
    # those whose subtree ends before leaf R - 1 (sum over levels of floor((R - 1) / 2^j)
    # = 2 (R - 1) - popcount(R - 1)) and its own descendants ending there (L - l).
    part = code >> (depth - sep)
    r1 = ((part + 1) << (depth - sep)) - 1
    key = 2 * r1 - _popcount(r1) + (depth - sep)
    return np.lexsort((np.arange(n), key)).astype(np.int64)


def _popcount(x: np.ndarray) -> np.ndarray:
    """Number of set bits of non-negative int64 values (SWAR; numpy < 2 has no bitwise_count)."""
    x = x.astype(np.uint64)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return ((x * np.uint64(0x0101010101010101)) >> np.uint64(56)).astype(np.int64)
