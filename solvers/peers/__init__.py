"""Adapters that run outside simulators (PyElastica, MuJoCo) through physval's protocols.

Each adapter is a :class:`~physval_data.registry.Solver` whose third-party package is an
optional extra (``physval[peers]``); importing an adapter module without its package raises
``ImportError``, which the registry records as "failed to load" instead of breaking.

This module holds what the adapters share and imports no third-party simulator:

* :func:`section_of`: the cross-section constants of a sweep row (the exact mapping of the
  physical parameters, used by every adapter);
* :func:`clamp_layout`: where the clamped first element sits relative to the clamp
  (``clamp="inside"`` or ``"centred"``, the variant both adapters expose);
* :class:`EquilibriumMonitor`: the static-equilibrium criterion of dynamic relaxation;
* :class:`PeerSolution` and :func:`run_cantilever`: one result per case, and the sweep driver.

Clamp placement
---------------
Both peers clamp a whole first element (PyElastica: node 0 and the director of element 0;
MuJoCo: both points of edge 0). The tangent of a discrete rod lives at element midpoints, so
the clamp condition acts at the midpoint of that element.

* ``"inside"``: the rod starts at the clamp (node 0 at the origin, element length L / n, the
  free end at arclength L from the origin). The clamp condition then acts at s = L / (2 n):
  the free length is effectively L (1 − 1/(2n)) and H/L is O(1/n) low (−1.05/n at Γ = 10).
* ``"centred"``: the midpoint of the clamped element is at the origin (node 0 at −Δ/2,
  Δ = L / (n − 1/2)); the clamp condition acts at s = 0 and the error is O(1/n²).

H and W are always measured from the origin (the clamp edge): ``W = x_tip``, ``H = −z_tip``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import xarray as xr

from physval_data.errors import ConvergenceError
from physval_data.protocols.cantilever import reduce as _cantilever

__all__ = [
    "CLAMPS",
    "EquilibriumMonitor",
    "PeerSolution",
    "Section",
    "clamp_layout",
    "reference_frequency",
    "run_cantilever",
    "section_of",
]

CLAMPS = ("centred", "inside")
"""Clamp placements every peer adapter accepts (see the module docstring)."""

_FIRST_MODE = 1.8751040687119611**2


def reference_frequency(length: float, bending_rigidity: float, mass_per_length: float,
                        gravity: float) -> float:
    """``ω_ref = √(ω₁² + g/L)``, ω₁ the first bending mode of the straight cantilever. [rad/s]

    The relaxation time scale of a hanging rod: ω₁ for a stiff rod (Γ ≪ 12), the pendulum
    frequency √(g/L) for a floppy one (Γ ≫ 12). The same definition as the built-in
    ``discrete-elastic-rod``.
    """
    omega1 = _FIRST_MODE * math.sqrt(bending_rigidity / (mass_per_length * length**4))
    return math.sqrt(omega1**2 + gravity / length)


@dataclass(frozen=True)
class Section:
    """Cross-section constants of one case, all derived from the sweep row.

    Axes: the rod lies along +x, the sag is in the x-z plane, so the sagging bending is about
    the y axis ("sag") and the stiff in-plane bending of a strip is about z ("lateral").

    Attributes
    ----------
    area : float
        Cross-section area A (circle π d²/4, strip w h). [m^2]
    density : float
        Volumetric density ρ. [kg/m^3]
    mass_per_length : float
        ρ A, the row's ``mass_per_length``. [kg/m]
    bending_rigidity : float
        Sagging bending rigidity B, the row's ``bending_rigidity`` (circle E π d⁴/64, strip
        E h³ w / (12 (1 − ν²))). [N m^2]
    lateral_bending_rigidity : float
        Bending rigidity about the other principal axis (circle: B; strip: E h w³ / 12). [N m^2]
    twisting_rigidity : float
        G J with G = E / (2 (1 + ν)), J = π d⁴/32 (circle) or w h³/3 (thin strip). [N m^2]
    axial_rigidity : float
        E A. [N]
    shear_rigidity : float
        G A (no shear correction factor; the adapters apply their own). [N]
    young_modulus, shear_modulus : float
        E and G. [Pa]
    second_moment_sag, second_moment_lateral : float
        Second moments of area about y and z, I_y and I_z. [m^4]
    """

    area: float
    density: float
    mass_per_length: float
    bending_rigidity: float
    lateral_bending_rigidity: float
    twisting_rigidity: float
    axial_rigidity: float
    shear_rigidity: float
    young_modulus: float
    shear_modulus: float
    second_moment_sag: float
    second_moment_lateral: float

    @property
    def wave_speed(self) -> float:
        """Axial wave speed √(EA / (ρ A)). [m/s]"""
        return math.sqrt(self.axial_rigidity / self.mass_per_length)


def section_of(row: pd.Series) -> Section:
    """The cross-section constants of a cantilever sweep row (see :class:`Section`).

    Parameters
    ----------
    row : pandas.Series
        One row of :func:`physval_data.protocols.cantilever.reduce.sweep_inputs`.

    Returns
    -------
    Section
    """
    E, nu, rho = float(row["young_modulus"]), float(row["poisson_ratio"]), float(row["density"])
    G = E / (2.0 * (1.0 + nu))
    if row["cross_section"] == "circle":
        d = float(row["diameter"])
        area, i_sag = math.pi * d**2 / 4, math.pi * d**4 / 64
        i_lat, polar = i_sag, 2.0 * i_sag
        lateral = float(row["bending_rigidity"])
    else:
        w, h = float(row["width"]), float(row["thickness"])
        area, i_sag, i_lat, polar = w * h, w * h**3 / 12, h * w**3 / 12, w * h**3 / 3
        lateral = E * i_lat
    values = (area, rho, float(row["bending_rigidity"]), float(row["mass_per_length"]))
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f"section of {row.get('sample_id', '?')}: non-positive or missing "
                         f"area, density, bending rigidity or mass per length {values}")
    return Section(area=area, density=rho, mass_per_length=float(row["mass_per_length"]),
                   bending_rigidity=float(row["bending_rigidity"]),
                   lateral_bending_rigidity=lateral, twisting_rigidity=G * polar,
                   axial_rigidity=E * area, shear_rigidity=G * area, young_modulus=E,
                   shear_modulus=G, second_moment_sag=i_sag, second_moment_lateral=i_lat)


def clamp_layout(length: float, n_elements: int, clamp: str) -> tuple[float, float]:
    """Element length Δ and abscissa of node 0 for a clamp placement (module docstring).

    Parameters
    ----------
    length : float
        Free length L. [m]
    n_elements : int
        Number of elements n, the clamped first one included.
    clamp : {"centred", "inside"}

    Returns
    -------
    delta, x0 : float
        Element rest length and abscissa of node 0. [m]
    """
    if n_elements < 2:
        raise ValueError(f"need at least 2 elements, got {n_elements}")
    if clamp == "inside":
        return length / n_elements, 0.0
    if clamp == "centred":
        delta = length / (n_elements - 0.5)
        return delta, -0.5 * delta
    raise ValueError(f"clamp must be one of {', '.join(CLAMPS)}, not {clamp!r}")


@dataclass
class EquilibriumMonitor:
    """Static-equilibrium criterion of a dynamic relaxation, fed with tip positions.

    Converged when the free end moved less than ``tol · L`` over the last ``window`` of
    simulated time (one relaxation time scale 1/ω_ref): a displacement over a whole time scale,
    not a velocity, so a turning point of an oscillation does not pass. Samples must be fed at
    a fixed simulated-time spacing.

    Attributes
    ----------
    length : float
        Free length L. [m]
    window : float
        Simulated time over which the tip change is measured. [s]
    tol : float
        Tolerance on the tip change over ``window``, relative to L. [-]
    """

    length: float
    window: float
    tol: float
    times: list[float] = field(default_factory=list)
    tips: list[np.ndarray] = field(default_factory=list)
    _start: int = field(default=0, repr=False)
    """First sample inside the last window (times only grow, so it only moves forward)."""

    def add(self, t: float, tip: np.ndarray) -> bool:
        """Record the tip at simulated time ``t`` [s]; True once the criterion holds.

        Raises
        ------
        ConvergenceError
            If the tip position is not finite (the simulation blew up).
        """
        tip = np.array(tip, dtype=float)
        if not np.all(np.isfinite(tip)):
            raise ConvergenceError(f"simulation blew up at t = {t:.4g} s (non-finite tip)")
        self.times.append(float(t))
        self.tips.append(tip)
        if self.times[-1] - self.times[0] < self.window * (1 - 1e-9):
            return False
        return self._moved() < self.tol * self.length

    def _moved(self) -> float:
        """Largest tip change over the last window. [m]"""
        first = self.times[-1] - self.window * (1 + 1e-9)
        while self.times[self._start] < first:  # as searchsorted(times, first), side left
            self._start += 1
        window = np.asarray(self.tips[self._start:]) - self.tips[-1]
        return float(np.sqrt(np.max(np.einsum("ij,ij->i", window, window))))

    def change(self) -> float:
        """Largest tip change over the last window, relative to L (NaN before a window)."""
        if not self.times or self.times[-1] - self.times[0] < self.window * (1 - 1e-9):
            return math.nan
        return self._moved() / self.length

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Recorded simulated times [s] and tip positions [m], shape (k,) and (k, 3)."""
        return np.asarray(self.times), np.asarray(self.tips)


