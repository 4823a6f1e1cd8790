//! Declared models (models/*.toml, `mfrl::model::declared`): the shipped files against the
//! built-in model and closed forms, every load-time error, and the parser on random input.

use mfrl::exact::solve::solve;
use mfrl::exact::SolverName;
use mfrl::learn::mfq::{mfq, MfqSettings, Variant, Visit};
use mfrl::model::cyber::Cyber;
use mfrl::model::declared::Declared;
use mfrl::model::{MeanFieldModel, Sampled};
use mfrl::simplex::SimplexGrid;
use mfrl::theory::constants::{lipschitz_f, lipschitz_phi};
use proptest::prelude::*;

fn path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name)
}

fn model_file(name: &str) -> Declared {
    Declared::load(&path(name)).unwrap()
}

/// A two-state model (states A and B, γ = 0.5) with the map μ ↦ (`next_a`, `next_b`) and the
/// reward `reward`; `head` holds the sections before the dynamics ([noise], [actions]), or "".
fn two_state_map(head: &str, next_a: &str, next_b: &str, reward: &str) -> String {
    format!(
        "name = \"m2\"\nstates = [\"A\", \"B\"]\ngamma = 0.5\n{head}[dynamics]\nkind = \"map\"\n\
         next.A = \"{next_a}\"\nnext.B = \"{next_b}\"\n[reward]\nreward = \"{reward}\"\n"
    )
}

#[test]
fn cyber_toml_steps_the_same_bits_as_the_built_in() {
    let file = model_file("cyber.toml");
    let cyber = Cyber::default_model();
    assert_eq!(file.n_feedbacks(), 16);
    assert_eq!(file.gamma().to_bits(), cyber.gamma().to_bits());
    assert_eq!(file.standard_starts(), cyber.standard_starts());
    let grid = SimplexGrid::new(10, 4).unwrap();
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    for r in 0..grid.size() {
        let mu = grid.point(r);
        for j in 0..16 {
            file.step(&mu, j, 0, &mut a);
            cyber.step(&mu, j, 0, &mut b);
            assert_eq!(
                a.map(f64::to_bits),
                b.map(f64::to_bits),
                "μ = {mu:?}, ã = {j}"
            );
            assert_eq!(
                file.reward(&mu, j).to_bits(),
                cyber.reward(&mu, j).to_bits()
            );
            assert_eq!(file.feedback_params(j), cyber.feedback_params(j));
        }
    }
}

#[test]
fn cyber_toml_solves_to_the_built_in_values_at_n_10_and_20() {
    let file = model_file("cyber.toml");
    let cyber = Cyber::default_model();
    for n in [10, 20] {
        let inits = cyber.standard_starts();
        let a = solve(&file, n, &[SolverName::Pi], &inits).unwrap();
        let b = solve(&cyber, n, &[SolverName::Pi], &inits).unwrap();
        let (va, vb) = (
            &a.solvers[&SolverName::Pi].report.values,
            &b.solvers[&SolverName::Pi].report.values,
        );
        assert_eq!(va.len(), SimplexGrid::new(n, 4).unwrap().size());
        let worst = va
            .iter()
            .zip(vb)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-12,
            "n = {n}: max |V_file − V_builtin| = {worst:e}"
        );
        for (p, q) in a.points.iter().zip(&b.points) {
            assert_eq!(p.action, q.action);
        }
    }
}

