//! Rates with their uncertainty: every success rate the toolkit reports carries n and a 95%
//! interval (Wilson's score interval; the exact Clopper-Pearson one where the paper used it,
//! from statrs's beta quantiles). Wilson's interval and Newcombe's difference interval are closed
//! formulas of a few lines that no well-kept crate offers; they stay here, tested against the
//! published values.

use serde::{Deserialize, Serialize};

/// z of a two-sided 95% interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval of `successes` out of `n` at normal quantile `z`; `(0, 1)` when
/// `n` is 0.
pub fn wilson_interval(successes: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (successes.min(n) as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The exact (Clopper-Pearson) two-sided interval of `successes` out of `n` at level
/// `1 - alpha`: the beta quantiles `Beta(alpha/2; k, n-k+1)` and `Beta(1-alpha/2; k+1, n-k)`
/// (statrs); `(0, 1)` when `n` is 0. The paper's Table II intervals are these.
pub fn clopper_pearson_interval(successes: usize, n: usize, alpha: f64) -> (f64, f64) {
    use statrs::distribution::{Beta, ContinuousCDF};
    if n == 0 {
        return (0.0, 1.0);
    }
    let k = successes.min(n) as f64;
    let n = n as f64;
    // Both shapes are positive here (k >= 1 on the lower end, k <= n - 1 on the upper).
    let quantile = |a: f64, b: f64, p: f64| Beta::new(a, b).map_or(f64::NAN, |d| d.inverse_cdf(p));
    let lo = if k == 0.0 { 0.0 } else { quantile(k, n - k + 1.0, alpha / 2.0) };
    let hi = if k == n { 1.0 } else { quantile(k + 1.0, n - k, 1.0 - alpha / 2.0) };
    (lo, hi)
}

/// A success rate, its count and its 95% Wilson interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// Successes.
    pub successes: usize,
    /// Trials.
    pub n: usize,
    /// successes / n (0 when n is 0).
    pub rate: f64,
    /// Lower end of the 95% interval.
    pub lo: f64,
    /// Upper end of the 95% interval.
    pub hi: f64,
}

impl Rate {
    /// The rate of `successes` in `n`, with its Wilson interval.
    pub fn new(successes: usize, n: usize) -> Self {
        let (lo, hi) = wilson_interval(successes, n, Z_95);
        Rate { successes, n, rate: if n == 0 { 0.0 } else { successes as f64 / n as f64 }, lo, hi }
    }

    /// The rate of `successes` in `n`, with its exact (Clopper-Pearson) interval, as the paper's
    /// Table II reports it.
    pub fn exact(successes: usize, n: usize) -> Self {
        let (lo, hi) = clopper_pearson_interval(successes, n, 0.05);
        Rate { lo, hi, ..Rate::new(successes, n) }
    }
}

/// The difference `a - b` of two independent rates and its 95% interval by Newcombe's hybrid
/// score method (his method 10: from the two Wilson intervals), which, unlike the Wald
/// interval, stays inside [-1, 1] and keeps its coverage near 0 and 1.
pub fn difference_interval(a: &Rate, b: &Rate) -> (f64, f64, f64) {
    let d = a.rate - b.rate;
    let lo = d - ((a.rate - a.lo).powi(2) + (b.hi - b.rate).powi(2)).sqrt();
    let hi = d + ((a.hi - a.rate).powi(2) + (b.rate - b.lo).powi(2)).sqrt();
    (d, lo, hi)
}

impl std::fmt::Display for Rate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.2} [{:.2}, {:.2}] (n={})", self.rate, self.lo, self.hi, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // Newcombe (1998), Statistics in Medicine 17, table I: 81/263 -> 0.2553 to 0.3662;
        // 15/148 -> 0.0624 to 0.1605; 0/20 -> 0 to 0.1611; 1/29 -> 0.0061 to 0.1718.
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let (l, h) = wilson_interval(k, n, Z_95);
            assert!((l - lo).abs() < 1e-4 && (h - hi).abs() < 1e-4, "{k}/{n}: ({l:.4}, {h:.4})");
        }
        let r = Rate::new(44, 50);
        assert_eq!(r.to_string(), "0.88 [0.76, 0.94] (n=50)");
        assert_eq!(Rate::new(0, 0).n, 0);
    }

    #[test]
    fn the_difference_interval_matches_newcombes_worked_example() {
        // Newcombe (1998), Statistics in Medicine 17:873, table II example (a): 56/70 - 48/80,
        // method 10: 0.2000 (0.0524, 0.3339).
        let (d, lo, hi) = difference_interval(&Rate::new(56, 70), &Rate::new(48, 80));
        assert!(
            (d - 0.2).abs() < 1e-12 && (lo - 0.0524).abs() < 1e-4 && (hi - 0.3339).abs() < 1e-4,
            "{lo} {hi}"
        );
    }

    #[test]
    fn clopper_pearson_matches_the_papers_table_ii_intervals() {
        // NGDF 55/90 -> (0.503, 0.712); B2 35/90 -> (0.288, 0.497); B4 28/90 -> (0.218, 0.417)
        // (docs/planner.md 8), and the ends: 0/20 -> (0, 0.1684), 20/20 -> (0.8316, 1).
        for (k, n, lo, hi) in [(55, 90, 0.503, 0.712), (35, 90, 0.288, 0.497), (28, 90, 0.218, 0.417)] {
            let (l, h) = clopper_pearson_interval(k, n, 0.05);
            assert!((l - lo).abs() < 6e-4 && (h - hi).abs() < 6e-4, "{k}/{n}: ({l:.4}, {h:.4})");
        }
        let (l, h) = clopper_pearson_interval(0, 20, 0.05);
        assert!(l == 0.0 && (h - 0.1684).abs() < 1e-4, "{h}");
        let (l, h) = clopper_pearson_interval(20, 20, 0.05);
        assert!((l - 0.8316).abs() < 1e-4 && h == 1.0, "{l}");
        assert_eq!(clopper_pearson_interval(0, 0, 0.05), (0.0, 1.0));
    }

    /// P(X <= k) for X ~ Binomial(n, p), summed in log space: the reference the crate's beta
    /// quantiles are checked against (the toolkit's own code before statrs).
    fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
        let (lp, lq) = (p.ln(), (1.0 - p).ln());
        let mut log_c = 0.0;
        let mut sum = 0.0;
        for i in 0..=k.min(n) {
            if i > 0 {
                log_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
            }
            sum += (log_c + i as f64 * lp + (n - i) as f64 * lq).exp();
        }
        sum.min(1.0)
    }

    #[test]
    fn the_exact_interval_ends_are_where_the_binomial_tails_reach_alpha_over_two() {
        // At the lower end P(X >= k) = alpha/2, at the upper end P(X <= k) = alpha/2: every k of
        // every n up to 120 (Table II's rows are n = 90).
        for n in 1..=120 {
            for k in 0..=n {
                let (lo, hi) = clopper_pearson_interval(k, n, 0.05);
                assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{k}/{n}: {lo} {hi}");
                if k > 0 {
                    let tail = 1.0 - binomial_cdf(k - 1, n, lo);
                    assert!((tail - 0.025).abs() < 1e-9, "{k}/{n}: P(X >= k | {lo}) = {tail}");
                }
                if k < n {
                    let tail = binomial_cdf(k, n, hi);
                    assert!((tail - 0.025).abs() < 1e-9, "{k}/{n}: P(X <= k | {hi}) = {tail}");
                }
            }
        }
    }
}
