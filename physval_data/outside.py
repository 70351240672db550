"""Bring your own simulator: export the sweep an outside code must run, grade what it returns.

``export_inputs`` writes, for every stored campaign of a protocol, the physical cases in SI
(CSV with units in the headers, and JSON) and what to report. ``score_outside`` reads the
outside code's results (:mod:`physval_data.io.results`), turns them into simulated datasets on
the campaigns' points, stores them under the code's name and grades them like the built-ins.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from physval_data.errors import CampaignError, Problem
from physval_data.io.results import read_results
from physval_data.protocols.registry import get_protocol
from physval_data.scoring import score_protocol
from physval_data.simulate import measured_entries
from physval_data.store import Store

INPUT_UNITS = {
    "length": "m", "thickness": "m", "width": "m", "diameter": "m", "density": "kg/m^3",
    "young_modulus": "Pa", "natural_curvature": "1/m", "gravity": "m/s^2",
    "bending_rigidity": "N*m^2", "mass_per_length": "kg/m",
}


def export_inputs(store: Store, protocol: str, folder: Path) -> list[Path]:
    """Write the sweep of every stored campaign of a protocol as CSV and JSON.

    Returns
    -------
    list of pathlib.Path
        Files written: ``inputs.csv``, ``inputs.json``, ``README.txt`` and an example
        ``results-template.csv``.
    """
    module = get_protocol(protocol)
    instructions = module.outside_instructions
    frames = []
    for entry in measured_entries(store, protocol):
        inputs = module.sweep_inputs(store.get(entry.id))
        inputs.insert(0, "campaign", entry.campaign_id)
        frames.append(inputs)
    import pandas as pd

    table = pd.concat(frames, ignore_index=True)
    folder.mkdir(parents=True, exist_ok=True)
    csv = table.rename(columns={c: f"{c} [{u}]" for c, u in INPUT_UNITS.items()})
    paths = [folder / "inputs.csv", folder / "inputs.json", folder / "README.txt",
             folder / "results-template.csv"]
    csv.to_csv(paths[0], index=False, float_format="%.10g")
    records = json.loads(table.to_json(orient="records", double_precision=15))
    paths[1].write_text(json.dumps({"protocol": protocol, "units": INPUT_UNITS,
                                    "report": instructions, "cases": records},
                                   indent=1))
    paths[2].write_text(f"physval sweep for {protocol}: {len(table)} cases.\n\n"
                        f"{instructions}\n\nThen: physval score {protocol}"
                        " --results results.csv --name YOUR_CODE [--variant KEY=VALUE]\n")
    template = table[["campaign", "point"]].assign(**{"H [m]": "", "W [m]": "",
                                                       "H_unum [m]": "", "W_unum [m]": ""})
    template.to_csv(paths[3], index=False)
    return paths


def _stated_unum(rows, L: np.ndarray, H: np.ndarray, W: np.ndarray) -> dict[str, np.ndarray]:
    """The outside code's own u_num of H/L, W/L and H/W (first order), or {} if not stated."""
    if {"H_unum", "W_unum"} <= set(rows.columns):
        u_h, u_w = rows["H_unum"].to_numpy(float), rows["W_unum"].to_numpy(float)
    elif {"H_over_L_unum", "W_over_L_unum"} <= set(rows.columns):
        u_h = rows["H_over_L_unum"].to_numpy(float) * L
        u_w = rows["W_over_L_unum"].to_numpy(float) * L
    else:
        return {}
    u_h, u_w = np.abs(u_h), np.abs(u_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.hypot(u_h, np.abs(H / W) * u_w) / np.abs(W)
    return {"H_over_L": u_h / L, "W_over_L": u_w / L, "H_over_W": ratio}


def score_outside(store: Store, protocol: str, results_path: Path, name: str,
                  variant: dict[str, Any], info: dict[str, str] | None = None
                  ) -> list[dict[str, Any]]:
    """Store an outside code's results as simulated datasets and grade them.

    Parameters
    ----------
    store : Store
        Holds the campaigns the results answer.
    protocol : str
        Protocol of the sweep.
    results_path : pathlib.Path
        The results CSV.
    name : str
        The outside code's name (its rows in the report).
    variant : dict
        Variant parameters of the outside run (free-form strings).
    info : dict, optional
        ``parameters``, ``time``, ``adaptive`` for the code-configurations table.

    Returns
    -------
    list of dict
        The grades, in the JSON shape of ``physval score``.
    """
    module = get_protocol(protocol)
    results = read_results(results_path, protocol)
    digest = hashlib.sha256(Path(results_path).read_bytes()).hexdigest()
    by_campaign = {e.campaign_id: e for e in measured_entries(store, protocol)}
    problems = [Problem(str(results_path), None, "campaign", f"no campaign {c} in the store")
                for c in sorted(set(results["campaign"]) - set(by_campaign))]
    if problems:
        raise CampaignError(problems)
    for campaign, rows in results.groupby("campaign"):
        entry = by_campaign[campaign]
        inputs = module.sweep_inputs(store.get(entry.id))
        rows = rows.set_index("point")
        missing = sorted(set(inputs["point"]) - set(rows.index))
        if missing:
            raise CampaignError([Problem(str(results_path), None, "point",
                                         f"campaign {campaign}: no result for points"
                                         f" {missing[:10]}{' ...' if len(missing) > 10 else ''}")])
        rows = rows.reindex(inputs["point"])
        L = inputs["length"].to_numpy()
        if {"H", "W"} <= set(rows.columns):  # an empty cell: a point not converged (read_results)
            H, W = rows["H"].to_numpy(dtype=float), rows["W"].to_numpy(dtype=float)
        else:
            H = rows["H_over_L"].to_numpy(dtype=float) * L
            W = rows["W_over_L"].to_numpy(dtype=float) * L
        converged = rows["converged"].to_numpy(dtype=bool) & np.isfinite(H) & np.isfinite(W)
        simulated = module.simulated_dataset(inputs, H, W, converged, name, variant)
        for observable, unum in _stated_unum(rows, L, H, W).items():
            simulated[f"{observable}_unum"] = ("point", unum, {
                "units": "1", "long_name": f"numerical uncertainty of {observable} (stated by"
                                           " the outside code)"})
        simulated.attrs.update({"outside": 1, "results_sha256": digest,
                                **{k: str(v) for k, v in (info or {}).items()}})
        simulated.attrs["measured_dataset"] = int(entry.id)
        store.put_result(simulated, "simulated", campaign_id=campaign, solver=name,
                         variant=variant, input_digest=f"outside:{digest}",
                         parents=[entry.id])
    return score_protocol(store, protocol, solver=name)
