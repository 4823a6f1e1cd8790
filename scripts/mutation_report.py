#!/usr/bin/env python3
"""The mutation score from the results kept in proofs/mutation/ (written by scripts/mutants.sh run).

    scripts/mutation_report.py          regenerate the generated parts of proofs/mutation.md and
                                        the score line of the README
    scripts/mutation_report.py --check [SCOPE...]  the gate: exit 1 when a scope (default: every
                                        scope) scores under its floor (proofs/mutation/floors.txt)
                                        or has no recorded run
    scripts/mutation_report.py --same-code COMMIT FILE...  exit 0 when the files' code is the
                                        commit's (changes of whole comment lines aside: see
                                        `code_changed`), 1 when it differs (scripts/mutants.sh's check)

Per scope, proofs/mutation/SCOPE/ holds cargo-mutants' lists (caught, missed, timeout, unviable),
either directly or per shard (shard-K-of-N/), and run.txt (commit, files, filter, time). A missed
mutant argued equivalent is listed in proofs/mutation/equivalent.txt: the mutant's line exactly as
cargo-mutants names it, then its reason on the lines below, indented. The score of a scope is
(caught + timeouts) / (mutants − unviable − equivalent): a timeout is a detection (the mutant hangs),
an unviable mutant does not compile and proves nothing either way.
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "proofs", "mutation")
KINDS = ["caught", "missed", "timeout", "unviable"]


def read_lines(path):
    if not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        return [l.rstrip("\n") for l in f if l.strip()]


def read_run(path):
    """run.txt's keys (a key written again, as each resume and re-test appends its own, keeps
    its last value) and, under "all", every value of each key in order."""
    out, every = {}, {}
    for l in read_lines(path):
        k, _, v = l.partition(" ")
        out[k] = v
        every.setdefault(k, []).append(v)
    out["all"] = every
    return out


def equivalents():
    eq, cur = {}, None
    for l in read_lines(os.path.join(BASE, "equivalent.txt")):
        if l.startswith("#"):
            continue
        if l.startswith((" ", "\t")):
            if cur is None:
                sys.exit("equivalent.txt: a reason before any mutant")
            eq[cur] = (eq[cur] + " " + l.strip()).strip()
        else:
            cur = l.strip()
            eq[cur] = ""
    for m, why in eq.items():
        if not why:
            sys.exit(f"equivalent.txt: `{m}` has no reason")
    return eq


def floors():
    out = {}
    for l in read_lines(os.path.join(BASE, "floors.txt")):
        if l.startswith("#"):
            continue
        s, f = l.split()[:2]
        out[s] = float(f)
    return out


def scope_order():
    """The scopes in scripts/mutants.sh's order."""
    text = open(os.path.join(ROOT, "scripts", "mutants.sh"), encoding="utf-8").read()
    block = text.split("SCOPES=$(cat <<'EOF'\n", 1)[1].split("\nEOF", 1)[0]
    return [(l.split("|")[0], l.split("|")[1]) for l in block.splitlines() if l.strip()]


