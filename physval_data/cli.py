"""The ``physval`` command. Every user-fixable error is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from physval_data.errors import CampaignError, PhysvalError
from physval_data.schema import PROTOCOLS
from physval_data.store import Store


def _store(args: argparse.Namespace) -> Store:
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
            result = ingest_campaign(folder, store)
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
    from physval_data.protocols.base import as_frame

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

    written = write_synthetic_campaign(args.protocol, Path(args.outdir), seed=args.seed)
    print(f"wrote synthetic {args.protocol} campaign to {written}")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    """Print reference curves (the cantilever master curve)."""
    from physval_data.reference.elastica import master_curve

    if args.protocol != "cantilever":
        raise PhysvalError(f"no reference command for {args.protocol} yet")
    gammas = [float(g) for g in args.gamma.split(",") if g.strip()]
    solution = master_curve(gammas)
    rows = [{"gamma": g, "H_over_L": float(h), "W_over_L": float(w), "H_over_W": float(r)}
            for g, h, w, r in zip(gammas, solution.H_over_L, solution.W_over_L,
                                  solution.H_over_W, strict=True)]
    if args.json:
        _print_json(rows)
    else:
        print(f"{'gamma':>12} {'H/L':>14} {'W/L':>14} {'H/W':>14}")
        for r in rows:
            print(f"{r['gamma']:>12g} {r['H_over_L']:>14.10f} {r['W_over_L']:>14.10f}"
                  f" {r['H_over_W']:>14.10f}")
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

    rows = score_protocol(_store(args), args.protocol, campaign=args.campaign,
                          solver=args.solver)
    if args.json:
        _print_json(rows)
    else:
        for r in rows:
            p = r["probabilities"]
            print(f"{r['solver']:<22} {json.dumps(r['variant']):<40} campaign {r['campaign']}:"
                  f" {r['grade']:<4} (pass {p['pass']:.2f}, OK {p['OK']:.2f},"
                  f" fail {p['fail']:.2f}) max|E|/u_val = {r['max_abs_E_over_uval']:.2f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``physval`` command."""
    parser = argparse.ArgumentParser(prog="physval", description=__doc__)
    parser.add_argument("--store", help="store directory (default $PHYSVAL_STORE or"
                        " ./physval-store)")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("ingest", help="ingest campaign folders into the store")
    p.add_argument("folders", nargs="+")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_ingest)

    p = sub.add_parser("list", help="list stored datasets")
    p.add_argument("--protocol", choices=PROTOCOLS)
    p.add_argument("--kind", choices=("measured", "simulated", "score"))
    p.add_argument("--solver")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_list)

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
    p.add_argument("protocol", choices=PROTOCOLS)
    p.add_argument("outdir")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("reference", help="print reference curves")
    p.add_argument("protocol", choices=PROTOCOLS)
    p.add_argument("--gamma", default="0.1,1,10,100,1000,10000")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_reference)

    p = sub.add_parser("simulate", help="run a solver on the stored campaigns of a protocol")
    p.add_argument("protocol", choices=PROTOCOLS)
    p.add_argument("--solver", required=True)
    p.add_argument("--variant", action="append", metavar="KEY=VALUE")
    p.add_argument("--campaign", type=int)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("score", help="grade simulated datasets against campaigns")
    p.add_argument("protocol", choices=PROTOCOLS)
    p.add_argument("--campaign", type=int)
    p.add_argument("--solver")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_score)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``physval`` console script."""
    args = build_parser().parse_args(argv)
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