#[test]
fn cyber_toml_learns_the_same_q_table_bits() {
    let grid = SimplexGrid::new(6, 4).unwrap();
    let s = MfqSettings {
        kappa: 0.75,
        episodes: 20,
        seed: 7,
        visit: Visit::Trajectory {
            epsilon: 0.3,
            restart: 50,
        },
        variant: Variant::Projected,
    };
    let a = mfq(&Sampled::new(model_file("cyber.toml")), &grid, &s).unwrap();
    let b = mfq(&Sampled::new(Cyber::default_model()), &grid, &s).unwrap();
    assert_eq!(a.q.len(), b.q.len());
    assert!(a
        .q
        .iter()
        .zip(&b.q)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn cyber_toml_has_the_same_certified_constants() {
    let file = model_file("cyber.toml");
    let cyber = Cyber::default_model();
    assert!(file.is_quadratic());
    for (x, y) in [
        (lipschitz_phi(&file), lipschitz_phi(&cyber)),
        (lipschitz_f(&file), lipschitz_f(&cyber)),
    ] {
        assert!(x.certified() && y.certified());
        assert!(
            (x.value - y.value).abs() <= 1e-12,
            "{} vs {}",
            x.value,
            y.value
        );
    }
}

/// A two-state map solved by hand: swapping the masses (u = 1, cost 0.1) or not, reward μ_A.
/// V(x) = max(x/(1−γ), x − 0.1 + γ(1−x)/(1−γ)) for μ = (x, 1 − x): staying is optimal from
/// x ≥ ½ (the second branch is then smaller), and from x < ½ one swap then staying. The swap
/// maps Š_n onto itself, so the projected problem is the exact one.
#[test]
fn a_two_state_map_matches_its_closed_form() {
    let text = r#"
        name = "swap"
        states = ["A", "B"]
        gamma = 0.9
        [actions]
        A.u = [0, 1]
        [dynamics]
        kind = "map"
        next.A = "a.A.u*mu.B + (1 - a.A.u)*mu.A"
        next.B = "a.A.u*mu.A + (1 - a.A.u)*mu.B"
        [reward]
        reward = "mu.A - 0.1*a.A.u"
    "#;
    let m = Declared::from_toml(text, "swap.toml").unwrap();
    let g: f64 = 0.9;
    let n = 10;
    let rep = solve(
        &m,
        n,
        &[SolverName::Vi, SolverName::Pi, SolverName::Lp],
        &[],
    )
    .unwrap();
    let grid = SimplexGrid::new(n, 2).unwrap();
    for (name, e) in &rep.solvers {
        for (i, v) in e.report.values.iter().enumerate() {
            let x = grid.point(i)[0];
            let want = (x / (1.0 - g)).max(x - 0.1 + g * (1.0 - x) / (1.0 - g));
            assert!(
                (v - want).abs() < 1e-9,
                "{name:?} at x = {x}: {v} vs {want}"
            );
        }
    }
    assert!(m.is_quadratic());
}

/// The kernel of models/systemic.toml written out by hand from its parameters.
#[test]
fn the_systemic_kernel_matches_an_explicit_transition_matrix() {
    let m = model_file("systemic.toml");
    assert_eq!(m.n_states(), 5);
    assert_eq!(m.n_feedbacks(), 81);
    assert_eq!(m.noise_probs(), &[0.9, 0.1]);
    let (q, c, bail) = (0.2, 0.4, 0.1);
    let shock = [0.0, 0.2];
    let us = [0.0, 0.5, 1.0];
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(3);
    let mut out = [0.0; 5];
    for _ in 0..50 {
        let mu = mfrl::simplex::uniform_simplex(5, &mut rng);
        let mean = (mu[1] + 2.0 * mu[2] + 3.0 * mu[3] + 4.0 * mu[4]) / 4.0;
        for j in 0..81 {
            // mixed radix, first state most significant; L0 has one option
            let u = [
                0.0,
                us[(j / 27) % 3],
                us[(j / 9) % 3],
                us[(j / 3) % 3],
                us[j % 3],
            ];
            for (e, s) in shock.iter().enumerate() {
                let mut p = [[0.0f64; 5]; 5];
                p[0][0] = 1.0 - bail;
                p[0][1] = bail;
                for x in 1..5 {
                    let level = x as f64 / 4.0;
                    let down = q + s + c * u[x] * (level - mean).max(0.0);
                    if x < 4 {
                        let up = q + c * u[x] * (mean - level).max(0.0);
                        p[x][x + 1] = up;
                        p[x][x - 1] = down;
                        p[x][x] = 1.0 - up - down;
                    } else {
                        let down = q + s + c * u[x] * (1.0 - mean);
                        p[x][x - 1] = down;
                        p[x][x] = 1.0 - down;
                    }
                }
                m.step(&mu, j, e, &mut out);
                for y in 0..5 {
                    let want: f64 = (0..5).map(|x| mu[x] * p[x][y]).sum();
                    assert!(
                        (out[y] - want).abs() < 1e-14,
                        "ã = {j}, e = {e}, y = {y}: {} vs {want}",
                        out[y]
                    );
                }
            }
        }
    }
}

/// The SIS map's constants in closed form: along the tangent (1, −1)/√2 the infected mass
/// g = keep·I + β·I·S·u has |dg| = |β·u·(I − S) − keep|·… so ‖DΦ|_T‖₂ = |βu(I − S) − keep|, largest
/// at S = 1, u = 1: β + keep; L_Φ = Σ_e p_e (β_e + keep) = 1.578. The reward −I − ½S(1 − u) has
/// tangent gradient (1 − ½(1 − u))/√2, largest at u = 1: 1/√2. (The clamp is never active.)
#[test]
fn sis_constants_are_certified_at_their_closed_forms() {
    let m = model_file("sis.toml");
    assert!(!m.is_quadratic(), "clamp makes Φ non-polynomial");
    let lphi = lipschitz_phi(&m);
    let lf = lipschitz_f(&m);
    assert!(
        lphi.certified() && lf.certified(),
        "{} / {}",
        lphi.how,
        lf.how
    );
    let want = 0.1 * (0.5 + 0.7) + 0.8 * (0.81 + 0.7) + 0.1 * (1.8 + 0.7);
    assert!(
        lphi.value >= want - 1e-12 && lphi.value <= 1.01 * want,
        "{} vs {want}",
        lphi.value
    );
    let want_f = 0.5f64.sqrt();
    assert!(
        lf.value >= want_f - 1e-12 && lf.value <= 1.01 * want_f,
        "{}",
        lf.value
    );
}

/// SIS's bound per (ã, e), behind L_Φ: next.I = keep·μ_I + β_e·μ_I·μ_S·u_j (the clamp is never
/// active: its largest value, at β = 1.8 and u = 1, is 0.868), whose derivative along the unit
/// tangent is keep + β_e·u_j·(1 − 2μ_I), largest at μ_I = 0: L_{j,e} = 0.7 + β_e·u_j, each
/// bounded within the branch and bound's 1 % of it (it stops on that target here; a stop on
/// stagnation or on its budget would not promise it, and fail this test), in the order |Ã| × K.
#[test]
fn sis_bounds_per_feedback_and_noise_outcome_are_at_their_closed_forms() {
    let m = model_file("sis.toml");
    let b = m
        .lipschitz_bounds()
        .expect("non-polynomial: interval bounds");
    let per = b.phi_outcomes.expect("certified");
    let (u, beta) = ([0.0, 0.25, 0.5, 0.75, 1.0], [0.5, 0.81, 1.8]);
    assert_eq!(per.len(), u.len() * beta.len());
    for (j, uj) in u.iter().enumerate() {
        for (e, be) in beta.iter().enumerate() {
            let want = 0.7 + be * uj;
            let got = per[j * beta.len() + e];
            assert!(
                got >= want - 1e-12 && got <= 1.01 * want,
                "ã = {j}, e = {e}: {got} vs {want}"
            );
        }
    }
}

/// A kernel's certified constants are those of the map it defines, written out: Φ_y = Σ_x μ_x·P_xy
/// as the load builds it (terms in the order of x), so the two models have the same expressions,
/// the same steps and the same bounds, bit for bit. Three states, with an entry that is not a
/// polynomial (so that the bounds come from intervals).
#[test]
fn a_kernel_has_the_constants_of_the_map_it_defines() {
    let p = [
        ["0.6 - 0.1*exp(-mu.B)", "0.3 + 0.1*exp(-mu.B)", "0.1"],
        ["0.1", "0.7", "0.2"],
        ["0.2", "0.2", "0.6"],
    ];
    let names = ["A", "B", "C"];
    let head = "name = \"k3\"\nstates = [\"A\", \"B\", \"C\"]\ngamma = 0.5\n[dynamics]\n";
    let tail = "[reward]\nreward = \"mu.A + 0.5*exp(-mu.C)\"\n";
    let mut kernel = format!("{head}kind = \"kernel\"\n");
    for (x, row) in p.iter().enumerate() {
        for (y, entry) in row.iter().enumerate() {
            kernel += &format!("P.{}.{} = \"{entry}\"\n", names[x], names[y]);
        }
    }
    kernel += tail;
    let mut map = format!("{head}kind = \"map\"\n");
    for (y, name) in names.iter().enumerate() {
        let terms: Vec<String> = (0..3)
            .map(|x| format!("mu.{}*({})", names[x], p[x][y]))
            .collect();
        map += &format!("next.{name} = \"{}\"\n", terms.join(" + "));
    }
    map += tail;
    let (k, m) = (
        Declared::from_toml(&kernel, "k3.toml").unwrap(),
        Declared::from_toml(&map, "m3.toml").unwrap(),
    );
    assert!(!k.is_quadratic() && !m.is_quadratic());
    let (lk, lm) = (lipschitz_phi(&k), lipschitz_phi(&m));
    assert!(lk.certified() && lm.certified(), "{} / {}", lk.how, lm.how);
    assert_eq!(
        lk.value.to_bits(),
        lm.value.to_bits(),
        "{} vs {}",
        lk.value,
        lm.value
    );
    assert_eq!(
        lipschitz_f(&k).value.to_bits(),
        lipschitz_f(&m).value.to_bits()
    );
}

/// The box count in a certified constant's report ("… over N boxes …").
fn boxes_in(how: &str) -> usize {
    how.split(" boxes")
        .next()
        .and_then(|h| h.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no box count in {how}"))
}

/// A constant map (written through exp, so that its bound comes from intervals) has L_Φ = 0:
/// every sample is 0, the gradients' enclosures are 0 but for outward rounding (their radii square
/// to 0), and the proved bound is matrix_bound's last rounding up of 0, the least subnormal
/// 5·10⁻³²⁴. The report gives no ratio of the two ("—").
///
/// The branch and bound stops when the bound stagnates: a bound that does not move stops it at the
/// (2d + 1)-th entry of its history, after 2d rounds in which every box is split (the target,
/// 1.01 × the largest sample, is 0). Š_8's boxes start it (9 on two states, 45 on three), each
/// round at most doubles them, and a half that misses the simplex is dropped:
/// scripts/bnb_box_count.py, which follows these rules apart from the crate, counts 207 boxes on two
/// states (of at most 9·(1 + 2 + … + 2⁴) = 279) and 4029 on three (of at most 45·(2⁷ − 1) = 5715;
/// a window of 2 + d rounds would give 2311, one of a round 27 and 135). The least subnormal once
/// never stopped it (0.998 × it rounds back to it, and the rule asked for a strict `>`): it ran
/// past the budget of 200 000 boxes to the end of that round, 257 553 boxes on two states.
#[test]
fn a_constant_map_has_a_zero_constant_and_no_ratio() {
    let text = two_state_map("", "0.3 + 0*exp(mu.A)", "0.7 - 0*exp(mu.A)", "mu.A");
    let m = Declared::from_toml(&text, "c.toml").unwrap();
    assert!(!m.is_quadratic());
    let l = lipschitz_phi(&m);
    assert!(
        l.certified() && l.value.to_bits() == 1,
        "{} ({})",
        l.value,
        l.how
    );
    assert!(
        l.how.contains("— × the largest sampled value 0.000000"),
        "{}",
        l.how
    );
    assert_eq!(boxes_in(&l.how), 207, "{}", l.how);
    let three = "name = \"c3\"\nstates = [\"A\", \"B\", \"C\"]\ngamma = 0.5\n[dynamics]\n\
                 kind = \"map\"\nnext.A = \"0.2 + 0*exp(mu.A)\"\nnext.B = \"0.3 - 0*exp(mu.B)\"\n\
                 next.C = \"0.5\"\n[reward]\nreward = \"mu.A\"\n";
    let l = lipschitz_phi(&Declared::from_toml(three, "c3.toml").unwrap());
    assert!(l.certified() && l.value.to_bits() == 1, "{}", l.how);
    assert_eq!(boxes_in(&l.how), 4029, "{}", l.how);
}

/// A proved bound at least `want` (less its closed form's rounding, 10⁻¹²) and within the branch
/// and bound's target of 1 % above it.
fn assert_proved_near(l: &mfrl::theory::constants::Constant, want: f64) {
    assert!(l.certified(), "{}", l.how);
    assert!(
        l.value >= want * (1.0 - 1e-12) && l.value <= 1.01 * want,
        "{} vs {want} ({})",
        l.value,
        l.how
    );
}

/// A bound that is infinite on the first boxes and finite on finer ones is certified: the search
/// does not count an infinite bound as stagnant. Φ = (0.1μ_A, 1 − 0.1μ_A) plus 0/(μ_A + μ_B − 0.88),
/// which is 0 on the simplex (the denominator is 0.12 there), so ‖DΦ|_T‖₂ = ‖(0.1, −0.1)/√2‖₂ = 0.1.
/// A box's enclosure of the denominator starts at Σ lo − 0.88: Š_8's boxes have Σ lo = 1 − 2/8 =
/// 0.75, where the reciprocal, and 0 times it, are unbounded; splitting raises the lower ends, and
/// some box's bound is still +∞ at the check where the first window of 2d = 4 rounds closes (a rule
/// that took +∞ for stagnant stopped there: "estimated: the interval enclosure of DΦ is
/// unbounded"). Once finite, 0 times the reciprocal encloses to ±5·10⁻³²⁴ and the bound is 0.1
/// but for rounding, within the target of 1 % above the largest sample (0.1 up to 10⁻¹²).
#[test]
fn a_bound_infinite_on_coarse_boxes_is_refined_until_finite() {
    let text = two_state_map(
        "",
        "0.1*mu.A + 0/(mu.A + mu.B - 0.88)",
        "1 - 0.1*mu.A - 0/(mu.A + mu.B - 0.88)",
        "mu.A",
    );
    assert_proved_near(
        &lipschitz_phi(&Declared::from_toml(&text, "inf.toml").unwrap()),
        0.1,
    );
}

/// A noise outcome of probability 0 adds nothing to L_Φ = Σ_e p_e·L_e, even where its enclosure is
/// unbounded. With c = 0 (outcome 0, p = 0), Φ_A = 0.5μ_A + 0.1√μ_A, whose slope is unbounded at
/// μ_A = 0; with c = 1 (outcome 1, p = 1, and 98 more of p = 0), Φ_A = 0.5μ_A + 0.1√2, so
/// L_Φ = ‖(0.5, −0.5)/√2‖₂ = 0.5, certified (0·∞ once made the sum NaN, and the constant
/// "estimated"). The 100 outcomes keep the unbounded outcome's search to its budget of
/// 200 000/100 boxes.
#[test]
fn a_noise_outcome_of_probability_zero_adds_nothing_to_the_constant() {
    let list = |first: &str, second: &str, rest: &str| {
        let mut v = vec![first, second];
        v.extend(std::iter::repeat_n(rest, 98));
        v.join(", ")
    };
    let noise = format!(
        "[noise]\nprob = [{}]\nc = [{}]\n",
        list("0.0", "1.0", "0.0"),
        list("0.0", "1.0", "1.0")
    );
    let text = two_state_map(
        &noise,
        "0.5*mu.A + 0.1*sqrt(max(mu.A, 2*c))",
        "1 - 0.5*mu.A - 0.1*sqrt(max(mu.A, 2*c))",
        "mu.A",
    );
    assert_proved_near(
        &lipschitz_phi(&Declared::from_toml(&text, "p0.toml").unwrap()),
        0.5,
    );
}

/// A certified bound is at least the constant to the last bit: the identity map has L_Φ = 1 and
/// the reward μ_A has L_f̃ = 1/√2, whose least double above is FRAC_1_SQRT_2 (0x3FE6A09E667F3BCD,
/// 0.70710678118654757… > 0.70710678118654752…). Their gradients' enclosures are points but for
/// the tangent's rounding, and matrix_bound's factor 1 + 10⁻¹² on ‖mid‖₂ covers the rounding of the
/// norm (a bound that divided by it, or multiplied by 1 − 10⁻¹², would fall 10⁻¹² under).
#[test]
fn a_certified_bound_is_not_under_the_constant_in_its_last_bit() {
    // + 0·exp(μ_A), which adds ±5·10⁻³²⁴ to the enclosures, so that the bounds come from intervals
    // (a linear model's constants come from its vertices)
    let text = two_state_map(
        "",
        "mu.A + 0*exp(mu.A)",
        "mu.B - 0*exp(mu.A)",
        "mu.A + 0*exp(mu.A)",
    );
    let m = Declared::from_toml(&text, "id.toml").unwrap();
    assert!(!m.is_quadratic());
    let (lp, lf) = (lipschitz_phi(&m), lipschitz_f(&m));
    assert!(lp.certified() && lf.certified(), "{} / {}", lp.how, lf.how);
    assert!(lp.value >= 1.0 && lp.value <= 1.0 + 1e-11, "{}", lp.value);
    let want = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        lf.value >= want && lf.value <= want * (1.0 + 1e-11),
        "{}",
        lf.value
    );
}

/// A reward whose slope is unbounded for one feedback of 100 (√μ_A at μ_A = 0 under u = 1; under
/// u = 0, √max(μ_A, 2) = √2 is constant) has no proved L_f̃: the enclosure stays unbounded on the
/// boxes at μ_A = 0, the search for that feedback runs to its budget of 200 000/100 boxes (not
/// asserted: an estimate's report gives no box count), and the constant is estimated, saying why.
#[test]
fn a_reward_of_unbounded_slope_for_one_feedback_is_estimated() {
    let options: Vec<&str> = std::iter::once("1.0")
        .chain(std::iter::repeat_n("0.0", 99))
        .collect();
    let text = two_state_map(
        &format!("[actions]\nA.u = [{}]\n", options.join(", ")),
        "mu.A",
        "mu.B",
        "mu.A + 0.1*sqrt(max(mu.A, 2 - 2*a.A.u))",
    );
    let m = Declared::from_toml(&text, "sqrt.toml").unwrap();
    assert_eq!(m.n_feedbacks(), 100);
    let lf = lipschitz_f(&m);
    assert!(!lf.certified(), "{}", lf.how);
    assert!(
        lf.how.contains("the interval enclosure of ∇f̃ is unbounded"),
        "{}",
        lf.how
    );
    // the samples see the slope grow towards μ_A = 0: above the u = 0 feedbacks' 1/√2
    assert!(lf.value.is_finite() && lf.value > 1.5, "{}", lf.value);
}

/// The largest sampled value in a certified constant's report ("… the largest sampled value
/// 0.123456", six decimals).
fn sampled_in(how: &str) -> f64 {
    how.rsplit("the largest sampled value ")
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no sampled value in {how}"))
}

/// A search that needs more boxes than the budget's floor of 200 (the budget per pair is
/// 200 000 over |Ã|·K = 1 pair here) reaches its target: a peak u·e^{−40000u²} (u = μ_A − 1/16) of slope 1 at
/// u = 0, in the map (Φ_A = 0.25 + 0.2·it, so L_Φ = 0.2) and in the reward (L_f̃ = 1/√2), as in
/// the test of a sup between the starting points. Each bound is proved (at least the constant)
/// and within 1 % above the largest sample (printed to six decimals), and took over 200 boxes.
#[test]
fn a_sharp_peak_is_bounded_within_the_target_past_two_hundred_boxes() {
    let g = "(mu.A - 0.0625)*exp(-40000*(mu.A - 0.0625)*(mu.A - 0.0625))";
    let text = two_state_map(
        "",
        &format!("0.25 + 0.2*{g}"),
        &format!("0.75 - 0.2*{g}"),
        g,
    );
    let m = Declared::from_toml(&text, "peak.toml").unwrap();
    for (l, want) in [
        (lipschitz_phi(&m), 0.2),
        (lipschitz_f(&m), 1.0 / 2f64.sqrt()),
    ] {
        assert!(l.certified(), "{}", l.how);
        let s = sampled_in(&l.how);
        assert!(
            l.value >= want * (1.0 - 1e-12) && l.value <= 1.01 * (s + 5e-7),
            "{} vs {want}, sampled {s} ({})",
            l.value,
            l.how
        );
        assert!(boxes_in(&l.how) > 200, "{}", l.how);
    }
}

/// A comparison on μ makes the constants estimated, and the report names the formula.
#[test]
fn a_discontinuous_formula_makes_the_constant_estimated_and_is_named() {
    let text = r#"
        name = "threshold"
        states = ["A", "B"]
        gamma = 0.5
        [dynamics]
        kind = "kernel"
        P.A.A = "0.5 + 0.4*(mu.A > 0.5)"
        P.A.B = "0.5 - 0.4*(mu.A > 0.5)"
        P.B.A = "0.3"
        P.B.B = "0.7"
        [reward]
        reward = "mu.A"
    "#;
    let m = Declared::from_toml(text, "t.toml").unwrap();
    let l = lipschitz_phi(&m);
    assert!(!l.certified());
    assert!(l.how.contains("dynamics.P.A.A"), "{}", l.how);
    assert!(lipschitz_f(&m).certified());
}

fn err(text: &str) -> String {
    Declared::from_toml(text, "bad.toml")
        .unwrap_err()
        .to_string()
}

const GOOD: &str = r#"
name = "m"
states = ["S", "I"]
gamma = 0.5
[params]
k = 0.7
[noise]
prob = [0.5, 0.5]
beta = [0.4, 0.8]
[actions]
S.u = [0.0, 1.0]
[dynamics]
kind = "kernel"
P.S.S = "1 - beta*mu.I*a.S.u"
P.S.I = "beta*mu.I*a.S.u"
P.I.I = "k"
P.I.S = "1 - k"
[reward]
cost = "mu.I"
"#;

#[test]
fn the_template_of_the_error_tests_loads() {
    let m = Declared::from_toml(GOOD, "good.toml").unwrap();
    assert_eq!(
        (m.n_states(), m.n_feedbacks(), m.noise_probs().len()),
        (2, 2, 2)
    );
}

#[test]
fn every_load_error_names_the_file_the_key_and_the_reason() {
    let cases: Vec<(String, &[&str])> = vec![
        (
            GOOD.replace("beta*mu.I*a.S.u\"\nP.I.I", "bta*mu.I*a.S.u\"\nP.I.I"),
            &[
                "bad.toml",
                "dynamics.P.S.I",
                "column 1",
                "unknown name `bta`",
            ],
        ),
        (
            GOOD.replace("\"1 - k\"", "\"1 - (k\""),
            &["dynamics.P.I.S", "column", "`)`"],
        ),
        (
            GOOD.replace("beta = [0.4, 0.8]", "beta = [0.4, 0.8, 1.0]"),
            &["noise.beta", "3 values", "2 outcomes"],
        ),
        (
            GOOD.replace("prob = [0.5, 0.5]", "prob = [0.5, 0.6]"),
            &["noise.prob", "sum to 1.1"],
        ),
        (
            GOOD.replace("P.I.S = \"1 - k\"", "P.I.S = \"0.2\""),
            &["dynamics.P.I", "row sums to 0.9", "check grid Š_8"],
        ),
        (
            GOOD.replace("P.I.I = \"k\"", "P.I.I = \"k + 0.5 - mu.S\"")
                .replace("\"1 - k\"", "\"0.5 - k + mu.S\""),
            &[
                "dynamics.P.I.S",
                "negative probability",
                "μ = (S = 0.0000, I = 1.0000)",
            ],
        ),
        (
            GOOD.replace("S.u = [0.0, 1.0]", "S.u = []"),
            &["actions.S.u", "empty"],
        ),
        (
            GOOD.replace("S.u = [0.0, 1.0]", "S.u = [0.0, 1.0]\nS.v = [1.0]"),
            &["actions.S.v", "1 options", "same length"],
        ),
        (
            GOOD.replace("gamma = 0.5", "gamma = 1.5"),
            &["`gamma`", "(0, 1)"],
        ),
        (
            GOOD.replace("kind = \"kernel\"", "kind = \"graph\""),
            &["dynamics.kind", "map, kernel, rates"],
        ),
        (
            GOOD.replace("[params]", "[parameters]"),
            &["`parameters`", "unknown key"],
        ),
        (
            GOOD.replace("cost = \"mu.I\"", "cost = \"1/mu.I\""),
            &["reward.cost", "inf"],
        ),
        (
            GOOD.replace("P.S.S", "P.X.S"),
            &["dynamics.P.X", "not a state"],
        ),
        (GOOD.replace("name = \"m\"\n", ""), &["`name`", "missing"]),
    ];
    for (text, wants) in cases {
        let e = err(&text);
        for w in wants {
            assert!(e.contains(w), "`{w}` not in: {e}");
        }
        assert!(
            e.starts_with("model file bad.toml") || e.starts_with("malformed config bad.toml"),
            "{e}"
        );
    }
}

/// The load-time errors of names, rows, caps and numbers (src/model/declared/spec.rs, mod.rs,
/// src/model/formula/mod.rs), each on a one-line change of the template that loads: the error
/// names the file, the key of the offending entry and the reason. A check that let any of them
/// through would load the model (the template's test above shows it loads) and this test fails.
#[test]
fn names_rows_caps_and_non_finite_numbers_are_refused_by_key() {
    let cases: Vec<(String, &[&str])> = vec![
        // a name declared twice: a noise parameter shadowing a parameter, a state named twice
        (
            GOOD.replace("beta = [0.4, 0.8]", "beta = [0.4, 0.8]\nk = [0.1, 0.2]"),
            &["noise.k", "already a parameter"],
        ),
        (
            GOOD.replace("states = [\"S\", \"I\"]", "states = [\"S\", \"S\"]"),
            &["states[1]", "`S` is named twice"],
        ),
        // reserved names: `mu`, `a` and a function name are not parameter names
        (
            GOOD.replace("k = 0.7", "k = 0.7\nmu = 0.1"),
            &["params.mu", "not a parameter name"],
        ),
        (
            GOOD.replace("k = 0.7", "k = 0.7\nexp = 0.1"),
            &["params.exp", "not a parameter name"],
        ),
        (
            GOOD.replace("states = [\"S\", \"I\"]", "states = [\"S\", \"a\"]"),
            &["states[1]", "\"a\" is not a state name"],
        ),
        // a kernel without a row for I
        (
            GOOD.replace("P.I.I = \"k\"\n", "")
                .replace("P.I.S = \"1 - k\"\n", ""),
            &["dynamics.P.I", "missing", "every state needs a row"],
        ),
        // non-finite numbers: in a formula, a parameter, a noise value
        (
            GOOD.replace("cost = \"mu.I\"", "cost = \"1e999*mu.I\""),
            &["reward.cost", "`1e999` is not a finite number"],
        ),
        (
            GOOD.replace("P.I.I = \"k\"", "P.I.I = \"k + 0*1e400\""),
            &["dynamics.P.I.I", "`1e400` is not a finite number"],
        ),
        (
            GOOD.replace("k = 0.7", "k = inf"),
            &["params.k", "inf is not a finite number"],
        ),
        (
            GOOD.replace("beta = [0.4, 0.8]", "beta = [0.4, nan]"),
            &["noise.beta", "NaN is not a finite number"],
        ),
    ];
    for (text, wants) in cases {
        let e = err(&text);
        for w in wants {
            assert!(e.contains(w), "`{w}` not in: {e}");
        }
        assert!(e.starts_with("model file bad.toml"), "{e}");
    }
}

/// |Ã|·K ≤ 65 536 (`MAX_FEEDBACK_OUTCOMES`): 256·256 = 65 536 feedbacks are allowed alone (the
/// |Ã| cap is the same number) but refused with the template's two noise outcomes, naming
/// `noise` and the product; 128·256 feedbacks with the two outcomes, exactly at the cap, load.
#[test]
fn the_feedbacks_times_noise_outcomes_cap_is_refused_by_key() {
    use mfrl::model::declared::{MAX_FEEDBACKS, MAX_FEEDBACK_OUTCOMES};
    assert_eq!((MAX_FEEDBACKS, MAX_FEEDBACK_OUTCOMES), (65_536, 65_536));
    let opts = |n: usize| {
        (0..n)
            .map(|i| format!("{}.0", i % 2))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = GOOD.replace(
        "S.u = [0.0, 1.0]",
        &format!("S.u = [{}]\nI.v = [{}]", opts(256), opts(256)),
    );
    let e = err(&text);
    assert!(
        e.contains("`noise`") && e.contains("|Ã|·K = 65536·2 exceeds 65536"),
        "{e}"
    );
    // at the cap: 128·256·2 = 65 536 loads (a `>=` for `>` would refuse it)
    let m = Declared::from_toml(
        &GOOD.replace(
            "S.u = [0.0, 1.0]",
            &format!("S.u = [{}]\nI.v = [{}]", opts(128), opts(256)),
        ),
        "cap.toml",
    )
    .unwrap();
    assert_eq!(m.n_feedbacks() * m.noise_probs().len(), 65_536);
}

#[test]
fn a_map_that_leaves_the_simplex_is_refused_with_the_point() {
    let text = r#"
        name = "leak"
        states = ["A", "B"]
        gamma = 0.5
        [dynamics]
        kind = "map"
        next.A = "0.9*mu.A"
        next.B = "mu.B"
        [reward]
        reward = "mu.A"
    "#;
    let e = err(text);
    assert!(
        e.contains("dynamics.next")
            && e.contains("sums to 0.9875")
            && e.contains("μ = (A = 0.1250, B = 0.8750)"),
        "{e}"
    );
    let e = err(&text
        .replace("0.9*mu.A", "mu.A - 0.1")
        .replace("\"mu.B\"", "\"mu.B + 0.1\""));
    assert!(
        e.contains("dynamics.next.A") && e.contains("negative entry"),
        "{e}"
    );
}

#[test]
fn too_many_feedbacks_are_refused() {
    let mut text = String::from("name = \"big\"\nstates = [");
    let states: Vec<String> = (0..9).map(|i| format!("\"s{i}\"")).collect();
    text += &states.join(", ");
    text += "]\ngamma = 0.5\n[actions]\n";
    for i in 0..9 {
        text += &format!("s{i}.u = [0, 1, 2, 3]\n");
    }
    text += "[dynamics]\nkind = \"map\"\n";
    for i in 0..9 {
        text += &format!("next.s{i} = \"mu.s{i}\"\n");
    }
    text += "[reward]\nreward = \"0\"\n";
    let e = err(&text);
    assert!(
        e.contains("`actions`") && e.contains("exceeds 65536"),
        "{e}"
    );
}

#[test]
fn an_euler_step_beyond_the_largest_exit_rate_is_refused_with_the_largest_dt() {
    let text = std::fs::read_to_string(path("cyber.toml"))
        .unwrap()
        .replace("dt = 0.2", "dt = 0.9");
    let e = err(&text);
    // the largest exit rate is DS's: v_H q_inf_D + max(β_DD, β_UD) + λ = 1.44, so Δt ≤ 1/1.44
    assert!(
        e.contains("dynamics.dt") && e.contains("(0, 0.694444]") && e.contains("DS"),
        "{e}"
    );
    let e = err(&text.replace("rate.DI.DS = \"q_rec_D\"", "rate.DI.DS = \"q_rec_D - 0.6\""));
    assert!(
        e.contains("dynamics.rate.DI.DS") && e.contains("negative rate"),
        "{e}"
    );
    let e = err(&text
        .replace("rate.DI.DI", "x")
        .replace("rate.DI.DS = \"q_rec_D\"", "rate.DI.DI = \"q_rec_D\""));
    assert!(
        e.contains("dynamics.rate.DI.DI") && e.contains("to itself"),
        "{e}"
    );
}

/// The check grid Š_m of the load-time checks is the largest m ≤ 8 whose points times |Ã|·K
/// are at most the budget of 4·10⁶ evaluations. Sixteen states, |Ã| = 2 and K = 5 (|Ã|·K = 10):
/// |Š_8| = C(23, 15) = 490 314 gives 4 903 140 evaluations, over the budget, and
/// |Š_7| = C(22, 15) = 170 544 gives 1 705 440, within it, so m = 7. (|Ã| + K = 7 would keep
/// Š_8: 3 432 198.) The template, with |Ã|·K = 4 on two states, keeps m = 8.
#[test]
fn the_check_grid_is_the_finest_within_the_evaluation_budget() {
    use mfrl::model::declared::{CHECK_BUDGET, CHECK_GRID};
    assert_eq!((CHECK_GRID, CHECK_BUDGET), (8, 4_000_000));
    let states: Vec<String> = (0..16).map(|i| format!("s{i}")).collect();
    let mut text = format!(
        "name = \"wide\"\nstates = [{}]\ngamma = 0.5\n",
        states
            .iter()
            .map(|s| format!("\"{s}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );
    text += "[noise]\nprob = [0.2, 0.2, 0.2, 0.2, 0.2]\n[actions]\ns0.u = [0, 1]\n";
    text += "[dynamics]\nkind = \"map\"\n";
    for s in &states {
        text += &format!("next.{s} = \"mu.{s}\"\n");
    }
    text += "[reward]\nreward = \"mu.s0 - 0.1*a.s0.u\"\n";
    let m = Declared::from_toml(&text, "wide.toml").unwrap();
    assert_eq!((m.n_feedbacks(), m.noise_probs().len()), (2, 5));
    assert_eq!(
        (
            SimplexGrid::new(8, 16).unwrap().size(),
            SimplexGrid::new(7, 16).unwrap().size()
        ),
        (490_314, 170_544)
    );
    assert_eq!(m.check_grid(), 7);
    let good = Declared::from_toml(GOOD, "good.toml").unwrap();
    assert_eq!(good.check_grid(), 8);
}

/// Where a load-time check fails, the error says at which point, feedback and noise outcome:
/// a start of the model (off the check grid) is named as one, the feedback and the outcome are
/// the ones whose programs failed (each (ã, e) has its own), and a probability of exactly
/// −10⁻¹² (the tolerance NEG_TOL) is accepted where −2·10⁻¹² is not.
#[test]
fn a_failed_check_names_the_start_the_feedback_and_the_outcome() {
    // negative only near μ_S = 0.3: no point of Š_8 (μ_S = k/8) comes within 0.001 of it
    let near = GOOD
        .replace(
            "P.I.I = \"k\"",
            "P.I.I = \"1 - (mu.S - 0.3)*(mu.S - 0.3) + 1e-6\"",
        )
        .replace(
            "P.I.S = \"1 - k\"",
            "P.I.S = \"(mu.S - 0.3)*(mu.S - 0.3) - 1e-6\"",
        );
    assert!(Declared::from_toml(&near, "near.toml").is_ok());
    let e = err(&format!("starts = [[0.3, 0.7]]\n{near}"));
    assert!(
        e.contains("dynamics.P.I.S")
            && e.contains("negative probability")
            && e.contains("μ = (S = 0.3000, I = 0.7000) (a start of the model)"),
        "{e}"
    );
    // negative only for the feedback u = 1 under the second noise outcome (c = 1)
    let text = GOOD
        .replace("beta = [0.4, 0.8]", "beta = [0.4, 0.8]\nc = [0.0, 1.0]")
        .replace(
            "P.S.S = \"1 - beta*mu.I*a.S.u\"",
            "P.S.S = \"1 - beta*mu.I*a.S.u + 0.5*c*a.S.u\"",
        )
        .replace(
            "P.S.I = \"beta*mu.I*a.S.u\"",
            "P.S.I = \"beta*mu.I*a.S.u - 0.5*c*a.S.u\"",
        );
    let e = err(&text);
    assert!(
        e.contains("dynamics.P.S.I")
            && e.contains("negative probability")
            && e.contains("a point of the check grid Š_8")
            && e.contains("feedback (S: 1, I: 0), noise outcome 1"),
        "{e}"
    );
    // the tolerance's edge: −10⁻¹² is allowed, −2·10⁻¹² is not
    let edge = GOOD
        .replace("P.I.I = \"k\"", "P.I.I = \"1 + 1e-12\"")
        .replace("P.I.S = \"1 - k\"", "P.I.S = \"-1e-12\"");
    assert!(Declared::from_toml(&edge, "edge.toml").is_ok());
    let e = err(&edge.replace("1e-12", "2e-12"));
    assert!(
        e.contains("dynamics.P.I.S") && e.contains("negative probability (-2e-12)"),
        "{e}"
    );
}

/// A two-state rates model whose exit rate 3·μ_S·μ_I has its sup 3/4 at μ_S = 1/2, a point of
/// every check grid (the sampled lower bound). Its enclosure over the boxes of Š_m (half-width
/// 1/m around each point, proofs/theorem2.md T9) is largest around that point:
/// U_m = 3·((m/2 + 1)/m)², rounded outwards: U_8 = 1.171875, U_16 = 0.94921875,
/// U_32 = 0.8466796875, U_64 = 0.797607421875. The load refines the cover (doubling m, up to 64)
/// while Δt·U_m > 1 ≥ Δt·(the sampled rate), and keeps the smallest bound.
fn rates_text(dt: f64) -> String {
    format!(
        "name = \"r\"\nstates = [\"S\", \"I\"]\ndiscount = 0.5\n[dynamics]\nkind = \"rates\"\n\
         dt = {dt:?}\nscheme = \"euler\"\nrate.S.I = \"3*mu.S*mu.I\"\nrate.I.S = \"0.5\"\n\
         [reward]\ncost = \"mu.I\"\n"
    )
}

/// `hi` is `want` rounded outwards by at most a few floats (relative 10⁻¹⁴).
fn near_above(hi: f64, want: f64) -> bool {
    hi >= want && hi <= want * (1.0 + 1e-14)
}

#[test]
fn the_exit_rate_bound_is_refined_until_it_decides_the_step() {
    let load = |dt: f64| Declared::from_toml(&rates_text(dt), "r.toml");
    let bound = |dt: f64| load(dt).unwrap().max_exit_rate().unwrap();
    // Δt·U_8 ≤ 1: no refinement
    let u8 = bound(0.1);
    assert!(near_above(u8, 1.171875), "{u8}");
    // the same rate through 1 − μ: (1 − μ_S)(1 − μ_I) = μ_I·μ_S on the simplex, but its enclosure
    // reads the boxes' lower ends ((c − 1)/m), and gives the same U_8
    let lower_ends = rates_text(0.1).replace("3*mu.S*mu.I", "3*(1 - mu.S)*(1 - mu.I)");
    let q = Declared::from_toml(&lower_ends, "r.toml")
        .unwrap()
        .max_exit_rate()
        .unwrap();
    assert!(near_above(q, 1.171875), "{q}");
    // Δt = 1.1: U_8 and U_16 cannot decide (1.29, 1.04), U_32 can (0.93)
    let u32 = bound(1.1);
    assert!(near_above(u32, 0.8466796875), "{u32}");
    // Δt·U_m = 1 exactly decides at once (the bound then leaves I + ΔtR's diagonal ≥ 0: still
    // stochastic)
    let mut dt = 1.0 / u8;
    while dt * u8 > 1.0 {
        dt = dt.next_down();
    }
    assert_eq!(dt * u8, 1.0, "no Δt with Δt·U_8 = 1 in f64 near {dt}");
    assert_eq!(bound(dt).to_bits(), u8.to_bits());
    // Δt = 1.3: U_64 still cannot decide (1.037), and the cover stops at Š_64
    let e = load(1.3).unwrap_err().to_string();
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 1.253750] for the Euler scheme")
            && e.contains("a certified bound 0.797607")
            && e.contains("the largest sampled one is 0.750000"),
        "{e}"
    );
    // beyond the sampled rate: refused at once, with the sampled rate's Δt
    let e = load(1.4).unwrap_err().to_string();
    assert!(
        e.contains("allowed (0, 1.333333]") && e.contains("of S"),
        "{e}"
    );
}

/// The refinement stops where the next cover's points times |Ã|·K exceed 4× the check budget
/// (1.6·10⁷): ten states, |Ã| = 2 and K = 4, the exit rate 4·μ_0·μ_1 (sampled sup 1 at
/// μ_0 = μ_1 = 1/2, enclosure 4·(5/8)² = 1.5625 on Š_8). At Δt = 0.85 the bound on Š_8 cannot
/// decide (1.33), and Š_16 would cost |Š_16|·8 = C(25, 9)·8 = 16 343 800 evaluations, so the
/// load stops with the bound of Š_8 and refuses Δt, naming both bounds.
#[test]
fn the_exit_rate_refinement_stops_at_the_budget() {
    let states: Vec<String> = (0..10).map(|i| format!("s{i}")).collect();
    let text =
        format!(
        "name = \"r10\"\nstates = [{}]\ndiscount = 0.5\n[noise]\nprob = [0.25, 0.25, 0.25, 0.25]\n\
         [actions]\ns0.u = [0, 1]\n[dynamics]\nkind = \"rates\"\ndt = 0.85\nscheme = \"euler\"\n\
         rate.s0.s1 = \"4*mu.s0*mu.s1\"\n[reward]\ncost = \"mu.s1 + 0.1*a.s0.u\"\n",
        states.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ")
    );
    assert_eq!(SimplexGrid::new(16, 10).unwrap().size(), 2_042_975);
    let e = err(&text);
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 0.640000] for the Euler scheme")
            && e.contains("a certified bound 1.562500")
            && e.contains("the largest sampled one is 1.000000"),
        "{e}"
    );
    // with Δt = 0.6 the bound of Š_8 decides
    let m = Declared::from_toml(&text.replace("dt = 0.85", "dt = 0.6"), "r10.toml").unwrap();
    assert_eq!(m.check_grid(), 8);
    assert!(near_above(m.max_exit_rate().unwrap(), 1.5625));
}

/// One refinement, then the budget: nine states, K = 6, the exit rate 4·μ_0·μ_1, Δt = 0.85.
/// U_8 = 1.5625 cannot decide (1.33); Š_16 costs |Š_16|·6 = C(24, 8)·6 = 4 412 826 evaluations,
/// within 1.6·10⁷ (though over the check budget of 4·10⁶), and gives U_16 = 4·(9/16)² = 1.265625,
/// which cannot decide either (1.08); Š_32 would cost C(40, 8)·6 = 461 428 110 (and its
/// 76 904 685 points are over the simplex grid's own cap of 5·10⁷, which must stop the
/// refinement, not fail the load). So the load refuses Δt with the bound of Š_16.
#[test]
fn the_exit_rate_refinement_goes_past_the_check_budget_up_to_four_times_it() {
    let states: Vec<String> = (0..9).map(|i| format!("s{i}")).collect();
    let text = format!(
        "name = \"r9\"\nstates = [{}]\ndiscount = 0.5\n[noise]\nprob = [{}]\n\
         [dynamics]\nkind = \"rates\"\ndt = 0.85\nscheme = \"euler\"\n\
         rate.s0.s1 = \"4*mu.s0*mu.s1\"\n[reward]\ncost = \"mu.s1\"\n",
        states
            .iter()
            .map(|s| format!("\"{s}\""))
            .collect::<Vec<_>>()
            .join(", "),
        vec!["0.125"; 2]
            .into_iter()
            .chain(vec!["0.1875"; 4])
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert_eq!(SimplexGrid::new(16, 9).unwrap().size(), 735_471);
    assert!(SimplexGrid::new(32, 9).is_err());
    let e = err(&text);
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 0.790123] for the Euler scheme")
            && e.contains("a certified bound 1.265625")
            && e.contains("the largest sampled one is 1.000000"),
        "{e}"
    );
}

/// The edges of the step's checks, where Δt·(rate) is exactly 1 (Euler) or 10⁶ (expm) in f64:
/// allowed (Euler's I + ΔtR then has a zero diagonal and is still stochastic; expm's
/// uniformization takes 10⁶ sub-steps), and refused above: by the certified bound one float
/// above, by the sampled rate itself two floats above.
#[test]
fn the_step_checks_allow_their_edges() {
    let text = |rate: &str, dt: f64, scheme: &str| {
        format!(
            "name = \"e\"\nstates = [\"S\", \"I\"]\ndiscount = 0.5\n[dynamics]\nkind = \"rates\"\n\
             dt = {dt:?}\nscheme = \"{scheme}\"\nrate.S.I = \"{rate}\"\n[reward]\ncost = \"mu.I\"\n"
        )
    };
    let load = |t: String| Declared::from_toml(&t, "e.toml");
    // Euler with a constant rate 3: the sampled rate is 3, its enclosure 3 rounded up one float;
    // Δt = fl(1/3) gives Δt·3 = 1 and Δt·(3 + ulp) = 1 in f64
    let third = 1.0f64 / 3.0;
    let up = 3.0f64.next_up();
    assert_eq!((third * 3.0, third * up), (1.0, 1.0));
    let m = load(text("3", third, "euler")).unwrap();
    assert_eq!(m.max_exit_rate(), Some(up));
    // one float above: Δt·3 = 1 + 2⁻⁵³ rounds to 1, Δt·(3 + ulp) = 1 + 2⁻⁵² does not
    let e = load(text("3", third.next_up(), "euler"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 0.333333]")
            && e.contains("a certified bound 3.000000"),
        "{e}"
    );
    // two floats above: Δt·3 = 1 + 2⁻⁵², over 1 at the sampled rate
    let e = load(text("3", third.next_up().next_up(), "euler"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("allowed (0, 0.333333]") && e.contains("the exit rate 3.000000 of S"),
        "{e}"
    );
    // expm with a constant rate 10⁶: Δt = 1 − 2⁻⁵³ gives Δt·(10⁶ + ulp) = 10⁶ in f64
    let q = 1e6f64.next_up();
    let dt = 1.0f64.next_down();
    assert_eq!(dt * q, 1e6);
    let m = load(text("1e6", dt, "expm")).unwrap();
    assert_eq!(m.max_exit_rate(), Some(q));
    let e = load(text("1e6", 1.0, "expm")).unwrap_err().to_string();
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 1.000000e0] for the exponential scheme")
            && e.contains("q ≤ 1000000.000000"),
        "{e}"
    );
    // expm with a rate the boxes cannot bound (a pole at μ_S = 0.3, between the grid's points):
    // refused whatever Δt
    let pole = "1/((mu.S - 0.3)*(mu.S - 0.3))";
    let e = load(text(pole, 1e-9, "expm")).unwrap_err().to_string();
    assert!(
        e.contains("dynamics.dt")
            && e.contains("for the exponential scheme")
            && e.contains("q ≤ inf"),
        "{e}"
    );
}