def line_starts_in_code(text):
    """For each line of the Rust source `text`, whether it starts outside any string literal
    (plain, byte, C or raw) and block comment (nested), by a small lexer; char literals are skipped
    so that a '"' does not open a string, and a lifetime's quote is left alone."""
    out, i, n = [], 0, len(text)
    state, depth, hashes = "code", 0, 0
    at_line_start = True
    while i < n:
        if at_line_start:
            out.append(state == "code")
            at_line_start = False
        c = text[i]
        if c == "\n":
            at_line_start = True
            i += 1
            continue
        if state == "code":
            if text.startswith("//", i):
                j = text.find("\n", i)
                i = n if j < 0 else j
            elif text.startswith("/*", i):
                state, depth, i = "block", 1, i + 2
            elif c == '"':
                state, i = "str", i + 1
            elif c == "r" and re.match(r'r#*"', text[i:]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_") or text[i - 1] in "bc"):
                m = re.match(r'r(#*)"', text[i:])
                state, hashes, i = "raw", len(m.group(1)), i + len(m.group(0))
            elif c == "'":
                if text.startswith("\\", i + 1):
                    j = text.find("'", i + 3)
                    i = n if j < 0 else j + 1
                elif i + 2 < n and text[i + 2] == "'" and text[i + 1] != "\n":
                    i += 3
                else:
                    i += 1  # a lifetime or a label
            else:
                i += 1
        elif state == "block":
            if text.startswith("/*", i):
                depth, i = depth + 1, i + 2
            elif text.startswith("*/", i):
                depth, i = depth - 1, i + 2
                if depth == 0:
                    state = "code"
            else:
                i += 1
        elif state == "str":
            if c == "\\":
                i += 2 if i + 1 < n and text[i + 1] != "\n" else 1
            elif c == '"':
                state, i = "code", i + 1
            else:
                i += 1
        else:  # raw string
            if c == '"' and text.startswith("#" * hashes, i + 1):
                state, i = "code", i + 1 + hashes
            else:
                i += 1
    return out


def doc_kind(line):
    """`///` or `//!` for a doc comment line (stripped), "" for a plain one (`////` is plain)."""
    if line.startswith("///") and not line.startswith("////"):
        return "///"
    return "//!" if line.startswith("//!") else ""


def code_changed(commit, files, root=ROOT):
    """Whether the files' code differs from the commit's: True, False, or None when git fails.
    A change of whole comment lines, line for line (the same number of lines, and each line that
    differs a `//` line on both sides that starts outside any string literal and block comment:
    `line_starts_in_code`), is not a change of code: it changes no mutant, nor any mutant's name
    (its line and column), so the results recorded at the commit still hold. Doc comments
    (`///`, `//!`) count as comments only in a file that does not mention clap, whose derives
    read them as help text."""
    for f in files:
        old = subprocess.run(["git", "show", f"{commit}:{f}"], cwd=root, capture_output=True)
        if old.returncode != 0:
            ok = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{commit}^{{commit}}"], cwd=root, capture_output=True)
            if ok.returncode != 0:
                return None
            if os.path.exists(os.path.join(root, f)):
                return True  # a file added since
            continue  # absent then and now
        path = os.path.join(root, f)
        if not os.path.exists(path):
            return True  # a file deleted since
        with open(path, "rb") as fh:
            new_b = fh.read()
        if new_b == old.stdout:
            continue
        try:
            a, b = old.stdout.decode("utf-8"), new_b.decode("utf-8")
        except UnicodeDecodeError:
            return True
        la, lb = a.split("\n"), b.split("\n")
        if len(la) != len(lb):
            return True
        ca, cb = line_starts_in_code(a), line_starts_in_code(b)
        docs_read = "clap" in a or "clap" in b
        for k, (x, y) in enumerate(zip(la, lb)):
            if x == y:
                continue
            xs, ys = x.lstrip(), y.lstrip()
            if not (k < len(ca) and k < len(cb) and ca[k] and cb[k]):
                return True
            if not (xs.startswith("//") and ys.startswith("//")):
                return True
            # a plain comment made a doc comment (or the reverse) is an attribute added (removed)
            if doc_kind(xs) != doc_kind(ys):
                return True
            if docs_read and doc_kind(xs):
                return True
    return False


def stale(commit, files):
    """Whether the scope's files changed (their code: `code_changed`) since the commit its
    results were recorded at."""
    if not commit:
        return None
    return code_changed(commit, files.split())


def scope_results(scope):
    d = os.path.join(BASE, scope)
    if not os.path.isdir(d):
        return None
    parts = [d] if os.path.exists(os.path.join(d, "run.txt")) else []
    parts += sorted(
        os.path.join(d, s) for s in os.listdir(d) if s.startswith("shard-")
    )
    if not parts:
        return None
    res = {k: [] for k in KINDS}
    runs = []
    for p in parts:
        for k in KINDS:
            res[k] += read_lines(os.path.join(p, f"{k}.txt"))
        runs.append(read_run(os.path.join(p, "run.txt")))
    shards = [r.get("shard", "all") for r in runs]
    complete = "all" in shards
    if "partial" in shards:
        # a run stopped before its end (scripts/mutants.sh record-partial): what it tested
        complete = False
    elif not complete and shards:
        n = int(shards[0].split("/")[1])
        complete = sorted(int(s.split("/")[0]) for s in shards) == list(range(1, n + 1))
        # cargo-mutants numbers shards from 0
        complete = complete or sorted(int(s.split("/")[0]) for s in shards) == list(range(n))
    res["runs"] = runs
    res["complete"] = complete
    planned = [int(r["planned"]) for r in runs if r.get("planned")]
    res["planned"] = planned[0] if len(planned) == 1 and len(runs) == 1 else None
    return res


def table():
    eq = equivalents()
    fl = floors()
    rows, open_survivors, used_eq = [], [], set()
    tot = dict(mutants=0, caught=0, timeout=0, missed=0, unviable=0, eq=0)
    for scope, files in scope_order():
        r = scope_results(scope)
        if r is None:
            rows.append(dict(scope=scope, files=files, run=False, floor=fl.get(scope)))
            continue
        missed_eq = [m for m in r["missed"] if m in eq]
        used_eq.update(missed_eq)
        n = sum(len(r[k]) for k in KINDS)
        viable = n - len(r["unviable"])
        detected = len(r["caught"]) + len(r["timeout"])
        raw = detected / viable if viable else None
        denom = viable - len(missed_eq)
        score = detected / denom if denom else None
        commits = sorted({x.get("commit", "") for x in r["runs"]})
        reruns = sorted({c for x in r["runs"] for c in x["all"].get("rerun_commit", [])})
        resumes = sorted({c for x in r["runs"] for c in x["all"].get("resume_commit", [])})
        # a resumed run's time is its first part's and every resume's (re-tests are not counted)
        secs = sum(float(x.get("seconds", 0)) + sum(float(v) for v in x["all"].get("resume_seconds", []))
                   for x in r["runs"])
        st = [stale(c, files) for c in commits]
        rows.append(
            dict(
                scope=scope,
                files=files,
                run=True,
                complete=r["complete"],
                planned=r["planned"],
                mutants=n,
                caught=len(r["caught"]),
                timeout=len(r["timeout"]),
                missed=len(r["missed"]),
                unviable=len(r["unviable"]),
                eq=len(missed_eq),
                raw=raw,
                score=score,
                floor=fl.get(scope),
                commits=commits,
                reruns=reruns,
                resumes=resumes,
                # a commit git cannot read (a shallow clone) counts as stale, as in mutants.sh
                stale=any(s is not False for s in st),
                per_mutant=secs / n if n else None,
                filter=r["runs"][0].get("filter", ""),
            )
        )
        for k in ["mutants", "caught", "timeout", "missed", "unviable"]:
            tot[k] += rows[-1][k]
        tot["eq"] += len(missed_eq)
        open_survivors += [(scope, m) for m in r["missed"] if m not in eq]
    return rows, tot, open_survivors, [m for m in eq if m not in used_eq]


def pct(x):
    return "—" if x is None else f"{100 * x:.1f} %"


def render(rows, tot, survivors, unused):
    out = []
    out.append(
        "| scope | files | mutants | caught | timeouts | missed | equivalent | unviable | "
        "score (raw) | score | floor | s/mutant | recorded at |"
    )
    out.append("|" + "---|" * 13)
    for r in rows:
        if not r["run"]:
            out.append(
                f"| {r['scope']} | {r['files']} | not run | | | | | | | | "
                f"{'' if r['floor'] is None else str(r['floor']) + ' %'} | | |"
            )
            continue
        total = r.get("planned")
        note = "" if r["complete"] else (
            f" of {total} (a partial run)" if total else " (some shards)")
        st = " **files changed since**" if r["stale"] else ""
        out.append(
            f"| {r['scope']} | {r['files']} | {r['mutants']}{note} | {r['caught']} | "
            f"{r['timeout']} | {r['missed']} | {r['eq']} | {r['unviable']} | {pct(r['raw'])} | "
            f"{pct(r['score'])} | {'' if r['floor'] is None else str(r['floor']) + ' %'} | "
            f"{r['per_mutant']:.0f} | {', '.join(c[:10] for c in r['commits'])}"
            + (f" (resumed at {', '.join(c[:10] for c in r['resumes'])})" if r["resumes"] else "")
            + (f" (survivors re-tested at {', '.join(c[:10] for c in r['reruns'])})" if r["reruns"] else "")
            + f"{st} |"
        )
    viable = tot["mutants"] - tot["unviable"]
    det = tot["caught"] + tot["timeout"]
    s_raw = det / viable if viable else None
    s = det / (viable - tot["eq"]) if viable - tot["eq"] else None
    ran = [r["scope"] + ("" if r["complete"] else " (incomplete)") for r in rows if r["run"]]
    notrun = [r["scope"] for r in rows if not r["run"]]
    out.append("")
    out.append(
        f"Over the scopes run ({', '.join(ran) or 'none'}): {tot['mutants']} mutants, "
        f"{det} detected ({tot['caught']} caught, {tot['timeout']} timeouts), {tot['missed']} "
        f"missed of which {tot['eq']} argued equivalent below, {tot['unviable']} unviable: "
        f"score {pct(s_raw)} raw, {pct(s)} of the non-equivalent mutants."
        + (f" Not run yet: {', '.join(notrun)}." if notrun else "")
    )
    out.append("")
    if survivors:
        out.append("Survivors not yet killed nor argued equivalent:")
        out.append("")
        for sc, m in survivors:
            out.append(f"- `{m}` ({sc})")
    else:
        out.append(
            "Every missed mutant of the scopes run is argued equivalent in proofs/mutation/equivalent.txt."
        )
    if unused:
        out.append("")
        out.append(
            "Equivalence arguments in equivalent.txt that match no recorded survivor (the code or "
            "the run moved): " + "; ".join(f"`{m}`" for m in unused)
        )
    return "\n".join(out), s_raw, s, ran, notrun


def replace_between(path, begin, end, text):
    s = open(path, encoding="utf-8").read()
    if begin not in s or end not in s:
        sys.exit(f"{path}: markers {begin} … {end} missing")
    a, rest = s.split(begin, 1)
    _, b = rest.split(end, 1)
    new = a + begin + "\n" + text + "\n" + end + b
    if new != s:
        open(path, "w", encoding="utf-8").write(new)


def main():
    if sys.argv[1:2] == ["--same-code"]:
        # scripts/mutants.sh's check that a scope's files are as at its recorded run
        if len(sys.argv) < 4:
            sys.exit("usage: mutation_report.py --same-code COMMIT FILE...")
        changed = code_changed(sys.argv[2], sys.argv[3:])
        if changed is None:
            sys.exit(f"git could not read commit {sys.argv[2]} or the files at it")
        sys.exit(1 if changed else 0)
    rows, tot, survivors, unused = table()
    text, s_raw, s, ran, notrun = render(rows, tot, survivors, unused)
    if "--check" in sys.argv:
        # the scopes to gate: those named after --check, or every scope; a scope without results
        # fails the gate (there is no score to hold against its floor)
        want = sys.argv[sys.argv.index("--check") + 1 :] or [r["scope"] for r in rows]
        unknown = [w for w in want if w not in [r["scope"] for r in rows]]
        if unknown:
            sys.exit(f"unknown scope(s) {', '.join(unknown)}")
        bad = 0
        for r in rows:
            if r["scope"] not in want:
                continue
            if not r["run"]:
                print(f"{r['scope']}: not run: no score to hold against its floor: FAILS THE GATE")
                bad += 1
                continue
            fl = r["floor"]
            # an incomplete run (some shards, or stopped before its end) has no scope score yet
            ok = r["complete"] and (fl is None or (r["score"] is not None and 100 * r["score"] >= fl))
            print(
                f"{r['scope']}: score {pct(r['score'])} (raw {pct(r['raw'])}), floor "
                f"{'none' if fl is None else str(fl) + ' %'}{'' if r['complete'] else ', an incomplete run'}"
                f"{', files changed since the run' if r['stale'] else ''}: "
                f"{'ok' if ok else ('UNDER THE FLOOR' if r['complete'] else 'INCOMPLETE: FAILS THE GATE')}"
            )
            bad += not ok
        sys.exit(1 if bad else 0)
    replace_between(
        os.path.join(ROOT, "proofs", "mutation.md"),
        "<!-- generated by scripts/mutation_report.py: begin -->",
        "<!-- generated by scripts/mutation_report.py: end -->",
        text,
    )
    line = (
        f"Mutation score (proofs/mutation.md, `scripts/mutants.sh`): {pct(s)} of the "
        f"non-equivalent mutants ({pct(s_raw)} raw) over the scopes run"
        f" ({', '.join(ran) or 'none'})"
        + (f"; not run yet: {', '.join(notrun)}." if notrun else ".")
    )
    replace_between(
        os.path.join(ROOT, "README.md"),
        "<!-- mutation score: begin -->",
        "<!-- mutation score: end -->",
        line,
    )
    print(text)


if __name__ == "__main__":
    main()
