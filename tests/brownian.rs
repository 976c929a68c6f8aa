//! The seeded Brownian path (`integrate::brownian`): one path whatever the times asked and their
//! order, W(t0) = 0, and the statistics of Brownian motion over many seeds.

use shepherd::integrate::brownian::BrownianPath;

fn path(seed: u64, dim: usize) -> BrownianPath {
    BrownianPath::new(seed, dim, 0.0, 2.0, 1e-6).unwrap()
}

/// W at each of `ts`, in the order given.
fn values(p: &mut BrownianPath, ts: &[f64]) -> Vec<Vec<f64>> {
    ts.iter()
        .map(|&t| {
            let mut w = vec![0.0; p.dim()];
            p.value_into(t, &mut w);
            w
        })
        .collect()
}

#[test]
fn the_path_is_the_same_whatever_the_order_and_resolution_of_the_queries() {
    let ts: Vec<f64> = (0..=400).map(|k| k as f64 * 0.005).collect();
    let forward = values(&mut path(7, 3), &ts);
    // Backwards, and in a scrambled order, on fresh paths of the same seed.
    let mut rev: Vec<f64> = ts.clone();
    rev.reverse();
    let mut backward = values(&mut path(7, 3), &rev);
    backward.reverse();
    assert_eq!(forward, backward);
    let order: Vec<usize> = (0..ts.len()).map(|i| (i * 173) % ts.len()).collect();
    let scrambled_ts: Vec<f64> = order.iter().map(|&i| ts[i]).collect();
    let scrambled = values(&mut path(7, 3), &scrambled_ts);
    for (k, &i) in order.iter().enumerate() {
        assert_eq!(scrambled[k], forward[i], "t = {}", ts[i]);
    }
    // A grid twice as fine samples the same path at the shared times, to the bit.
    let fine_ts: Vec<f64> = (0..=800).map(|k| k as f64 * 0.0025).collect();
    let fine = values(&mut path(7, 3), &fine_ts);
    for (k, w) in forward.iter().enumerate() {
        assert_eq!(&fine[2 * k], w, "t = {}", ts[k]);
    }
    // W(t0) = 0; another seed is another path; increments telescope.
    assert!(forward[0].iter().all(|&w| w == 0.0));
    assert_ne!(values(&mut path(8, 3), &ts)[200], forward[200]);
    let mut p = path(7, 3);
    let (mut inc, mut scratch) = (vec![0.0; 3], vec![0.0; 3]);
    let mut sum = [0.0; 3];
    for w in ts.windows(2) {
        p.increment_into(w[0], w[1], &mut inc, &mut scratch);
        for (s, i) in sum.iter_mut().zip(&inc) {
            *s += i;
        }
    }
    for (s, w) in sum.iter().zip(&forward[400]) {
        assert!((s - w).abs() < 1e-12, "{s} against {w}");
    }
}

#[test]
fn over_many_seeds_the_path_has_the_statistics_of_brownian_motion() {
    // Var W(t) = t, independent increments, independent components: 1 000 seeds × 4
    // components, each moment within five standard errors of its value.
    let (seeds, dim) = (1000u64, 4usize);
    let (mut w03, mut w1, mut w2) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..seeds {
        let v = values(&mut path(seed, dim), &[0.3, 1.0, 2.0]);
        w03.extend(v[0].iter().copied());
        w1.extend(v[1].iter().copied());
        w2.extend(v[2].iter().copied());
    }
    let n = w1.len() as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / n;
    let cov = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / n;
    for (x, t) in [(&w03, 0.3), (&w1, 1.0), (&w2, 2.0)] {
        let se_mean = (t / n).sqrt();
        assert!(mean(x).abs() < 5.0 * se_mean, "mean of W({t}): {}", mean(x));
        // The variance of a sample variance of normals: 2σ⁴/n.
        let se_var = t * (2.0 / n).sqrt();
        assert!(
            (cov(x, x) - t).abs() < 5.0 * se_var,
            "Var W({t}) = {}",
            cov(x, x)
        );
    }
    // Increments over [0, 0.3] and [0.3, 1] are independent; so are [0, 1] and [1, 2].
    let d1: Vec<f64> = w1.iter().zip(&w03).map(|(a, b)| a - b).collect();
    let d2: Vec<f64> = w2.iter().zip(&w1).map(|(a, b)| a - b).collect();
    for (x, y, sx, sy) in [(&w03, &d1, 0.3, 0.7), (&w1, &d2, 1.0, 1.0)] {
        let se = (sx * sy / n).sqrt();
        assert!(cov(x, y).abs() < 5.0 * se, "covariance {}", cov(x, y));
    }
    assert!((cov(&d1, &d1) - 0.7).abs() < 5.0 * 0.7 * (2.0 / n).sqrt());
    // Components are independent: the first two at t = 1.
    let (a, b): (Vec<f64>, Vec<f64>) = w1.chunks(dim).map(|c| (c[0], c[1])).unzip();
    let m = a.len() as f64;
    let c: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / m;
    assert!(c.abs() < 5.0 / m.sqrt(), "components correlate: {c}");
}

#[test]
fn bad_spans_are_refused_and_the_tolerance_sets_the_depth() {
    assert!(BrownianPath::new(1, 2, 1.0, 1.0, 1e-3).is_none());
    assert!(BrownianPath::new(1, 2, 0.0, f64::INFINITY, 1e-3).is_none());
    assert!(BrownianPath::new(1, 2, 0.0, 1.0, 0.0).is_none());
    assert!(BrownianPath::new(1, 0, 0.0, 1.0, 1e-3).is_none());
    // 2^10 = 1024 leaves of at most 1e-3 on [0, 1].
    assert_eq!(BrownianPath::new(1, 2, 0.0, 1.0, 1e-3).unwrap().depth(), 10);
    // Below the leaves the path is linear: the midpoint of a leaf is its ends' mean.
    let mut p = BrownianPath::new(3, 1, 0.0, 1.0, 0.25).unwrap();
    let w = values(&mut p, &[0.25, 0.375, 0.5]);
    assert!((w[1][0] - 0.5 * (w[0][0] + w[2][0])).abs() < 1e-15);
}