@dataclass(frozen=True)
class PeerSolution:
    """Static equilibrium of one cantilever case computed by a peer simulator.

    Attributes
    ----------
    H, W : float
        Drop and reach of the free end from the clamp edge. [m]
    steps : int
        Time steps taken.
    simulated_time : float
        Simulated time at convergence. [s]
    wall_time : float
        Wall-clock time of the stepping loop (model building excluded). [s]
    build_time : float
        Wall-clock time to build the model. [s]
    max_strain : float
        Largest |edge length / rest length − 1| at the end. [-]
    times : numpy.ndarray
        Simulated times of the tip samples. [s]
    wall_times : numpy.ndarray
        Wall-clock time since the start of stepping at each sample. [s]
    tips : numpy.ndarray
        Tip positions (x, y, z) at each sample, shape (k, 3). [m]
    """

    H: float
    W: float
    steps: int
    simulated_time: float
    wall_time: float
    build_time: float
    max_strain: float
    times: np.ndarray
    wall_times: np.ndarray
    tips: np.ndarray

    def wall_time_to(self, accuracy: float, length: float) -> float:
        """Wall time after which the tip stayed within ``accuracy · L`` of its final position.

        Parameters
        ----------
        accuracy : float
            Relative distance to the final tip position. [-]
        length : float
            Free length L. [m]

        Returns
        -------
        float
            [s]
        """
        distance = np.linalg.norm(self.tips - self.tips[-1], axis=1) / length
        outside = np.nonzero(distance > accuracy)[0]
        index = 0 if outside.size == 0 else min(outside[-1] + 1, len(distance) - 1)
        return float(self.wall_times[index])


