"""The surface mesh: vertices and separate triangle / quad blocks, validated once.

Triangles and quadrilaterals stay in separate ``(t, 3)`` and ``(q, 4)`` blocks so that
every kernel vectorises over one element type.  Elements are numbered triangles first,
then quads, wherever a single element index is needed (``element ids``).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import (
    ClosedSurfaceError,
    EmptyMeshError,
    MeshError,
    NonManifoldError,
    OrientationError,
)
from .numerics.keysort import argsort_keys

#: Elements per chunk of the element-wise geometry: the temporaries stay in cache.
CHUNK = 8192
#: Largest coordinate magnitude accepted, in the mesh's unit (1e12 mm is a million km): beyond
#: it the squared lengths and areas of the solver lose every digit of a part's size or overflow
#: (coordinates near 1e300 made the weld tolerance infinite).
MAX_COORDINATE = 1e12


#: Places of a topology error kept on the error (``MeshError.points``) for the caller to name.
MAX_PLACES = 5


def _xyz(p) -> str:
    return "(" + ", ".join(f"{c:.4g}" for c in np.asarray(p, dtype=float)) + ")"


def huge_coordinates(v: np.ndarray):
    """``(first vertex, count)`` of the finite coordinates beyond :data:`MAX_COORDINATE`, or None."""
    big = (np.abs(v) > MAX_COORDINATE).any(axis=1)
    if not big.any():
        return None
    return int(np.flatnonzero(big)[0]), int(big.sum())


def huge_coordinates_message(v, i: int, count: int) -> str:
    """The sentence for :func:`huge_coordinates`."""
    return (f"vertex {i} has the coordinate {v[i].tolist()} ({count} vertices beyond {MAX_COORDINATE:.0e}): "
            "no part is that large; the file is corrupt or its coordinates are not lengths")


def chunks(m):
    """Slices of at most :data:`CHUNK` items covering ``range(m)``."""
    return [slice(i, min(i + CHUNK, m)) for i in range(0, m, CHUNK)]


#: Local edges of each element type, as (from, to) pairs of local corner indices.
TRI_EDGES = np.array([[0, 1], [1, 2], [2, 0]])
QUAD_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


def _as_array(x, name) -> np.ndarray:
    """``np.asarray`` that reports ragged or unconvertible input as a :class:`MeshError`."""
    try:
        return np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged nested lists, objects without a length
        raise MeshError(f"{name} must be a rectangular array of numbers, got {type(x).__name__}: {exc}") from None


def _dtype_name(a) -> str:
    return {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "Python objects"}.get(
        a.dtype.kind, f"dtype {a.dtype}")


def _as_index_block(arr, width, name, n_vertices):
    """Normalise an element block to a read-only (k, width) int64 array, validating it."""
    if arr is None:
        return np.zeros((0, width), dtype=np.int64)
    a = _as_array(arr, name)
    if a.dtype.kind in "bc" or (a.size and a.dtype.kind not in "iuf"):
        raise MeshError(f"{name} must hold integer vertex indices, got {_dtype_name(a)}")
    if a.size == 0:
        return np.zeros((0, width), dtype=np.int64)
    if a.ndim != 2 or a.shape[1] != width:
        raise MeshError(f"{name} must be ({'t' if width == 3 else 'q'}, {width}) int, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.integer):
        if not np.issubdtype(a.dtype, np.floating) or not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
            raise MeshError(f"{name} must hold integer vertex indices, got dtype {a.dtype}")
    a = a.astype(np.int64)
    bad = (a < 0) | (a >= n_vertices)
    if bad.any():
        e, c = np.argwhere(bad)[0]
        raise MeshError(
            f"{name[:-1]} {e} refers to vertex {a[e, c]}, but the mesh has {n_vertices} vertices "
            f"(valid indices 0..{n_vertices - 1})"
        )
    s = np.sort(a, axis=1)
    rep = np.any(s[:, 1:] == s[:, :-1], axis=1)
    if rep.any():
        e = int(np.flatnonzero(rep)[0])
        raise MeshError(f"{name[:-1]} {e} repeats a vertex: {a[e].tolist()}")
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class SurfaceMesh:
    """An immutable surface mesh of triangles and/or quadrilaterals.

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex coordinates (any consistent length unit).
    triangles : (t, 3) int, optional
        Triangle vertex indices, counter-clockwise about the outward normal.
    quads : (q, 4) int, optional
        Quadrilateral vertex indices, in cyclic order.

    Raises
    ------
    MeshError
        Wrong shapes, NaN/inf coordinates, indices out of range, a vertex repeated in
        one element, or no elements at all (:class:`EmptyMeshError`).

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    >>> m.n_elements
    1
    """

    vertices: np.ndarray
    triangles: np.ndarray = None
    quads: np.ndarray = None

    def __post_init__(self):
        v = _as_array(self.vertices, "vertices")
        if v.dtype.kind not in "iuf":
            # booleans, complex numbers, strings and objects are not coordinates: converting
            # them would drop an imaginary part or turn text into numbers without a word
            raise MeshError(f"vertices must be real numbers, got {_dtype_name(v)}")
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
            if v.size == 0:
                raise EmptyMeshError("the mesh has no vertices")
            raise MeshError(f"vertices must be (n, 3) float, got shape {v.shape}")
        try:
            v = v.astype(np.float64)
        except (TypeError, ValueError) as exc:
            raise MeshError(f"vertices must be numbers: {exc}") from None
        finite = np.isfinite(v).all(axis=1)
        if not finite.all():
            i = int(np.flatnonzero(~finite)[0])
            raise MeshError(
                f"vertex {i} has a non-finite coordinate {v[i].tolist()} "
                f"({int((~finite).sum())} such vertices)"
            )
        huge = huge_coordinates(v)
        if huge:
            raise MeshError(huge_coordinates_message(v, *huge))
        v.setflags(write=False)
        n = v.shape[0]
        t = _as_index_block(self.triangles, 3, "triangles", n)
        q = _as_index_block(self.quads, 4, "quads", n)
        if len(t) + len(q) == 0:
            raise EmptyMeshError("the mesh has no elements (no triangles and no quads)")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "triangles", t)
        object.__setattr__(self, "quads", q)

    # ------------------------------------------------------------------ basic facts
    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_elements(self) -> int:
        return int(len(self.triangles) + len(self.quads))

    def __repr__(self):
        return (
            f"SurfaceMesh({self.n_vertices} vertices, {len(self.triangles)} triangles, "
            f"{len(self.quads)} quads)"
        )

    def element_blocks(self):
        """Yield ``(name, elements, first_element_id)`` for the non-empty blocks."""
        if len(self.triangles):
            yield "tri", self.triangles, 0
        if len(self.quads):
            yield "quad", self.quads, len(self.triangles)

    def scale(self) -> float:
        """Characteristic length: the diagonal of the bounding box of used vertices."""
        v = self.vertices[self.used_vertices]
        return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))

    # ------------------------------------------------------------------ derived topology
    @functools.cached_property
    def used_vertices(self) -> np.ndarray:
        """(n,) bool: vertex is referenced by at least one element."""
        used = np.zeros(self.n_vertices, dtype=bool)
        used[self.triangles.ravel()] = True
        used[self.quads.ravel()] = True
        used.setflags(write=False)
        return used

    @functools.cached_property
    def halfedges(self):
        """Directed edges of all elements.

        Returns
        -------
        he : (h, 2) int
            ``(from, to)`` vertex ids, in element order (triangles then quads).
        elem : (h,) int
            Element id of each half-edge.
        corner : (h,) int
            Local corner index of the ``from`` vertex.
        """
        # written in place: (i, i + 1 mod k) of every element, block after block
        h = self.triangles.size + self.quads.size
        he = np.empty((h, 2), dtype=np.int64)
        elem = np.empty(h, dtype=np.int64)
        corner = np.empty(h, dtype=np.int64)
        start = 0
        for _, el, first in self.element_blocks():
            k = el.shape[1]
            blk = slice(start, start + el.size)
            he[blk].reshape(len(el), k, 2)[:, :, 0] = el
            he[blk].reshape(len(el), k, 2)[:, :-1, 1] = el[:, 1:]
            he[blk].reshape(len(el), k, 2)[:, -1, 1] = el[:, 0]
            elem[blk].reshape(len(el), k)[:] = np.arange(first, first + len(el))[:, None]
            corner[blk].reshape(len(el), k)[:] = np.arange(k)
            start += el.size
        return he, elem, corner

    @functools.cached_property
    def edge_table(self):
        """Undirected edges.

        Returns
        -------
        edges : (e, 2) int
            Sorted vertex pairs.
        he_edge : (h,) int
            Undirected edge id of each half-edge.
        count : (e,) int
            Number of half-edges on each edge (1 boundary, 2 interior, >2 non-manifold).
        """
        return self._edge_sort[:3]

    @functools.cached_property
    def _edge_sort(self):
        """Edge table plus the half-edge order sorted by edge (pairs interior half-edges)."""
        he, _, _ = self.halfedges
        n = np.int64(self.n_vertices)
        a, b = he[:, 0], he[:, 1]
        key = np.minimum(a, b)  # lo * n + hi, in place (at 1e6 elements each temporary is 27 MB)
        key *= n
        key += np.maximum(a, b)
        order, ks = argsort_keys(key, int(n) * int(n))  # stable
        del key
        first = np.empty(len(ks), dtype=bool)
        first[:1] = True
        np.not_equal(ks[1:], ks[:-1], out=first[1:])
        starts = np.flatnonzero(first)
        rank = np.cumsum(first, dtype=np.int64)
        rank -= 1
        inv = np.empty(len(ks), dtype=np.int64)
        inv[order] = rank
        del rank
        count = np.diff(starts, append=len(ks))
        # the edges decoded from their sorted keys: two integer divisions over the edges
        # instead of a random-access gather of the half-edges in sort order, which is the
        # expensive part at large sizes (benchmarks/RESULTS.md, facts behind the code)
        uk = ks[starts]
        edges = np.empty((len(starts), 2), dtype=np.int64)
        np.floor_divide(uk, n, out=edges[:, 0])
        np.remainder(uk, n, out=edges[:, 1])
        return edges, inv, count, order, starts

    @functools.cached_property
    def node_pairs(self):
        """The vertex pairs that share an element: the node-level sparsity of a stiffness matrix.

        Derived from :attr:`edge_table` (sorted once, by the topology check) instead of a
        sort of every element's corner pairs.

        Returns
        -------
        pairs : (p, 2) int
            ``lo < hi``: the edges (ids ``0 .. e-1`` as in :attr:`edge_table`), then the
            quad diagonals that are not also edges.
        local : list of dict
            Per element block (:meth:`element_blocks` order) ``{(i, j): (m,) int}``: the
            pair id of the local corners ``i < j`` of every element.
        """
        edges, he_edge, _ = self.edge_table
        local = []
        start = 0
        for _, el, _ in self.element_blocks():
            m, k = el.shape
            he_e = he_edge[start : start + el.size].reshape(m, k)  # half-edge (c, c + 1) of each element
            local.append({(min(c, (c + 1) % k), max(c, (c + 1) % k)): he_e[:, c] for c in range(k)})
            start += el.size
        pairs = edges
        if len(self.quads):  # the diagonals (0, 2), (1, 3): edges elsewhere, or new pairs
            n = np.int64(self.n_vertices)
            q = self.quads
            key = (np.minimum(q[:, :2], q[:, 2:]) * n + np.maximum(q[:, :2], q[:, 2:])).ravel()
            ekey = edges[:, 0] * n + edges[:, 1]  # ascending: the edge table is sorted
            at = np.minimum(np.searchsorted(ekey, key), len(ekey) - 1)
            ids = at.copy()
            new = ekey[at] != key
            ukey, inv = np.unique(key[new], return_inverse=True)
            ids[new] = len(edges) + inv
            pairs = np.concatenate([edges, np.stack([ukey // n, ukey % n], axis=1)])
            ids = ids.reshape(-1, 2)
            local[-1][(0, 2)] = ids[:, 0]
            local[-1][(1, 3)] = ids[:, 1]
        return pairs, local

    @functools.cached_property
    def _interior_pairs(self):
        """(a, b): the two half-edges (a < b) of each edge with exactly two, in edge order."""
        _, _, count, order, starts = self._edge_sort
        s2 = starts[count == 2]
        return order[s2], order[s2 + 1]  # a < b: the sort is stable

    @functools.cached_property
    def _misoriented_pairs(self):
        """(p,) bool per interior pair: both half-edges run the same way (inconsistent)."""
        he, _, _ = self.halfedges
        a, b = self._interior_pairs
        return (he[a, 0] < he[a, 1]) == (he[b, 0] < he[b, 1])

    @functools.cached_property
    def components(self):
        """(n_components, element labels (m,)) of the element adjacency through edges and vertices."""
        # elements sharing a vertex are connected, so the patches are those of the vertex
        # graph of the (undirected) edges; edges are sorted by their first vertex (CSR rows)
        edges = self.edge_table[0]
        m = self.n_elements
        n = self.n_vertices
        it = np.int32 if max(n, len(edges)) < 2**31 - 1 else np.int64
        indptr = np.searchsorted(edges[:, 0], np.arange(n + 1)).astype(it)
        g = sp.csr_matrix((np.ones(len(edges)), edges[:, 1].astype(it), indptr), shape=(n, n))
        k, vlab = connected_components(g, directed=False)
        lab = np.concatenate([vlab[el[:, 0]] for _, el, _ in self.element_blocks()])
        # number the patches by their first element, as the element-vertex graph did
        first = np.full(k, m, dtype=np.int64)
        np.minimum.at(first, lab, np.arange(m))
        rank = np.empty(k, dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(k)
        return int(np.count_nonzero(first < m)), rank[lab]

    def boundary_halfedges(self) -> np.ndarray:
        """(b, 2) int: the directed half-edges that lie on the boundary."""
        he, _, _ = self.halfedges
        _, he_edge, count = self.edge_table
        return he[count[he_edge] == 1]

    def boundary_loops(self):
        """The boundary loops as lists of vertex ids in the mesh's orientation.

        Returns
        -------
        list of (k,) int arrays
            Each loop follows the boundary half-edges (interior on the left for a
            counter-clockwise oriented mesh).  Call :meth:`check_topology` first: on a
            non-manifold boundary the result is undefined.
        """
        bhe = self.boundary_halfedges()
        if len(bhe) == 0:
            return []
        order = np.argsort(bhe[:, 0], kind="stable")
        starts = bhe[order, 0]
        # successor of half-edge i: the half-edge starting where i ends
        pos = np.searchsorted(starts, bhe[:, 1])
        pos = np.clip(pos, 0, len(bhe) - 1)
        succ = order[pos]
        # cycles of the successor permutation via connected components
        nb = len(bhe)
        g = sp.coo_matrix((np.ones(nb), (np.arange(nb), succ)), shape=(nb, nb))
        k, lab = connected_components(g, directed=True, connection="weak")
        first = np.full(k, nb)
        np.minimum.at(first, lab, np.arange(nb))
        sizes = np.bincount(lab, minlength=k)
        # list ranking by pointer jumping (log2 of the loop length steps): cut each cycle
        # just before its first half-edge, then count the steps to the cut.
        nxt = succ.copy()
        end = succ == first[lab]
        nxt[end] = np.flatnonzero(end)
        dist = (~end).astype(np.int64)
        while True:
            nn = nxt[nxt]
            if np.array_equal(nn, nxt):
                break
            dist = dist + dist[nxt]
            nxt = nn
        pos = sizes[lab] - 1 - dist
        order = np.lexsort((pos, lab))
        bounds = np.cumsum(sizes)[:-1]
        return [bhe[o, 0].copy() for o in np.split(order, bounds)]

    # ------------------------------------------------------------------ checks
    def check_topology(self, require_boundary: bool = True):
        """Raise a typed :class:`MeshError` unless the mesh is manifold, oriented and open.

        Raises
        ------
        NonManifoldError
            An edge with more than two elements (its vertex ids are named), or a vertex
            whose elements form more than one fan (bow-tie).
        OrientationError
            Neighbouring elements with opposite orientation (use :func:`repair`).
        ClosedSurfaceError
            No boundary at all (``require_boundary``).
        """
        edges, he_edge, count = self.edge_table
        x = self.vertices
        bad = count > 2
        if bad.any():
            a, b = edges[np.flatnonzero(bad)[0]]
            mid = (x[edges[bad]].mean(axis=1))[:MAX_PLACES]
            raise NonManifoldError(
                f"non-manifold edge between vertices {a} and {b} at {_xyz(mid[0])} "
                f"({int(bad.sum())} edges are shared by more than two elements): "
                "split the mesh into manifold parts",
                points=mid,
            )
        wrong = self._misoriented_pairs
        if wrong.any():
            e = he_edge[self._interior_pairs[0][wrong]]
            a, b = edges[e[0]]
            mid = x[edges[e]].mean(axis=1)[:MAX_PLACES]
            raise OrientationError(
                f"inconsistent element orientation across the edge between vertices {a} and {b} at {_xyz(mid[0])} "
                f"({int(wrong.sum())} such edges): repair the mesh (rreo_core.repair) first",
                points=mid,
            )
        fans = self.fans_per_vertex()
        nm = fans > 1
        if nm.any():
            v = int(np.flatnonzero(nm)[0])
            raise NonManifoldError(
                f"non-manifold vertex {v}: its elements form {int(fans[v])} separate fans at {_xyz(x[v])} "
                f"({int(nm.sum())} such vertices); split the mesh there",
                points=x[nm][:MAX_PLACES],
            )
        if require_boundary:
            he_b = count[he_edge] == 1
            if not he_b.any():
                raise ClosedSurfaceError(
                    "the surface is closed (it has no boundary): select fewer faces or add a cut"
                )
            # every component needs a boundary
            ncomp, lab = self.components
            _, elem, _ = self.halfedges
            has_b = np.zeros(ncomp, dtype=bool)
            has_b[lab[elem[he_b]]] = True
            if not has_b.all():
                c = int(np.flatnonzero(~has_b)[0])
                raise ClosedSurfaceError(
                    f"patch {c} of the surface is closed (it has no boundary): "
                    "select fewer faces or add a cut"
                )

    @property
    def consistently_oriented(self) -> bool:
        """True when the two elements of every interior edge traverse it in opposite directions."""
        return not self._misoriented_pairs.any()

    def fans_per_vertex(self) -> np.ndarray:
        """(n,) int: the number of edge-connected element fans around each vertex (1 if manifold)."""
        he, _, _ = self.halfedges
        rep = self.corner_fans()
        return np.bincount(he[rep == np.arange(len(rep)), 0], minlength=self.n_vertices)

    def corner_fans(self) -> np.ndarray:
        """(h,) int: per element corner (in half-edge order), one corner of its fan around its vertex.

        Two corners of a vertex have the same value iff their elements are connected around that
        vertex through shared edges.  Meaningful on an edge-manifold, consistently oriented mesh.
        """
        he, _, _ = self.halfedges
        h = len(he)
        # corner id per half-edge: (elem, from-vertex) == half-edge index itself.  Half-edge
        # a: u->v in element e; its twin b: v->u in f.  The corner (e, u) is followed, around
        # u, by the corner (f, u): the half-edge of f starting at u, the successor of b in f.
        # "rot" maps every corner to the next one around its vertex (-1 across a boundary
        # edge): one-to-one, so the fans are its chains and cycles.  (Twins that run the
        # same way link corners of different vertices: the count is then not meaningful.)
        a, b = self._interior_pairs
        nxt = self._next_halfedge()
        it = np.int32 if h < 2**31 - 1 else np.int64  # half the memory traffic
        rot = np.full(h, -1, dtype=it)
        rot[a] = nxt[b]
        rot[b] = nxt[a]
        # pointer doubling: after k rounds p is the 2^k-th successor (a chain's last corner
        # stays put) and low the smallest corner among the 2^k from each; a fan has at most
        # as many corners as its vertex, so enough rounds make p the end of every chain and
        # low the smallest corner of every cycle
        idx = np.arange(h, dtype=it)
        end = rot < 0
        p = np.where(end, idx, rot)
        low = idx.copy()
        longest = int(np.bincount(he[:, 0]).max()) if h else 1
        for _ in range(max(1, longest - 1).bit_length()):  # log2(corners per vertex) rounds
            np.minimum(low, low[p], out=low)
            p = p[p]
        return np.where(end[p], p, low)  # one corner per fan: a chain's end, a cycle's smallest

    def _next_halfedge(self) -> np.ndarray:
        """(h,) int: the next half-edge inside the same element."""
        idx = []
        start = 0
        for name, el, _ in self.element_blocks():
            k = 3 if name == "tri" else 4
            base = start + np.arange(len(el))[:, None] * k
            idx.append((base + (np.arange(k)[None, :] + 1) % k).ravel())
            start += len(el) * k
        return np.concatenate(idx)

    # ------------------------------------------------------------------ geometry
    def element_areas(self):
        """(t,) and (q,) float: triangle areas and quad areas (Newell vector area).

        Computed once per mesh (the mesh is immutable); the arrays are read-only.
        """
        return self._element_areas

    @functools.cached_property
    def _element_areas(self):
        # |a x b| / 2 with a = v1 - v0, b = v2 - v0 (triangles), a = v2 - v0, b = v3 - v1
        # (quads), per coordinate and in cache-sized chunks; the same operations as
        # norm(cross(a, b)), so the same bits.
        cols = [np.ascontiguousarray(self.vertices[:, d]) for d in range(3)]
        out = []
        for el, (i, j, k, l) in ((self.triangles, (0, 1, 0, 2)), (self.quads, (0, 2, 1, 3))):
            area = np.empty(len(el))
            for s in chunks(len(el)):
                e = np.ascontiguousarray(el[s].T)
                ax, ay, az = (c[e[j]] - c[e[i]] for c in cols)
                bx, by, bz = (c[e[l]] - c[e[k]] for c in cols)
                cx = ay * bz - az * by
                cy = az * bx - ax * bz
                cz = ax * by - ay * bx
                area[s] = 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)
            area.setflags(write=False)
            out.append(area)
        return tuple(out)

    def area(self) -> float:
        at, aq = self.element_areas()
        return float(at.sum() + aq.sum())

    def submesh(self, tri_mask=None, quad_mask=None):
        """A new mesh of the selected elements with unused vertices removed.

        Returns
        -------
        mesh : SurfaceMesh
        vertex_ids : (k,) int
            Original vertex id of each new vertex.
        """
        t = self.triangles if tri_mask is None else self.triangles[tri_mask]
        q = self.quads if quad_mask is None else self.quads[quad_mask]
        ids = np.unique(np.concatenate([t.ravel(), q.ravel()]))
        remap = np.full(self.n_vertices, -1, dtype=np.int64)
        remap[ids] = np.arange(len(ids))
        return SurfaceMesh(self.vertices[ids], remap[t], remap[q]), ids

    def split_components(self):
        """List of ``(SurfaceMesh, vertex_ids)``, one per connected patch, largest first."""
        k, lab = self.components
        if k == 1:
            return [(self, np.arange(self.n_vertices))]
        nt = len(self.triangles)
        sizes = np.bincount(lab, minlength=k)
        out = []
        for c in np.argsort(-sizes, kind="stable"):  # one iteration per patch
            sel = lab == c
            out.append(self.submesh(sel[:nt], sel[nt:]))
        return out

    def triangulated(self) -> "SurfaceMesh":
        """The same mesh with each quad split along its shorter diagonal (for comparisons only)."""
        q = self.quads
        v = self.vertices
        d02 = np.linalg.norm(v[q[:, 0]] - v[q[:, 2]], axis=1)
        d13 = np.linalg.norm(v[q[:, 1]] - v[q[:, 3]], axis=1)
        use02 = d02 <= d13
        t1 = np.where(use02[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
        t2 = np.where(use02[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
        return SurfaceMesh(v, np.concatenate([self.triangles, t1, t2]), None)
