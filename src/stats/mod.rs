//! Small statistics on numbers: means, quantiles (also of censored samples), binomial
//! confidence intervals, log-log slopes, and the anytime-valid ones adaptive studies stop on
//! ([`sequential`]). A leaf: the studies and the plots both use it.

pub mod sequential;

/// Mean of the finite values (NaN if none).
pub fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        return f64::NAN;
    }
    f.iter().sum::<f64>() / f.len() as f64
}

/// The q-quantile (0 ≤ q ≤ 1) of the finite values, linear between order statistics
/// (type 7, as numpy's default). NaN if none.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        return f64::NAN;
    }
    f.sort_by(f64::total_cmp);
    let h = q.clamp(0.0, 1.0) * (f.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    f[lo] + (h - lo as f64) * (f[hi] - f[lo])
}

/// A value of a sample censored at the ends of a range: below it, a value in it, or above it
/// (ordered so).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub enum Censored {
    /// Below the range's low end (the exact value is not known).
    Below,
    /// A value inside the range.
    Value(f64),
    /// Above the range's high end.
    Above,
}

/// The q-quantile of a censored sample as the inverse of its empirical distribution (type 1:
/// the smallest order statistic x₍ₖ₎ with k ≥ q·n; no interpolation), the censored values
/// counted at their ends. It is always one of the sample's values, so it is exact whenever it
/// falls inside the range and says which end it lies beyond otherwise. `None` for an empty
/// sample.
pub fn censored_quantile(v: &[Censored], q: f64) -> Option<Censored> {
    let mut s: Vec<Censored> = v
        .iter()
        .copied()
        .filter(|c| !matches!(c, Censored::Value(x) if !x.is_finite()))
        .collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(|a, b| a.partial_cmp(b).expect("finite values order"));
    // The rank k = ⌈q·n⌉, kept from rounding up where q·n is whole (0.1 · 20).
    let k = (q.clamp(0.0, 1.0) * s.len() as f64 - 1e-9).ceil() as usize;
    Some(s[k.clamp(1, s.len()) - 1])
}

/// Wilson score interval at 95 % for `k` successes out of `n` (honest at small n and at
/// rates of 0 or 1, unlike the normal approximation).
pub fn wilson95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    // At k = 0 (k = n) the bound is exactly 0 (1); the subtraction leaves a rounding residue.
    let lo = if k == 0.0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    (lo, hi)
}

/// Least-squares slope of ln y against ln x over the points where both are positive and
/// finite (NaN with fewer than two).
pub fn log_slope(xs: &[f64], ys: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| **x > 0.0 && **y > 0.0 && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let mx = mean(&pts.iter().map(|p| p.0).collect::<Vec<_>>());
    let my = mean(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    num / den
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_like_numpy() {
        let v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!((quantile(&v, 0.1) - 1.3).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn wilson_interval_contains_the_rate_and_stays_in_0_1() {
        let (lo, hi) = wilson95(100, 100);
        assert!(lo > 0.96 && lo < 1.0 && hi == 1.0);
        let (lo, hi) = wilson95(50, 100);
        assert!((lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3);
        let (lo, hi) = wilson95(0, 3);
        assert!(lo == 0.0 && (hi - 0.5615).abs() < 1e-3);
    }
}
