#!/usr/bin/env python3
"""Copies the generated claims of the published sweep into the pages of proofs/.

    scripts/sweep_claims.py           replace the blocks (T10) of proofs/theorem2.md and (C6) of
                                      proofs/corollary3.md by those of
                                      proofs/sweeps/theorem2/claims.md
    scripts/sweep_claims.py --check   exit 1 when a page's block differs from claims.md

claims.md is written by the report code (src/sweep/report.rs) with report.md, from results.jsonl:
`mfrl sweep` writes it at the end of a run, `mfrl merge proofs/sweeps/theorem2` rewrites it from
the rows. The suite's test `published_claims_are_current` checks the same from the rows.
"""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLAIMS = os.path.join(ROOT, "proofs", "sweeps", "theorem2", "claims.md")
PAGES = {"T10": "proofs/theorem2.md", "C6": "proofs/corollary3.md"}


def block(name):
    b = f"<!-- generated from proofs/sweeps/theorem2/results.jsonl ({name}): begin -->"
    e = f"<!-- generated from proofs/sweeps/theorem2/results.jsonl ({name}): end -->"
    return b, e


def main():
    check = "--check" in sys.argv[1:]
    text = open(CLAIMS, encoding="utf-8").read()
    bad = 0
    for name, page in PAGES.items():
        b, e = block(name)
        m = re.search(re.escape(b) + r"\n(.*?)\n" + re.escape(e), text, re.S)
        if not m:
            sys.exit(f"{CLAIMS}: no block {name}")
        path = os.path.join(ROOT, page)
        cur = open(path, encoding="utf-8").read()
        i, j = cur.find(b), cur.find(e)
        if i < 0 or j < 0:
            sys.exit(f"{page}: no block {name}")
        new = cur[: i + len(b)] + "\n" + m.group(1) + "\n" + cur[j:]
        if new != cur:
            bad += 1
            if check:
                print(f"{page}: block {name} is not current")
            else:
                open(path, "w", encoding="utf-8").write(new)
                print(f"{page}: block {name} updated")
    sys.exit(1 if check and bad else 0)


if __name__ == "__main__":
    main()
