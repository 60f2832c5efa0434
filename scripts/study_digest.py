"""sha256 digest of a study's records (:mod:`fly_g1_study.digest`): ``python scripts/study_digest.py DIR``.

Prints one digest per part (episodes, each ``*.jsonl``) and one for all (16 hex digits each); two studies of
the same runs agree exactly when their records are bit-identical.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fly_g1_study.digest import study_digests
from fly_g1_study.records import RecordError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", type=Path, help="study directory (results.jsonl, probes, episodes/)")
    args = ap.parse_args(argv)
    if not (args.study / "results.jsonl").is_file():
        print(f"{args.study}: no results.jsonl (not a study directory)", file=sys.stderr)
        return 2
    try:
        parts = study_digests(args.study)
    except RecordError as exc:
        print(f"study_digest: error: {exc}", file=sys.stderr)
        return 2
    for k in sorted(p for p in parts if p != "all"):
        print(f"{k:20s} {parts[k][:16]}")
    print(f"{'all':20s} {parts['all'][:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
