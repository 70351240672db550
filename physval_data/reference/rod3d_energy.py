"""The discrete energy of the 3D Kirchhoff rod of :mod:`physval_data.reference.rod3d`.

Nodal orientations are the unknowns, so that every element's strains depend only on its two
end frames and the Hessian is banded; the solvers and the stability analysis are in
:mod:`physval_data.reference.rod3d`.

Model
-----
Nodes ``s_0 = 0 < s_1 < ... < s_n = L`` (``s_j = L (j/n)^p``). Node j carries a material frame
``R_j = [d1 d2 d3]`` (``d3`` the tangent); ``R_0`` is imposed by the clamp (any orientation).
Element i (nodes i-1, i, length ``h_i``) has constant material strains (two curvatures and a
twist) read from the relative rotation ``Q_i = R_{i-1}^T R_i`` by the skew measure

    omega_i = axial(Q_i - Q_i^T) / (2 h_i)      (= sin(phi) a / h for Q = exp(phi a^)),

a consistent O(h^2) approximation of the Darboux vector that is polynomial in the frames. The
energy over ``B_ref / L`` (arclength over L, strains times L) is

    E = sum_i 1/2 h_i (omega_i - omega_bar_i)^T K (omega_i - omega_bar_i)
        + 1/2 c_w sum (d tau / ds)^2                         (optional restrained warping)
        + sum_j c_j  t_j . e_z

with ``K = diag(B1, B2, C) / B_ref`` (two bending rigidities, torsional rigidity),
``omega_bar_i`` the skew measure of ``exp(h_i qbar_i)`` for the natural strains ``qbar`` (so
that the unloaded rest shape is reproduced exactly), and gravity (along -z) written as
``int w g z ds = int w g (L - s) t_z ds`` with ``t`` interpolated linearly between nodes: the
weights ``c_j = Gamma int (1 - s) N_j ds + P int N_j ds`` (hat functions ``N_j``) also carry an
optional dead end load ``P`` (over ``B_ref / L^2``, along -z). The centreline is the integral of
the same interpolated tangent (trapezoid rule), consistent with the energy. The warping term (a
finite-width correction, see :mod:`physval_data.protocols.lateral_buckling.reference`) uses the
twist ``tau_i = omega_i[2]`` with the clamp restraining warping (``tau = 0`` at ``s = 0``).

Derivatives
-----------
Frames are updated multiplicatively, ``R_j <- exp(theta_j^) R_j`` (world-frame rotation
vectors ``theta_j``), and the gradient and Hessian are those of ``E(theta)`` at ``theta = 0``,
exact: with ``exp(x^) = I + x^ + x^x^/2 + O(x^3)`` every strain is a quadratic polynomial in
``theta`` to second order and the gravity term ``e_z . exp(theta^) t`` likewise. Each Newton
step re-bases the frames, so the stationarity test and the Hessian used for stability are
always taken at ``theta = 0`` (at an equilibrium the Hessian's inertia does not depend on the
coordinates). The clamp is eliminated (reduced coordinates), so this is the constrained Hessian;
it is banded with 3 unknowns per node (half-bandwidth 5, 8 with the warping term).

"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from physval_data.reference import _rod3d_kernels as kernels

__all__ = [
    "EPS",
    "E_Z",
    "ROTATION_D1",
    "ROTATION_D2",
    "Rod3DEnergy",
    "expm_so3",
    "skew_axial",
    "unloaded_frames",
]

EPS = float(np.finfo(float).eps)
"""Machine epsilon of float64 (round-off floors of the energy and the gradient). [-]"""

E_Z = np.array([0.0, 0.0, 1.0])
"""The world's vertical, up (gravity acts along −E_Z). [-]"""


