//! Adding an algorithm is one file: expected SARSA with softmax (Boltzmann) exploration on the
//! grid Š_n, a learner the crate does not have, written against the public traits only, and
//! measured by the harness beside MFQ on the quick suite's finite models.
//!
//!     cargo run --release --example new_learner
//!
//! The learner follows one trajectory of the *true* distribution μ_t (restarted at a uniform μ
//! every `restart` steps), reads its table at Proj μ_t, picks ã with probability
//! ∝ exp(τ·Q̌(Proj μ_t, ã)) and moves Q̌(Proj μ_t, ã) towards f̃ + γ Σ_ã' softmax_τ(Q̌(Proj μ', ·))_ã' Q̌(Proj μ', ã').

use mfrl::eval::bench::{suite_eval, suite_models, Suite};
use mfrl::eval::{Harness, LearnerReport, Problem};
use mfrl::learn::mfq::{MfqLearner, MfqSettings, TablePolicy, Variant};
use mfrl::learn::{wrong_env, Env, EnvKind, Learned, Learner, QTable, TrainingReport};
use mfrl::simplex::{uniform_simplex, SimplexGrid};
use mfrl::theory::checks::softmax;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Expected SARSA with softmax exploration (see the module docs).
pub struct SoftmaxSarsa {
    /// Grid resolution n.
    pub n: usize,
    /// Inverse temperature τ of the softmax.
    pub tau: f64,
    /// Constant step size α.
    pub alpha: f64,
    /// Steps between restarts of the trajectory.
    pub restart: u64,
}

impl Learner for SoftmaxSarsa {
    fn name(&self) -> String {
        "softmax-sarsa".into()
    }
    fn env_kind(&self) -> EnvKind {
        EnvKind::Finite
    }
    fn learn(&self, env: Env<'_>, budget: u64, seed: u64) -> mfrl::Result<Learned> {
        let Env::Finite(sim) = env else {
            return Err(wrong_env(&self.name(), env.kind()));
        };
        let start = std::time::Instant::now();
        let (d, nj, g) = (sim.n_states(), sim.n_feedbacks(), sim.gamma());
        let grid = SimplexGrid::new(self.n, d)?;
        let mut q = vec![0.0; grid.size() * nj];
        let mut rng = Pcg64::seed_from_u64(seed);
        let (mut mu, mut next) = (uniform_simplex(d, &mut rng), vec![0.0; d]);
        for t in 0..budget {
            if t % self.restart == 0 {
                mu = uniform_simplex(d, &mut rng);
            }
            let i = grid.project_rank(&mu);
            let p = softmax(&q[i * nj..(i + 1) * nj], self.tau);
            let u: f64 = rng.random();
            let j = p
                .iter()
                .scan(0.0, |c, x| {
                    *c += x;
                    Some(*c)
                })
                .position(|c| u < c)
                .unwrap_or(nj - 1);
            let r = sim.sample_step(&mu, j, &mut rng, &mut next);
            let k = grid.project_rank(&next);
            let row = &q[k * nj..(k + 1) * nj];
            let ev: f64 = softmax(row, self.tau)
                .iter()
                .zip(row)
                .map(|(a, b)| a * b)
                .sum();
            q[i * nj + j] += self.alpha * (r + g * ev - q[i * nj + j]);
            mu.copy_from_slice(&next);
        }
        let table = QTable {
            grid,
            n_feedbacks: nj,
            values: q,
        };
        Ok(Learned {
            policy: Box::new(TablePolicy {
                table: table.clone(),
                variant: Variant::Projected,
            }),
            q_table: Some(table),
            report: TrainingReport {
                learner: self.name(),
                calls: budget,
                updates: budget,
                seconds: start.elapsed().as_secs_f64(),
                curve_label: "none".into(),
                curve: vec![],
                details: serde_json::json!({"tau": self.tau, "alpha": self.alpha}),
            },
        })
    }
}

/// Measures the new learner and MFQ at the same budget on every finite model of the quick suite.
pub fn compare_on_quick_suite(seeds: &[u64]) -> mfrl::Result<Vec<(LearnerReport, LearnerReport)>> {
    let mut out = Vec::new();
    for m in suite_models(Suite::Quick)? {
        let Some(model) = &m.finite else { continue };
        let h = Harness::new(
            Problem::Finite {
                name: m.name.clone(),
                model: model.as_ref(),
            },
            &suite_eval(Suite::Quick),
        )?;
        let sarsa = SoftmaxSarsa {
            n: m.n,
            tau: 50.0,
            alpha: 0.1,
            restart: 50,
        };
        let mfq = MfqLearner::new(
            m.n,
            MfqSettings {
                kappa: 0.75,
                episodes: 1,
                seed: 0,
                visit: Default::default(),
                variant: Variant::Projected,
            },
        )?;
        out.push((
            h.measure(&sarsa, m.budget, seeds)?,
            h.measure(&mfq, m.budget, seeds)?,
        ));
    }
    Ok(out)
}

#[allow(dead_code)]
fn main() -> mfrl::Result<()> {
    println!("| model | learner | calls | q_error | policy_gap_abs | policy_gap_rel |\n| --- | --- | --- | --- | --- | --- |");
    for (a, b) in compare_on_quick_suite(&[0, 1])? {
        for r in [a, b] {
            println!(
                "| {} | {} | {:.0} | {:.3e} | {:.3e} | {:.3e} |",
                r.model,
                r.learner,
                r.calls,
                r.q_error.unwrap_or(f64::NAN),
                r.policy_gap_abs,
                r.policy_gap_rel
            );
        }
    }
    Ok(())
}
