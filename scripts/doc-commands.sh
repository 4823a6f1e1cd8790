#!/usr/bin/env bash
# The documented commands too slow for `cargo test --release` (more than about 10 s): today all
# are commands that proofs/*.md gives as the way to reproduce a number (a README command listed
# here would say so beside it). tests/suite/docs_commands.rs runs every other command of the README's
# `sh` blocks and of proofs/*.md, and checks that each `mfrl` line below is one of those
# documents' commands (a document's `--out DIR` is `--out "$OUT/NAME"`
# here), that its flags are in the subcommand's `--help`, and that the line above it gives its
# measured wall time.
#
# Usage: scripts/doc-commands.sh [OUT]   (OUT defaults to out/doc-commands; every command's output
# goes to stdout, with its name and its time on stderr). About 75 minutes in all on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/doc-commands}
mkdir -p "$OUT"
cargo build --release
mfrl() {
    echo "== mfrl $*" >&2
    local start=$SECONDS
    target/release/mfrl "$@"
    echo "== $((SECONDS - start)) s" >&2
}

# measured 3 min 0 s on 2 cores (proofs/population.md P3, the bias's rate under the reference's control)
mfrl population --model cyber --agents 64,128,256,512,1024 --paths 400000 --horizon 10 --init 0.25,0.25,0.25,0.25
# measured 35 s on 2 cores (proofs/population.md P4, the tabular learners on agents)
mfrl bench-learners --suite standard --learners mfq-projected,mfq-interpolated,best-constant --population 100,1000,10000 --seeds 3 --out "$OUT/bench-learners-population"
# measured 36 min on 2 cores (proofs/population.md P4, DDPG on agents; timed when that section was written)
mfrl bench-learners --suite standard --learners ddpg --models cyber,swarm-64 --population 100,1000,10000 --seeds 2 --out "$OUT/bench-learners-ddpg-population"
# measured 42 s on 2 cores shared with a mutation run (32 s of CPU; proofs/population.md P5, the swarm's particles and the Miller–Madow bias)
mfrl population --model swarm --policy ergodic --agents 640,1280,2560,5120,10240 --paths 200
# measured 22 s on 2 cores, beside another command (proofs/population.md, the bias against N under a constant policy)
mfrl population --model cyber --policy constant:5 --agents 20,40,80,160,320,640 --paths 40000 --horizon 10
# measured 14 s on 2 cores, beside another command (proofs/population.md, J^N against J up to N = 10⁵)
mfrl population --model cyber --agents 10,100,1000,10000,100000 --paths 200
# measured 18 s on 2 cores, beside another command (proofs/cyber_stationary.md; the same command from the uniform start is run by cargo test)
mfrl rollout --model cyber --policy reference --init 0,0,0,1 --horizon 10 --json
# measured 17 s on 2 cores, beside another command (proofs/cyber_stationary.md)
mfrl rollout --model cyber --policy reference --init 1,0,0,0 --horizon 10 --json
# measured 115 s on 2 cores shared with another build (proofs/lq.md §8, the LQ models of the standard suite)
mfrl bench-learners --suite standard --models lq-tutorial,lq-2d --out "$OUT/bench-learners-lq"
# measured 4 min 13 s on 2 cores shared with two other jobs (proofs/robust.md R11, the peer's SIS row with 20 seeds of robust MFQ)
mfrl robust-profile --model-file models/sis-robust.toml --radii 0,0.005,0.01,0.02,0.03,0.04,0.05,0.06,0.08,0.1,0.15,0.2,0.3,0.5,0.75,1 --drifts 0,0.125,0.25,0.375,0.5,0.625,0.75,0.875,1 --lambda-grid peer --projection ties-high --learner robust-mfq --seeds 20 --set updates=1000000 --set w=0.7 --out "$OUT/peer-seeds-sis"
# measured 14 min 35 s on 2 cores shared with two other jobs (proofs/robust.md R11, the peer's SEIR row with 20 seeds of robust MFQ)
mfrl robust-profile --model-file models/seir-robust.toml --grid 8 --radii 0,0.005,0.01,0.02,0.03,0.04,0.05,0.06,0.08,0.1,0.15,0.2,0.3,0.5,0.75,1 --drifts 0,0.125,0.25,0.375,0.5,0.625,0.75,0.875,1 --lambda-grid peer --projection ties-high --learner robust-mfq --seeds 20 --set updates=3000000 --set w=0.7 --out "$OUT/peer-seeds-seir"
# measured 15 min 21 s on 2 cores shared with two other jobs (proofs/robust.md R11, the peer's systemic-risk row with 20 seeds of robust MFQ)
mfrl robust-profile --model-file models/sysrisk-robust.toml --grid 5 --radii 0,0.05,0.1,0.2,0.3,0.4,0.5,0.6,0.75,1 --drifts 0,0.125,0.25,0.375,0.5,0.625,0.75,0.875,1 --lambda-grid peer --projection ties-high --learner robust-mfq --seeds 20 --set updates=5000000 --set w=0.75 --out "$OUT/peer-seeds-sysrisk"
# measured 5.5 s on 2 cores shared with two other jobs (proofs/robust.md R11, the SEIR's exact profile over the peer's 16 radii; here to keep cargo test short)
mfrl robust-profile --model-file models/seir-robust.toml --grid 8 --radii 0,0.005,0.01,0.02,0.03,0.04,0.05,0.06,0.08,0.1,0.15,0.2,0.3,0.5,0.75,1 --drifts 0,0.125,0.25,0.375,0.5,0.625,0.75,0.875,1 --lambda-grid peer --projection ties-high --out "$OUT/peer-seeds-seir-exact"