/// A map's entries may dip to −10⁻¹² (NEG_TOL) and no further.
#[test]
fn a_map_entry_may_be_negative_up_to_the_tolerance() {
    let text = |eps: &str| {
        two_state_map(
            "",
            &format!("mu.A - {eps}"),
            &format!("mu.B + {eps}"),
            "mu.A",
        )
    };
    assert!(Declared::from_toml(&text("1e-12"), "m.toml").is_ok());
    let e = err(&text("2e-12"));
    assert!(
        e.contains("dynamics.next.A") && e.contains("negative entry (-2e-12)"),
        "{e}"
    );
}

/// A rates model whose rates depend on the feedback and the noise outcome (|Ã| = 2, K = 4):
/// r_SI = (1 + c_e)(0.5 + u_j), a constant per (ã, e), largest (3) only at (u = 1, c = 1), the
/// pair (ã_1, e_2), and r_IS = 0.25 + c_e·μ_S. Each (ã, e) has its own programs, flows, sampled
/// rate and enclosure: the Euler step is μ + Δt·(inflows − outflows) for each of the eight, the
/// certified bound is 3 rounded up one float, and the refusal of a long step names that pair's
/// feedback. (With K = 4 the pair (ã_1, e_2) is not among those that a wrong index into the
/// |Ã|·K pairs reaches: j = je·K gives ã_0 only, j = e = je mod K gives (ã_1, e_1) and
/// (ã_1, e_3), |Ã| + K = 6 pairs stop before it.)
#[test]
fn rates_under_every_feedback_and_noise_outcome_are_read_for_their_own_pair() {
    let text = |dt: f64| {
        format!(
            "name = \"rj\"\nstates = [\"S\", \"I\"]\ndiscount = 0.5\n[noise]\nprob = [0.1, 0.2, 0.3, 0.4]\n\
             c = [0.0, 0.25, 1.0, 0.5]\n[actions]\nS.u = [0, 1]\n[dynamics]\nkind = \"rates\"\n\
             dt = {dt:?}\nscheme = \"euler\"\nrate.S.I = \"(1 + c)*(0.5 + a.S.u)\"\n\
             rate.I.S = \"0.25 + c*mu.S\"\n[reward]\ncost = \"mu.I\"\n"
        )
    };
    let m = Declared::from_toml(&text(0.1), "rj.toml").unwrap();
    assert_eq!((m.n_feedbacks(), m.noise_probs().len()), (2, 4));
    assert_eq!(m.max_exit_rate(), Some(3.0f64.next_up()));
    let c = [0.0, 0.25, 1.0, 0.5];
    let mut out = [0.0; 2];
    for mu in [[1.0, 0.0], [0.3, 0.7], [0.0, 1.0]] {
        for j in 0..2 {
            for (e, &ce) in c.iter().enumerate() {
                let r_si: f64 = (1.0 + ce) * (0.5 + j as f64);
                let r_is: f64 = 0.25 + ce * mu[0];
                let (f_si, f_is) = (r_si * mu[0], r_is * mu[1]);
                let want = [mu[0] + 0.1 * (f_is - f_si), mu[1] + 0.1 * (f_si - f_is)];
                m.step(&mu, j, e, &mut out);
                assert_eq!(
                    out.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "μ = {mu:?}, ã = {j}, e = {e}: {out:?} vs {want:?}"
                );
            }
        }
    }
    let e = err(&text(0.5));
    assert!(
        e.contains("dynamics.dt")
            && e.contains("allowed (0, 0.333333] for the Euler scheme")
            && e.contains("the exit rate 3.000000 of S")
            && e.contains("feedback 1"),
        "{e}"
    );
}

