//! The constants of (A1)–(A2) are upper bounds (random pairs never exceed them) and tight (pairs
//! near the maximising vertex come within 1%), and the certified L_V bounds finite differences of
//! the reference V (proofs/theorem2.md T1–T3).

use mfrl::exact::reference::{Reference, ReferenceSettings};
use mfrl::model::cyber::{CommonNoise, Cyber, CyberParams};
use mfrl::model::random::RandomModel;
use mfrl::model::MeanFieldModel;
use mfrl::simplex::dist;
use mfrl::simplex::uniform_simplex;
use mfrl::theory::constants::{lipschitz_f, lipschitz_phi, lipschitz_v};
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn ratios<M: MeanFieldModel>(m: &M, seed: u64) -> (f64, f64) {
    let d = m.n_states();
    let mut rng = Pcg64::seed_from_u64(seed);
    let (mut rphi, mut rf): (f64, f64) = (0.0, 0.0);
    let (mut a, mut b) = (vec![0.0; d], vec![0.0; d]);
    for _ in 0..3000 {
        let x = uniform_simplex(d, &mut rng);
        let y = uniform_simplex(d, &mut rng);
        let dxy = dist(&x, &y);
        for j in 0..m.n_feedbacks() {
            let mut e_dist = 0.0;
            for (e, p) in m.noise_probs().iter().enumerate() {
                m.step(&x, j, e, &mut a);
                m.step(&y, j, e, &mut b);
                e_dist += p * dist(&a, &b);
            }
            rphi = rphi.max(e_dist / dxy);
            rf = rf.max((m.reward(&x, j) - m.reward(&y, j)).abs() / dxy);
        }
    }
    (rphi, rf)
}

fn check_model<M: MeanFieldModel>(m: &M, tag: &str) {
    let (lphi, lf) = (lipschitz_phi(m), lipschitz_f(m));
    assert!(lphi.certified() && lf.certified(), "{tag}");
    let (rphi, rf) = ratios(m, 1);
    assert!(
        rphi <= lphi.value * (1.0 + 1e-9),
        "{tag}: L_Φ {} < observed {rphi}",
        lphi.value
    );
    assert!(
        rf <= lf.value * (1.0 + 1e-9),
        "{tag}: L_f {} < observed {rf}",
        lf.value
    );
}

#[test]
fn cyber_constants_bound_random_pairs() {
    check_model(&Cyber::default_model(), "cyber");
    let noisy = CyberParams {
        common_noise: Some(CommonNoise {
            v_h: vec![0.3, 0.9],
            prob: vec![0.5, 0.5],
        }),
        ..CyberParams::default()
    }
    .build()
    .unwrap();
    check_model(&noisy, "cyber with noise");
}

#[test]
fn random_model_constants_bound_random_pairs() {
    for seed in 0..6 {
        for d in 2..=4 {
            check_model(
                &RandomModel::new(seed, d, 0.8, seed % 2 == 0).unwrap(),
                &format!("random {seed} {d}"),
            );
        }
    }
}

/// Tightness: at the vertex DI along the maximising direction the ratio reaches L_Φ (a pair
/// μ ± h v around a point near the vertex, h = 1e-4).
#[test]
fn l_phi_is_attained_near_a_vertex() {
    let m = Cyber::default_model();
    let l = lipschitz_phi(&m).value;
    let mut best: f64 = 0.0;
    let mut rng = Pcg64::seed_from_u64(3);
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    for k in 0..4 {
        for _ in 0..4000 {
            let mut v: Vec<f64> = (0..4)
                .map(|_| rand::Rng::random_range(&mut rng, -1.0..1.0))
                .collect();
            let mean = v.iter().sum::<f64>() / 4.0;
            v.iter_mut().for_each(|x| *x -= mean);
            let mut c = [0.01; 4];
            c[k] = 0.97;
            let x: Vec<f64> = c.iter().zip(&v).map(|(c, v)| c + 1e-4 * v).collect();
            let y: Vec<f64> = c.iter().zip(&v).map(|(c, v)| c - 1e-4 * v).collect();
            for j in 0..16 {
                m.step(&x, j, 0, &mut a);
                m.step(&y, j, 0, &mut b);
                best = best.max(dist(&a, &b) / dist(&x, &y));
            }
        }
    }
    assert!(
        best >= 0.99 * l && best <= l * (1.0 + 1e-9),
        "observed {best} vs L_Φ {l}"
    );
}

/// The certified L_V = L_f/(1 − γL_Φ) bounds |V(μ) − V(ν)|/d(μ, ν) for the reference V.
#[test]
fn certified_l_v_bounds_the_reference() {
    let m = Cyber::default_model();
    let (lf, lphi) = (lipschitz_f(&m), lipschitz_phi(&m));
    let lv = lipschitz_v(m.gamma(), &lf, &lphi, || f64::NAN);
    assert!(lv.certified());
    let s = ReferenceSettings {
        fine_grid: 16,
        sample_grid: 4,
        sample_random: 40,
        ..ReferenceSettings::default()
    };
    let r = Reference::build(&m, &s).unwrap();
    let mut rng = Pcg64::seed_from_u64(9);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let x = uniform_simplex(4, &mut rng);
        let y = uniform_simplex(4, &mut rng);
        worst = worst.max(
            ((r.value(&x).0 - r.value(&y).0).abs() - 2.0 * r.certificate.bound) / dist(&x, &y),
        );
    }
    assert!(
        worst <= lv.value,
        "observed {worst} > certified L_V {}",
        lv.value
    );
    assert!(
        worst > 0.1 * lv.value,
        "the bound is not vacuous here: observed {worst}"
    );
}
