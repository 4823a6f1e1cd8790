#!/usr/bin/env bash
# Mutation testing of the numerical core (cargo mutants; .cargo/mutants.toml; proofs/mutation.md).
#
#   scripts/mutants.sh run SCOPE [--shard K/N]   run one scope (or one shard of it); its results
#                                                are kept in proofs/mutation/SCOPE/ (per shard);
#                                                stopped by an interrupt, an unsharded run keeps
#                                                the mutants it finished, marked partial
#   scripts/mutants.sh rerun SCOPE               re-test the scope's recorded survivors (missed and
#                                                unviable, less those argued equivalent) and its
#                                                timeouts (a loaded machine can time a test out) with the
#                                                current tests, the scope's files
#                                                unchanged since its run; the records are updated
#                                                and run.txt notes the re-test's commit
#   scripts/mutants.sh resume SCOPE              test the mutants a partial run did not reach (the
#                                                scope's files unchanged since its run) and fold
#                                                them into its records: complete once all are in;
#                                                a resume or rerun stopped by an interrupt keeps the
#                                                mutants it finished (the next resume goes on)
#   scripts/mutants.sh record-partial SCOPE [C]  record what a stopped `run SCOPE` tested (its
#                                                mutants.out-SCOPE, run at commit C, default HEAD;
#                                                the files must be unchanged), marked partial: the report
#                                                shows it and the gate fails it until a full run
#   scripts/mutants.sh report                    regenerate the tables of proofs/mutation.md
#   scripts/mutants.sh check [SCOPE...]          the gate: exit 1 when a scope's score is under its
#                                                floor (proofs/mutation/floors.txt) or it has no run
#   scripts/mutants.sh list                      the scopes, their files and test filters
#   scripts/mutants.sh diff [BASE]               cargo mutants --in-diff on the change since BASE
#                                                (default origin/main or main), whole suite
#
# Each scope runs only the test modules that exercise it (a nextest filter over the one test
# binary tests/suite), stopped at its first failure (NEXTEST_STOP), under the `mutants` profile
# (dependencies at opt-level 3, the crate at opt-level 1, or 0 for the scopes in OPT0_SCOPES,
# incremental), after a verified baseline;
# a mutant's tests time out at 3× the baseline's. run, rerun and resume refuse a tree with
# uncommitted changes to the code (require_committed), since the records name the commit. Needs cargo-mutants and cargo-nextest, one
# with `--max-fail N:immediate` (`cargo install cargo-mutants cargo-nextest`; 0.9.143 here).
set -euo pipefail
cd "$(dirname "$0")/.."
export PROPTEST_RNG_SEED=20261214
# nextest's `mutants` profile (.config/nextest.toml): the slowest tests run last
export NEXTEST_PROFILE=mutants

# scope | files | test modules (regex alternatives over the test names' first component)
# A scope's modules are the ones that test its files directly: each test process rebuilds its
# shared contexts under nextest, so a wide filter (supremum's once included theorem2 and verdicts:
# a 256 s baseline) multiplies the cost of every mutant. metrics' once included teeth (six tests
# of about 20 s each, a 189 s baseline); they call none of its functions but sup_of and
# sup_distance, which metrics' own tests check, so they were dropped (a resumed or re-tested run
# records the filter it used in run.txt).
SCOPES=$(cat <<'EOF'
simplex|src/simplex.rs|simplex|projected_tables|supremum
supremum|src/supremum.rs|supremum
bellman|src/bellman.rs|bellman|projected_tables|reference|cyber|solvers_agree
exact|src/exact/mod.rs src/exact/vi.rs src/exact/pi.rs src/exact/lp.rs src/exact/solve.rs src/exact/robust.rs|exact|solvers_agree|solve_checks|projected_tables|cyber|statuses|robust|robust_theorem2|cli
reference|src/exact/reference.rs|reference|verdicts|learners|theorem2|robust_theorem2
ergodic|src/exact/ergodic.rs src/exact/ergodic_newton.rs|ergodic|ergodic_newton|swarm|particles
metrics|src/metrics.rs|metrics|solvers_agree|ergodic
theory|src/theory/mod.rs src/theory/constants.rs src/theory/audit.rs src/theory/checks.rs|theory|constants|audit|checks|theorem2|teeth|corollary3|verdicts|robust_theorem2
mfq|src/learn/mfq.rs|mfq|learners
nn|src/learn/nn.rs src/learn/kernels.rs|nn|kernels|ddpg
formula|src/model/formula/mod.rs src/model/formula/interval.rs|formula|interval|declared|cli_models
declared|src/model/declared/checks.rs src/model/declared/lipschitz.rs src/model/declared/compile.rs|declared|cli_models
model|src/model/mod.rs|model_core|model_contract
EOF
)