/// Two rates out of one state add up in its exit rate (S → I at 1, S → R at 2: 3, rounded up
/// at each sum); and at a tie (a constant rate, the same at every point) the witness named is
/// the first point of Š_8 in rank order.
#[test]
fn the_exit_rate_sums_a_states_outflows_and_names_the_first_witness() {
    let text = |dt: f64| {
        format!(
            "name = \"r3\"\nstates = [\"S\", \"I\", \"R\"]\ndiscount = 0.5\n[dynamics]\nkind = \"rates\"\n\
             dt = {dt:?}\nscheme = \"euler\"\nrate.S.I = \"1\"\nrate.S.R = \"2\"\nrate.I.R = \"0.5\"\n\
             [reward]\ncost = \"mu.I\"\n"
        )
    };
    let q = Declared::from_toml(&text(0.1), "r3.toml")
        .unwrap()
        .max_exit_rate()
        .unwrap();
    assert!(q >= 3.0 && q <= 3.0f64.next_up().next_up(), "{q}");
    let first = SimplexGrid::new(8, 3).unwrap().point(0);
    let e = err(&text(0.5));
    let at = format!(
        "the exit rate 3.000000 of S μ = (S = {:.4}, I = {:.4}, R = {:.4}), feedback 0",
        first[0], first[1], first[2]
    );
    assert!(e.contains(&at), "`{at}` not in: {e}");
}

