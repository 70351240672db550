"""Triangle meshes of a clamped rectangular plate, and their hinge (interior-edge) topology.

The plate occupies ``x ∈ [0, L]``, ``y ∈ [-w/2, w/2]`` in its flat rest state, plus one *ghost
row* of cells ``x ∈ [-dx, 0]`` behind the clamp. The clamp fixes every vertex with ``x <= 0``
(the clamp row and the ghost row): fixing two rows clamps both the position and the slope of
the plate at ``x = 0``, through the hinges along the clamp edge, while the free length stays
exactly ``L``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

MESH_KINDS = ("regular", "irregular")


@dataclass(frozen=True)
class PlateMesh:
    """A flat triangle mesh of the plate with its clamp and hinge data.

    Attributes
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3), ``z = 0``. [m]
    triangles : numpy.ndarray
        Vertex indices, shape (m, 3), counter-clockwise seen from +z.
    hinges : numpy.ndarray
        Interior edges, shape (k, 4): ``(v0, v1, v2, v3)`` with ``(v0, v1)`` the shared edge,
        ``v2`` opposite in the triangle ``(v0, v1, v2)`` and ``v3`` opposite in ``(v1, v0, v3)``
        (both counter-clockwise).
    clamped : numpy.ndarray
        Boolean mask, shape (n,): vertices fixed by the clamp (``x <= 0``).
    tip : tuple[int, int, float]
        Free-edge vertices ``(i, j, t)`` whose interpolation ``(1 - t) x_i + t x_j`` is the
        midpoint ``y = 0`` of the free edge ``x = L``.
    nx, ny : int
        Vertices along the free length (``x ∈ [0, L]``) and across the width.
    dx : float
        Grid spacing along x, also the ghost row's depth behind the clamp. [m]
    """

    rest: np.ndarray
    triangles: np.ndarray
    hinges: np.ndarray
    clamped: np.ndarray
    tip: tuple[int, int, float]
    nx: int
    ny: int
    dx: float


def n_across(mesh_x: int, length: float, width: float) -> int:
    """Number of mesh points across the width, ``max(2, round(mesh_x w / L))``.

    Parameters
    ----------
    mesh_x : int
        Mesh points along the free length.
    length : float
        Free length. [m]
    width : float
        Plate width. [m]
    """
    return max(2, int(round(mesh_x * width / length)))


def _grid(length: float, width: float, nx: int, ny: int) -> tuple[np.ndarray, float]:
    dx = length / (nx - 1)
    xs = np.linspace(-dx, length, nx + 1)  # ghost column first
    ys = np.linspace(-0.5 * width, 0.5 * width, ny)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")  # vertex (i, j) -> i * ny + j
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    pts[:ny, 0] = -dx
    pts[ny : 2 * ny, 0] = 0.0  # exact clamp row
    pts[-ny:, 0] = length  # exact free edge
    return pts, dx


def _regular_triangles(nx_tot: int, ny: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(nx_tot - 1), np.arange(ny - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a = i * ny + j  # (i, j)
    b = (i + 1) * ny + j  # (i+1, j)
    c = (i + 1) * ny + j + 1  # (i+1, j+1)
    d = i * ny + j + 1  # (i, j+1)
    flip = (i + j) % 2 == 1  # alternate the diagonal cell by cell (no directional bias)
    t1 = np.where(flip[:, None], np.column_stack([a, b, d]), np.column_stack([a, b, c]))
    t2 = np.where(flip[:, None], np.column_stack([b, c, d]), np.column_stack([a, c, d]))
    return np.vstack([t1, t2])


def _orient_ccw(pts: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p0, p1, p2 = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    area2 = (p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (
        p2[:, 0] - p0[:, 0]
    )
    tris = tris.copy()
    neg = area2 < 0
    tris[neg] = tris[neg][:, [0, 2, 1]]
    return tris, 0.5 * np.abs(area2)


def build_hinges(triangles: np.ndarray) -> np.ndarray:
    """Interior edges of a consistently oriented manifold triangle mesh.

    Parameters
    ----------
    triangles : numpy.ndarray
        Shape (m, 3), consistently oriented.

    Returns
    -------
    numpy.ndarray
        Shape (k, 4), ``(v0, v1, v2, v3)`` as described in :class:`PlateMesh`.
    """
    t = np.asarray(triangles)
    # directed edges (a -> b) of every triangle with the opposite vertex
    a = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
    b = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
    opp = np.concatenate([t[:, 2], t[:, 0], t[:, 1]])
    n = int(t.max()) + 1
    key = np.minimum(a, b).astype(np.int64) * n + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    if len(same) and np.any(np.diff(same) == 1):
        raise ValueError("non-manifold mesh: an edge is shared by more than two triangles")
    e1, e2 = order[same], order[same + 1]
    # make e1 the directed edge v0 -> v1 (its triangle is (v0, v1, v2))
    v0, v1, v2 = a[e1], b[e1], opp[e1]
    if np.any(a[e2] != v1) or np.any(b[e2] != v0):
        raise ValueError("triangles are not consistently oriented")
    v3 = opp[e2]
    return np.column_stack([v0, v1, v2, v3])


def plate_mesh(
    length: float,
    width: float,
    mesh_x: int,
    kind: str = "regular",
    seed: int = 0,
    jitter: float = 0.3,
) -> PlateMesh:
    """Mesh the clamped plate.

    Parameters
    ----------
    length : float
        Free length L. [m]
    width : float
        Width w. [m]
    mesh_x : int
        Mesh points along the free length (``x = 0 .. L``); the ghost row at ``x = -dx`` comes
        on top. Across the width: ``max(2, round(mesh_x w / L))`` points.
    kind : {"regular", "irregular"}
        ``regular``: structured grid, each cell split along alternating diagonals.
        ``irregular``: the same grid with interior vertices jittered (seeded), then Delaunay
        triangulated; boundary, clamp and ghost vertices stay on the grid.
    seed : int
        Seed of the jitter (``irregular`` only).
    jitter : float
        Jitter amplitude as a fraction of the grid spacing (uniform in ``±jitter``).

    Returns
    -------
    PlateMesh
    """
    if kind not in MESH_KINDS:
        raise ValueError(f"unknown mesh kind {kind!r}; expected one of {MESH_KINDS}")
    if mesh_x < 2:
        raise ValueError("mesh_x must be at least 2")
    if not (length > 0 and width > 0):
        raise ValueError("length and width must be positive")
    nx = int(mesh_x)
    ny = n_across(nx, length, width)
    pts, dx = _grid(length, width, nx, ny)
    nx_tot = nx + 1
    if kind == "regular":
        tris = _regular_triangles(nx_tot, ny)
    else:
        dy = width / (ny - 1)
        ii, jj = np.divmod(np.arange(len(pts)), ny)
        interior = (ii >= 2) & (ii <= nx_tot - 2) & (jj >= 1) & (jj <= ny - 2)
        rng = np.random.default_rng(seed)
        k = int(interior.sum())
        pts = pts.copy()
        pts[interior, 0] += jitter * dx * rng.uniform(-1.0, 1.0, k)
        pts[interior, 1] += jitter * dy * rng.uniform(-1.0, 1.0, k)
        tris = Delaunay(pts).simplices.astype(np.int64)
    tris, area = _orient_ccw(pts, tris)
    cell = dx * (width / (ny - 1))
    keep = area > 1e-10 * cell  # drop slivers Qhull may leave along the straight boundary
    tris = tris[keep]
    if len(np.unique(tris)) != len(pts):
        raise ValueError("mesh generation left unused vertices")
    hinges = build_hinges(tris)
    rest = np.column_stack([pts, np.zeros(len(pts))])
    clamped = pts[:, 0] <= 0.0
    first_free_edge = nx_tot * ny - ny
    if ny % 2 == 1:
        mid = first_free_edge + ny // 2
        tip = (mid, mid, 0.0)
    else:
        lo = first_free_edge + ny // 2 - 1
        tip = (lo, lo + 1, 0.5)
    return PlateMesh(rest, tris, hinges, clamped, tip, nx, ny, dx)


def lumped_masses(rest: np.ndarray, triangles: np.ndarray, areal_density: float) -> np.ndarray:
    """Lumped vertex masses, a third of each adjacent triangle's mass.

    Parameters
    ----------
    rest : numpy.ndarray
        Rest positions, shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3).
    areal_density : float
        Mass per area ρ h. [kg/m²]

    Returns
    -------
    numpy.ndarray
        Shape (n,). [kg]
    """
    p = rest[triangles]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    m = np.zeros(len(rest))
    np.add.at(m, triangles.ravel(), np.repeat(areal_density * area / 3.0, 3))
    return m


def assemble_blocks(elements: np.ndarray, blocks: np.ndarray, n_vertices: int):
    """Assemble per-element dense blocks into a sparse (3n × 3n) CSR matrix.

    Parameters
    ----------
    elements : numpy.ndarray
        Vertex indices, shape (m, k).
    blocks : numpy.ndarray
        Shape (m, 3k, 3k), dof order ``3 a + c`` (local vertex a, coordinate c).
    n_vertices : int

    Returns
    -------
    scipy.sparse.csr_matrix
    """
    from scipy.sparse import coo_matrix

    m, k = elements.shape
    dof = (3 * elements[:, :, None] + np.arange(3)).reshape(m, 3 * k)
    rows = np.broadcast_to(dof[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dof[:, None, :], blocks.shape).ravel()
    n = 3 * n_vertices
    return coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()


@dataclass(frozen=True)
class BlockPattern:
    """The fixed sparsity pattern of a sum of per-element dense blocks, restricted to the
    free degrees of freedom, in CSC form, with the slot of every block entry.

    Built once per mesh (:func:`block_pattern`); each Newton step then scatters its blocks
    into one data array (:meth:`matrix`) instead of building and sorting a COO matrix and
    slicing out the free rows and columns.

    Attributes
    ----------
    indptr, indices : numpy.ndarray
        CSC structure of the free-dof matrix (sorted row indices in each column).
    size : int
        Number of free dofs.
    slots : numpy.ndarray
        The data index of each block entry, the element sets' (m, 3k, 3k) blocks flattened
        and concatenated in order, or ``nnz`` (a discarded slot) where its row or column is
        fixed.
    keys : numpy.ndarray
        Sorted ``column · size + row`` of the stored entries (to locate other matrices'
        entries in the pattern, :meth:`scatter`).
    """

    indptr: np.ndarray
    indices: np.ndarray
    size: int
    slots: np.ndarray
    keys: np.ndarray

    @property
    def nnz(self) -> int:
        """Number of stored entries."""
        return len(self.indices)

    def matrix(self, blocks, constant: np.ndarray | None = None):
        """The free-dof CSC matrix ``Σ blocks`` (+ ``constant`` data). [units of the blocks]

        Parameters
        ----------
        blocks : sequence of numpy.ndarray
            One array per element set, shape (m, 3k, 3k), in the order of the pattern's
            element sets; trailing sets may be left out (their entries then hold only
            ``constant``).
        constant : numpy.ndarray, optional
            Data array (nnz,) added on top, e.g. from :meth:`scatter`.

        Returns
        -------
        scipy.sparse.csc_matrix
        """
        from scipy.sparse import csc_matrix

        nnz = self.nnz
        values = np.concatenate([np.asarray(b).ravel() for b in blocks])
        if len(values) > len(self.slots):
            raise ValueError("more blocks than the pattern's element sets")
        data = np.bincount(self.slots[:len(values)], weights=values, minlength=nnz + 1)[:nnz]
        if constant is not None:
            data += constant
        return csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))

    def scatter(self, matrix, free: np.ndarray) -> np.ndarray:
        """Data array (nnz,) of a sparse (3n × 3n) matrix's free rows and columns.

        Parameters
        ----------
        matrix : scipy.sparse matrix
            Every free-free entry must lie in the pattern.
        free : numpy.ndarray
            The free dof indices the pattern was built with.

        Raises
        ------
        ValueError
            If an entry lies outside the pattern.
        """
        coo = matrix.tocoo()
        where = np.full(matrix.shape[0], -1, dtype=np.int64)
        where[free] = np.arange(len(free))
        r, c = where[coo.row], where[coo.col]
        keep = (r >= 0) & (c >= 0)
        key = c[keep] * self.size + r[keep]
        pos = np.searchsorted(self.keys, key)
        if np.any(pos >= len(self.keys)) or np.any(self.keys[np.minimum(pos, len(self.keys) - 1)]
                                                   != key):
            raise ValueError("matrix has entries outside the block pattern")
        return np.bincount(pos, weights=coo.data[keep], minlength=self.nnz)


def block_pattern(element_sets, n_vertices: int, free: np.ndarray) -> BlockPattern:
    """Sparsity pattern of the free-dof matrix assembled from per-element blocks.

    Parameters
    ----------
    element_sets : sequence of numpy.ndarray
        Vertex indices per element set, each shape (m, k) (triangles, hinges, ...); blocks use
        the dof order ``3 a + c`` of :func:`assemble_blocks`.
    n_vertices : int
    free : numpy.ndarray
        Free dof indices into the flattened (3n) vector; row and column ``k`` of the pattern
        is dof ``free[k]`` (any order, e.g. :func:`fill_reducing_order`'s).

    Returns
    -------
    BlockPattern
    """
    return dof_block_pattern([(3 * e[:, :, None] + np.arange(3)).reshape(len(e), 3 * e.shape[1])
                              for e in element_sets], 3 * n_vertices, free)


def dof_block_pattern(dof_sets, n_dofs: int, free: np.ndarray) -> BlockPattern:
    """Sparsity pattern of the free-dof matrix assembled from per-element blocks over any
    degrees of freedom (:func:`block_pattern` for vertex blocks; koiter-shell's faces also
    carry director angles).

    Parameters
    ----------
    dof_sets : sequence of numpy.ndarray
        Global dof indices per element set, each shape (m, k): the rows (and columns) of the
        set's (m, k, k) blocks.
    n_dofs : int
        Length of the global dof vector.
    free : numpy.ndarray
        Free dof indices; row and column ``k`` of the pattern is dof ``free[k]``.

    Returns
    -------
    BlockPattern
    """
    size = len(free)
    where = np.full(n_dofs, -1, dtype=np.int64)
    where[free] = np.arange(size)
    keys = []
    for dofs in dof_sets:
        m, k = dofs.shape
        dof = where[dofs]
        rows = np.broadcast_to(dof[:, :, None], (m, k, k))
        cols = np.broadcast_to(dof[:, None, :], (m, k, k))
        keys.append(np.where((rows >= 0) & (cols >= 0), cols * size + rows, -1).ravel())
    allkeys = np.concatenate(keys)
    unique, inverse = np.unique(allkeys, return_inverse=True)
    stored = unique[unique >= 0]
    offset = len(unique) - len(stored)  # 0 or 1 (the discarded key −1 sorts first)
    nnz = len(stored)
    slots = np.where(allkeys >= 0, inverse.ravel() - offset, nnz)
    cols, rows = np.divmod(stored, size)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=size))])
    return BlockPattern(indptr.astype(np.int32), rows.astype(np.int32), size, slots, stored)


def fill_reducing_order(pattern: BlockPattern) -> np.ndarray:
    """A fill-reducing symmetric ordering of a block pattern: ``order[k]`` is the pattern row
    (and column) that goes to position ``k``.

    SuperLU's minimum degree on ``A + Aᵀ`` (``permc_spec="MMD_AT_PLUS_A"``), the ordering the
    solver's factorisations used to compute at every Newton step, here computed once from the
    structure alone (a diagonally dominant matrix with this pattern, factorised with diagonal
    pivots; the column ordering depends only on the structure). Free dofs listed in this
    order (``free[order]``) give a pattern whose matrices factorise with no ordering of their
    own (``permc_spec="NATURAL"``).

    Parameters
    ----------
    pattern : BlockPattern

    Returns
    -------
    numpy.ndarray
        Permutation of ``range(pattern.size)``.
    """
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    counts = np.diff(pattern.indptr).astype(float)
    data = -np.ones(pattern.nnz)
    cols = np.repeat(np.arange(pattern.size), np.diff(pattern.indptr))
    diagonal = pattern.indices == cols
    data[diagonal] = counts[cols[diagonal]] + 1.0
    if diagonal.sum() != pattern.size:
        raise ValueError("the pattern lacks diagonal entries")
    a = csc_matrix((data, pattern.indices, pattern.indptr), shape=(pattern.size,) * 2)
    lu = splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    return np.argsort(lu.perm_c)


def ordered_block_pattern(element_sets, n_vertices: int,
                          free: np.ndarray) -> tuple[np.ndarray, BlockPattern]:
    """The free dofs in a fill-reducing order (:func:`fill_reducing_order`) and the block
    pattern (:func:`block_pattern`) built in that order.

    Parameters
    ----------
    element_sets, n_vertices, free
        As :func:`block_pattern`.

    Returns
    -------
    free : numpy.ndarray
        The same dofs, reordered.
    pattern : BlockPattern
    """
    order = fill_reducing_order(block_pattern(element_sets, n_vertices, free))
    free = np.asarray(free)[order]
    return free, block_pattern(element_sets, n_vertices, free)