def run_cantilever(solver, inputs: pd.DataFrame, variant: dict,
                   simulate_row: Callable[[pd.Series], PeerSolution],
                   applicable: pd.Series | None = None) -> xr.Dataset:
    """Run a peer's ``simulate_row`` on every case of a cantilever sweep.

    A case whose simulation raises :class:`ConvergenceError` (no equilibrium within the
    budget, a blow-up, or a refused stretched rod) is a flagged point with its message; it
    never gets a value.

    Parameters
    ----------
    solver : Solver
        The adapter (for its name).
    inputs : pandas.DataFrame
        Cases of :func:`~physval_data.protocols.cantilever.reduce.sweep_inputs`.
    variant : dict
        The resolved variant.
    simulate_row : callable
        One case to a :class:`PeerSolution`.
    applicable : pandas.Series of bool, optional
        Cases the peer can simulate at all (default all); the others are not run.

    Returns
    -------
    xarray.Dataset
        The simulated cantilever dataset.
    """
    H = np.full(len(inputs), np.nan)
    W = np.full(len(inputs), np.nan)
    ok = np.zeros(len(inputs), dtype=bool)
    messages: list[str] = []
    start = time.perf_counter()
    usable = (np.ones(len(inputs), dtype=bool) if applicable is None
              else np.asarray(applicable, dtype=bool))
    for k, (_, row) in enumerate(inputs.iterrows()):  # one case at a time: no re-runs
        if not usable[k]:
            continue
        try:
            solution = simulate_row(row)
        except ConvergenceError as exc:
            messages.append(f"{row['sample_id']} L={row['length']:.4g} m: {exc}")
            continue
        H[k], W[k], ok[k] = solution.H, solution.W, True
    ds = _cantilever.simulated_dataset(inputs, H, W, ok, solver.name, variant, messages,
                                       applicable=usable)
    ds.attrs["wall_time_s"] = time.perf_counter() - start
    return ds
