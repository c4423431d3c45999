"""``python -m benchmarks DOMAIN NAME [options]``: every benchmark and data tool, from one ``--help``.

Run from the repository root.  Each command runs in a :class:`benchmarks._harness.Session`:
every CSV or JSON result it writes gets a provenance sidecar ``FILE.json`` (``slit_speed.csv``
→ ``slit_speed.csv.json``: the command, the commit, threads, the machine's speed at the start
and the end, versions, start and wall time), and its log starts and ends with one provenance
line.
"""
from __future__ import annotations

import argparse
import inspect
import sys

from . import _harness, bie_bench, data_tools, hmc_bench, slit_bench, suspension_bench

#: domain → entry-point module (its COMMANDS: name → (arguments, command, help[, description]))
DOMAINS = {"bie": bie_bench, "slit": slit_bench, "suspension": suspension_bench, "hmc": hmc_bench,
           "tools": data_tools}
#: commands that time nothing: no machine speed at their start and end
UNTIMED = {("tools", "copy-runs"), ("tools", "compare-series"), ("tools", "machine-speed"),
           ("tools", "check-sidecars")}


def _first_line(text: str) -> str:
    return (text or "").strip().splitlines()[0]


def index() -> str:
    """Every command, one line each, by domain (the epilog of ``--help``)."""
    lines = ["commands:"]
    for domain, module in DOMAINS.items():
        lines.append(f"  {domain}: {_first_line(module.__doc__)}")
        for name, (_, _, help_text, *_) in module.COMMANDS.items():
            lines.append(f"    {domain + ' ' + name:<28} {help_text}")
    lines.append("")
    lines.append("Committed results and the command that made each: data/benchmarks/README.md and "
                 "the sidecar beside each file (FILE.json).")
    return "\n".join(lines)


class HelpAll(argparse.Action):
    """``--help-all``: the help of the dispatcher, of every domain and of every command."""

    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, help="print the help of every command and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        for p in parser.every_parser:
            print(f"{'=' * 100}\n{p.format_help()}")
        parser.exit()


def parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__, epilog=index(),
                                formatter_class=raw)
    p.add_argument("--help-all", action=HelpAll)
    p.add_argument("--no-machine-speed", action="store_true",
                   help="do not time the fixed kernel at the start and the end (the sidecars say so)")
    p.every_parser = [p]
    domains = p.add_subparsers(dest="domain", required=True, metavar="DOMAIN")
    for domain, module in DOMAINS.items():
        dp = domains.add_parser(domain, help=_first_line(module.__doc__), description=module.__doc__,
                                formatter_class=raw)
        names = dp.add_subparsers(dest="name", required=True, metavar="NAME")
        p.every_parser.append(dp)
        for name, (arguments, command, help_text, *description) in module.COMMANDS.items():
            cp = names.add_parser(name, help=help_text, formatter_class=raw,
                                  description=inspect.cleandoc(description[0] if description
                                                                 else command.__doc__ or help_text))
            arguments(cp)
            cp.set_defaults(bench_command=command, parser=cp)
            p.every_parser.append(cp)
    return p


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    a = parser().parse_args(argv)
    speed = not a.no_machine_speed and (a.domain, a.name) not in UNTIMED
    with _harness.session(["python", "-m", "benchmarks", *argv], speed=speed):
        a.bench_command(a)


if __name__ == "__main__":
    main()
