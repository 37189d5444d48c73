"""``mavreact report DIR [--out OUT] [--sysid N] [--json]``: figures and summary of a flight."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("report", help="figures and a summary table of a flight directory",
                       description="Reads truth.csv, the .tlog and mission.waypoints of a flight directory, "
                                   "draws PNG figures and prints a summary (also saved as summary.json).")
    p.add_argument("dir", metavar="DIR", help="the flight directory (as written by mavreact fly --out)")
    p.add_argument("--out", metavar="OUT", help="write figures and summary.json here (default: DIR)")
    p.add_argument("--sysid", type=int, metavar="N", help="the vehicle in the tlog (default: the first heard)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON instead of a table")
    p.set_defaults(func=run)


def run(args) -> int:
    import json

    from rich.console import Console

    from mavreact.errors import UserError
    from mavreact.flightlog.report import summary_table, write_report

    if args.sysid is not None and not 1 <= args.sysid <= 254:
        raise UserError(f"--sysid must be in 1..254, got {args.sysid}")
    try:
        summary = write_report(args.dir, args.out, args.sysid, sysid_required=args.sysid is not None)
    except OSError as exc:
        raise UserError(f"{exc.filename or args.out or args.dir}: cannot write the report: {exc.strerror}") from None
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    console = Console()
    console.print(summary_table(summary))
    for warning in summary["warnings"]:
        console.print(f"[yellow]note:[/] {warning}")
    out = args.out or args.dir
    console.print(f"figures in {out}: {', '.join(summary['figures'])}; summary in {out}/summary.json")
    return 0
