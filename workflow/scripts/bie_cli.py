"""`python -m bie …` for the table commands, tolerant of a CLI whose table sub-commands
lack --threads (bie/cli.py main() reads args.threads for every command).

Runs bie.cli.main unchanged (same options, outputs, errors and exit codes); the only
difference is that a parsed namespace without ``threads`` gets ``threads=None``.
Once every bie sub-command accepts --threads this is plain ``python -m bie``.
"""
import sys

from bie import cli

_build = cli.build_parser


def _parser():
    p = _build()
    parse = p.parse_args

    def parse_args(argv=None, namespace=None):
        a = parse(argv, namespace)
        if not hasattr(a, "threads"):
            a.threads = None
        return a

    p.parse_args = parse_args
    return p


cli.build_parser = _parser
sys.exit(cli.main(sys.argv[1:]))
