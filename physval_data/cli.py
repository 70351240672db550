"""The ``physval`` command. Every user-fixable error is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from physval_data import _blas_threads  # noqa: F401  (before numpy: one BLAS thread)
from physval_data.cli_shared import add_shared_commands
from physval_data.errors import CampaignError, PhysvalError
from physval_data.protocols.registry import get_protocol, protocol_names, protocol_registry

if TYPE_CHECKING:
    from physval_data.store import Store


def _store(args: argparse.Namespace) -> Store:
    from physval_data.store import Store  # lazy: a diagnosis of a folder needs no store

    return Store(args.store) if args.store else Store()


def _print_json(value: Any) -> None:
    print(json.dumps(value, indent=2, sort_keys=False, default=str))


def cmd_ingest(args: argparse.Namespace) -> int:
    """Ingest campaign folders; every problem of every campaign is reported, nothing written
    for a campaign that has problems."""
    from physval_data.ingest import ingest_campaign

    store = _store(args)
    failed = 0
    results = []
    for folder in args.folders:
        try:
            result = ingest_campaign(folder, store, keep_outliers=args.keep_outliers)
        except CampaignError as exc:
            failed += 1
            for problem in exc.problems:
                print(f"error: {problem}", file=sys.stderr)
            continue
        for warning in result.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        results.append({"path": folder, "id": result.put.id, "campaign": result.put.campaign_id,
                        "created": result.put.created, "version": result.put.version,
                        "message": result.put.message})
        if not args.json:
            print(f"{folder}: {result.put.message}")
    if args.json:
        _print_json(results)
    return 2 if failed else 0


def cmd_list(args: argparse.Namespace) -> int:
    """List the catalog."""
    entries = _store(args).entries(protocol=args.protocol, kind=args.kind, solver=args.solver)
    if args.json:
        _print_json([e.as_dict() for e in entries])
        return 0
    print(f"{'id':>4}  {'kind':<9} {'protocol':<16} {'campaign':<34} {'solver':<22} variant")
    for e in entries:
        title = f"{e.title} v{e.version}" if e.title else "-"
        variant = ",".join(f"{k}={v}" for k, v in e.variant.items())
        print(f"{e.id:>4}  {e.kind:<9} {e.protocol:<16} {title[:34]:<34} {e.solver or '-':<22}"
              f" {variant}")
    return 0


PARTS = ("diagnose", "diagnose_against_solver", "diagnose_simulated", "suggest_measurements",
         "synthesize", "write_blinded", "reference_rows", "convergence_study",
         "campaign_figures")
"""The optional parts of the protocol contract ``physval protocols`` lists."""


def cmd_protocols(args: argparse.Namespace) -> int:
    """List the registered protocols, what each offers, and the plug-ins left out."""
    from physval_data.registry import registry

    rows = [{"name": p.name, "title": p.title, "source": protocol_registry().sources[p.name],
             "solvers": [s.name for s in registry().for_protocol(p.name)],
             "offers": [part for part in PARTS if p.offers(part)]}
            for p in protocol_registry()]
    if args.json:
        _print_json({"protocols": rows, "left_out": protocol_registry().errors})
        return 0
    for row in rows:
        print(f"{row['name']:<18} {row['title']:<22} solvers: {', '.join(row['solvers']) or '-'}")
        print(f"{'':<18} offers: {', '.join(row['offers']) or '-'}")
    for name, reason in protocol_registry().errors.items():
        print(f"left out: {name}: {reason}")
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    """Show one dataset: catalog entry, attributes and variables."""
    store = _store(args)
    entry = store.entry(args.id)
    ds = store.get(args.id)
    if args.json:
        _print_json({
            "entry": entry.as_dict(),
            "attrs": {k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()},
            "dims": dict(ds.sizes),
            "variables": {n: {"dims": list(v.dims), **{k: str(a) for k, a in v.attrs.items()}}
                          for n, v in ds.variables.items()},
        })
        return 0
    print(f"dataset {entry.id}: {entry.kind} {entry.protocol}"
          f" {entry.title or ''} {entry.solver or ''} {entry.variant or ''}")
    print(ds)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """Export a dataset's point variables as CSV."""
    from physval_data.protocols.reduction import as_frame

    ds = _store(args).get(args.id)
    as_frame(ds).to_csv(args.csv)
    print(f"wrote {args.csv}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """Verify every stored file against its catalog sha256."""
    problems = _store(args).check()
    for problem in problems:
        print(f"error: {problem}", file=sys.stderr)
    if not problems:
        print("store is consistent")
    return 2 if problems else 0


def cmd_synth(args: argparse.Namespace) -> int:
    """Write a synthetic campaign (marked synthetic) from the built-in reference models."""
    from physval_data.synth import write_synthetic_campaign

    if args.hidden_effect:
        folder, truth = get_protocol(args.protocol).write_blinded(Path(args.outdir), args.seed,
                                                                  args.hidden_effect)
        print(f"wrote blinded synthetic {args.protocol} campaign to {folder}; truth in {truth}")
        return 0
    written = write_synthetic_campaign(args.protocol, Path(args.outdir), seed=args.seed)
    print(f"wrote synthetic {args.protocol} campaign to {written}")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    """Print a protocol's reference values (the cantilever master curve, the lateral-buckling
    thresholds)."""
    protocol = get_protocol(args.protocol)
    rows = protocol.reference_rows(vars(args))
    print(json.dumps(rows, indent=2, default=str) if args.json
          else protocol.format_reference(rows))
    return 0


def _variant(items: list[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise PhysvalError(f"--variant {item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def cmd_simulate(args: argparse.Namespace) -> int:
    """Run a solver variant on the stored campaigns of a protocol."""
    from physval_data.simulate import simulate_campaigns

    results = simulate_campaigns(_store(args), args.protocol, args.solver,
                                 _variant(args.variant), campaign=args.campaign)
    if args.json:
        _print_json(results)
    else:
        for r in results:
            print(f"campaign {r['campaign']}: {r['solver']} {r['variant']} -> dataset {r['id']}"
                  f" ({'new' if r['created'] else 'reused'})")
    return 0


def cmd_score(args: argparse.Namespace) -> int:
    """Grade stored simulated datasets (or an outside code's results) against campaigns."""
    from physval_data.scoring import score_protocol

    if args.results:
        from physval_data.outside import score_outside

        if not args.name:
            raise PhysvalError("--results needs --name NAME (the outside code's name)")
        info = {k: v for k, v in (("parameters", args.parameters), ("time", args.time),
                                  ("adaptive", args.adaptive)) if v}
        rows = score_outside(_store(args), args.protocol, Path(args.results), args.name,
                             _variant(args.variant), info)
    else:
        if args.name or args.variant:
            raise PhysvalError("--name and --variant go with --results")
        rows = score_protocol(_store(args), args.protocol, campaign=args.campaign,
                              solver=args.solver)
    if args.json:
        _print_json(rows)
    else:
        for r in rows:
            p = r["probabilities"]
            detail = (f"{r['refine_reason']}; within band {r['consistent_grade']}"
                      if r["grade"] == "refine" else
                      f"pass {p['pass']:.2f}, OK {p['OK']:.2f}, fail {p['fail']:.2f}")
            print(f"{r['solver']:<22} {json.dumps(r['variant']):<40} campaign {r['campaign']}:"
                  f" {r['grade']:<4} ({detail}) max|E|/u_val = {r['max_abs_E_over_uval']:.2f}")
    return 0


def cmd_protocol(args: argparse.Namespace) -> int:
    """Protocol utilities: export the sweep an outside code must run."""
    from physval_data.outside import export_inputs

    if not args.export_inputs:
        raise PhysvalError("nothing to do: give --export-inputs DIR")
    for path in export_inputs(_store(args), args.protocol, Path(args.export_inputs)):
        print(f"wrote {path}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """The main job: ingest the bundled campaigns, run every built-in solver variant, score,
    study convergence, and write the report."""
    from physval_data.pipeline import machine_cores, resolve_jobs, run_pipeline
    from physval_data.report.build import build_report

    store = _store(args)
    jobs, note = resolve_jobs(args.jobs) if args.scheduler is None else (1, None)
    if note:
        print(note, file=sys.stderr)
    result = run_pipeline(store, Path(args.experiments), jobs=jobs,
                          scheduler=args.scheduler, progress=not args.quiet,
                          include=tuple(args.include or ()))
    for problem in result.problems:
        print(f"error: {problem}", file=sys.stderr)
    if not args.quiet:
        print("[6/6] report: tables, figures, HTML", file=sys.stderr, flush=True)
    # the figures are drawn on this machine's cores even when the sweeps ran on a scheduler
    written = build_report(store, Path(args.out), clock=result.clock,
                           jobs=jobs if args.scheduler is None else machine_cores())
    print(f"ingested {len(result.ingested)} campaign(s); simulated {result.simulated} sweep(s),"
          f" reused {result.reused}; {len(result.scores)} grade(s);"
          f" {len(result.diagnoses)} campaign diagnosis(es);"
          f" wrote {len(written)} file(s) to {args.out}")
    return 2 if result.problems else 0


def cmd_diagnose(args: argparse.Namespace) -> int:
    """Locate a mismatch, name the physics left out, refit (every protocol)."""
    from physval_data.diagnosis import diagnose

    target = Path(args.campaign)
    variant = _variant(args.variant)
    if variant and not args.solver:
        raise PhysvalError("--variant goes with --solver")
    if target.is_dir():
        from physval_data.io.campaign import read_campaign
        from physval_data.protocols import reduce_campaign

        campaign = read_campaign(target)
        for warning in campaign.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        measured, simulated = reduce_campaign(campaign), None
    elif args.campaign.isdigit():
        store = _store(args)
        entry = store.entry(int(args.campaign))
        if (entry.kind == "simulated" and not args.solver
                and get_protocol(entry.protocol).offers("diagnose_simulated")):
            measured, simulated = store.get(entry.parents[0]), store.get(entry.id)
        elif entry.kind == "measured":
            measured, simulated = store.get(entry.id), None
        else:
            raise PhysvalError(f"dataset {entry.id} is a {entry.kind} {entry.protocol} dataset:"
                               " give a campaign folder, a measured dataset id, or a simulated"
                               " dataset id of a protocol that diagnoses them")
    else:
        raise PhysvalError(f"{args.campaign}: not a campaign folder nor a store dataset id")
    protocol = str(measured.attrs.get("protocol", ""))
    if not get_protocol(protocol).diagnosable:
        able = [p.name for p in protocol_registry() if p.diagnosable]
        raise PhysvalError(f"no diagnosis for {protocol} (available: {', '.join(able)})")
    try:
        if simulated is not None:
            result = get_protocol(protocol).diagnose_simulated(simulated, measured)
        elif args.solver:
            from physval_data.diagnosis.against_solver import diagnose_against_solver

            result = diagnose_against_solver(measured, args.solver, variant)
        else:
            result = diagnose(measured)
    except ValueError as exc:  # unusable readings (no sds, no finite points): one line
        raise PhysvalError(f"cannot diagnose {args.campaign}: {exc}") from exc
    if args.suggest:
        result.suggested_measurements = get_protocol(protocol).suggest_measurements(result)
    if args.plot:
        result.plot(Path(args.plot))
    print(result.to_json() if args.json else result.format())
    return 0


def cmd_benchmark_diagnosis(args: argparse.Namespace) -> int:
    """Benchmark of the diagnosis on blinded cases made by the independent generator (open
    world: singles, leave-one-out, pairs, physics outside the catalogue, controls); with
    ``--identifiability`` the earlier benchmark whose cases the fitted elastica itself made."""
    if args.cases < 1:
        raise PhysvalError("--cases must be at least 1")
    if args.identifiability:
        from physval_data.protocols.cantilever.benchmark import run_benchmark

        result = run_benchmark(cases=args.cases, seed=args.seed)
        print(result.format())
        if args.plot:
            result.plot(Path(args.plot))
        return 0
    if args.plot:
        raise PhysvalError("--plot goes with --identifiability (the detection curve)")
    from physval_data.protocols.cantilever.open_world import run_open_world

    result = run_open_world(cases=args.cases, seed=args.seed)
    print(result.to_json() if args.json else result.format())
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    """Plot every stored grade of a protocol: its figures per measured dataset."""
    from physval_data.report.figure_style import Run

    protocol = get_protocol(args.protocol)
    if not protocol.offers("campaign_figures"):
        raise PhysvalError(f"no figures for {args.protocol} yet")
    store = _store(args)
    out = Path(args.out)
    for measured in store.entries(protocol=protocol.name, kind="measured"):
        scores = [e for e in store.entries(protocol=protocol.name, kind="score")
                  if e.parents and e.parents[0] == measured.id]
        runs = [Run(store.get(e.parents[1]), store.get(e.id), dict(e.variant), False)
                for e in scores]
        written = protocol.campaign_figures(store.get(measured.id), runs, out,
                                            f"dataset{measured.id:04d}",
                                            f"{measured.title} v{measured.version}")
        for _, png in written:
            print(f"wrote {png}")
            print(f"wrote {png.with_suffix('.pdf')}")
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    """Convergence study of a solver against the master curve; optional figure."""
    from physval_data.protocols.cantilever.convergence import convergence_study
    from physval_data.registry import registry

    solver = registry().get(args.solver)
    resolutions = [int(n) for n in args.resolutions.split(",")]
    study = convergence_study(solver, resolutions, variant=_variant(args.variant))
    rows = [{"resolution": int(n), "max_error": float(e), "observed_order": float(o)}
            for n, e, o in zip(study["resolution"].values, study["max_error"].values,
                               study["observed_order"].values, strict=True)]
    if args.plot:
        from physval_data.report.figures import convergence_figure

        convergence_figure([study], Path(args.plot))
    if args.json:
        _print_json({"solver": solver.name, "coarsest_passing": study.attrs["coarsest_passing"],
                     "tolerance": study.attrs["tolerance"], "rows": rows})
    else:
        for r in rows:
            print(f"{solver.resolution}={r['resolution']:<6} max error {r['max_error']:.3e}"
                  f"  order {r['observed_order']:.2f}")
        print(f"coarsest passing (max error <= {study.attrs['tolerance']:g}):"
              f" {study.attrs['coarsest_passing']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``physval`` command."""
    parser = argparse.ArgumentParser(prog="physval", description=__doc__)
    parser.add_argument("--store", help="store directory or postgresql://USER@HOST:PORT/DB URL"
                        " (default $PHYSVAL_STORE or ./physval-store)")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("ingest", help="ingest campaign folders into the store")
    p.add_argument("folders", nargs="+")
    p.add_argument("--keep-outliers", action="store_true",
                   help="keep readings beyond a physical bound by more than 10 sd (recorded in"
                   " the dataset's attributes) instead of refusing the campaign")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_ingest)

    p = sub.add_parser("list", help="list stored datasets")
    p.add_argument("--protocol", choices=protocol_names())
    p.add_argument("--kind", choices=("measured", "simulated", "score", "diagnosis",
                                       "convergence"))
    p.add_argument("--solver")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("protocols", help="list the registered protocols and what each offers")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_protocols)

    p = sub.add_parser("show", help="show one stored dataset")
    p.add_argument("id", type=int)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("export", help="export a dataset as CSV")
    p.add_argument("id", type=int)
    p.add_argument("--csv", required=True)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("check", help="verify stored files against the catalog")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("synth", help="write a synthetic (generated) campaign")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("outdir")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hidden-effect", help="cantilever: conceal one effect (or 'random', or"
                   " 'none'); the truth goes to OUTDIR.truth.json")
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("reference", help="print reference curves")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("--gamma", default="0.1,1,10,100,1000,10000", help="cantilever: Γ values")
    p.add_argument("--w-over-l", default="0.05,0.2,0.4", help="lateral_buckling: w/L values")
    p.add_argument("--poisson-ratio", type=float, default=0.35, help="lateral_buckling: ν")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_reference)

    p = sub.add_parser("simulate", help="run a solver on the stored campaigns of a protocol")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("--solver", required=True)
    p.add_argument("--variant", action="append", metavar="KEY=VALUE")
    p.add_argument("--campaign", type=int)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("score", help="grade simulated datasets (or an outside code's results)")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("--campaign", type=int)
    p.add_argument("--solver")
    p.add_argument("--results", help="an outside code's results CSV (units in brackets)")
    p.add_argument("--name", help="the outside code's name, with --results")
    p.add_argument("--variant", action="append", metavar="KEY=VALUE",
                   help="variant parameters of the outside run, with --results")
    p.add_argument("--parameters", choices=("dimensional", "dimensionless"),
                   help="how the outside code takes parameters (code-configurations table)")
    p.add_argument("--time", choices=("static", "dynamic"), help="static or dynamic solve")
    p.add_argument("--adaptive", choices=("yes", "no"), help="adaptive grid or mesh")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_score)

    p = sub.add_parser("protocol", help="export the sweep an outside code must run")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("--export-inputs", metavar="DIR")
    p.set_defaults(func=cmd_protocol)

    p = sub.add_parser("report", help="the main job: ingest, simulate, score, write reports/")
    p.add_argument("--out", default="reports")
    p.add_argument("--experiments", default="experiments")
    p.add_argument("--jobs", type=int, default=None,
                   help="dask.distributed worker processes (default: 2 on a machine with two or"
                        " more cores and dask installed, else 1 in this process; capped at the"
                        " cores)")
    p.add_argument("--scheduler", help="address of an existing dask.distributed scheduler")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--include", action="append", metavar="SOLVER",
                   help="also run a solver that the default report leaves out (pyelastica),"
                        " or every variant of one whose default only it runs"
                        " (projective-dynamics)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("diagnose", help="locate a mismatch and name the physics a model leaves"
                       " out")
    p.add_argument("campaign", help="a campaign folder, or a measured/simulated dataset id")
    p.add_argument("--solver", help="model: this registered solver (default: the protocol's"
                   " reference; cantilever and lateral buckling)")
    p.add_argument("--variant", action="append", metavar="KEY=VALUE",
                   help="variant parameters of --solver")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", help="before/after figure (PNG path)")
    p.add_argument("--suggest", action="store_true",
                   help="propose the next readings that best separate rival explanations "
                        "(cantilever; when the answer is degenerate or unexplained)")
    p.set_defaults(func=cmd_diagnose)

    p = sub.add_parser("benchmark-diagnosis", help="blinded benchmark of the diagnosis (cases "
                       "made by an independent solve_bvp generator)")
    p.add_argument("--cases", type=int, default=40)
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--identifiability", action="store_true",
                   help="the earlier benchmark: cases made by the fitted elastica itself "
                        "(identifiability, not robustness)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", help="detection-curve figure (PNG path; --identifiability)")
    p.set_defaults(func=cmd_benchmark_diagnosis)

    p = sub.add_parser("figures", help="plot stored grades (PNG and PDF)")
    p.add_argument("protocol", choices=protocol_names())
    p.add_argument("--out", default="reports/figures")
    p.set_defaults(func=cmd_figures)

    p = sub.add_parser("convergence", help="convergence study of a solver (cantilever)")
    p.add_argument("protocol", choices=("cantilever",))
    p.add_argument("--solver", required=True)
    p.add_argument("--resolutions", default="5,10,20,40,80")
    p.add_argument("--variant", action="append", metavar="KEY=VALUE")
    p.add_argument("--plot", help="write a convergence figure (path without suffix)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_convergence)
    add_shared_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``physval`` console script."""
    try:
        parser = build_parser()  # loads the protocol registry (its choices)
    except PhysvalError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_status
    args = parser.parse_args(argv)
    for name, reason in protocol_registry().errors.items():
        print(f"warning: protocol entry point {name!r} left out: {reason}", file=sys.stderr)
    try:
        return int(args.func(args) or 0)
    except CampaignError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return exc.exit_status
    except PhysvalError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
