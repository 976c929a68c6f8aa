//! Anytime-valid inference on success counts: a confidence sequence for a success probability
//! and an e-value for "law A reaches more often than law B" on paired runs. Both stay valid
//! however often they are looked at and whatever rule stops the sampling, where a fixed-n
//! interval checked after every batch is not (its error grows with the number of looks).
//!
//! The construction is Robbins' conjugate mixture (H. Robbins, "Statistical methods related
//! to the law of the iterated logarithm", Ann. Math. Statist. 41, 1970), in the form of Howard,
//! Ramdas, McAuliffe & Sekhon, "Time-uniform, nonparametric, nonasymptotic confidence
//! sequences" (Ann. Statist. 49, 2021), Section 3 (the beta-binomial mixture). For s successes
//! in n Bernoulli(p) trials, with a Beta(½, ½) mixing density,
//!
//! ```text
//! M_n(p) = B(½ + s, ½ + n − s) / B(½, ½) / (p^s (1 − p)^(n − s))
//! ```
//!
//! is a nonnegative martingale of mean 1 under p, so by Ville's inequality
//! P(∃ n: M_n(p) ≥ 1/α) ≤ α. The confidence sequence is {p : M_n(p) < 1/α}, an interval
//! around s/n (−log M_n is concave in p and M_n(s/n) ≤ 1). The paired e-value is M_n(½) over
//! the discordant pairs: under equal laws each discordant pair is won by either law with
//! probability ½.

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine terms; relative error below 1e-14 here).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// ln B(a, b) = ln Γ(a) + ln Γ(b) − ln Γ(a + b).
pub fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
}

/// The mixing density's parameters, Beta(½, ½) (Jeffreys'): it keeps mass near 0 and 1,
/// where many of a study's success rates lie.
const PRIOR: f64 = 0.5;

/// ln M_n(p) for `s` successes in `n` trials, 0 < p < 1 (see the module's docs).
pub fn ln_mixture(s: u64, n: u64, p: f64) -> f64 {
    let (s, f) = (s as f64, (n - s) as f64);
    // 0 · ln 0 is 0: a term without trials contributes nothing.
    let lik = |k: f64, q: f64| if k == 0.0 { 0.0 } else { k * q.ln() };
    ln_beta(PRIOR + s, PRIOR + f) - ln_beta(PRIOR, PRIOR) - lik(s, p) - lik(f, 1.0 - p)
}

/// Whether the confidence sequence at level `confidence` excludes `p` after `s` successes in
/// `n` trials (M_n(p) ≥ 1/α): an anytime-valid rejection of "the rate is p".
pub fn excludes(s: u64, n: u64, p: f64, confidence: f64) -> bool {
    ln_mixture(s, n, p) >= -(1.0 - confidence).ln()
}

/// The confidence sequence's interval after `s` successes in `n` trials, at level
/// `confidence`: (lo, hi) with P(∃ n: p ∉ (lo, hi)) ≤ 1 − confidence. (0, 1) before any trial.
pub fn interval(s: u64, n: u64, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let p_hat = s as f64 / n as f64;
    let bound = -(1.0 - confidence).ln();
    let outside = |p: f64| ln_mixture(s, n, p) >= bound;
    // Bisection between a point inside (p̂) and an end; the set is an interval, so one
    // crossing on each side.
    let edge = |mut inside: f64, mut out: f64| {
        for _ in 0..64 {
            let mid = 0.5 * (inside + out);
            if outside(mid) {
                out = mid;
            } else {
                inside = mid;
            }
        }
        inside
    };
    let lo = if s == 0 { 0.0 } else { edge(p_hat, 0.0) };
    let hi = if s == n { 1.0 } else { edge(p_hat, 1.0) };
    (lo, hi)
}

/// The e-value of "the first law reaches more often than the second, or less" after `wins`
/// pairs the first law alone reached and `losses` the second alone reached (M_n(½) over the
/// discordant pairs). Under equal laws P(∃ n: e ≥ 1/α) ≤ α.
pub fn paired_e_value(wins: u64, losses: u64) -> f64 {
    ln_mixture(wins, wins + losses, 0.5).exp()
}

/// The discordant pairs of two laws run on the same seeds, from each seed's (first reached,
/// second reached): (seeds the first alone reached, seeds the second alone reached).
pub fn discordant(pairs: impl IntoIterator<Item = (bool, bool)>) -> (u64, u64) {
    pairs.into_iter().fold((0, 0), |(w, l), (x, y)| {
        (w + u64::from(x && !y), l + u64::from(y && !x))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_agrees_with_factorials_and_half_integers() {
        let mut f = 1.0f64;
        for n in 1..30u32 {
            // Γ(n + 1) = n!
            f *= f64::from(n);
            assert!((ln_gamma(f64::from(n) + 1.0) - f.ln()).abs() < 1e-12 * f.ln().max(1.0));
        }
        // Γ(½) = √π
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(1.0)).abs() < 1e-14);
    }

    #[test]
    fn the_interval_holds_the_rate_narrows_and_is_where_m_crosses_the_bound() {
        let (lo, hi) = interval(30, 100, 0.95);
        assert!(lo < 0.3 && 0.3 < hi);
        let bound = -(0.05f64).ln();
        assert!((ln_mixture(30, 100, lo) - bound).abs() < 1e-9);
        assert!((ln_mixture(30, 100, hi) - bound).abs() < 1e-9);
        let (lo2, hi2) = interval(300, 1000, 0.95);
        assert!(hi2 - lo2 < hi - lo);
        // Wider than the fixed-n Wilson interval, the price of looking at every n.
        let (wl, wh) = crate::stats::wilson95(30, 100);
        assert!(hi - lo > wh - wl);
        assert_eq!(interval(0, 20, 0.95).0, 0.0);
        assert_eq!(interval(20, 20, 0.95).1, 1.0);
        assert!(interval(0, 20, 0.95).1 < 0.25);
        assert_eq!(interval(0, 0, 0.95), (0.0, 1.0));
    }

    #[test]
    fn discordant_pairs_count_lone_successes_only() {
        let pairs = [
            (true, true),
            (true, false),
            (false, true),
            (false, false),
            (true, false),
        ];
        assert_eq!(discordant(pairs), (2, 1));
        assert_eq!(discordant(pairs.map(|(x, y)| (y, x))), (1, 2));
    }

    #[test]
    fn the_paired_e_value_grows_with_one_sided_wins_only() {
        assert!(paired_e_value(0, 0) == 1.0);
        assert!(paired_e_value(10, 10) < 1.0);
        assert!(paired_e_value(20, 0) > 20.0);
        let (a, b) = (paired_e_value(15, 3), paired_e_value(3, 15));
        assert!((a - b).abs() < 1e-12 * a && a > 10.0);
    }
}
