"""Arcsim-style adaptive remeshing of the flat plate mesh: curvature sizing, longest-edge
bisection, edge collapse and Delaunay flips (after Narain, Samii and O'Brien 2012).

Algorithm (one remeshing pass, between two static solves):

1. **Curvature per face** (Arcsim's ``curvature(face)``): in the flat rest frame,
   ``S_f = −(1 / A_f) Σ_{e ∈ f} ½ θ_e |e| t_e t_eᵀ`` with θ_e the current dihedral angle of the
   edge (0 on the boundary) and ``t_e`` the in-plane unit normal of the edge; κ_f is the largest
   ``|eigenvalue|`` of ``S_f``. [1/m]
2. **Sizing**: the target edge length of a face is ``ℓ_f = clip(Δn / κ_f, ℓ_min, ℓ_max)`` (Δn
   the refine angle: the largest change of the normal across one edge). The metric of a
   vertex is the area-weighted mean of ``1 / ℓ_f²`` over its faces, and the size of an edge is
   ``s_e = |e| sqrt((m_a + m_b) / 2)`` (rest length |e|). Arcsim's metric is anisotropic
   (the tensor ``SᵀS / Δn²``); this one is isotropic (its largest eigenvalue), so a cylinder is
   refined across as well as along the bend.
3. **Refinement**: while some edge has ``s_e > 1``, split it by longest-edge bisection
   (Rivara's LEPP): an edge is split only when it is the longest edge of its faces, otherwise
   the longer neighbouring edge is split first. The new vertex sits at the edge midpoint, in the
   rest state (flat: its rest position is the midpoint of the flat reference) and in the current
   state (linear interpolation); its metric is the mean of the endpoints'.
4. **Coarsening**: an edge ``(a, b)`` collapses (``b`` merged into ``a``) where curvature is
   low: only if every edge it creates has size ``≤ 1 − hysteresis`` (Arcsim's margin against
   split/collapse cycles), no face it leaves is inverted or has quality
   ``4√3 A / Σ ℓ² < 0.3``, the link condition holds (the mesh stays manifold), ``b`` is not a
   corner nor a clamped vertex, and a boundary ``b`` slides only along its boundary edge.
5. **Flips**: interior edges whose opposite angles sum to more than π (non-Delaunay in the rest
   metric) are flipped; edges on the clamp line ``x = 0`` never are.

Clamp: vertices with rest ``x ≤ 0`` (the clamp line and the ghost strip behind it) are fixed
and never removed; the clamp line stays a chain of mesh edges across the full width (a split
of one of its edges puts the new vertex on it, also clamped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physval_data.errors import ConvergenceError

from .bending import dihedral_angles
from .mesh import build_hinges

_EPS = 1e-9  # geometric tolerance relative to the plate size
MIN_QUALITY = 0.3  # 4√3 A / Σℓ² of a face a collapse may create (1 for equilateral)


@dataclass(frozen=True)
class RemeshStats:
    """What one remeshing pass did.

    Attributes
    ----------
    splits, collapses, flips : int
        Edge operations performed.
    """

    splits: int
    collapses: int
    flips: int

    @property
    def changed(self) -> bool:
        """Whether the pass changed the vertex set."""
        return self.splits + self.collapses > 0


def face_curvature(rest: np.ndarray, x: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Largest principal curvature of each face (Arcsim's per-face curvature tensor). [1/m]

    Parameters
    ----------
    rest : numpy.ndarray
        Flat rest positions, shape (n, 3), ``z = 0``. [m]
    x : numpy.ndarray
        Current positions, shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3), counter-clockwise.

    Returns
    -------
    numpy.ndarray
        Shape (m,). [1/m]
    """
    tris = np.asarray(triangles)
    n = len(rest)
    hinges = build_hinges(tris)
    theta = dihedral_angles(x, hinges)
    keys = np.minimum(hinges[:, 0], hinges[:, 1]).astype(np.int64) * n + np.maximum(
        hinges[:, 0], hinges[:, 1])
    order = np.argsort(keys)
    keys, theta = keys[order], theta[order]
    p = rest[tris][:, :, :2]
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    s = np.zeros((len(tris), 2, 2))
    for k in range(3):
        a, b = tris[:, k], tris[:, (k + 1) % 3]
        key = np.minimum(a, b).astype(np.int64) * n + np.maximum(a, b)
        pos = np.clip(np.searchsorted(keys, key), 0, max(len(keys) - 1, 0))
        th = np.where(keys[pos] == key, theta[pos], 0.0) if len(keys) else np.zeros(len(key))
        e = p[:, (k + 1) % 3] - p[:, k]
        le = np.linalg.norm(e, axis=1)
        t = np.column_stack([e[:, 1], -e[:, 0]]) / le[:, None]
        s -= (0.5 * th * le)[:, None, None] * t[:, :, None] * t[:, None, :]
    s /= area[:, None, None]
    return np.max(np.abs(np.linalg.eigvalsh(s)), axis=1)