# same_code COMMIT FILE...: whether the files' code is the commit's; a change of whole comment
# lines, line for line, changes no mutant nor its name, and so keeps a scope's records
# (mutation_report.py's code_changed)
same_code() { python3 scripts/mutation_report.py --same-code "$@"; }

# The CPU a run tests on, for run.txt: the outcome of a mutant in an instruction set's kernel
# depends on it (src/learn/kernels.rs's AVX-512 code runs only on a CPU with AVX-512F: on one
# without, its mutants are missed whatever the tests, and a re-test on one with it can catch
# them). No /proc/cpuinfo (not Linux) gives "unknown".
cpu_line() {
  local model fam mod flags
  model=$(awk -F': ' '/^model name/{print $2; exit}' /proc/cpuinfo 2>/dev/null || true)
  fam=$(awk -F': ' '/^cpu family/{print $2; exit}' /proc/cpuinfo 2>/dev/null || true)
  mod=$(awk -F': ' '/^model[[:space:]]*:/{print $2; exit}' /proc/cpuinfo 2>/dev/null || true)
  flags=$(awk -F': ' '/^flags/{print $2; exit}' /proc/cpuinfo 2>/dev/null | tr ' ' '\n' | grep -xE 'avx2|fma|avx512f' | sort | paste -sd' ' - || true)
  if [ ! -r /proc/cpuinfo ]; then echo "unknown (no /proc/cpuinfo)"; return; fi
  echo "${model:-unknown} (family ${fam:-?} model ${mod:-?}): ${flags:-no avx2, fma or avx512f}"
}
export MUTANTS_CPU
MUTANTS_CPU=$(cpu_line)

# The crate's opt-level in a scope's run (CARGO_PROFILE_MUTANTS_OPT_LEVEL; the dependencies stay
# at 3): 0 for the scopes whose tests are light, where a one-line change rebuilds in about 8 s
# against 25-70 s at opt-level 1 and the tests take a few seconds more; 1 (the profile's) for the
# others, whose tests run about 10x slower at 0 (proofs/mutation.md, "Cost per mutant"). run.txt
# records the level of each run, re-test and resume.
OPT0_SCOPES="simplex formula declared model"
opt_level() { case " $OPT0_SCOPES " in *" $1 "*) echo 0 ;; *) echo 1 ;; esac; }