/// The reward's range over the simplex: exact at the vertices for a reward affine in μ (the
/// boxes' enclosure of 2μ_A + μ_B would be [0.75, 2.25]), the boxes' enclosure otherwise (μ_A·μ_B:
/// [0, 1/4] on the simplex, (5/8)² = 0.390625 on the box around (1/2, 1/2), each end rounded
/// outwards), and refused where the enclosure is unbounded (exp(700·(μ_A + μ_B)) is e^700 on the
/// simplex, but its boxes reach e^875, over f64's range).
#[test]
fn the_reward_range_is_exact_for_affine_rewards_and_enclosed_otherwise() {
    let text = |reward: &str| two_state_map("", "mu.A", "mu.B", reward);
    let range = |reward: &str| {
        Declared::from_toml(&text(reward), "w.toml")
            .unwrap()
            .reward_range()
    };
    assert_eq!(range("2*mu.A + mu.B"), (1.0, 2.0));
    let (lo, hi) = range("mu.A*mu.B");
    assert!(lo <= 0.0 && lo > -1e-300, "{lo}");
    assert!(near_above(hi, 0.390625), "{hi}");
    let e = err(&text("exp(700*mu.A + 700*mu.B)"));
    assert!(
        e.contains("reward.reward")
            && e.contains("could not be bounded on the simplex")
            && e.contains("Š_8 is ["),
        "{e}"
    );
    // an enclosure with one undefined end is no bound either: 10³⁰⁹ folds to +∞, and
    // exp(−(∞ − 1/(μ_A − 0.3)²)) is 0 at every check point (μ_A = k/8), but on a box around the
    // pole ∞ − [−∞, ∞] has the lower end ∞ − ∞ (NaN), and the exponential of its negation
    // encloses to [−5·10⁻³²⁴, NaN] (every other box gives [−5·10⁻³²⁴, 5·10⁻³²⁴])
    let e = err(&text("exp(-(1e308*10 - 1/((mu.A - 0.3)*(mu.A - 0.3))))"));
    assert!(
        e.contains("reward.reward") && e.contains("could not be bounded on the simplex"),
        "{e}"
    );
}