def vertex_metric(rest: np.ndarray, triangles: np.ndarray, curvature: np.ndarray,
                  refine_angle: float, size_min: float, size_max: float) -> np.ndarray:
    """Isotropic sizing metric of each vertex, ``1 / ℓ²`` area-averaged over its faces. [1/m²]

    Parameters
    ----------
    rest : numpy.ndarray
        Flat rest positions, shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3).
    curvature : numpy.ndarray
        Per-face curvature κ_f, shape (m,). [1/m]
    refine_angle : float
        Δn, the normal change allowed across one edge. [rad]
    size_min, size_max : float
        Bounds of the target edge length. [m]
    """
    with np.errstate(divide="ignore"):
        target = np.clip(refine_angle / curvature, size_min, size_max)
    p = rest[triangles]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    num = np.zeros(len(rest))
    den = np.zeros(len(rest))
    for k in range(3):
        np.add.at(num, triangles[:, k], area / target**2)
        np.add.at(den, triangles[:, k], area)
    return num / den


class _Editor:
    """Mutable triangle mesh: faces by id, the faces of each vertex, edge operations."""

    def __init__(self, rest, x, triangles, metric, hysteresis):
        self.rest = [tuple(map(float, p[:2])) for p in rest]
        self.x = [np.array(p, dtype=float) for p in x]
        self.metric = [float(m) for m in metric]
        self.faces: dict[int, tuple[int, int, int]] = {}
        self.vf: list[set[int]] = [set() for _ in rest]
        self.alive = [True] * len(rest)
        self._next_face = 0
        for t in triangles:
            self._add_face(tuple(int(v) for v in t))
        xs = np.asarray(rest)[:, 0]
        ys = np.asarray(rest)[:, 1]
        self.x_min, self.x_max = float(xs.min()), float(xs.max())
        self.y_min, self.y_max = float(ys.min()), float(ys.max())
        self.tol = _EPS * max(self.x_max - self.x_min, self.y_max - self.y_min)
        self.hysteresis = hysteresis
        self.splits = self.collapses = self.flips = 0

    # --- bookkeeping -------------------------------------------------------------------
    def _add_face(self, tri):
        fid = self._next_face
        self._next_face += 1
        self.faces[fid] = tri
        for v in tri:
            self.vf[v].add(fid)
        return fid

    def _remove_face(self, fid):
        for v in self.faces.pop(fid):
            self.vf[v].discard(fid)

    def edge_faces(self, a, b):
        return self.vf[a] & self.vf[b]

    def neighbours(self, v):
        return {u for f in self.vf[v] for u in self.faces[f]} - {v}

    def edges(self):
        out = set()
        for a, b, c in self.faces.values():
            out.update({(min(a, b), max(a, b)), (min(b, c), max(b, c)), (min(c, a), max(c, a))})
        return out

    def length(self, a, b):
        pa, pb = self.rest[a], self.rest[b]
        return float(np.hypot(pa[0] - pb[0], pa[1] - pb[1]))

    def size(self, a, b):
        return self.length(a, b) * np.sqrt(0.5 * (self.metric[a] + self.metric[b]))

    def clamped(self, v):
        return self.rest[v][0] <= self.tol

    def on_clamp_line(self, v):
        return abs(self.rest[v][0]) <= self.tol

    def _sides(self, v):
        px, py = self.rest[v]
        t = self.tol
        return (abs(px - self.x_min) <= t, abs(px - self.x_max) <= t,
                abs(py - self.y_min) <= t, abs(py - self.y_max) <= t)

    def boundary(self, v):
        return any(self._sides(v))

    def corner(self, v):
        return sum(self._sides(v)) >= 2

    def signed_area(self, a, b, c):
        pa, pb, pc = self.rest[a], self.rest[b], self.rest[c]
        return 0.5 * ((pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]))

    def quality(self, a, b, c):
        s = self.length(a, b) ** 2 + self.length(b, c) ** 2 + self.length(c, a) ** 2
        return 4.0 * np.sqrt(3.0) * self.signed_area(a, b, c) / s

    def longest_edge(self, fid):
        a, b, c = self.faces[fid]
        return max(((a, b), (b, c), (c, a)), key=lambda e: self.length(*e))

    # --- operations ----------------------------------------------------------------------
    def split(self, a, b):
        """Bisect edge (a, b) at its midpoint (rest and current state); return the new vertex."""
        m = len(self.rest)
        pa, pb = self.rest[a], self.rest[b]
        self.rest.append((0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])))
        self.x.append(0.5 * (self.x[a] + self.x[b]))
        self.metric.append(0.5 * (self.metric[a] + self.metric[b]))
        self.vf.append(set())
        self.alive.append(True)
        for fid in list(self.edge_faces(a, b)):
            tri = self.faces[fid]
            i = next(k for k in range(3) if {tri[k], tri[(k + 1) % 3]} == {a, b})
            p, q, c = tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]
            self._remove_face(fid)
            self._add_face((p, m, c))
            self._add_face((m, q, c))
        self.splits += 1
        return m

    def split_lepp(self, a, b, depth=0):
        """Split (a, b) after splitting, first, any longer edge of its faces (Rivara)."""
        la = self.length(a, b)
        for fid in self.edge_faces(a, b):
            p, q = self.longest_edge(fid)
            if {p, q} != {a, b} and self.length(p, q) > la * (1.0 + 1e-9) and depth < 200:
                self.split_lepp(p, q, depth + 1)
                return
        self.split(a, b)

    def refine(self, max_passes=60):
        for _ in range(max_passes):
            todo = sorted(((self.size(a, b), a, b) for a, b in self.edges()), reverse=True)
            todo = [t for t in todo if t[0] > 1.0]
            if not todo:
                return
            for _, a, b in todo:
                if self.edge_faces(a, b) and self.size(a, b) > 1.0:
                    self.split_lepp(a, b)
        raise ConvergenceError(f"adaptive remeshing: refinement did not finish in {max_passes}"
                               " passes")

    def can_collapse(self, b, a):
        """Whether merging vertex b into a keeps a valid, coarse-enough mesh."""
        if self.clamped(b) or self.corner(b):
            return False
        shared = self.edge_faces(a, b)
        if self.boundary(b) and len(shared) != 1:
            return False  # a boundary vertex slides only along its boundary edge
        opposite = {v for f in shared for v in self.faces[f]} - {a, b}
        if self.neighbours(a) & self.neighbours(b) != opposite:
            return False  # link condition
        limit = 1.0 - self.hysteresis
        for c in self.neighbours(b) - {a}:
            size = self.length(a, c) * np.sqrt(0.5 * (self.metric[a] + self.metric[c]))
            if size > limit:
                return False
        for fid in self.vf[b] - shared:
            tri = tuple(a if v == b else v for v in self.faces[fid])
            if self.signed_area(*tri) <= 0.0 or self.quality(*tri) < MIN_QUALITY:
                return False
        return True

    def collapse(self, b, a):
        for fid in list(self.vf[b]):
            tri = self.faces[fid]
            self._remove_face(fid)
            if a not in tri:
                self._add_face(tuple(a if v == b else v for v in tri))
        self.alive[b] = False
        self.collapses += 1

    def coarsen(self, max_passes=20):
        for _ in range(max_passes):
            done = 0
            for _, a, b in sorted((self.size(a, b), a, b) for a, b in self.edges()):
                if not (self.alive[a] and self.alive[b] and self.edge_faces(a, b)):
                    continue
                if self.size(a, b) > 0.5 * (1.0 - self.hysteresis):
                    break
                for keep, drop in ((a, b), (b, a)):
                    if self.can_collapse(drop, keep):
                        self.collapse(drop, keep)
                        done += 1
                        break
            if not done:
                return

    def _angle(self, v, p, q):
        a = np.subtract(self.rest[p], self.rest[v])
        b = np.subtract(self.rest[q], self.rest[v])
        return float(np.arctan2(abs(a[0] * b[1] - a[1] * b[0]), a @ b))

    def flip_delaunay(self, max_passes=20):
        for _ in range(max_passes):
            done = 0
            for a, b in sorted(self.edges()):
                shared = self.edge_faces(a, b)
                if len(shared) != 2 or (self.on_clamp_line(a) and self.on_clamp_line(b)):
                    continue
                f1, f2 = shared
                t1 = self.faces[f1]
                i = next(k for k in range(3) if {t1[k], t1[(k + 1) % 3]} == {a, b})
                p, q, c = t1[i], t1[(i + 1) % 3], t1[(i + 2) % 3]
                d = (set(self.faces[f2]) - {a, b}).pop()
                if self._angle(c, p, q) + self._angle(d, p, q) <= np.pi + 1e-9:
                    continue
                if self.edge_faces(c, d):
                    continue
                if self.signed_area(p, d, c) <= 0 or self.signed_area(d, q, c) <= 0:
                    continue
                self._remove_face(f1)
                self._remove_face(f2)
                self._add_face((p, d, c))
                self._add_face((d, q, c))
                self.flips += 1
                done += 1
            if not done:
                return

    def arrays(self):
        keep = np.flatnonzero(self.alive)
        index = np.full(len(self.alive), -1)
        index[keep] = np.arange(len(keep))
        rest = np.array([(*self.rest[v], 0.0) for v in keep])
        x = np.array([self.x[v] for v in keep])
        tris = index[np.array(list(self.faces.values()), dtype=np.int64)]
        return rest, x, tris


