"""Fill-reducing node ordering for the stiffness factorisation: geometric nested dissection.

The stiffness graph of a surface mesh is a planar-like graph with coordinates (the solver
passes the flat start, a planar embedding).  Cutting it recursively in half and numbering
each cut (the separator) after both halves gives the O(n log n) fill of nested dissection
(George 1973; the geometric variant of Miller, Teng, Thurston and Vavasis).  Here each cut
splits a cell at its median vertex across the longest side of the cell's bounding box, so
both halves hold the same number of vertices on graded meshes too (an o-grid, a CAD
tessellation refined at its edges); a vertex's place in the dissection tree is a bit code,
and the whole ordering is one sort per level and a few vectorised passes.  Its fill is
lower than that of CHOLMOD's AMD order on large meshes and does not depend on the input's
vertex numbering (the numbers are in benchmarks/RESULTS.md).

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

    Every cell is cut at its median ``depth`` times (about ``log2(n / leaf)``), each time
    across the longest side of its bounding box; a vertex's cell is a binary code whose
    bits say on which side of each cut it lies.  A coupled pair first separated by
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
    code = _median_codes(xyz, depth)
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


def _median_codes(xyz: np.ndarray, depth: int) -> np.ndarray:
    """(n,) int64 cell codes of ``depth`` median cuts, one bit per level, coarsest first.

    At every level each cell is cut across the longest side of its own bounding box, at the
    median vertex: both halves get the same number of vertices however the mesh is graded
    (a cut at the middle of the box leaves the fine half with most of the vertices and
    their fill).  The vertices are kept sorted by cell; one sort per level, vectorised
    over all the cells of that level.
    """
    n = len(xyz)
    order = np.arange(n)
    code = np.zeros(n, dtype=np.int64)  # in the current order
    ar = np.arange(n)
    for _ in range(depth):  # over the levels (at most MAX_LEVELS)
        x = xyz[order]
        starts = np.flatnonzero(np.r_[True, code[1:] != code[:-1]])
        seg = np.cumsum(np.r_[True, code[1:] != code[:-1]]) - 1
        ext = np.maximum.reduceat(x, starts, axis=0) - np.minimum.reduceat(x, starts, axis=0)
        key = x[ar, np.argmax(ext, axis=1)[seg]]
        s = np.lexsort((key, code))  # within each cell, along its longest side
        order, code, seg = order[s], code[s], seg[s]
        key = key[s]
        # at the median vertex, ties kept on one side: a cut along a grid line stays straight
        med = key[starts + np.diff(np.r_[starts, n]) // 2]
        code = 2 * code + (key >= med[seg])  # upper half: bit 1
    out = np.empty(n, dtype=np.int64)
    out[order] = code
    return out


def _popcount(x: np.ndarray) -> np.ndarray:
    """Number of set bits of non-negative int64 values (SWAR; numpy < 2 has no bitwise_count)."""
    x = x.astype(np.uint64)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return ((x * np.uint64(0x0101010101010101)) >> np.uint64(56)).astype(np.int64)
