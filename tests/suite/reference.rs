//! The reference for the true V: its certificate is an upper bound on the real error (tested with
//! a deliberately coarse candidate against a fine one), and no admissible policy beats it.

use mfrl::exact::reference::{certify, rollout_value, Reference, ReferenceSettings};
use mfrl::model::cyber::Cyber;
use mfrl::model::cyber::CYBER_INITS;
use mfrl::model::MeanFieldModel;

fn small(fine: usize) -> ReferenceSettings {
    ReferenceSettings {
        fine_grid: fine,
        sample_grid: 6,
        sample_random: 200,
        ..ReferenceSettings::default()
    }
}

/// The default cyber reference certifies itself to better than 1e-9.
#[test]
fn cyber_reference_is_tight() {
    let m = Cyber::default_model();
    let r = Reference::build(&m, &small(24)).unwrap();
    assert_eq!(
        r.certificate.label,
        mfrl::exact::reference::CertificateLabel::ExactRollout
    );
    assert!(r.certificate.bound < 1e-9, "{:?}", r.certificate);
}

/// No policy does better than V^π + bound: the 16 constant feedbacks, rolled out independently.
#[test]
fn no_constant_policy_beats_the_reference() {
    let m = Cyber::default_model();
    let r = Reference::build(&m, &small(24)).unwrap();
    let h = r.certificate.horizon;
    for init in CYBER_INITS {
        let (v, _) = r.value(&init);
        for j in 0..m.n_feedbacks() {
            let (vc, _) = rollout_value(&m, |_| j, &init, h, 2, 0);
            assert!(
                vc <= v + r.certificate.bound,
                "feedback {j} from {init:?}: {vc} > {v}"
            );
        }
    }
}

/// The certificate of poor policies (each constant feedback) still bounds their true error
/// against the reference, measured at uniform random points; and it is not vacuous for them
/// (it exceeds the measured error, which is positive for the suboptimal ones).
#[test]
fn certificate_bounds_the_error_of_poor_policies() {
    let m = Cyber::default_model();
    let s = small(24);
    let fine = Reference::build(&m, &s).unwrap();
    let h = fine.certificate.horizon;
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(11);
    let pts: Vec<Vec<f64>> = (0..30)
        .map(|_| mfrl::simplex::uniform_simplex(4, &mut rng))
        .collect();
    let mut nontrivial = 0;
    for j in [0usize, 3, 12, 15] {
        let cert = certify(&m, |_| j, &s).unwrap();
        let mut worst: f64 = 0.0;
        for mu in &pts {
            let err = fine.value(mu).0 - rollout_value(&m, |_| j, mu, h, 2, 0).0;
            assert!(
                err >= -fine.certificate.bound,
                "feedback {j} beats the reference at {mu:?}"
            );
            worst = worst.max(err);
        }
        assert!(
            worst <= cert.bound + fine.certificate.bound,
            "feedback {j}: error {worst} > certificate {}",
            cert.bound
        );
        if worst > 1e-3 {
            nontrivial += 1;
        }
    }
    assert!(
        nontrivial >= 3,
        "the poor policies should be measurably suboptimal"
    );
}

/// The fine-grid iteration's limit is a status in the certificate, never a silent stop: one policy
/// evaluation leaves the myopic policy unimproved (measured: policy iteration needs 2 here).
#[test]
fn sweep_limit_is_reported() {
    let m = Cyber::default_model();
    let s = ReferenceSettings {
        max_sweeps: 1,
        ..small(12)
    };
    let r = Reference::build(&m, &s).unwrap();
    assert_eq!(
        r.certificate.fine_status,
        mfrl::exact::Status::MaxIterations
    );
    assert_eq!(r.policy.iterations, 1);
    let full = Reference::build(&m, &small(12)).unwrap();
    assert_eq!(full.certificate.fine_status, mfrl::exact::Status::Converged);
}
