//! The quick versions of the paper checks (paper_checks/): each must pass.

#[test]
fn cyber_stationary_quick() {
    let r = mfrl::paper_checks::cyber_stationary::run(true).unwrap();
    assert!(r.pass, "{}: {}", r.name, r.detail);
}

/// x is the positive root of 0.3x² + 0.28x − 0.18 = 0 (proofs/cyber_stationary.md).
#[test]
fn stationary_root() {
    let x = mfrl::paper_checks::cyber_stationary::stationary_x(&Default::default());
    assert!((0.3 * x * x + 0.28 * x - 0.18).abs() < 1e-15 && x > 0.0);
    assert!((x - 0.4376).abs() < 1e-4);
}

#[test]
fn swarm_ergodic_quick() {
    let r = mfrl::paper_checks::swarm_ergodic::run(true).unwrap();
    assert!(r.pass, "{}: {}", r.ours, r.detail);
}

#[test]
fn theorem2_quick() {
    let r = mfrl::paper_checks::theorem2::run(true).unwrap();
    assert!(r.pass, "{}: {}", r.ours, r.detail);
}

#[test]
fn corollary3_quick() {
    let r = mfrl::paper_checks::corollary3::run(true).unwrap();
    assert!(r.pass, "{}: {}", r.ours, r.detail);
}

#[test]
fn cyber_ddpg_quick() {
    let r = mfrl::paper_checks::cyber_ddpg::run(true).unwrap();
    assert!(r.pass, "{}", r.ours);
}

#[test]
fn swarm_ddpg_quick() {
    let r = mfrl::paper_checks::swarm_ddpg::run(true).unwrap();
    assert!(r.pass, "{}", r.ours);
}
