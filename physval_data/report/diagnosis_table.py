"""The diagnosis table of the report: which physics each simulator's output differs by.

Every stored simulated dataset (built-in or outside) of the latest campaign versions, of every
protocol that diagnoses simulated data (the cantilever; the stick-slip protocol for each
solver's default variant), is diagnosed against the exact
reference (:meth:`~physval_data.protocols.contract.Protocol.diagnose_simulated`,
with the solver's own Richardson uncertainty as the sd of its results, or for the friction
solvers a stated numerical sd): a solver that only
carries discretisation error comes out ``none``; a simulator whose clamp sits inside its first
element is named a ``length_offset`` of about half an element; a hinge energy with the wrong
coefficient is named a ``rigidity_scale``. The diagnosis is deterministic, so the table is
byte-identical on rebuild.
"""

from __future__ import annotations

from physval_data.protocols.registry import protocol_registry
from physval_data.report import tables as tb
from physval_data.store import Store

COLUMNS = (
    tb.Column("Solver", "Solver"), tb.Column("Variant", "Variant"),
    tb.Column("Campaign", "Campaign"), tb.Column("Effect", "Effect"),
    tb.Column("Parameter", "Parameter"),
    tb.Column("χ²/dof before", r"$\chi^2$/dof before", "r"),
    tb.Column("χ²/dof after", r"$\chi^2$/dof after", "r"),
    tb.Column("Fit after", "Fit after"),
    tb.Column("ΔBIC", r"$\Delta$BIC", "r"),
)


def _parameters(parameters: dict) -> str:
    """Every reported parameter (one for an effect, each member's for a combination)."""
    if not parameters:
        return tb.MISSING
    return "; ".join(f"{name} = {tb.fmt_number(_number(value['value']), '.3g')} ± "
                     f"{tb.fmt_number(_number(value['sd']), '.2g')} {value['units']}"
                     for name, value in parameters.items())


def _adequacy(entry: dict) -> str:
    """``adequate (p = …)`` or ``NOT adequate (p = …)`` of a contract ``fit_*`` entry."""
    if entry.get("adequate") is None:
        return tb.MISSING
    word = "adequate" if entry["adequate"] else "NOT adequate"
    return f"{word} (p = {tb.fmt_number(_number(entry.get('p_value')), '.2g')})"


def _effect(result: dict) -> str:
    if result["effect"] == "unexplained":
        return "unexplained (no catalogued effect or pair fits)"
    return str(result["effect"])


def _stored_or_computed(store: Store, protocol, entry) -> dict:
    """The diagnosis JSON of a solver output: the stored one of this code version
    (:func:`~physval_data.diagnosis.stored.diagnose_simulated_store`), else computed now (the
    report only reads the store)."""
    from physval_data.diagnosis.stored import read_diagnosis, simulated_digest

    measured = store.entry(entry.parents[0])
    found = store.find("diagnosis", entry.protocol, entry.solver, entry.variant,
                       simulated_digest(measured, entry), [measured.id, entry.id])
    if found is not None:
        result, _, _ = read_diagnosis(store.get(found.id))
        if result is not None:
            return result
    return protocol.diagnose_simulated(store.get(entry.id), store.get(measured.id)).to_dict()


def solver_diagnoses(store: Store, campaigns: list[int] | None = None) -> list[tuple]:
    """The diagnosis of every simulated dataset whose protocol diagnoses them.

    Parameters
    ----------
    store : Store
        The store (read only).
    campaigns : list of int, optional
        Campaign ids to include (default: all).

    Returns
    -------
    list of tuple
        (simulated entry, diagnosis JSON dict) per dataset, in store order.
    """
    from physval_data.diagnosis.stored import diagnoses_output

    entries = [(protocol, entry) for protocol in protocol_registry()
               if protocol.offers("diagnose_simulated")
               for entry in store.entries(protocol=protocol.name, kind="simulated")
               if diagnoses_output(protocol, entry)]
    return [(entry, _stored_or_computed(store, protocol, entry)) for protocol, entry in entries
            if campaigns is None or entry.campaign_id in campaigns]


def diagnosed_effects(diagnoses: list[tuple]) -> dict[tuple[str, str], str]:
    """(solver, variant text) → the effect its output is diagnosed as (several campaigns that
    differ: their effects joined by "; ", in campaign order)."""
    by_code: dict[tuple[str, str], dict[int, str]] = {}
    for entry, result in diagnoses:
        key = (entry.solver or "", tb.variant_text(entry.variant))
        by_code.setdefault(key, {})[entry.campaign_id or 0] = str(result["effect"])
    return {key: "; ".join(dict.fromkeys(effects[c] for c in sorted(effects)))
            for key, effects in by_code.items()}


