"""The lateral displacements of a campaign by the reference 3D rod, for a diagnosis: the readings
only, solves reused.

A diagnosis evaluates its model some fifty times (nuisance steps, the misalignment profile,
the other candidates), and needs only the lateral displacement of every reading. The solver's
``run`` (:class:`~physval_data.reference.rod3d_model.Rod3DReference`) also computes, on every
call, what a simulated dataset carries: the tilt-0 transition length of each sample (a length
continuation and a Brent search, twice for Richardson — the dearest part with a
misalignment), the threshold Γ*_c of every length, and the stability of every equilibrium.
None of them enters the readings, and the threshold does not depend on Γ* at all.

:class:`RodSweeps` solves the same equilibria as ``run`` — per sample and length, the tilts
visited from the largest down, each solve started from the previous tilt's solution rotated by
the change of tilt (:func:`~physval_data.reference.rod3d_stability.tilted_clamp_sweep`), a
length without a tilt sweep solved at tilt 0 from load continuation — with two savings:

* only the displacements are computed;
* a reading solved before (at other nuisances or misalignment) starts from its own nearest
  earlier solution, the same misalignment preferred (else rotated by the change of
  misalignment): a swept reading whose clamp angle (tilt plus misalignment) is at least
  :data:`WARM_ANGLE`, and a tilt-0 length from its solutions at the same sign of the
  misalignment (a strip with a natural twist: from load continuation every time, as the
  solver). The first evaluation follows the solver's own path.

Why those two limits: past its threshold the strip at a clamp angle near zero or below can rest
leaning either way. A sweep coming down from 90 deg is on the branch that leans with the tilt
at every positive angle, and so is every earlier solution of that reading: starting there ends
on the same equilibrium. At zero or negative angles the sweep's history picks the branch, so
those readings follow the sweep as the solver does. A tilt-0 length reached by continuation
leans to the side its misalignment sets; its solutions are reused within one sign only.
Starting every reading from any earlier solution (the first version) moved the bundled
campaign's diagnosis onto another branch at some readings (misalignment 0.98 instead of 1.05
deg, χ²/dof after 1.11 instead of 0.97): measured, hence these limits. With them the
diagnosis equals the solver's to 1e-9 (``benchmarks/bench_diagnosis.py`` prints the change),
and the displacements equal the reference's own sweep to Newton's tolerance
(``tests/test_lateral_rod_sweeps.py``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from physval_data.errors import ConvergenceError
from physval_data.reference.rod3d import solve_equilibrium
from physval_data.reference.rod3d_stability import (
    STRONG_RATIO_CAP,
    lateral_buckling_problem,
    lateral_displacement,
)

__all__ = ["WARM_ANGLE", "RodSweeps", "rotate_about_x"]

WARM_ANGLE = np.radians(0.5)
"""Smallest clamp angle (tilt plus misalignment) at which a swept reading starts from its own
solution at other parameters. [rad] At and below zero, past the threshold, the strip can rest
on two branches (leaning either way) and the sweep's history picks the experiment's: there the
solve starts from the previous tilt, as the solver's."""