def remesh(rest: np.ndarray, x: np.ndarray, triangles: np.ndarray, *, refine_angle: float,
           size_min: float, size_max: float, hysteresis: float = 0.2,
           coarsen: bool = True, flip: bool = True):
    """One adaptive remeshing pass (see the module docstring): refine, coarsen, flip.

    Parameters
    ----------
    rest : numpy.ndarray
        Flat rest positions, shape (n, 3). [m]
    x : numpy.ndarray
        Current positions, shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3), counter-clockwise.
    refine_angle : float
        Δn: normal change allowed across one edge. [rad]
    size_min, size_max : float
        Bounds of the target edge length. [m]
    hysteresis : float
        Collapses must leave edges of size ≤ 1 − hysteresis. [-]
    coarsen : bool
        Whether to collapse edges.
    flip : bool
        Whether to flip non-Delaunay edges.

    Returns
    -------
    rest, x, triangles : numpy.ndarray
        The new mesh, its current state interpolated (new vertices at edge midpoints).
    stats : RemeshStats
    """
    if not refine_angle > 0:
        raise ValueError(f"refine_angle must be positive, got {refine_angle!r}")
    if not 0 < size_min <= size_max:
        raise ValueError(f"need 0 < size_min <= size_max, got {size_min!r}, {size_max!r}")
    metric = vertex_metric(rest, triangles, face_curvature(rest, x, triangles), refine_angle,
                           size_min, size_max)
    ed = _Editor(rest, x, triangles, metric, hysteresis)
    ed.refine()
    if coarsen:
        ed.coarsen()
    if flip:
        ed.flip_delaunay()
    new_rest, new_x, tris = ed.arrays()
    return new_rest, new_x, tris, RemeshStats(ed.splits, ed.collapses, ed.flips)