def _hat(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Skew matrices of vectors, shape (..., 3) -> (..., 3, 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def skew_axial(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """axial((Q - Q^T) / 2) of matrices, shape (..., 3, 3) -> (..., 3)."""
    return 0.5 * np.stack([q[..., 2, 1] - q[..., 1, 2], q[..., 0, 2] - q[..., 2, 0],
                           q[..., 1, 0] - q[..., 0, 1]], axis=-1)


def expm_so3(v: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices exp(v^) (Rodrigues), shape (..., 3) -> (..., 3, 3).

    ``I + c1 v^ + c2 v^ v^`` written as ``(1 − c2 |v|²) I + c1 v^ + c2 v v^T``."""
    v = np.asarray(v, dtype=float)
    a2 = np.einsum("...i,...i->...", v, v)
    small = a2 < 1e-8  # |v| < 1e-4
    safe = np.sqrt(np.where(small, 1.0, a2))
    c1 = np.where(small, 1.0 - a2 / 6.0 + a2 * a2 / 120.0, np.sin(safe) / safe)
    c2 = np.where(small, 0.5 - a2 / 24.0 + a2 * a2 / 720.0, (1.0 - np.cos(safe)) / (safe * safe))
    out = c2[..., None, None] * (v[..., :, None] * v[..., None, :])
    diag = 1.0 - c2 * a2
    sv = c1[..., None] * v
    out[..., 0, 0] += diag
    out[..., 1, 1] += diag
    out[..., 2, 2] += diag
    out[..., 0, 1] -= sv[..., 2]
    out[..., 0, 2] += sv[..., 1]
    out[..., 1, 0] += sv[..., 2]
    out[..., 1, 2] -= sv[..., 0]
    out[..., 2, 0] -= sv[..., 1]
    out[..., 2, 1] += sv[..., 0]
    return out


_GEN = _hat(np.eye(3))  # generators G_c = e_c^, shape (3, 3, 3)


def _derivative_tensors() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """First and second derivatives of exp(-a^) exp(b^) at a = b = 0 (6 variables: a, b)."""
    first = np.concatenate([-_GEN, _GEN])
    second = np.zeros((6, 6, 3, 3))
    for c in range(3):
        for d in range(3):
            sym = 0.5 * (_GEN[c] @ _GEN[d] + _GEN[d] @ _GEN[c])
            second[c, d] = sym
            second[3 + c, 3 + d] = sym
            second[c, 3 + d] = -_GEN[c] @ _GEN[d]
            second[3 + d, c] = -_GEN[c] @ _GEN[d]
    return first, second


ROTATION_D1, ROTATION_D2 = _derivative_tensors()
"""First (6, 3, 3) and second (6, 6, 3, 3) derivatives of the relative rotation
``exp(-a^) exp(b^)`` of an element's end frames at a = b = 0 (variables a, b). [-]"""


def _strain_curvature(ra: NDArray[np.float64], rb: NDArray[np.float64],
                      sigma: NDArray[np.float64]) -> NDArray[np.float64]:
    """Second derivatives of ``skew_axial(Ra^T exp(-a^) exp(b^) Rb)`` at a = b = 0 per
    element, shape (n, 6, 6, 3) (variables a, b), in closed form.

    With ``α_d = Ra^T e_d``, ``β_c = Rb^T e_c`` and ``σ = skew_axial(Ra^T Rb)``:
    ``Ra^T G_c G_d Rb = α_d β_c^T − δ_cd Ra^T Rb``, whose skew axial vector is
    ``C_cd − δ_cd σ`` with ``C_cd = (β_c × α_d) / 2``; the (a, a) and (b, b) blocks take its
    symmetric part, the (a, b) and (b, a) blocks minus it (:data:`ROTATION_D2`). Equal to the
    contraction of :data:`ROTATION_D2` to round-off, without its (n, 36, 3, 3) products.
    """
    # β_c = Rb^T e_c is row c of Rb, α_d row d of Ra
    cross = 0.5 * np.cross(rb[:, :, None, :], ra[:, None, :, :])  # C[:, c, d]
    delta = np.eye(3)[None, :, :, None] * sigma[:, None, None, :]
    sym = 0.5 * (cross + np.swapaxes(cross, 1, 2)) - delta
    mixed = delta - cross  # (a_c, b_d)
    out = np.empty((ra.shape[0], 6, 6, 3))
    out[:, :3, :3] = sym
    out[:, 3:, 3:] = sym
    out[:, :3, 3:] = mixed
    out[:, 3:, :3] = np.swapaxes(mixed, 1, 2)
    return out


@dataclass(frozen=True)
class Rod3DEnergy:
    """Dimensionless discrete energy of a clamped 3D rod under gravity (module docstring).

    Arclength is scaled by L, energy by ``B_ref / L``. The unknowns are the frames
    ``R_1 .. R_n`` (array ``frames`` of shape (n+1, 3, 3) with ``frames[0]`` the clamp's).

    Parameters
    ----------
    h : ndarray, shape (n,)
        Element lengths over L (summing to 1). [-]
    gamma : float
        Gravito-bending number w g L^3 / B_ref. [-]
    stiffness : ndarray, shape (3,)
        (B1, B2, C) / B_ref: bending about d1, bending about d2, torsion. [-]
    natural : ndarray, shape (n, 3)
        Natural strains (kappa1, kappa2, tau) times L per element, material frame. [-]
    clamp : ndarray, shape (3, 3)
        Clamp frame (columns d1, d2, d3 in world coordinates, z up). [-]
    end_load : float
        Dead load at the free end along -z, over B_ref / L^2. [-]
    warping : float
        Warping rigidity over B_ref L^2 (0: none). [-]
    """

    h: NDArray[np.float64]
    gamma: float
    stiffness: NDArray[np.float64]
    natural: NDArray[np.float64]
    clamp: NDArray[np.float64]
    end_load: float = 0.0
    warping: float = 0.0

    @property
    def n(self) -> int:
        """Number of elements."""
        return int(self.h.size)

    @property
    def s_nodes(self) -> NDArray[np.float64]:
        """Node arclengths over L, shape (n+1,). [-]"""
        return np.concatenate(([0.0], np.cumsum(self.h)))

    def load_weights(self) -> NDArray[np.float64]:
        """Nodal weights c_j of the tangents' z components in the energy, shape (n+1,)
        (computed once per rod, read-only)."""
        return self._load_weights

    @cached_property
    def _load_weights(self) -> NDArray[np.float64]:
        a = self.s_nodes[:-1]
        h = self.h
        c = np.zeros(self.n + 1)
        c[:-1] += self.gamma * h * ((1.0 - a) / 2.0 - h / 6.0) + self.end_load * h / 2.0
        c[1:] += self.gamma * h * ((1.0 - a) / 2.0 - h / 3.0) + self.end_load * h / 2.0
        c.flags.writeable = False
        return c

    @cached_property
    def _stiffness_array(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.stiffness, dtype=float)

    def rest_strains(self) -> NDArray[np.float64]:
        """Skew measure of the natural relative rotations, shape (n, 3) (computed once per
        rod, read-only). [-]"""
        return self._rest_strains

    @cached_property
    def _rest_strains(self) -> NDArray[np.float64]:
        q = expm_so3(self.natural * self.h[:, None])
        out = skew_axial(q) / self.h[:, None]
        out.flags.writeable = False
        return out

    def strains(self, frames: NDArray[np.float64]) -> NDArray[np.float64]:
        """Element strains omega_i (times L), material frame, shape (n, 3). [-]"""
        q = np.einsum("nji,njk->nik", frames[:-1], frames[1:])
        return skew_axial(q) / self.h[:, None]

    def energy(self, frames: NDArray[np.float64]) -> float:
        """Energy over B_ref / L. [-]"""
        if kernels.enabled():
            return float(kernels.energy(np.ascontiguousarray(frames, dtype=float), self.h,
                                        self._stiffness_array, self.rest_strains(),
                                        self.load_weights(), float(self.warping)))
        omega = self.strains(frames)
        m = omega - self.rest_strains()
        e = 0.5 * float(np.sum(self.h[:, None] * self.stiffness * m * m))
        if self.warping:
            tau = omega[:, 2]
            e += 0.5 * self.warping * tau[0] ** 2 / (0.5 * self.h[0])
            ell = 0.5 * (self.h[1:] + self.h[:-1])
            e += 0.5 * self.warping * float(np.sum(np.diff(tau) ** 2 / ell))
        return e + float(np.dot(self.load_weights(), frames[:, 2, 2]))

    def energy_noise(self, frames: NDArray[np.float64]) -> float:
        """Round-off level of :meth:`energy`. [-]"""
        m = self.strains(frames) - self.rest_strains()
        strain = 0.5 * float(np.sum(self.h[:, None] * self.stiffness * m * m))
        load = float(np.sum(np.abs(self.load_weights())))
        return 64.0 * EPS * (strain + load + 1.0)

    def gradient_hessian(
        self, frames: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Exact gradient (3n,) and dense Hessian (3n, 3n) in the rotation vectors of nodes 1..n.

        Entry ``3 (j-1) + c`` is the world component c of the rotation of node j. With numba,
        computed by :func:`physval_data.reference._rod3d_kernels.gradient_hessian` (the same to
        round-off).
        """
        if kernels.enabled():
            return kernels.gradient_hessian(np.ascontiguousarray(frames, dtype=float), self.h,
                                            self._stiffness_array, self.rest_strains(),
                                            self.load_weights(), float(self.warping))
        n = self.n
        ra, rb = frames[:-1], frames[1:]
        q = np.einsum("nji,njk->nik", ra, rb)  # Ra^T Rb
        inv_h = 1.0 / self.h
        # d omega / d b_c = skew_axial(Ra^T G_c Rb) / h = (tr(Q) I - Q) α_c / (2 h), α_c row c
        # of Ra; d omega / d a_c is minus it (:data:`ROTATION_D1`)
        m = 0.5 * (np.trace(q, axis1=1, axis2=2)[:, None, None] * np.eye(3) - q)
        jb = np.einsum("nij,ncj->nci", m, ra) * inv_h[:, None, None]
        jac = np.concatenate((-jb, jb), axis=1)  # (n, 6, 3): d omega_k / d var
        omega = skew_axial(q) * inv_h[:, None]  # self.strains(frames)
        curv = _strain_curvature(ra, rb, omega * self.h[:, None]) * inv_h[:, None, None, None]
        km = self.stiffness * (omega - self.rest_strains())
        ge = self.h[:, None] * np.einsum("nvk,nk->nv", jac, km)
        he = self.h[:, None, None] * (np.einsum("nvk,k,nwk->nvw", jac, self.stiffness, jac)
                                      + np.einsum("nvwk,nk->nvw", curv, km))
        # assembled by 3x3 node blocks (the clamp node included, dropped at the end); every
        # entry receives its terms in the order of an element-by-element assembly
        grad = np.zeros((n + 1, 3))
        blocks = np.zeros((n + 1, n + 1, 3, 3))
        i = np.arange(n)
        grad[:-1] += ge[:, :3]
        grad[1:] += ge[:, 3:]
        blocks[i, i] += he[:, :3, :3]
        blocks[i, i + 1] += he[:, :3, 3:]
        blocks[i + 1, i] += he[:, 3:, :3]
        blocks[i + 1, i + 1] += he[:, 3:, 3:]
        if self.warping:
            tau = omega[:, 2]
            dtau = jac[:, :, 2]
            d2tau = curv[:, :, :, 2]
            w0 = self.warping / (0.5 * self.h[0])
            grad[:2] += (w0 * tau[0] * dtau[0]).reshape(2, 3)
            first = w0 * (np.outer(dtau[0], dtau[0]) + tau[0] * d2tau[0])
            blocks[:2, :2] += first.reshape(2, 3, 2, 3).transpose(0, 2, 1, 3)
            if n > 1:
                ell = 0.5 * (self.h[1:] + self.h[:-1])
                wk = self.warping / ell
                delta = np.diff(tau)
                dd = np.zeros((n - 1, 9))
                dd[:, 3:] += dtau[1:]
                dd[:, :6] -= dtau[:-1]
                d2 = np.zeros((n - 1, 9, 9))
                d2[:, 3:, 3:] += d2tau[1:]
                d2[:, :6, :6] -= d2tau[:-1]
                gp = (wk * delta)[:, None] * dd
                hp = wk[:, None, None] * (dd[:, :, None] * dd[:, None, :]
                                          + delta[:, None, None] * d2)
                k = np.arange(n - 1)
                for a in (2, 1, 0):  # an entry's terms in increasing k, as element by element
                    grad[k + a] += gp[:, 3 * a:3 * a + 3]
                    for b in range(3):
                        blocks[k + a, k + b] += hp[:, 3 * a:3 * a + 3, 3 * b:3 * b + 3]
        t = frames[:, :, 2]
        c = self.load_weights()
        grad += c[:, None] * np.cross(t, E_Z)
        hg = 0.5 * (t[:, :, None] * E_Z[None, None, :] + E_Z[None, :, None] * t[:, None, :])
        hg -= t[:, 2, None, None] * np.eye(3)[None]
        nodes = np.arange(n + 1)
        blocks[nodes, nodes] += c[:, None, None] * hg
        size = 3 * (n + 1)
        g = grad.ravel()
        hess = blocks.transpose(0, 2, 1, 3).reshape(size, size)
        return g[3:], hess[3:, 3:]

    def torque_scale(self) -> float:
        """Torque scale of the load over B_ref / L (as in the planar rod). [-]"""
        natural = float(np.max(np.abs(self.natural) * self.stiffness))
        scale = abs(self.gamma) + abs(self.end_load) + natural
        return scale if scale > 0.0 else 1.0

    def gradient_tolerance(self, tol: float) -> float:
        """Stopping threshold on the l1 norm of the gradient (over B_ref / L). [-]"""
        floor = 16.0 * EPS * float(np.max(self.stiffness)) * float(np.sum(1.0 / self.h))
        return tol * self.torque_scale() + floor

    def with_load(self, factor: float) -> Rod3DEnergy:
        """The same rod under ``factor`` times the gravity and end load."""
        return replace(self, gamma=self.gamma * factor, end_load=self.end_load * factor)


def unloaded_frames(problem: Rod3DEnergy) -> NDArray[np.float64]:
    """Exact equilibrium without load: ``R_i = R_{i-1} exp(h_i qbar_i^)``, shape (n+1, 3, 3)."""
    steps = expm_so3(problem.natural * problem.h[:, None])
    frames = np.empty((problem.n + 1, 3, 3))
    frames[0] = problem.clamp
    for i in range(problem.n):
        frames[i + 1] = frames[i] @ steps[i]
    return frames
