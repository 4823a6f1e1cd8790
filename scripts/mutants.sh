#!/usr/bin/env bash
# Mutation testing of the numerical core (cargo mutants; .cargo/mutants.toml; proofs/mutation.md).
# Each scope runs only the tests that exercise it (not the whole suite):
#   scripts/mutants.sh [SCOPE...]      (default: every scope; results in mutants.out-SCOPE/)
# Needs `cargo install cargo-mutants`. Measured ≈ 40 s per mutant on 2 cores (301 mutants in the
# simplex scope alone): many hours for all scopes; proofs/mutation.md has the sampled runs.
set -euo pipefail
cd "$(dirname "$0")/.."
export PROPTEST_RNG_SEED=20261214
run() {
  local scope=$1; shift
  local files=(); local targets=()
  while [ "$1" != "--" ]; do files+=(--file "$1"); shift; done; shift
  # the test targets go to both the build and the test phase, so that a mutant rebuilds only them
  for t in "$@"; do targets+=("--cargo-arg=$t"); done
  cargo mutants --in-place --profile mutants --baseline skip --timeout 300 "${files[@]}" \
    "${targets[@]}" --output "mutants.out-$scope" || true
}
scopes=("${@:-simplex bellman exact metrics theory mfq nn}")
for s in ${scopes[@]}; do
  case $s in
    simplex) run simplex src/simplex.rs src/supremum.rs -- --lib --test=simplex --test=projected_tables ;;
    bellman) run bellman src/bellman.rs -- --lib --test=projected_tables --test=reference ;;
    exact)   run exact src/exact/mod.rs src/exact/vi.rs src/exact/pi.rs src/exact/lp.rs -- --test=solvers_agree --test=projected_tables ;;
    metrics) run metrics src/metrics.rs -- --test=solvers_agree --test=ergodic --test=teeth ;;
    theory)  run theory src/theory/constants.rs src/theory/audit.rs src/theory/checks.rs -- --test=theorem2 --test=teeth --test=constants --test=corollary3 ;;
    mfq)     run mfq src/learn/mfq.rs -- --test=mfq --test=learners ;;
    nn)      run nn src/learn/nn.rs -- --test=nn --test=ddpg ;;
  esac
done