def diagnosis_table(diagnoses: list[tuple]) -> tb.Table:
    """One row per solver variant and campaign of :func:`solver_diagnoses`.

    Parameters
    ----------
    diagnoses : list of tuple
        (simulated entry, diagnosis JSON dict) pairs.

    Returns
    -------
    Table
        Key ``diagnosis``.
    """
    rows = []
    for entry, result in diagnoses:
        best = result["candidates"][0]["delta_bic"] if result["candidates"] else None
        rows.append((
            (entry.solver or "", tb.variant_key(entry.variant), entry.campaign_id or 0),
            (entry.solver or "", tb.variant_text(entry.variant), f"C{entry.campaign_id}",
             _effect(result), _parameters(result["parameters"]),
             tb.fmt_number(_number(result["fit_before"]["chi2_per_dof"]), ".3g"),
             tb.fmt_number(_number(result["fit_after"]["chi2_per_dof"]), ".3g"),
             _adequacy(result["fit_after"]),
             tb.fmt_number(_number(best) if result["mismatch"] else 0.0, ".3g")),
        ))
    rows.sort(key=lambda r: r[0])
    from physval_data.protocols.stick_slip.simulated import NUMERICAL_SD as STICK_SLIP_SD

    return tb.Table(
        key="diagnosis",
        caption="Diagnosis: which physics each simulator's output differs by",
        columns=COLUMNS,
        rows=tuple(r[1] for r in rows),
        notes=("Each simulated dataset is diagnosed against the exact elastica with the solver's"
               " own Richardson uncertainty as the sd of its results (cantilever), or against"
               f" the stuck / sliding elastica with Q/P sd {STICK_SLIP_SD:g} (stick-slip: each"
               " friction solver's default variant); 'none' means its output is consistent with"
               " the reference within that uncertainty.",
               "ΔBIC: BIC(none) - BIC(effect) of the declared effect (an effect is declared when"
               " it exceeds the diagnosis threshold and the reference fit is inconsistent).",
               "Fit after: goodness of fit of the settled model at the 1 % level; "
               "'unexplained' when neither one catalogued effect nor a pair fits adequately."),
    )


CAMPAIGN_COLUMNS = (
    tb.Column("Campaign", "Campaign"), tb.Column("Protocol", "Protocol"),
    tb.Column("Effect", "Effect"), tb.Column("Parameter", "Parameter"),
    tb.Column("χ²/dof before", r"$\chi^2$/dof before", "r"),
    tb.Column("χ²/dof after", r"$\chi^2$/dof after", "r"),
    tb.Column("Fit after", "Fit after"),
    tb.Column("ΔBIC", r"$\Delta$BIC", "r"), tb.Column("Located", "Located"),
    tb.Column("Candidates", "Candidates"),
)


def _located(result: dict) -> str:
    located = result.get("located") or []
    if not located:
        return tb.MISSING
    first = located[0]
    more = f" (+{len(located) - 1} more)" if len(located) > 1 else ""
    at = f" at L = {tb.fmt_number(first['length'], '.3g')} m" if "length" in first else ""
    units = f" {first['units']}" if "units" in first else ""
    return (f"{first['sample']} {first['variable']} {tb.fmt_number(first['from'], '.3g')}–"
            f"{tb.fmt_number(first['to'], '.3g')}{units}{at}{more}")


def _number(value) -> float:
    return float("nan") if value is None else float(value)


def stored_diagnoses(store: Store, campaigns: list[tuple[int, str]]) -> list[tuple]:
    """The stored diagnosis of each campaign (the newest for its measured dataset).

    Parameters
    ----------
    store : Store
        The store (read only).
    campaigns : list of tuple
        (measured dataset id, label) per campaign, in report order.

    Returns
    -------
    list of tuple
        (label, protocol, diagnosis JSON dict or None, error text, figure PNG bytes or None)
        per campaign that has a stored diagnosis.
    """
    from physval_data.diagnosis.stored import is_current, read_diagnosis

    measured = {e.id: e for e in store.entries(kind="measured")}
    newest = {}
    for entry in store.entries(kind="diagnosis"):  # of this code's version only, newest last
        parent = measured.get(entry.parents[0]) if entry.parents else None
        if parent is not None and is_current(entry, parent):
            newest[parent.id] = entry
    out = []
    for measured_id, label in campaigns:
        if measured_id in newest:
            entry = newest[measured_id]
            result, error, figure = read_diagnosis(store.get(entry.id))
            out.append((label, entry.protocol, result, error, figure))
    return out


def campaign_diagnosis_table(results: list[tuple]) -> tb.Table:
    """The table of :func:`stored_diagnoses`: key ``campaign_diagnosis``."""
    rows = []
    for label, protocol, result, error, _ in results:
        if result is None:
            rows.append((label, protocol, error, tb.MISSING, tb.MISSING, tb.MISSING,
                         tb.MISSING, tb.MISSING, tb.MISSING, tb.MISSING))
            continue
        candidates = result.get("candidates") or []
        best = _number(candidates[0]["delta_bic"]) if candidates else float("nan")
        rows.append((
            label, protocol, _effect(result), _parameters(result.get("parameters") or {}),
            tb.fmt_number(_number(result["fit_before"]["chi2_per_dof"]), ".3g"),
            tb.fmt_number(_number(result["fit_after"]["chi2_per_dof"]), ".3g"),
            _adequacy(result["fit_after"]),
            tb.fmt_number(best if result["mismatch"] else 0.0, ".3g"), _located(result),
            ", ".join(f"{c['effect']} {_number(c['delta_bic']):+.1f}"
                      + (" (partial)" if c.get("partial") else "") for c in candidates[:4])))
    return tb.Table(
        key="campaign_diagnosis",
        caption="Diagnosis of every campaign against its protocol's reference: the physics "
                "the reference leaves out",
        columns=CAMPAIGN_COLUMNS, rows=tuple(rows),
        notes=("Each campaign is fitted by the reference with every sample's material values "
               "free within their stated sds, then by each named effect of the protocol's "
               "catalogue; an effect is declared when its ΔBIC over 'none' exceeds 6 "
               "(stored by the main job as 'diagnosis' datasets).",
               "Located: the strongest systematic range of the reference fit's standardized "
               "residuals (sample, variable, from–to); Candidates: ΔBIC over none, best "
               "first, '(partial)' where the candidate alone does not fit adequately. The "
               "synthetic campaigns' generators state the effect they conceal (campaign "
               "table).",
               "Fit after: goodness of fit of the settled model at the 1 % level (χ² with the "
               "residual scan for the cantilever; a parametric bootstrap of the deviance for "
               "bend-twist); 'unexplained' when nothing in the catalogue fits adequately."),
    )
