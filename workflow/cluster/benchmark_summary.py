"""Per-rule cost of a finished workflow run, from its benchmark files (logs/benchmarks/).

Every rule writes logs/benchmarks/<rule>/...tsv (or <rule>.tsv), one row per job (Snakemake's
`benchmark:`): wall seconds, CPU seconds and peak resident memory. This prints, per rule, the
number of jobs, the largest wall time, the total wall time, the CPU time over the wall time
of the longest job and the largest peak memory: the figures the cluster profile's runtime and
mem_mb are set from (data/cluster/README.md).

    python workflow/cluster/benchmark_summary.py [logs/benchmarks] [--markdown]
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def read(root: Path) -> dict[str, list[dict]]:
    """{rule: [row, ...]} of every benchmark file under root (the rule is the first path part)."""
    rules: dict[str, list[dict]] = {}
    for f in sorted(root.rglob("*.tsv")):
        rule = f.relative_to(root).parts[0].removesuffix(".tsv")
        with f.open() as fh:
            for row in csv.DictReader(fh, delimiter="\t"):
                rules.setdefault(rule, []).append(row)
    return rules


def number(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):  # "NA": a job too short for a memory sample
        return 0.0


def summary(rules: dict[str, list[dict]]) -> list[tuple]:
    out = []
    for rule, rows in sorted(rules.items()):
        s = [number(r["s"]) for r in rows]
        longest = rows[s.index(max(s))]
        cpu = number(longest["cpu_time"]) / max(s) if max(s) > 0 else 0.0
        rss = max(number(r["max_rss"]) for r in rows)
        out.append((rule, len(rows), max(s), sum(s), cpu, rss))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default="logs/benchmarks", type=Path)
    ap.add_argument("--markdown", action="store_true", help="a Markdown table")
    a = ap.parse_args(argv)
    if not a.root.is_dir():
        print(f"benchmark_summary: no folder {a.root} (run the workflow first)", file=sys.stderr)
        return 2
    rows = summary(read(a.root))
    if not rows:
        print(f"benchmark_summary: no benchmark files under {a.root}", file=sys.stderr)
        return 2
    head = ("rule", "jobs", "max s", "total s", "cpu/wall", "max RSS MB")
    if a.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print(f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.2f} | {r[5]:.0f} |")
    else:
        print(f"{head[0]:18s} {head[1]:>5s} {head[2]:>8s} {head[3]:>9s} {head[4]:>8s} {head[5]:>10s}")
        for r in rows:
            print(f"{r[0]:18s} {r[1]:5d} {r[2]:8.1f} {r[3]:9.1f} {r[4]:8.2f} {r[5]:10.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
