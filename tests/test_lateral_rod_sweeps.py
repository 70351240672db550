"""The lateral diagnosis's readings-only model of the reference rod
(:class:`~physval_data.protocols.lateral_buckling.rod_sweeps.RodSweeps`) against the solver's
own ``run``: the same displacements, to Newton's tolerance, cold and warm-started."""

from __future__ import annotations

import numpy as np

from physval_data.io.campaign import read_campaign
from physval_data.protocols import reduce_campaign
from physval_data.protocols.lateral_buckling.model import LateralModel, lateral_data
from physval_data.reference.rod3d_model import Rod3DReference

SEED_CAMPAIGN = "experiments/lateral_buckling/synthetic-tilted-clamp-seed-plates"


def _swept_by_the_reference(rows, misalignment_deg: float) -> np.ndarray:
    """d/L of the 23 cm sweep by the reference's own sweep (cold, tilts from 90 deg down)."""
    from physval_data.reference.rod3d_stability import STRONG_RATIO_CAP, tilted_clamp_sweep

    first = rows.iloc[0]
    values, _ = tilted_clamp_sweep(
        float(first["gamma_star"]), rows["tilt"].to_numpy(), 30,
        torsion_ratio=float(first["torsional_rigidity"] / first["bending_rigidity"]),
        strong_ratio=min(float(first["strong_rigidity"] / first["bending_rigidity"]),
                         STRONG_RATIO_CAP),
        warping=(float(first["width"]) / float(first["length"])) ** 2 / 12.0,
        misalignment=np.radians(misalignment_deg))
    return values


def test_readings_only_model_equals_the_solver_run():
    data = lateral_data(reduce_campaign(read_campaign(SEED_CAMPAIGN)))
    # one swept length past the threshold and one tilt-0 length: the two kinds of reading
    keep = np.isclose(data.length, 0.23) | np.isclose(data.length, 0.25)
    model = LateralModel(data)
    assert model.sweeps is not None
    rows = model.inputs(np.zeros(1))[keep]
    full = Rod3DReference().run("lateral_buckling", rows, misalignment=0.0)
    assert np.allclose(model.sweeps(rows, 0.0), full["lateral_displacement_over_L"].to_numpy(),
                       rtol=0, atol=1e-8)
    # later calls start from the earlier solutions (warm): the same equilibria
    for eta, misalignment in ((0.03, 0.0), (0.01, 0.75), (0.01, -0.75)):
        rows = model.inputs(np.array([eta]))[keep]
        lean = model.sweeps(rows, misalignment)
        swept = np.isclose(rows["length"].to_numpy(), 0.23)
        order = np.argsort(-rows["tilt"].to_numpy()[swept], kind="stable")
        expected = _swept_by_the_reference(rows[swept].iloc[order], misalignment)
        assert np.allclose(lean[swept][order], expected, rtol=0, atol=1e-8), (eta, misalignment)


def test_another_solver_is_run_as_it_is():
    class Subclassed(Rod3DReference):
        def _run_lateral(self, inputs, variant):
            return super()._run_lateral(inputs, variant)

    data = lateral_data(reduce_campaign(read_campaign(SEED_CAMPAIGN)))
    assert LateralModel(data, Subclassed()).sweeps is None
