//! SDE methods on one Brownian path: Euler–Maruyama's strong order on an Ornstein–Uhlenbeck
//! process (additive noise, so order 1), measured against a fine run on the same paths; its
//! σ → 0 limit (forward Euler to the bit); a step re-taken to a time inside it samples the same
//! path.

use shepherd::integrate::{AdditiveNoise, BrownianPath, Euler, EulerMaruyama, Integrator, Rhs};

/// dy = −λ·y dt + σ dW in two dimensions, λ = (1, 3).
struct Ou;

impl Rhs for Ou {
    fn dim(&self) -> usize {
        2
    }
    fn eval(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
        dy[1] = -3.0 * y[1];
    }
}

fn noise(sigma: f64, path: BrownianPath) -> AdditiveNoise {
    AdditiveNoise {
        sigma: vec![sigma; 2],
        path,
    }
}

/// y(T) by Euler–Maruyama at `dt` on the path of `seed`.
fn solve(dt: f64, sigma: f64, seed: u64) -> Vec<f64> {
    let path = BrownianPath::new(seed, 2, 0.0, 1.0, 1e-6).unwrap();
    let mut em = EulerMaruyama::new(dt, 2, Some(noise(sigma, path)));
    em.reset(0.0, &[1.0, -0.5]);
    em.advance(&Ou, 1.0, &mut |_, _| false).unwrap();
    em.state().to_vec()
}

#[test]
fn euler_maruyama_converges_strongly_at_order_one_for_additive_noise() {
    let dts = [1.0 / 16.0, 1.0 / 32.0, 1.0 / 64.0, 1.0 / 128.0, 1.0 / 256.0];
    let paths = 200u64;
    // E|y_dt(T) − y_ref(T)| over the paths, the reference at dt = 2⁻¹³ on each same path.
    let mut err = vec![0.0; dts.len()];
    for seed in 0..paths {
        let reference = solve(1.0 / 8192.0, 0.5, seed);
        for (e, &dt) in err.iter_mut().zip(&dts) {
            let y = solve(dt, 0.5, seed);
            *e += (y[0] - reference[0]).hypot(y[1] - reference[1]) / paths as f64;
        }
    }
    // The least-squares slope of log error against log dt.
    let (x, y): (Vec<f64>, Vec<f64>) = dts.iter().zip(&err).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let (mx, my) = (
        x.iter().sum::<f64>() / x.len() as f64,
        y.iter().sum::<f64>() / y.len() as f64,
    );
    let slope = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (a - mx) * (b - my))
        .sum::<f64>()
        / x.iter().map(|a| (a - mx).powi(2)).sum::<f64>();
    assert!(
        (0.85..=1.15).contains(&slope),
        "strong order {slope} (errors {err:?})"
    );
    // Halving the step roughly halves the error at every step.
    for w in err.windows(2) {
        assert!(w[1] < 0.7 * w[0], "{err:?}");
    }
}

#[test]
fn without_noise_it_is_forward_euler_and_a_retaken_step_samples_the_same_path() {
    // σ = 0, and no noise at all: the same bits as forward Euler.
    let mut euler = Euler::new(0.01, 2);
    euler.reset(0.0, &[1.0, -0.5]);
    euler.advance(&Ou, 1.0, &mut |_, _| false).unwrap();
    assert_eq!(solve(0.01, 0.0, 3), euler.state());
    let mut plain = EulerMaruyama::new(0.01, 2, None);
    plain.reset(0.0, &[1.0, -0.5]);
    plain.advance(&Ou, 1.0, &mut |_, _| false).unwrap();
    assert_eq!(plain.state(), euler.state());
    // One step of 0.1 re-taken to its end by `state_at` is the step itself; re-taken to its
    // middle it uses W(0.05) − W(0) of the same path, which two steps of 0.05 use too.
    let path = || BrownianPath::new(9, 2, 0.0, 1.0, 1e-6).unwrap();
    let mut one = EulerMaruyama::new(0.1, 2, Some(noise(0.7, path())));
    one.reset(0.0, &[1.0, -0.5]);
    one.advance(&Ou, 0.1, &mut |_, _| false).unwrap();
    let end = one.state().to_vec();
    let mut out = vec![0.0; 2];
    one.state_at(&Ou, 0.1, &mut out).unwrap();
    assert_eq!(out, end);
    one.state_at(&Ou, 0.05, &mut out).unwrap();
    let mut half = EulerMaruyama::new(0.05, 2, Some(noise(0.7, path())));
    half.reset(0.0, &[1.0, -0.5]);
    half.advance(&Ou, 0.05, &mut |_, _| false).unwrap();
    assert_eq!(out, half.state());
}
