//! paper_checks/swarm_ergodic — the explicit ergodic solution of the swarm example (paper §4,
//! Example 2).
//!
//! **Claim.** With σ = 1 the optimal ergodic control is a(x) = 2π cos(2πx) and the ergodic density
//! μ(x) = e^{2 sin(2πx)}/∫e^{2 sin(2πx')}dx'. **Ours.** The conic ergodic solver
//! ([`crate::exact::ergodic`]) converges to that pair as N grows, at the observed order of its
//! scheme (at least 1.8 centred, 0.8 upwind), its value to J* = ln I₀(2), and the dual of the mass
//! row to the HJB constant J_h − 1. Tolerances: the orders above, and at N = 64 (centred) max errors
//! below 5e-3 in m and a and 2e-2 in J.

use serde_json::json;

use super::CheckResult;
use crate::exact::ergodic::{solve_ergodic, ErgodicScheme};

/// The observed order between successive refinements (by 2): log2(e_N / e_2N).
pub fn orders(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Runs the check; `quick` uses N ∈ {64, 128, 256}, the full one up to 1024.
pub fn run(quick: bool) -> crate::Result<CheckResult> {
    let ns: &[usize] = if quick {
        &[64, 128, 256]
    } else {
        &[64, 128, 256, 512, 1024]
    };
    let mut pass = true;
    let mut table = Vec::new();
    let mut summary = Vec::new();
    for (scheme, min_order) in [(ErgodicScheme::Centred, 1.8), (ErgodicScheme::Upwind, 0.8)] {
        let reps: Vec<_> = ns
            .iter()
            .map(|&n| solve_ergodic(n, 1.0, scheme))
            .collect::<crate::Result<_>>()?;
        let em: Vec<f64> = reps.iter().map(|r| r.max_err_m).collect();
        let ea: Vec<f64> = reps.iter().map(|r| r.max_err_a).collect();
        let ej: Vec<f64> = reps.iter().map(|r| r.value_err.abs()).collect();
        let (om, oa) = (orders(&em), orders(&ea));
        let solved = reps.iter().all(|r| r.status == "Solved");
        let dual_ok = reps
            .iter()
            .all(|r| (r.hjb_constant - (r.value - 1.0)).abs() < 1e-6);
        let ord_ok = om.iter().chain(&oa).all(|&o| o >= min_order);
        pass &= solved && dual_ok && ord_ok;
        if scheme == ErgodicScheme::Centred {
            pass &= em[0] < 5e-3 && ea[0] < 5e-3 && ej[0] < 2e-2;
        }
        summary.push(format!(
            "{scheme:?}: orders m {:?}, a {:?}",
            om.iter().map(|o| format!("{o:.2}")).collect::<Vec<_>>(),
            oa.iter().map(|o| format!("{o:.2}")).collect::<Vec<_>>()
        ));
        for (k, r) in reps.iter().enumerate() {
            table.push(
                json!({"scheme": format!("{scheme:?}"), "n": r.n, "status": r.status,
                "max_err_m": em[k], "max_err_a": ea[k], "value": r.value, "value_err": r.value_err,
                "hjb_constant": r.hjb_constant, "seconds": r.seconds}),
            );
        }
    }
    Ok(CheckResult {
        name: "swarm_ergodic".into(),
        claim: "a(x) = 2π cos(2πx), μ ∝ e^{2 sin(2πx)} is the ergodic solution (σ = 1)".into(),
        section: "§4 Example 2".into(),
        paper_value: "a = 2π cos(2πx), μ = e^{2 sin 2πx}/Z; J* = ln I₀(2) = 0.8239935 (proofs/swarm_ergodic.md S1)".into(),
        ours: summary.join("; "),
        tolerance: "order ≥ 1.8 centred, ≥ 0.8 upwind; N = 64: 5e-3 in m, a; 2e-2 in J; dual = J_h − 1 to 1e-6".into(),
        pass,
        informative: None,
        detail: json!({"table": table, "quick": quick}),
    })
}