def check_mesh(rest: np.ndarray, triangles: np.ndarray, width: float) -> None:
    """Raise ValueError unless the mesh is a valid clamped-plate mesh.

    Checks: every vertex used; every face counter-clockwise with positive area; every edge in
    one or two faces, an interior edge in two with opposite orientations (manifold, oriented);
    a disc (V − E + F = 1); boundary edges on the rectangle's sides; the clamp line ``x = 0``
    a chain of interior edges covering the full width.

    Parameters
    ----------
    rest : numpy.ndarray
        Shape (n, 3). [m]
    triangles : numpy.ndarray
        Shape (m, 3).
    width : float
        Plate width. [m]
    """
    tris = np.asarray(triangles)
    if len(np.unique(tris)) != len(rest):
        raise ValueError("mesh has unused vertices")
    p = rest[tris][:, :, :2]
    area2 = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    if np.any(area2 <= 0):
        raise ValueError(f"{int(np.sum(area2 <= 0))} inverted or degenerate faces")
    hinges = build_hinges(tris)  # raises on non-manifold or inconsistent orientation
    a = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    b = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    keys, counts = np.unique(np.minimum(a, b) * len(rest) + np.maximum(a, b),
                             return_counts=True)
    n_edges = len(keys)
    if len(rest) - n_edges + len(tris) != 1:
        raise ValueError("mesh is not a disc (Euler characteristic != 1)")
    lo, hi = keys[counts == 1] // len(rest), keys[counts == 1] % len(rest)
    r = rest[:, :2]
    span = float(np.ptp(r[:, 0]))
    tol = _EPS * max(span, width)
    x_min, x_max = r[:, 0].min(), r[:, 0].max()
    on_side = lambda v: ((np.abs(r[v, 0] - x_min) <= tol) | (np.abs(r[v, 0] - x_max) <= tol)  # noqa: E731
                         | (np.abs(np.abs(r[v, 1]) - 0.5 * width) <= tol))
    if not (np.all(on_side(lo)) and np.all(on_side(hi))):
        raise ValueError("a boundary edge lies inside the plate")
    e0, e1 = hinges[:, 0], hinges[:, 1]
    on_clamp = (np.abs(r[e0, 0]) <= tol) & (np.abs(r[e1, 0]) <= tol)
    covered = float(np.sum(np.abs(r[e0[on_clamp], 1] - r[e1[on_clamp], 1])))
    if abs(covered - width) > 1e-6 * width:
        raise ValueError(f"clamp line covers {covered:.6g} m of the width {width:.6g} m")
