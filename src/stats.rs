//! Summaries over seeds: the mean and a 95% Student-t interval.

use serde::{Deserialize, Serialize};

/// Two-sided 97.5% quantiles of Student's t for 1..=30 degrees of freedom (any statistics table,
/// e.g. Abramowitz & Stegun table 26.10).
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// The 97.5% quantile of Student's t with `df` ≥ 1 degrees of freedom (the table up to 30, then
/// the Cornish–Fisher expansion z + (z³ + z)/(4·df) + (5z⁵ + 16z³ + 3z)/(96·df²), within 1e-3).
pub fn t975(df: usize) -> f64 {
    if df == 0 {
        return f64::NAN;
    }
    if df <= 30 {
        return T975[df - 1];
    }
    let z: f64 = 1.959_963_984_540_054;
    let n = df as f64;
    z + (z.powi(3) + z) / (4.0 * n)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
}

/// Mean and 95% interval of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The mean (NaN for an empty sample).
    pub mean: f64,
    /// mean ± t_{0.975, n−1}·s/√n; None with fewer than two values.
    pub ci95: Option<[f64; 2]>,
    /// The sample size.
    pub n: usize,
}

/// The mean and 95% t-interval of `values` (NaN values are skipped; `n` counts the others).
pub fn summarise(values: &[f64]) -> Summary {
    let v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    let n = v.len();
    if n == 0 {
        return Summary {
            mean: f64::NAN,
            ci95: None,
            n,
        };
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Summary {
            mean,
            ci95: None,
            n,
        };
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = t975(n - 1) * (var / n as f64).sqrt();
    Summary {
        mean,
        ci95: Some([mean - half, mean + half]),
        n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// t_{0.975, df} from the NIST/SEMATECH e-Handbook of Statistical Methods, §1.3.6.7.2
    /// ("Critical values of the Student's t distribution", column 0.025, three decimals), for df
    /// 1–40, 50, 60, 70, 80, 90, 100 and ∞ (z = 1.960): the table up to 30 and the expansion beyond
    /// must meet it to its rounding (5e-4) and the expansion's stated 1e-3.
    #[test]
    fn t975_meets_the_published_table() {
        const NIST: [(usize, f64); 46] = [
            (1, 12.706),
            (2, 4.303),
            (3, 3.182),
            (4, 2.776),
            (5, 2.571),
            (6, 2.447),
            (7, 2.365),
            (8, 2.306),
            (9, 2.262),
            (10, 2.228),
            (11, 2.201),
            (12, 2.179),
            (13, 2.160),
            (14, 2.145),
            (15, 2.131),
            (16, 2.120),
            (17, 2.110),
            (18, 2.101),
            (19, 2.093),
            (20, 2.086),
            (21, 2.080),
            (22, 2.074),
            (23, 2.069),
            (24, 2.064),
            (25, 2.060),
            (26, 2.056),
            (27, 2.052),
            (28, 2.048),
            (29, 2.045),
            (30, 2.042),
            (31, 2.040),
            (32, 2.037),
            (33, 2.035),
            (34, 2.032),
            (35, 2.030),
            (36, 2.028),
            (37, 2.026),
            (38, 2.024),
            (39, 2.023),
            (40, 2.021),
            (50, 2.009),
            (60, 2.000),
            (70, 1.994),
            (80, 1.990),
            (90, 1.987),
            (100, 1.984),
        ];
        for (df, want) in NIST {
            let tol = if df <= 30 { 5e-4 + 1e-12 } else { 1e-3 };
            assert!(
                (t975(df) - want).abs() <= tol,
                "df {df}: {} vs {want}",
                t975(df)
            );
        }
        // df → ∞: the normal quantile 1.959964 (to the expansion's O(1/df) at df = 10⁶)
        assert!((t975(1_000_000) - 1.959_964).abs() < 1e-5);
        assert!(t975(0).is_nan());
    }

    #[test]
    fn interval_of_a_known_sample() {
        // 1, 2, 3: mean 2, s = 1, half width 4.303/√3
        let s = summarise(&[1.0, 2.0, 3.0]);
        let h = 4.303 / 3f64.sqrt();
        let [lo, hi] = s.ci95.unwrap();
        assert!(
            (s.mean - 2.0).abs() < 1e-15
                && (lo - (2.0 - h)).abs() < 1e-12
                && (hi - (2.0 + h)).abs() < 1e-12
        );
        assert!(summarise(&[5.0]).ci95.is_none());
    }
}