/// A reward that reads a noise parameter is the expectation over the noise outcomes; one that
/// does not is read once per feedback, whatever K.
#[test]
fn a_noisy_reward_is_averaged_and_a_plain_one_read_per_feedback() {
    let text = |reward: &str| {
        two_state_map(
            "[noise]\nprob = [0.2, 0.3, 0.5]\nc = [0.0, 0.5, 1.0]\n[actions]\nA.u = [0, 1]\n",
            "(1 - 0.1*c)*mu.A",
            "mu.B + 0.1*c*mu.A",
            reward,
        )
    };
    let mu = [0.6, 0.4];
    let m = Declared::from_toml(&text("c*mu.A - 0.1*a.A.u"), "n.toml").unwrap();
    for j in 0..2 {
        let want = 0.2 * (0.0 * 0.6 - 0.1 * j as f64)
            + 0.3 * (0.5 * 0.6 - 0.1 * j as f64)
            + 0.5 * (1.0 * 0.6 - 0.1 * j as f64);
        // the same operations in the same order as the load's average: the same bits
        assert_eq!(m.reward(&mu, j).to_bits(), want.to_bits(), "ã = {j}");
    }
    let m = Declared::from_toml(&text("mu.A - 0.1*a.A.u"), "n.toml").unwrap();
    assert_eq!(m.reward(&mu, 0), 0.6);
    assert_eq!(m.reward(&mu, 1), 0.6 - 0.1);
    // read once, not averaged: the average 0.2·0.9 + 0.3·0.9 + 0.5·0.9 is 0.9000000000000001
    assert_eq!(m.reward(&[0.9, 0.1], 0).to_bits(), 0.9f64.to_bits());
}