def rotate_about_x(frames: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Frames rotated rigidly by ``angle`` about the clamp axis x (a change of tilt). [rad]"""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return rot[None] @ frames


class RodSweeps:
    """Lateral displacement / L of every reading by the reference 3D rod (readings only).

    Parameters
    ----------
    n_elements : int
        Elements of the rod. [-]
    model : str
        ``"plate-strip"`` (restrained warping D w³/12) or ``"rod"``.
    warm_angle : float
        Smallest clamp angle of a swept reading started from its own earlier solutions
        (:data:`WARM_ANGLE`). [rad]
    warm_isolated : bool
        Start a tilt-0 reading without a sweep from its own earlier solutions at the same sign
        of misalignment (else from load continuation every time).

    Attributes
    ----------
    solves : int
        Equilibria solved. [-]
    """

    def __init__(self, n_elements: int, model: str, warm_angle: float = WARM_ANGLE,
                 warm_isolated: bool = True):
        self.warm_angle = float(warm_angle)
        self.warm_isolated = bool(warm_isolated)
        self.n = int(n_elements)
        self.model = str(model)
        self.solves = 0
        self._solved: dict[tuple, list[tuple[float, float, NDArray[np.float64]]]] = {}

    def __call__(self, inputs: pd.DataFrame, misalignment_deg: float) -> np.ndarray:
        """Lateral displacement / L per row of ``inputs`` (NaN where not solved).

        Parameters
        ----------
        inputs : pandas.DataFrame
            Solver inputs of
            :func:`physval_data.protocols.lateral_buckling.reduce.sweep_inputs`.
        misalignment_deg : float
            Clamp misalignment about its axis. [deg]

        Returns
        -------
        numpy.ndarray
            ``lateral_displacement_over_L`` as the solver's ``run`` gives it. [-]
        """
        misalign = np.radians(float(misalignment_deg))
        size = len(inputs)
        lateral = np.full(size, np.nan)
        positions = np.arange(size)
        rectangle = (inputs["cross_section"] == "rectangle").to_numpy()
        for sid, rows in inputs[rectangle].groupby("sample_id", sort=False):
            first = rows.iloc[0]
            ratio = float(first["torsional_rigidity"] / first["bending_rigidity"])
            strong = min(float(first["strong_rigidity"] / first["bending_rigidity"]),
                         STRONG_RATIO_CAP)
            for length, group in rows.groupby("length", sort=True):
                where = positions[inputs.index.get_indexer(group.index)]
                warping = ((float(first["width"]) / length) ** 2 / 12.0
                           if self.model == "plate-strip" else 0.0)
                gamma = float(group["gamma_star"].iloc[0])
                twist = float(first["natural_torsion"]) * length
                order = np.argsort(-group["tilt"].to_numpy(), kind="stable")
                tilts = group["tilt"].to_numpy()[order]
                shape = (str(sid), float(length), ratio, strong, warping, twist)
                try:
                    values = self._sweep(shape, gamma, tilts, misalign)
                except ConvergenceError:
                    continue
                if misalign == 0.0 and twist == 0.0:
                    values = np.where(tilts == 0.0, np.abs(values), values)
                lateral[where[order]] = values * length
        return lateral / inputs["length"].to_numpy(dtype=float)

    def _sweep(self, shape: tuple, gamma: float, tilts: np.ndarray, misalign: float
               ) -> np.ndarray:
        """Displacement / L per tilt of one sample length, tilts visited in the given order."""
        _, _, ratio, strong, warping, twist = shape

        def problem(angle: float):
            return lateral_buckling_problem(gamma, self.n, torsion_ratio=ratio,
                                            strong_ratio=strong, warping=warping, tilt=angle,
                                            natural_twist=twist)

        sweep = bool(tilts[0] > 0.0)
        lateral = []
        frames, previous = None, None
        for position, alpha in enumerate(np.asarray(tilts if sweep else tilts[:1], dtype=float)):
            angle = float(alpha) + misalign
            rod = problem(angle)
            # a tilt-0 length: warm only from solutions of the same sign of misalignment
            key = (*shape, tuple(tilts), position, 0.0 if sweep else float(np.sign(misalign)))
            # (not with a natural twist: it sets the side too, against the misalignment's)
            warm = angle >= self.warm_angle if sweep else self.warm_isolated and twist == 0.0
            start = self._start(key, gamma, misalign) if warm else None
            if start is None and previous is not None:
                start = rotate_about_x(frames, angle - previous)
            frames, _, _ = solve_equilibrium(rod, start)
            self.solves += 1
            if warm:
                self._solved.setdefault(key, []).append((gamma, misalign, frames))
            previous = angle
            lateral.append(lateral_displacement(frames, rod.s_nodes))
        if not sweep:  # no sweep: one solve at tilt 0, as the solver
            return np.full(len(tilts), lateral[0])
        return np.array(lateral)

    def _start(self, key: tuple, gamma: float, misalign: float) -> NDArray[np.float64] | None:
        """A start from this reading's solutions at other (Γ*, misalignment): the same
        misalignment and the nearest Γ* if solved, else the nearest misalignment (rotated by
        its change); None the first time (the solver's own start)."""
        known = self._solved.get(key)
        if not known:
            return None
        same = [item for item in known if item[1] == misalign]
        if same:
            return min(same, key=lambda item: abs(np.log(item[0] / gamma)))[2]
        g, m, frames = min(known, key=lambda item: (abs(item[1] - misalign),
                                                    abs(np.log(item[0] / gamma))))
        return rotate_about_x(frames, misalign - m)
