//! Rates with their uncertainty: every success rate the toolkit reports carries n and a 95%
//! interval (Wilson's score interval; the exact Clopper-Pearson one where the paper used it,
//! from statrs's beta quantiles); a rate pooled over objects, the two-stage cluster bootstrap's.
//! Wilson's interval, Newcombe's difference interval and the cluster bootstrap (a loop over
//! rand_distr's binomial) are a few lines each that no well-kept crate offers; they stay here,
//! tested against the published values and against the binomial interval.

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

/// Resamples of [`cluster_bootstrap_interval`] in the toolkit's tables.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The 95% interval of a rate pooled over clusters of trials (the trials of one object share
/// its shape, so they are not independent) by the two-stage cluster bootstrap: `resamples`
/// times, the clusters (`(successes, trials)` each) are drawn with replacement and then each
/// drawn cluster's trials within it (its successes drawn from a binomial of its own rate), and
/// the pooled rate of each resample (its successes over its trials) is kept; the interval is
/// their 2.5th and 97.5th percentiles. Clusters alike give about the binomial interval of all
/// the trials; clusters that differ widen it, as the spread over objects asks. Seeded; `(0, 1)`
/// with fewer than two clusters that have trials (one object says nothing of the others). With
/// few clusters the interval is coarse and, if anything, too narrow: it cannot see objects
/// unlike every one it was given.
pub fn cluster_bootstrap_interval(clusters: &[(usize, usize)], resamples: usize, seed: u64) -> (f64, f64) {
    use rand::Rng;
    use rand_distr::{Binomial, Distribution};
    let clusters: Vec<(usize, usize)> =
        clusters.iter().filter(|(_, n)| *n > 0).map(|&(k, n)| (k.min(n), n)).collect();
    if clusters.len() < 2 || resamples == 0 {
        return (0.0, 1.0);
    }
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    let mut rates: Vec<f64> = (0..resamples)
        .map(|_| {
            let (mut k, mut n) = (0u64, 0u64);
            for _ in 0..clusters.len() {
                let (ck, cn) = clusters[rng.random_range(0..clusters.len())];
                let p = ck as f64 / cn as f64;
                // A binomial of a valid probability and count never fails.
                k += Binomial::new(cn as u64, p).map_or(ck as u64, |b| b.sample(&mut rng));
                n += cn as u64;
            }
            k as f64 / n as f64
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    let at = |q: f64| rates[((q * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
}

impl Rate {
    /// The rate pooled over `clusters` (`(successes, trials)` of each object) with the wider of
    /// two intervals at each end: the Wilson interval of all its trials as if independent, and
    /// the two-stage cluster bootstrap's ([`cluster_bootstrap_interval`],
    /// [`BOOTSTRAP_RESAMPLES`] resamples from `seed`), which is wider where objects differ and
    /// collapses where every object scored 0 or 1 (0/90 would read [0, 0]).
    pub fn pooled(clusters: &[(usize, usize)], seed: u64) -> Self {
        let successes = clusters.iter().map(|(k, n)| (*k).min(*n)).sum();
        let n = clusters.iter().map(|(_, n)| n).sum();
        Rate::new(successes, n).widened_over(clusters, seed)
    }

    /// This rate's interval widened at each end to the two-stage cluster bootstrap's over
    /// `clusters` (the same trials by object), as [`Rate::pooled`] widens the Wilson interval:
    /// for a table whose independent interval is another one (Table II's exact intervals).
    pub fn widened_over(self, clusters: &[(usize, usize)], seed: u64) -> Self {
        let (lo, hi) = cluster_bootstrap_interval(clusters, BOOTSTRAP_RESAMPLES, seed);
        Rate { lo: lo.min(self.lo), hi: hi.max(self.hi), ..self }
    }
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
    fn the_cluster_bootstrap_is_the_binomial_interval_for_alike_objects_and_wider_for_unlike_ones() {
        // Ten objects of 15/30 each: about Wilson's interval of 150/300.
        let alike = vec![(15, 30); 10];
        let (lo, hi) = cluster_bootstrap_interval(&alike, 4000, 1);
        let (wlo, whi) = wilson_interval(150, 300, Z_95);
        assert!((lo - wlo).abs() < 0.015 && (hi - whi).abs() < 0.015, "[{lo}, {hi}] vs [{wlo}, {whi}]");
        // Five objects always failed and five always held: the same 150/300, but what the next
        // object does is anyone's guess, and the interval says so.
        let unlike: Vec<(usize, usize)> = (0..10).map(|i| if i < 5 { (0, 30) } else { (30, 30) }).collect();
        let (ulo, uhi) = cluster_bootstrap_interval(&unlike, 4000, 1);
        assert!(ulo < 0.25 && uhi > 0.75, "[{ulo}, {uhi}]");
        // Seeded; one object (or none with trials) says nothing of others.
        assert_eq!(cluster_bootstrap_interval(&unlike, 500, 7), cluster_bootstrap_interval(&unlike, 500, 7));
        assert_eq!(cluster_bootstrap_interval(&[(3, 10)], 500, 0), (0.0, 1.0));
        assert_eq!(cluster_bootstrap_interval(&[(3, 10), (0, 0)], 500, 0), (0.0, 1.0));
        let pooled = Rate::pooled(&unlike, 0);
        assert_eq!((pooled.successes, pooled.n), (150, 300));
        assert!(pooled.lo < 0.25 && pooled.hi > 0.75, "{pooled}");
        // Every object 0 of 30: the bootstrap alone says [0, 0]; the pooled rate keeps Wilson's.
        assert_eq!(cluster_bootstrap_interval(&[(0, 30); 3], 500, 0), (0.0, 0.0));
        let none = Rate::pooled(&[(0, 30); 3], 0);
        assert_eq!((none.lo, none.hi), (0.0, wilson_interval(0, 90, Z_95).1));
    }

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