# link_failure_check OUT: fails when a build in the run (the baseline's or a mutant's) failed at the
# link rather than at the compile. rustc's incremental cache can hand the linker objects whose
# symbols are gone (rust-lld's "undefined hidden symbol"; stop 42 met it once, on a baseline):
# such a mutant would be listed as unviable, leaving the score's denominator without a mutant
# that compiles, so nothing of the run is recorded (the script exits 5, a code of its own: 1 is
# the gate's and an interrupt's, 4 cargo mutants' failed baseline). A mutant that does not compile
# fails in rustc (error[E...]), before any link.
link_failure_check() {
  local hits
  hits=$(grep -l -E 'undefined hidden symbol|undefined symbol: |ld returned 1 exit status|error: linking with `' "$1"/mutants.out/log/*.log 2>/dev/null || true)
  if [ -n "$hits" ]; then
    echo "a build in $1 failed at the link, not in rustc ($(echo "$hits" | wc -l) logs, the first $(echo "$hits" | head -1)): a stale incremental cache; remove target/mutants/incremental and run again (if that is not enough, cargo clean -p mfrl --profile mutants) (the mutants' outcomes are in $1/mutants.out; the ones whose logs are not named here can be kept by hand). Records not changed" >&2
    return 5
  fi
}

# The first failing test ends a mutant's tests at once: nextest's fail-fast otherwise waits for
# the tests still running (the exact scope's cli tests take 12-35 s each), so a mutant caught by
# a 0.2 s test cost the slowest test in flight. Killing those tests changes no outcome: a caught
# mutant is caught by the failure already seen, and a survivor or the baseline has no failure.
NEXTEST_STOP="--max-fail 1:immediate"

# fresh_crate_build: the crate's artifacts of the mutants profile are removed before a run
# (cargo clean -p mfrl --profile mutants: the crate's, not its dependencies'), so that its
# baseline builds the crate from scratch. A baseline failed at the link (rust-lld's "undefined
# hidden symbol", link_failure_check) once in stop 42 and twice in stop 43: after two runs shared
# a tree (removing target/mutants/incremental alone did not cure that one), and after a run
# stopped by an interrupt (SIGINT at 01:17 UTC; the next baseline failed at 01:37), with nothing
# else running. It costs the baseline a build of the crate (137 s in stop 43's resume), once a run.
fresh_crate_build() {
  cargo clean -q -p mfrl --profile mutants
}

# require_committed: a run's records name the commit it tested (git rev-parse HEAD), so what it
# builds must be that commit: uncommitted or untracked changes to the crate's code, tests, the
# configs and models that the code includes or the tests read, or the build settings are refused
# (exit 2) before anything runs. Left out: proptest's regression files (tests/suite/*.proptest-
# regressions, and the older tests/proptest-regressions/), which a failing property test writes (a
# mutant's, during a run) and which only add cases to try first; and README.md and proofs/, which
# some tests read but which the run itself rewrites (the records and the score's line).
require_committed() {
  local dirty
  dirty=$(git status --porcelain --untracked-files=normal -- src tests paper_checks benches \
    examples python/src configs models Cargo.toml Cargo.lock build.rs .cargo .config \
    ':(exclude)tests/proptest-regressions' ':(exclude,glob)**/*.proptest-regressions' \
    2>/dev/null || echo "?? (git status failed)")
  if [ -n "$dirty" ]; then
    echo "uncommitted changes (the records would name commit $(git rev-parse --short HEAD), which is not what would be tested); commit or restore them first:" >&2
    echo "$dirty" | head -5 >&2
    exit 2
  fi
}

scope_line() { echo "$SCOPES" | grep "^$1|" || { echo "unknown scope '$1'; scopes: $(echo "$SCOPES" | cut -d'|' -f1 | tr '\n' ' ')" >&2; exit 2; }; }

# merge_records DEST OUT SECS LABEL FILTER COMMIT: fold the outcomes of a re-test or a resumed run (OUT, a
# mutants.out folder) into the scope's records (DEST): each mutant it tested takes its new outcome,
# the others keep theirs; run.txt notes LABEL's commit (COMMIT, the one tested), test filter, count, time and date. With LABEL = resume,
# a partial run whose records now hold every planned mutant becomes a complete one (shard all).
merge_records() {
  python3 - "$1" "$2" "$6" "$3" "$4" "$5" <<'PY'
import sys, os, time
dest, out, commit, secs, label, filt = sys.argv[1:7]
kinds = ["caught", "missed", "timeout", "unviable"]
read = lambda p: [l.rstrip("\n") for l in open(p)] if os.path.exists(p) else []
rec = {k: [l for l in read(os.path.join(dest, k + ".txt")) if l.strip()] for k in kinds}
new = {k: [l for l in read(os.path.join(out, k + ".txt")) if l.strip()] for k in kinds}
tested = {m for k in kinds for m in new[k]}
for k in kinds:
    rec[k] = sorted({m for m in rec[k] if m not in tested} | set(new[k]))
    with open(os.path.join(dest, k + ".txt"), "w") as f:
        f.writelines(m + "\n" for m in rec[k])
run = os.path.join(dest, "run.txt")
lines = read(run)
total = sum(len(rec[k]) for k in kinds)
planned = [int(l.split()[1]) for l in lines if l.startswith("planned ")]
if label == "resume" and planned and total >= planned[0]:
    lines = [("shard all" if l.startswith("shard ") else f"mutants {total}" if l.startswith("mutants ") else l)
             for l in lines]
    lines.append(f"completed_by_resume {planned[0]} of {planned[0]}")
elif label == "resume":
    lines = [f"mutants {total}" if l.startswith("mutants ") else l for l in lines]
lines += [f"{label}_commit {commit}", f"{label}_filter {filt}", f"{label}_mutants {len(tested)}",
          f"{label}_seconds {secs}",
          f"{label}_opt_level {os.environ.get('CARGO_PROFILE_MUTANTS_OPT_LEVEL', '1')}",
          f"{label}_cpu {os.environ.get('MUTANTS_CPU', 'unknown')}",
          f"{label}_date {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}"]
with open(run, "w") as f:
    f.writelines(l + "\n" for l in lines)
print(f"{label}: tested {len(tested)} mutants: " + ", ".join(f"{len(new[k])} {k}" for k in kinds)
      + f"; the scope's records hold {total}" + (f" of {planned[0]} planned" if planned else ""))
PY
}

# record DEST OUT COMMIT FILES FILTER SHARD SECS PLANNED: a run's outcomes (OUT, a mutants.out-*
# folder) become the scope's records (DEST: the four lists, sorted, and run.txt; PLANNED, the
# scope's mutant count, only for a partial run).
record() {
  local dest=$1 out=$2 commit=$3 files=$4 filter=$5 shard=$6 secs=$7 planned=$8 k total
  mkdir -p "$dest"
  for k in caught missed timeout unviable; do
    sort "$out/mutants.out/$k.txt" > "$dest/$k.txt" 2>/dev/null || : > "$dest/$k.txt"
  done
  total=$(cat "$dest"/{caught,missed,timeout,unviable}.txt | wc -l)
  {
    echo "commit $commit"
    echo "files $files"
    echo "filter $filter"
    echo "shard $shard"
    [ -n "$planned" ] && echo "planned $planned"
    echo "mutants $total"
    echo "seconds $secs"
    echo "seconds_per_mutant $(awk "BEGIN{printf \"%.1f\", $secs/($total>0?$total:1)}")"
    echo "cores $(nproc)"
    echo "opt_level ${CARGO_PROFILE_MUTANTS_OPT_LEVEL:-1}"
    echo "cpu $MUTANTS_CPU"
    echo "date $(date -u +%FT%TZ)"
  } > "$dest/run.txt"
}

# retest SCOPE LABEL: test the scope's mutants named on standard input (one a line), with its
# test filter, the scope's files unchanged since its recorded run, and fold the outcomes into its
# records (merge_records; LABEL is rerun or resume), then the report and the gate.
retest() {
  local scope=$1 label=$2 line files mods filter dest rec out start rc
  line=$(scope_line "$scope")
  files=$(echo "$line" | cut -d'|' -f2)
  mods=$(echo "$line" | cut -d'|' -f3- )
  filter="test(/^(${mods})::/) - test(=learners::example_binary_runs_subcommands_for_its_learner)"
  dest="proofs/mutation/$scope"
  require_committed
  rec=$(awk '$1=="commit"{print $2}' "$dest/run.txt")
  if ! same_code "$rec" $files; then
    echo "the files of $scope changed since its run at $rec: run the scope again" >&2; exit 2
  fi
  local fargs=() rargs=() f m
  for f in $files; do fargs+=(--file "$f"); done
  while IFS= read -r m; do
    [ -n "$m" ] && rargs+=(-F "^$(python3 -c 'import re,sys; print(re.escape(sys.argv[1]))' "$m")\$")
  done
  if [ ${#rargs[@]} -eq 0 ]; then echo "$scope: no mutants to $label"; exit 0; fi
  echo "$label $scope: $(( ${#rargs[@]} / 2 )) mutants"
  out="mutants.out-$scope-$label"
  start=$(date +%s)
  local commit
  commit=$(git rev-parse HEAD)   # the tests' commit, whatever is committed while it runs
  rm -rf "$out"   # an earlier re-test's lists are not this one's (see `run`)
  export CARGO_PROFILE_MUTANTS_OPT_LEVEL
  CARGO_PROFILE_MUTANTS_OPT_LEVEL=$(opt_level "$scope")
  set +e
  trap ':' INT TERM HUP   # stop cargo mutants, not this script (see `run`)
  fresh_crate_build
  cargo mutants --in-place --test-tool nextest --profile mutants --baseline run \
    "${fargs[@]}" "${rargs[@]}" --output "$out" -C --test=suite -- -E "$filter" $NEXTEST_STOP </dev/null
  rc=$?
  trap - INT TERM HUP
  set -e
  local done_n
  done_n=$(cat "$out"/mutants.out/{caught,missed,timeout,unviable}.txt 2>/dev/null | wc -l || true)
  link_failure_check "$out" || exit 5
  # exit 4: the baseline failed; exit 1 with nothing tested: a usage error (an interrupt also
  # exits 1, after the mutants it finished, which are kept below)
  if [ $rc -eq 4 ] || { [ $rc -ne 0 ] && [ $rc -ne 2 ] && [ $rc -ne 3 ] && [ "$done_n" -eq 0 ]; }; then
    echo "cargo mutants failed (exit $rc: usage, or the baseline failed): records not changed" >&2; exit $rc
  fi
  if [ $rc -ne 0 ] && [ $rc -ne 2 ] && [ $rc -ne 3 ]; then
    # stopped before its end (an interrupt: cargo mutants lists a mutant only once its outcome
    # is final): keep the outcomes it has, so that nothing tested is lost and `resume` goes on
    if ! same_code "$rec" $files; then
      echo "cargo mutants stopped (exit $rc) and the files of $scope differ from $rec (a mutant left in place? git diff): records not changed; the lists are in $out" >&2
      exit $rc
    fi
    echo "cargo mutants stopped (exit $rc): keeping the $done_n mutants it finished" >&2
    merge_records "$dest" "$out/mutants.out" "$(( $(date +%s) - start ))" "$label" "$filter" "$commit"
    python3 scripts/mutation_report.py
    exit $rc
  fi
  merge_records "$dest" "$out/mutants.out" "$(( $(date +%s) - start ))" "$label" "$filter" "$commit"
  python3 scripts/mutation_report.py
  python3 scripts/mutation_report.py --check "$scope"
}

# One mutating run a tree: run, rerun, resume and diff mutate the sources in place
# (--in-place), so a second one started in the same tree while the first runs would test the
# first's mutants with its own, and their builds would share one target folder (stop 43 did this
# once by mistake: the baseline of the next run then failed at the link, and removing
# target/mutants/incremental was not enough; `cargo clean -p mfrl --profile mutants` was).
# The lock is a file in the tree's git folder (each worktree has its own), held by file
# descriptor 9 until this script and cargo mutants, which inherits it, have ended.
lock_tree() {
  local lock
  if ! command -v flock >/dev/null; then
    echo "warning: no flock (util-linux) here, so one run a tree is not enforced" >&2; return 0
  fi
  lock="$(git rev-parse --absolute-git-dir)/mfrl-mutants.lock"
  exec 9>"$lock"
  if ! flock -n 9; then
    echo "another scripts/mutants.sh run is under way in this tree (it holds $lock): wait for it, or stop it (pkill -INT -f 'cargo-mutants mutants' stops every cargo mutants run on this machine; pgrep -a cargo-mutants and /proc/PID/cwd tell which is this tree's)" >&2
    exit 2
  fi
}

# The tools, checked before anything is listed: without cargo mutants, `--list` prints nothing
# (its error went to /dev/null), and `resume` once answered "no mutants to resume" on a fresh
# machine for a scope with 188 left
need_tools() {
  local t
  for t in cargo-mutants cargo-nextest; do
    if ! command -v "$t" >/dev/null; then
      echo "$t is not installed here: cargo install --locked $t (see the header)" >&2; exit 2
    fi
  done
}

cmd=${1:-}
case $cmd in
  run|rerun|resume|record-partial|diff|list) need_tools ;;
esac
case $cmd in
  run|rerun|resume|record-partial|diff) lock_tree ;;
esac
case $cmd in
  list)
    echo "$SCOPES" | while IFS='|' read -r s files rest; do
      n=$(cargo mutants --list $(for f in $files; do printf -- '--file %s ' "$f"; done) 2>/dev/null | wc -l)
      printf '%-10s %5d mutants  %s\n  tests: %s\n' "$s" "$n" "$files" "$rest"
    done ;;
  run)
    scope=${2:?scope}; shift 2
    shard=""; if [ "${1:-}" = "--shard" ]; then shard=${2:?K/N}; shift 2; fi
    require_committed
    line=$(scope_line "$scope")
    files=$(echo "$line" | cut -d'|' -f2)
    mods=$(echo "$line" | cut -d'|' -f3- )
    # the example binary's test needs `cargo test`'s build of the examples, which this run skips
    filter="test(/^(${mods})::/) - test(=learners::example_binary_runs_subcommands_for_its_learner)"
    dest="proofs/mutation/$scope"; [ -n "$shard" ] && dest="$dest/shard-${shard/\//-of-}"
    out="mutants.out-$scope${shard:+-${shard/\//-of-}}"
    fargs=(); for f in $files; do fargs+=(--file "$f"); done
    sargs=(); [ -n "$shard" ] && sargs=(--shard "$shard")
    start=$(date +%s)
    commit=$(git rev-parse HEAD)   # the commit tested, whatever is committed while it runs
    # an earlier run's lists are not this run's (cargo mutants moves them aside only once it has
    # started, so a run that fails before would leave them to be recorded below)
    rm -rf "$out"
    export CARGO_PROFILE_MUTANTS_OPT_LEVEL
    CARGO_PROFILE_MUTANTS_OPT_LEVEL=$(opt_level "$scope")
    set +e
    # SIGINT, SIGTERM or SIGHUP stop cargo mutants (which lists the mutants it finished) and not
    # this script, which then records them
    trap ':' INT TERM HUP
    # the test binary goes to the build and the test phase (-C), so that a mutant rebuilds the
    # crate, the one test binary and the `mfrl` binary it runs, and nothing else (not the library's
    # unit-test harness, a second full build of the crate: the few unit tests of these files are
    # not run here); the filter goes to the test phase
    fresh_crate_build
    cargo mutants --in-place --test-tool nextest --profile mutants --baseline run \
      "${fargs[@]}" "${sargs[@]}" --output "$out" -C --test=suite \
      -- -E "$filter" $NEXTEST_STOP
    rc=$?
    trap - INT TERM HUP
    set -e
    # cargo mutants: 0 all caught, 2 some missed, 3 some timed out, 4 the baseline failed; 1 a
    # usage error or an interrupt (after the mutants it finished: it lists a mutant only once its
    # outcome is final)
    done_n=$(cat "$out"/mutants.out/{caught,missed,timeout,unviable}.txt 2>/dev/null | wc -l || true)
    link_failure_check "$out" || exit 5
    if [ $rc -eq 4 ] || { [ $rc -ne 0 ] && [ $rc -ne 2 ] && [ $rc -ne 3 ] && [ "$done_n" -eq 0 ]; }; then
      echo "cargo mutants failed (exit $rc): results not recorded" >&2; exit $rc
    fi
    if [ $rc -ne 0 ] && [ $rc -ne 2 ] && [ $rc -ne 3 ]; then
      # stopped before its end: keep what it finished, marked partial (as record-partial does),
      # so that `resume` goes on from there; a shard's partial run is not kept (run it again)
      if [ -n "$shard" ]; then
        echo "cargo mutants stopped (exit $rc): a shard's partial run is not recorded" >&2; exit $rc
      fi
      # a mutant left in the source (cargo mutants killed before it restored the file) would make
      # the files not the run's: nothing is recorded then
      if ! same_code "$commit" $files; then
        echo "cargo mutants stopped (exit $rc) and the files of $scope differ from $commit (a mutant left in place? git diff): results not recorded; the lists are in $out" >&2
        exit $rc
      fi
      # a complete run on record is not replaced by a partial one
      if grep -qx 'shard all' "$dest/run.txt" 2>/dev/null; then
        echo "cargo mutants stopped (exit $rc): $dest holds a complete run, kept; this run's $done_n mutants are in $out" >&2
        exit $rc
      fi
      planned=$(cargo mutants --list "${fargs[@]}" 2>/dev/null | wc -l)
      record "$dest" "$out" "$commit" "$files" "$filter" partial \
        "$(( $(date +%s) - start ))" "$planned"
      echo "cargo mutants stopped (exit $rc): recorded the $done_n of $planned mutants it finished (partial) in $dest" >&2
      python3 scripts/mutation_report.py
      exit $rc
    fi
    record "$dest" "$out" "$commit" "$files" "$filter" "${shard:-all}" \
      "$(( $(date +%s) - start ))" ""
    echo "recorded in $dest"
    python3 scripts/mutation_report.py
    python3 scripts/mutation_report.py --check "$scope" ;;
  rerun)
    scope=${2:?scope}
    [ -f "proofs/mutation/$scope/run.txt" ] || { echo "no recorded run of $scope (a sharded run is re-run shard by shard)" >&2; exit 2; }
    cat "proofs/mutation/$scope/missed.txt" "proofs/mutation/$scope/unviable.txt" \
        "proofs/mutation/$scope/timeout.txt" |
      { grep -vxF -f <(grep -v '^[#[:space:]]' proofs/mutation/equivalent.txt) || true; } |
      retest "$scope" rerun ;;
  resume)
    scope=${2:?scope}
    dest="proofs/mutation/$scope"
    grep -qx 'shard partial' "$dest/run.txt" 2>/dev/null || { echo "$scope has no partial run to resume" >&2; exit 2; }
    fargs=(); for f in $(scope_line "$scope" | cut -d'|' -f2); do fargs+=(--file "$f"); done
    # a listing that fails (a file that does not parse) stops here instead of listing nothing
    all=$(cargo mutants --list "${fargs[@]}") || { echo "cargo mutants --list failed" >&2; exit 2; }
    printf '%s\n' "$all" |
      { grep -vxF -f <(cat "$dest"/{caught,missed,timeout,unviable}.txt) || true; } |
      retest "$scope" resume ;;
  record-partial)
    scope=${2:?scope}
    commit=$(git rev-parse "${3:-HEAD}")
    line=$(scope_line "$scope")
    files=$(echo "$line" | cut -d'|' -f2)
    mods=$(echo "$line" | cut -d'|' -f3- )
    if ! same_code "$commit" $files; then
      echo "the files of $scope changed since $commit: the run's mutants are not these files'" >&2; exit 2
    fi
    out="mutants.out-$scope"
    [ -f "$out/mutants.out/outcomes.json" ] || { echo "no run of $scope in $out" >&2; exit 2; }
    link_failure_check "$out" || exit 5
    dest="proofs/mutation/$scope"
    fargs=(); for f in $files; do fargs+=(--file "$f"); done
    planned=$(cargo mutants --list "${fargs[@]}" 2>/dev/null | wc -l)
    # from the list written at the start to the last outcome written
    secs=$(( $(stat -c %Y "$out/mutants.out/outcomes.json") - $(stat -c %Y "$out/mutants.out/mutants.json") ))
    # the level `run` uses for the scope (the stopped run's, unless the table changed since)
    CARGO_PROFILE_MUTANTS_OPT_LEVEL=$(opt_level "$scope")
    record "$dest" "$out" "$commit" "$files" \
      "test(/^(${mods})::/) - test(=learners::example_binary_runs_subcommands_for_its_learner)" \
      partial "$secs" "$planned"
    echo "recorded $(cat "$dest"/{caught,missed,timeout,unviable}.txt | wc -l) of $planned mutants of $scope (partial) in $dest"
    python3 scripts/mutation_report.py ;;
  report)
    python3 scripts/mutation_report.py ;;
  check)
    shift; python3 scripts/mutation_report.py --check "$@" ;;
  diff)
    base=${2:-$(git rev-parse --verify -q origin/main || echo main)}
    git diff "$base" > /tmp/mfrl-mutants.diff
    cargo mutants --in-place --test-tool nextest --profile mutants --in-diff /tmp/mfrl-mutants.diff \
      -C --test=suite -- $NEXTEST_STOP ;;
  *)
    sed -n '2,/^# Each/p' "$0" | sed '$d'; exit 2 ;;
esac