/// The load refuses a formula whose compiled program needs a stack deeper than MAX_STACK (160),
/// and accepts one that needs exactly 160. Nesting within the parser's 64 levels reaches past it:
/// each level of `mu.A < mu.B + mu.A*(…)` holds three pending operands.
#[test]
fn a_formula_deeper_than_the_stack_limit_is_refused_and_one_at_it_loads() {
    use mfrl::model::formula::{parse, MAX_STACK};
    assert_eq!(MAX_STACK, 160);
    let names = |n: &str| match n {
        "mu.A" => Some(0),
        "mu.B" => Some(1),
        _ => None,
    };
    let nested = |n: usize, inner: &str| {
        format!(
            "{}{inner}{}",
            "mu.A < mu.B + mu.A*(".repeat(n),
            ")".repeat(n)
        )
    };
    let inners = ["mu.A", "mu.A - mu.B*mu.A", "mu.A - mu.B*(mu.A - mu.B*mu.A)"];
    let find = |depth: usize| {
        (1..=63)
            .flat_map(|n| inners.iter().map(move |i| nested(n, i)))
            .find(|f| parse(f, &names).unwrap().compile().stack == depth)
            .unwrap_or_else(|| panic!("no formula of the family compiles to a stack of {depth}"))
    };
    let model = |f: &str| two_state_map("", "mu.A", "mu.B", f);
    assert!(Declared::from_toml(&model(&find(160)), "s.toml").is_ok());
    let e = err(&model(&find(161)));
    assert!(
        e.contains("reward.reward") && e.contains("needs a stack of 161 (more than 160)"),
        "{e}"
    );
}

/// A rates model under the exponential scheme has no polynomial step, so its constants go
/// through the interval bounds, where the step reward is −Δt·cost: cost μ_I at Δt = 0.1 gives
/// f̃ = −0.1·μ_I, whose gradient along the unit tangent (1, −1)/√2 is 0.1/√2.
#[test]
fn an_expm_model_is_not_quadratic_and_its_reward_constant_carries_dt() {
    let text =
        "name = \"x\"\nstates = [\"S\", \"I\"]\ndiscount = 0.5\n[dynamics]\nkind = \"rates\"\n\
                dt = 0.1\nscheme = \"expm\"\nrate.S.I = \"0.5 + mu.I\"\nrate.I.S = \"0.3\"\n\
                [reward]\ncost = \"mu.I\"\n";
    let m = Declared::from_toml(text, "x.toml").unwrap();
    assert!(!m.is_quadratic());
    // L_Φ is estimated: the exponential scheme's step has no formula to bound
    let lphi = lipschitz_phi(&m);
    assert!(
        !lphi.certified() && lphi.how.contains("exponential scheme"),
        "{}",
        lphi.how
    );
    let lf = lipschitz_f(&m);
    let want = 0.1 / 2f64.sqrt();
    assert!(lf.certified(), "{}", lf.how);
    // a proved bound: at least the constant (less the closed form's rounding) and within the
    // branch and bound's target of 1 % above the largest sample (where it stops here, not on
    // stagnation or its budget)
    assert!(
        lf.value >= want * (1.0 - 1e-12) && lf.value <= 1.01 * want,
        "{} vs {want}",
        lf.value
    );
    // the same model under Euler is quadratic (μ + Δt·(rates affine in μ)·μ)
    let e = Declared::from_toml(&text.replace("expm", "euler"), "x.toml").unwrap();
    assert!(e.is_quadratic());
}

/// A rates model under Euler with a rate that is not a polynomial: its step μ + Δt·(flows) is a
/// formula, so L_Φ is a proved bound. With r_SI = exp(μ_I), r_IS = 0.3 and Δt = 0.1, along the
/// unit tangent Φ_I(x) = x + 0.1·(eˣ(1 − x) − 0.3x) for x = μ_I, whose derivative
/// 1 − 0.1·(x·eˣ + 0.3) decreases from 0.97 at x = 0 to 0.698 at x = 1: L_Φ = 0.97.
#[test]
fn an_euler_rates_model_that_is_not_polynomial_has_a_certified_step_constant() {
    let text =
        "name = \"e\"\nstates = [\"S\", \"I\"]\ndiscount = 0.5\n[dynamics]\nkind = \"rates\"\n\
                dt = 0.1\nscheme = \"euler\"\nrate.S.I = \"exp(mu.I)\"\nrate.I.S = \"0.3\"\n\
                [reward]\ncost = \"mu.I\"\n";
    let m = Declared::from_toml(text, "e.toml").unwrap();
    assert!(!m.is_quadratic());
    let l = lipschitz_phi(&m);
    assert!(l.certified(), "{}", l.how);
    // a proved bound, within the branch and bound's target of 1 % above the largest sample (where
    // it stops here, not on stagnation or its budget)
    assert!(
        l.value >= 0.97 - 1e-12 && l.value <= 1.01 * 0.97,
        "{}",
        l.value
    );
}

/// What `is_quadratic` and `discontinuous` say, which choose the constants' method: a map with a
/// reward of degree 2 is quadratic and one of degree 3 is not; a model with no comparison on μ
/// is continuous, one with a comparison names its formula.
#[test]
fn the_analysis_flags_degree_and_comparisons() {
    let text = |reward: &str, next_a: &str, next_b: &str| two_state_map("", next_a, next_b, reward);
    let load = |t: String| Declared::from_toml(&t, "q.toml").unwrap();
    let m = load(text("mu.A*mu.B", "mu.A", "mu.B"));
    assert!(m.is_quadratic());
    assert_eq!(m.discontinuous(), None);
    let m = load(text("mu.A*mu.A*mu.B", "mu.A", "mu.B"));
    assert!(!m.is_quadratic());
    let m = load(text(
        "mu.A",
        "mu.A + 0.1*mu.B*(mu.A > 0.5)",
        "mu.B - 0.1*mu.B*(mu.A > 0.5)",
    ));
    assert_eq!(m.discontinuous(), Some("dynamics.next.A"));
}

/// A reward that reads no noise parameter has the same certified constant whatever the noise
/// law: the noise enters its bound only through the rewards that read it (a non-polynomial
/// reward, so that the constant comes from the interval bound).
#[test]
fn a_noise_free_reward_has_the_same_constant_under_any_noise_law() {
    let text = |noise: &str| two_state_map(noise, "mu.A", "mu.B", "exp(mu.A)");
    let one = Declared::from_toml(&text(""), "k.toml").unwrap();
    let three = Declared::from_toml(
        &text("[noise]\nprob = [0.1, 0.2, 0.7]\nc = [0.0, 0.5, 1.0]\n"),
        "k.toml",
    )
    .unwrap();
    let (a, b) = (lipschitz_f(&one), lipschitz_f(&three));
    assert!(a.certified() && b.certified(), "{} / {}", a.how, b.how);
    assert_eq!(
        a.value.to_bits(),
        b.value.to_bits(),
        "{} vs {}",
        a.value,
        b.value
    );
    // e^1 / √2, the gradient's largest tangent part, at the vertex μ_A = 1; a proved bound, within
    // the branch and bound's target of 1 % above the largest sample (where it stops here)
    let want = 1f64.exp() / 2f64.sqrt();
    assert!(
        a.value >= want * (1.0 - 1e-12) && a.value <= 1.01 * want,
        "{}",
        a.value
    );
}

/// Estimated constants (a comparison on μ): the largest central difference over Š_16, moved
/// inside the simplex. Φ_A = 0.8μ_A + 0.1μ_B·1(μ_A > 0.3) has slope 0.8 below the jump and 0.7
/// above it along the unit tangent, so L_Φ = 0.8 (no point of Š_16, moved inside, has the jump
/// within its difference step); the reward 0.6μ_A + 0.2·1(μ_A > 0.3) has L_f̃ = 0.6/√2.
#[test]
fn estimated_constants_are_the_largest_central_differences() {
    // two noise outcomes with the same law (K = 2 > |Ã| = 1): L_Φ = Σ_e p_e·0.8 = 0.8
    let text = two_state_map(
        "[noise]\nprob = [0.5, 0.5]\nc = [0.0, 1.0]\n",
        "0.8*mu.A + 0.1*mu.B*(mu.A > 0.3)",
        "mu.B + 0.2*mu.A - 0.1*mu.B*(mu.A > 0.3)",
        "0.6*mu.A + 0.2*(mu.A > 0.3)",
    );
    let m = Declared::from_toml(&text, "j.toml").unwrap();
    let (lphi, lf) = (lipschitz_phi(&m), lipschitz_f(&m));
    assert!(!lphi.certified() && !lf.certified());
    // a central difference of a map linear on its side of the jump is exact but for rounding,
    // about ε/h ≈ 10⁻¹² with the step h = 2.5·10⁻⁴
    assert!((lphi.value - 0.8).abs() < 1e-9, "{}", lphi.value);
    let want_f = 0.6 / 2f64.sqrt();
    assert!((lf.value - want_f).abs() < 1e-9, "{} vs {want_f}", lf.value);
}

