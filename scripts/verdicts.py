"""Fingerprint of per-composition verdicts: write one from a results folder, or compare.

The fingerprint is a text file, one line per composition: index, name, the stage that
decided it and whether it passed. It is how a change that moves a verdict on the paper's task
says which compositions moved and why::

    python scripts/verdicts.py results/ --write docs/paper_verdicts.tsv --note "planner: both"
    python scripts/verdicts.py results/ --compare docs/paper_verdicts.tsv
"""

from __future__ import annotations

import argparse
import sqlite3
from collections import Counter
from pathlib import Path

Verdict = tuple[str, str, bool]  # name, stage, passed


def read_store(folder: Path) -> dict[int, Verdict]:
    """{index: (name, stage, passed)} from a results folder's store."""
    db = folder / "compositions.sqlite"
    connection = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        rows = connection.execute("SELECT idx, name, stage, passed FROM compositions").fetchall()
    finally:
        connection.close()
    return {int(k): (name, stage, bool(ok)) for k, name, stage, ok in rows}


def read_fingerprint(path: Path) -> dict[int, Verdict]:
    """{index: (name, stage, passed)} from a fingerprint file."""
    out: dict[int, Verdict] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line or line.startswith("#"):
            continue
        k, name, stage, ok = line.split("\t")
        out[int(k)] = (name, stage, ok == "1")
    return out


def write_fingerprint(verdicts: dict[int, Verdict], path: Path, note: str = "") -> None:
    lines = [f"# {note}"] if note else []
    lines += ["# index\tname\tstage\tpassed"]
    lines += [f"{k}\t{n}\t{s}\t{int(p)}" for k, (n, s, p) in sorted(verdicts.items())]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def compare(new: dict[int, Verdict], old: dict[int, Verdict]) -> list[str]:
    """Lines describing every composition whose verdict differs."""
    changed = []
    for k in sorted(set(new) | set(old)):
        a, b = old.get(k), new.get(k)
        if a == b:
            continue
        before = f"{a[1]}:{'pass' if a[2] else 'fail'}" if a else "absent"
        after = f"{b[1]}:{'pass' if b[2] else 'fail'}" if b else "absent"
        name = (b or a or ("?", "", False))[0]
        changed.append(f"{k}\t{name}\t{before} -> {after}")
    return changed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="results folder of 'synth run'")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="write the fingerprint here")
    group.add_argument("--compare", type=Path, help="compare with this fingerprint")
    parser.add_argument("--note", default="", help="a header comment (e.g. the planner setting)")
    args = parser.parse_args()
    verdicts = read_store(args.results)
    if args.write:
        write_fingerprint(verdicts, args.write, args.note)
        print(f"wrote {len(verdicts)} verdicts to {args.write}")
        return
    old = read_fingerprint(args.compare)
    changed = compare(verdicts, old)
    moves = Counter(line.split("\t")[2] for line in changed)
    for line in changed:
        print(line)
    print(f"{len(changed)} of {len(set(verdicts) | set(old))} verdicts differ")
    for move, n in moves.most_common():
        print(f"  {n:6d}  {move}")


if __name__ == "__main__":
    main()
