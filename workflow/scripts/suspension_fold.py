"""A suspension segment job's handling of a run that a fold ended (suspension.on_fold).

    python workflow/scripts/suspension_fold.py ended PREVIOUS_MARKER
        exit 0 if that segment's run was ended by a fold (the later segments then copy its
        marker and run nothing), else 1;
    python workflow/scripts/suspension_fold.py end RUN MARKER MODE
        after `python -m bie suspension` failed: with MODE end_run and a run whose summary says
        it failed on an inverted (folded) element, write MARKER (the summary with
        "ended_by_fold": true) and exit 0 -- the statistics then take the run up to the fold,
        flagged in the figure's caption; otherwise (MODE stop, or another failure) exit 1.

At nsub 2 a floppy capsule pressed by another folds an element over within a few strain at a
rate of ~1 per 1000 strain at phi_v 0.12 (data/suspension/README.md), which neither the time
step, the near-field quadrature nor the repulsion cures; a 1000-strain run then fails more
often than not, and with it every figure downstream.  Thin glue: no physics here.
"""
import json
import sys
from pathlib import Path

from margio.files import write_text
from margio.runfolder import read_summary, run_status


def ended(marker) -> bool:
    try:
        return bool(json.loads(Path(marker).read_text()).get("ended_by_fold"))
    except (OSError, ValueError):
        return False


def end(run, marker, mode) -> int:
    if mode not in ("stop", "end_run"):
        print(f"suspension_fold: on_fold must be stop or end_run, got {mode!r}", file=sys.stderr)
        return 2
    # no summary is a job that died, not a run that ended: the job fails as before
    if mode != "end_run" or run_status(run) != "failed: fold":
        return 1
    s = read_summary(run)
    write_text(marker, json.dumps({**s, "ended_by_fold": True}, indent=1) + "\n")
    print(f"suspension_fold: {run} ended by a fold at strain {s.get('strain')}: {marker} "
          f"(suspension.on_fold: end_run)")
    return 0


def main(argv) -> int:
    if len(argv) == 2 and argv[0] == "ended":
        return 0 if ended(argv[1]) else 1
    if len(argv) == 4 and argv[0] == "end":
        return end(*argv[1:])
    print(__doc__.split("\n\n")[0], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