/// A certified constant whose sup lies between the points where the branch and bound starts:
/// the reward u·e^{−400u²} with u = μ_A − 1/16 has derivative e^{−400u²}(1 − 800u²), of largest
/// modulus 1 at u = 0, midway between two points of Š_8 (μ_A = 0 and 1/8), where its modulus is
/// 2.125·e^{−1.5625} = 0.445 (its other extremes, at u² = 3/800, are −2e^{−1.5} = −0.446). So
/// L_f̃ = 1/√2, and a bound under it would drop the boxes the search split instead of searching
/// them. The bound stops on its target, within 1 % above the largest sample.
#[test]
fn a_certified_constant_finds_a_sup_between_the_starting_points() {
    let text = two_state_map(
        "",
        "mu.A",
        "mu.B",
        "(mu.A - 0.0625)*exp(-400*(mu.A - 0.0625)*(mu.A - 0.0625))",
    );
    let m = Declared::from_toml(&text, "b.toml").unwrap();
    let lf = lipschitz_f(&m);
    let want = 1.0 / 2f64.sqrt();
    assert!(lf.certified(), "{}", lf.how);
    assert!(
        lf.value >= want * (1.0 - 1e-12) && lf.value <= 1.01 * want,
        "{} vs {want} ({})",
        lf.value,
        lf.how
    );
}

/// Where the estimate samples: at the points of Š_16 moved a fraction δ = 10⁻³ towards the centre,
/// μ → (1 − δ)μ + δ/d, with the difference step h = δ/(2d) along the unit tangent. For the reward
/// μ_A³ (+ a jump at μ_A = 0.3 that makes it estimated), the central difference at x = μ_A along
/// (1, −1)/√2 is 3x²/√2 + h²/(2√2) exactly, largest at the vertex, moved to x = 1 − δ/2 = 0.9995;
/// h = 2.5·10⁻⁴ puts 2.2·10⁻⁸ in the h² term. The difference's rounding is about ε/h ≈ 10⁻¹².
#[test]
fn estimates_sample_inside_the_simplex_with_the_documented_step() {
    let text = two_state_map("", "mu.A", "mu.B", "mu.A*mu.A*mu.A + 0.1*(mu.A > 0.3)");
    let m = Declared::from_toml(&text, "c3.toml").unwrap();
    let lf = lipschitz_f(&m);
    assert!(!lf.certified());
    let (x, h, r2) = (0.9995f64, 2.5e-4f64, 2f64.sqrt());
    let want = 3.0 * x * x / r2 + h * h / (2.0 * r2);
    assert!((lf.value - want).abs() < 1e-10, "{} vs {want}", lf.value);
}

/// Certified constants of a three-state map that is linear on the boxes (Φ = Mμ with every entry
/// of M in (0, 1), under a clamp that makes it non-polynomial but that no box reaches): the bound
/// is ‖M·B‖₂ for an orthonormal basis B of the tangent space, up to its rounding, and the reward
/// μ_A + 2μ_B has L_f̃ = ‖(1, 2, 0) − 1‖₂ = √2.
#[test]
fn a_linear_three_state_map_has_its_operator_norm_as_constant() {
    let m_cols = [[0.6, 0.3, 0.1], [0.1, 0.7, 0.2], [0.2, 0.2, 0.6]]; // column x: M[·][x]
    let names = ["A", "B", "C"];
    let mut text = String::from(
        "name = \"l3\"\nstates = [\"A\", \"B\", \"C\"]\ngamma = 0.5\n[dynamics]\nkind = \"map\"\n",
    );
    for (y, name) in names.iter().enumerate() {
        text += &format!(
            "next.{name} = \"clamp({}*mu.A + {}*mu.B + {}*mu.C, 0, 1)\"\n",
            m_cols[0][y], m_cols[1][y], m_cols[2][y]
        );
    }
    text += "[reward]\nreward = \"mu.A + 2*mu.B\"\n";
    let model = Declared::from_toml(&text, "l3.toml").unwrap();
    assert!(!model.is_quadratic());
    // σ_max(M·B), B = [(1, −1, 0)/√2, (1, 1, −2)/√6], from the 2 × 2 Gram matrix
    let (s2, s6) = (2f64.sqrt(), 6f64.sqrt());
    let b = [[1.0 / s2, -1.0 / s2, 0.0], [1.0 / s6, 1.0 / s6, -2.0 / s6]];
    let mb: Vec<[f64; 3]> = b
        .iter()
        .map(|v| {
            let mut out = [0.0; 3];
            for (y, o) in out.iter_mut().enumerate() {
                *o = (0..3).map(|x| m_cols[x][y] * v[x]).sum();
            }
            out
        })
        .collect();
    let dot = |u: &[f64; 3], w: &[f64; 3]| u.iter().zip(w).map(|(p, q)| p * q).sum::<f64>();
    let (ga, gb, gc) = (
        dot(&mb[0], &mb[0]),
        dot(&mb[0], &mb[1]),
        dot(&mb[1], &mb[1]),
    );
    let sigma = ((ga + gc) / 2.0 + (((ga - gc) / 2.0).powi(2) + gb * gb).sqrt()).sqrt();
    let lphi = lipschitz_phi(&model);
    assert!(lphi.certified(), "{}", lphi.how);
    assert!(
        lphi.value >= sigma * (1.0 - 1e-12) && lphi.value <= sigma * (1.0 + 1e-9),
        "{} vs {sigma}",
        lphi.value
    );
    // the report gives the bound over the largest sample: 1 to four places here
    assert!(
        lphi.how
            .contains("1.0000 × the largest sampled value 0.458258"),
        "{}",
        lphi.how
    );
    let lf = lipschitz_f(&model);
    assert!(lf.certified(), "{}", lf.how);
    assert!(
        lf.value >= s2 * (1.0 - 1e-12) && lf.value <= s2 * (1.0 + 1e-9),
        "{}",
        lf.value
    );
}

#[test]
fn the_overrides_are_checked() {
    use mfrl::model::declared::DeclaredOverrides;
    let text = std::fs::read_to_string(path("cyber.toml")).unwrap();
    let o = DeclaredOverrides {
        dt: Some(0.1),
        ..Default::default()
    };
    let m = Declared::from_toml_with(&text, "c.toml", &o).unwrap();
    assert_eq!(m.gamma(), 0.5f64.powf(0.1));
    let o = DeclaredOverrides {
        noise_probs: Some(vec![0.5, 0.5]),
        ..Default::default()
    };
    assert!(Declared::from_toml_with(&text, "c.toml", &o)
        .unwrap_err()
        .to_string()
        .contains("eval-noise"));
    let sis = model_file("sis.toml");
    let other = sis.with_noise_probs(&[0.0, 0.0, 1.0]).unwrap();
    assert_eq!(other.noise_probs(), &[0.0, 0.0, 1.0]);
    assert!(sis.with_noise_probs(&[0.5, 0.6, 0.0]).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]
    /// Random strings over the formula alphabet: the parser returns a program or an error, and
    /// never panics; a program evaluates without panicking.
    #[test]
    fn the_parser_never_panics(src in "[-+*/^(), <=>0-9.eEmuaxSIkpclog_ ]{0,60}") {
        let names = |n: &str| match n { "mu.S" => Some(0), "mu.I" => Some(1), "k" => Some(2), "a.S.u" => Some(3), _ => None };
        if let Ok(e) = mfrl::model::formula::parse(&src, &names) {
            let _ = e.compile().eval(&[0.3, 0.7, 0.5, 1.0]);
            let _ = e.substitute(&[None, None, Some(0.5), Some(1.0)]).degree();
        }
    }

    /// The compiled program computes the same bits as the formula's tree (the fused
    /// instructions and the inline shapes — affine, c·(x op y), a binary op of two leaves — keep
    /// the tree's operations and their order), on random well-formed formulas and points.
    #[test]
    fn programs_compute_the_bits_of_the_tree(src in formula_strategy(), x in 0.0f64..1.0, u in 0.0f64..1.0) {
        let names = |n: &str| match n { "mu.S" => Some(0), "mu.I" => Some(1), "k" => Some(2), "a.S.u" => Some(3), _ => None };
        let e = mfrl::model::formula::parse(&src, &names).unwrap();
        let env = [x, 1.0 - x, 0.7, u];
        let (t, p) = (e.eval(&env), e.compile().eval(&env));
        prop_assert!(t.to_bits() == p.to_bits() || (t.is_nan() && p.is_nan()), "{src}: tree {t}, program {p}");
        let sub = e.substitute(&[None, None, Some(0.7), Some(u)]);
        let (t, p) = (sub.eval(&env), sub.compile().eval(&env));
        prop_assert!(t.to_bits() == p.to_bits() || (t.is_nan() && p.is_nan()), "{src} substituted: tree {t}, program {p}");
    }

    /// Any string as a whole model file: an error or a model, never a panic.
    #[test]
    fn a_model_file_never_panics(tail in "[ -~\n]{0,80}") {
        let _ = Declared::from_toml(&format!("{GOOD}\n{tail}"), "fuzz.toml");
    }
}

/// Well-formed formulas over μ_S, μ_I, a parameter k and an action a.S.u, built from the whole
/// grammar (so every instruction and every inline shape is reached).
fn formula_strategy() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        (0.0f64..3.0).prop_map(|c| format!("{c}")),
        Just("mu.S".to_string()),
        Just("mu.I".to_string()),
        Just("k".to_string()),
        Just("a.S.u".to_string()),
    ];
    leaf.prop_recursive(4, 24, 3, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*", "/"]),
                inner.clone()
            )
                .prop_map(|(a, o, b)| format!("({a} {o} {b})")),
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*"]),
                inner.clone()
            )
                .prop_map(|(a, o, b)| format!("{a} {o} {b}")),
            inner.clone().prop_map(|a| format!("-({a})")),
            (inner.clone(), 0i32..4).prop_map(|(a, k)| format!("({a})^{k}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("min({a}, {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            inner.clone().prop_map(|a| format!("clamp({a}, 0, 1)")),
            inner.clone().prop_map(|a| format!("exp(-({a}))")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} < {b})")),
            (
                0.0f64..2.0,
                prop::sample::select(vec!["mu.S", "mu.I"]),
                prop::sample::select(vec!["+", "-"]),
                prop::sample::select(vec!["mu.S", "mu.I", "k"])
            )
                .prop_map(|(c, v, o, w)| format!("{c}*({v} {o} {w})")),
        ]
    })
}
