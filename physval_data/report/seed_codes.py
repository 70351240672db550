"""The seed's codes beside their analogues here: the report's ``seed_codes`` table.

The seed (Romero et al. 2021, supplementary Table 1) lists the 17 codes it tested, with three
facts per code: whether it takes dimensional or dimensionless parameters, whether it solves
statics or dynamics, and whether its mesh adapts. Those facts are the paper's and are kept here
as data (:data:`SEED_TABLE_1`). Everything else in the table comes from the store and the
registry:

* the analogue: every registered solver declares which seed codes it stands for, and with which
  variant (:attr:`physval_data.registry.SolverInfo.seed_codes`); the variant is completed with
  the solver's defaults, so a row is one exact solver configuration;
* its own setup (the registry's :class:`~physval_data.registry.SolverInfo`);
* its grade on every campaign of every protocol, read from the stored scores (``n/a`` where the
  solver does not offer the protocol, ``not run`` where it does but no score of that exact
  variant is stored);
* what the diagnosis of its output names (the stored solver-output diagnosis: cantilever, or
  stick-slip for a friction solver).

A seed code no solver declares is listed with ``none`` as its analogue, so the table always has
the seed's 17 rows (plus one row per extra analogue of the same code).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from physval_data.report import tables as tb


@dataclass(frozen=True)
class SeedCode:
    """One row of the seed's Table 1 (supplementary, section 7).

    Attributes
    ----------
    name : str
        The code as the seed names it.
    family : str
        The seed's grouping: rod, ribbon, plate, contact & friction, reference.
    parameters : str
        ``dim`` or ``dim-less`` (the seed's "parameter dimensions").
    time : str
        ``stat``, ``dyn`` or ``stat & dyn``.
    adaptive : str
        ``yes``, ``yes*`` (some plots on a fixed mesh) or ``no``.
    reference_model : str
        For the seed's mechanical-engineering references: the reference model here that plays
        its part (not a graded solver), or "".
    """

    name: str
    family: str
    parameters: str
    time: str
    adaptive: str
    reference_model: str = ""


SEED_TABLE_1: tuple[SeedCode, ...] = (
    SeedCode("Discrete Elastic Rod", "rod", "dim", "dyn", "no"),
    SeedCode("Super-Helix", "rod", "dim-less", "dyn", "no"),
    SeedCode("Super-Clothoid", "rod", "dim-less", "stat", "no"),
    SeedCode("Super-Ribbon", "ribbon", "dim-less", "stat", "no"),
    SeedCode("LibShell", "plate", "dim", "stat", "no"),
    SeedCode("Discrete Shell (+ LibShell)", "plate", "dim", "dyn", "no"),
    SeedCode("Arcsim", "plate", "dim", "dyn", "yes*"),
    SeedCode("Discrete Shell + Arcsim", "plate", "dim", "dyn", "yes*"),
    SeedCode("Projective Dynamics", "plate", "dim", "dyn", "no"),
    SeedCode("Viscous Friction (+ Super-Helix 2D)", "contact & friction", "dim", "dyn", "no"),
    SeedCode("So-Bogus (+ Super-Helix 2D)", "contact & friction", "dim", "dyn", "no"),
    SeedCode("Argus", "contact & friction", "dim", "dyn", "yes"),
    SeedCode("Argus Non Adaptive", "contact & friction", "dim", "dyn", "no"),
    SeedCode("Bridson-Harmon (+ Arcsim)", "contact & friction", "dim", "dyn", "no"),
    SeedCode("Projective Friction", "contact & friction", "dim", "dyn", "no"),
    SeedCode("FEniCS-Shells", "reference", "dim-less", "stat", "no",
             reference_model="fe-plate (lateral-buckling threshold reference: "
                             "`physval reference lateral_buckling`)"),
    SeedCode("Abaqus", "reference", "dim", "stat & dyn", "yes"),
)
"""The seed's Table 1, in its order (Romero et al. 2021, supplementary section 7)."""

SEED_NAMES = frozenset(c.name for c in SEED_TABLE_1)

COLUMNS = (
    tb.Column("Seed code", "Seed code"), tb.Column("Family", "Family"),
    tb.Column("Seed setup", "Seed setup"), tb.Column("Analogue here", "Analogue here"),
    tb.Column("Its setup", "Its setup"),
)
"""Leading columns; one grade column per protocol and the diagnosis column follow."""


@dataclass(frozen=True)
class Analogue:
    """One solver configuration standing for a seed code.

    Attributes
    ----------
    solver : str
        Registered solver name.
    variant : dict
        Its full variant (the declared one completed with defaults).
    protocols : tuple of str
        Protocols the solver offers.
    setup : str
        Its parameters / time / adaptive, in the seed's words.
    in_report : bool
        Whether ``physval report`` runs this exact configuration without being asked: the
        solver is ``in_report`` and, when it runs its default variant only
        (``report_variants = "default"``), this is that variant.
    invalid : str
        Why the declared variant is not a variant of the solver ("" when it is); such a row
        is shown with the reason and no grades.
    """

    solver: str
    variant: dict[str, Any]
    protocols: tuple[str, ...]
    setup: str
    in_report: bool = True
    invalid: str = ""


def _setup(parameters: str, time: str, adaptive: bool | str) -> str:
    dims = {"dimensional": "dim", "dimensionless": "dim-less"}.get(parameters, parameters)
    times = {"static": "stat", "dynamic": "dyn"}.get(time, time)
    adapt = adaptive if isinstance(adaptive, str) else ("yes" if adaptive else "no")
    return f"{dims} / {times} / adaptive {adapt}"


def _reported(cls: type, variant: dict[str, Any], invalid: str) -> bool:
    """Whether the default ``physval report`` runs this solver configuration
    (:attr:`Analogue.in_report`)."""
    if not getattr(cls, "in_report", True):
        return False
    if getattr(cls, "report_variants", "all") != "default" or invalid:
        return True
    try:
        return variant == cls().resolve_variant()
    except Exception:  # a plugin whose defaults do not resolve: its rows say so elsewhere
        return True


def declared_analogues(solvers: Mapping[str, type]) -> dict[str, list[Analogue]]:
    """Every solver's declared seed codes, by seed code name.

    Parameters
    ----------
    solvers : mapping
        Registered solver classes by name (:attr:`physval_data.registry.Registry.solvers`).

    Returns
    -------
    dict
        Seed code name → analogues, sorted by solver and variant. Names not in the seed's table
        are kept (under their own name) so that a typo shows as an extra row, not silently.
    """
    out: dict[str, list[Analogue]] = {}
    for name in sorted(solvers):
        cls = solvers[name]
        info = cls.info
        for code, partial in getattr(info, "seed_codes", ()):
            invalid = ""
            try:
                variant = cls().resolve_variant(dict(partial))
            except Exception as exc:  # a plugin's bad declaration must not break the report
                variant, invalid = dict(partial), str(exc).splitlines()[0] if str(exc) else ""
                invalid = invalid or type(exc).__name__
            out.setdefault(code, []).append(Analogue(
                solver=name, variant=variant, protocols=tuple(cls.protocols),
                setup=_setup(info.parameters, info.time, info.adaptive),
                in_report=_reported(cls, variant, invalid), invalid=invalid))
    for analogues in out.values():
        analogues.sort(key=lambda a: (a.solver, tb.variant_key(a.variant)))
    return out


def _grades(analogue: Analogue, protocol: str, scores: Sequence[tb.ScoreRow]) -> str:
    if protocol not in analogue.protocols:
        return "n/a"
    rows = [s for s in scores if s.protocol == protocol and s.solver == analogue.solver
            and s.variant == analogue.variant]
    if not rows:
        return "not run" if analogue.in_report else f"not in report (--include {analogue.solver})"
    rows.sort(key=lambda s: s.campaign_id)
    if len(rows) == 1:
        return rows[0].grade
    return ", ".join(f"{s.campaign} {s.grade}" for s in rows)


def seed_codes_table(scores: Sequence[tb.ScoreRow], solvers: Mapping[str, type],
                     diagnosed: Mapping[tuple[str, str], str],
                     protocols: Sequence[str]) -> tb.Table:
    """The seed's 17 codes, their analogues here, grades and diagnoses.

    Parameters
    ----------
    scores : sequence of ScoreRow
        The report's grades (latest campaign versions).
    solvers : mapping
        Registered solver classes by name.
    diagnosed : mapping
        (solver, variant text) → what the diagnosis of its output names (effect names
        joined by "; " when several campaigns differ).
    protocols : sequence of str
        Registered protocols, in column order (those no analogue offers are left out).

    Returns
    -------
    Table
        Key ``seed_codes``.
    """
    analogues = declared_analogues(solvers)
    offered = {p for found in analogues.values() for a in found for p in a.protocols}
    protocols = [p for p in protocols if p in offered]
    extra = sorted(set(analogues) - SEED_NAMES)
    seeds = list(SEED_TABLE_1) + [SeedCode(name, "not in the seed's Table 1", "—", "—", "—")
                                  for name in extra]
    rows = []
    for seed in seeds:
        setup = f"{seed.parameters} / {seed.time} / adaptive {seed.adaptive}"
        head = (seed.name, seed.family, setup)
        found = analogues.get(seed.name, [])
        if not found:
            label = seed.reference_model or "none"
            rows.append(head + (label, tb.MISSING) + tuple(tb.MISSING for _ in protocols)
                        + (tb.MISSING,))
            continue
        for a in found:
            text = tb.variant_text(a.variant)
            label = a.solver if text == tb.MISSING else f"{a.solver} ({text})"
            if a.invalid:
                rows.append(head + (f"{label}: invalid declaration ({a.invalid})", a.setup)
                            + tuple(tb.MISSING for _ in protocols) + (tb.MISSING,))
                continue
            rows.append(head + (label, a.setup)
                        + tuple(_grades(a, p, scores) for p in protocols)
                        + (diagnosed.get((a.solver, text), tb.MISSING),))
    columns = COLUMNS + tuple(tb.Column(p.replace("_", " ").capitalize(),
                                        p.replace("_", " ").capitalize()) for p in protocols)
    columns += (tb.Column("Output diagnosed as", "Output diagnosed as"),)
    return tb.Table(
        key="seed_codes",
        caption="The seed's codes (its Table 1) and their analogues here",
        columns=columns, rows=tuple(rows),
        notes=("Seed setup: the seed's Table 1 (parameter dimensions / static or dynamic /"
               " adaptive; yes* = some plots on a fixed mesh). Everything to its right is"
               " computed: the analogue is the solver configuration that declares the seed code"
               " (its variant completed with defaults), its grades are the stored scores of that"
               " exact variant per campaign (n/a: the solver does not offer the protocol; not"
               " run: no stored score; not in report: a solver, or a non-default variant of a"
               " solver whose default report runs its default only, too slow for the default"
               " report, graded by 'physval report --include <solver>'), and the diagnosis is"
               " the stored diagnosis of its output against the exact reference (its cantilever"
               " output; a friction solver's stick-slip output).",
               "An analogue is this repository's re-implementation of the method, not the"
               " seed's code: a grade here says how the method fares on the bundled (synthetic)"
               " campaigns, not how the original software does."),
    )
