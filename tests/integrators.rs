//! What tests/harness.rs (every method's convergence, order and located states on problems
//! with exact solutions) does not check: the fixed-step methods' last step shortened onto
//! the target, the Dormand–Prince errors bounded by their tolerance, long output intervals
//! integrated in chunks, and rkc on a stiff problem.

mod common;

use shepherd::integrate::{AdaptiveOptions, Integrator, IntegratorSpec, Rhs};

/// y'' = −y as a first-order system; y(t) = (cos t, −sin t) from (1, 0).
struct Oscillator;
impl Rhs for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn eval(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -y[0];
    }
}

use common::{damped_rotation_exact as damped_exact, DampedRotation};

fn error_at(spec: &IntegratorSpec, rhs: &dyn Rhs, t_end: f64, exact: [f64; 2]) -> f64 {
    let mut m = spec.build(2);
    m.reset(0.0, &[1.0, 0.0]);
    m.advance(rhs, t_end, &mut |_, _| false).unwrap();
    assert_eq!(
        m.t(),
        t_end,
        "{} must land exactly on the target time",
        m.name()
    );
    common::max_diff(m.state(), &exact)
}

#[test]
fn fixed_step_methods_shorten_the_last_step_onto_the_target() {
    for spec in [
        IntegratorSpec::Euler { dt: 0.3 },
        IntegratorSpec::Rk4 { dt: 0.3 },
    ] {
        let mut m = spec.build(2);
        m.reset(0.0, &[1.0, 0.0]);
        let mut times = Vec::new();
        m.advance(&Oscillator, 1.0, &mut |t, _| {
            times.push(t);
            false
        })
        .unwrap();
        assert_eq!(times.len(), 4);
        assert_eq!(*times.last().unwrap(), 1.0);
        assert!((m.last_step_size() - 0.1).abs() < 1e-12);
    }
}

#[test]
fn adaptive_errors_fall_with_the_tolerance() {
    for make in [
        IntegratorSpec::Dopri5 as fn(AdaptiveOptions) -> IntegratorSpec,
        IntegratorSpec::Dop853,
    ] {
        let mut last = f64::INFINITY;
        for tol in [1e-4, 1e-6, 1e-8, 1e-10] {
            let spec = make(AdaptiveOptions {
                rtol: tol,
                atol: tol,
                ..Default::default()
            });
            let err = error_at(&spec, &DampedRotation, 5.0, damped_exact(5.0));
            assert!(
                err < last,
                "{} tol {tol}: error {err} not below {last}",
                spec.name()
            );
            assert!(err < 100.0 * tol, "{} tol {tol}: error {err}", spec.name());
            last = err;
        }
    }
}

#[test]
fn long_output_intervals_are_integrated_in_chunks_without_loss() {
    for spec in [
        IntegratorSpec::Dopri5(AdaptiveOptions {
            h_max: 1e-5,
            ..AdaptiveOptions::default()
        }),
        IntegratorSpec::Dop853(AdaptiveOptions {
            h_max: 1e-5,
            ..AdaptiveOptions::default()
        }),
    ] {
        let mut integ = spec.build(2);
        integ.reset(0.0, &[1.0, 0.0]);
        let mut seen = 0u64;
        integ
            .advance(&Oscillator, 1.0, &mut |_, _| {
                seen += 1;
                false
            })
            .unwrap();
        assert_eq!(integ.t(), 1.0);
        let y = integ.state();
        assert!((y[0] - 1f64.cos()).abs() < 1e-9 && (y[1] + 1f64.sin()).abs() < 1e-9);
        let (accepted, _) = integ.steps();
        assert_eq!(accepted, seen, "every accepted step is counted once");
        assert!(
            (99_990..=100_010).contains(&accepted),
            "{accepted} steps of 1e-5"
        );
    }
}

/// The heat equation u_t = u_xx on (0, 1), zero at both ends, by second differences on
/// `HEAT_N` interior points: a stiff linear system with real spectrum, ρ = 4(N+1)²·sin²(Nπ/(2(N+1))),
/// whose exact solution for a sum of two eigenmodes is known.
struct Heat;
const HEAT_N: usize = 60;
impl Rhs for Heat {
    fn dim(&self) -> usize {
        HEAT_N
    }
    fn eval(&self, _t: f64, u: &[f64], d: &mut [f64]) {
        let h2 = ((HEAT_N + 1) as f64).powi(2);
        for i in 0..HEAT_N {
            let l = if i > 0 { u[i - 1] } else { 0.0 };
            let r = if i + 1 < HEAT_N { u[i + 1] } else { 0.0 };
            d[i] = h2 * (l - 2.0 * u[i] + r);
        }
    }
    fn jac_vec(&self, t: f64, _u: &[f64], v: &[f64], out: &mut [f64]) {
        self.eval(t, v, out);
    }
}

/// Eigenvalue of the discrete Laplacian for mode k, and the mode itself.
fn heat_mode(k: usize) -> (f64, Vec<f64>) {
    let m = (HEAT_N + 1) as f64;
    let lambda = -4.0 * m * m * (k as f64 * std::f64::consts::PI / (2.0 * m)).sin().powi(2);
    let v = (1..=HEAT_N)
        .map(|i| (k as f64 * std::f64::consts::PI * i as f64 / m).sin())
        .collect();
    (lambda, v)
}

/// Modes 1 and 7 from t = 0; exact values at `t`.
fn heat_initial_and_exact(t: f64) -> (Vec<f64>, Vec<f64>) {
    let ((l1, v1), (l7, v7)) = (heat_mode(1), heat_mode(7));
    let u0 = v1.iter().zip(&v7).map(|(a, b)| a + b).collect();
    let ut = v1
        .iter()
        .zip(&v7)
        .map(|(a, b)| a * (l1 * t).exp() + b * (l7 * t).exp())
        .collect();
    (u0, ut)
}

#[test]
fn rkc_errors_fall_with_the_tolerance_on_a_stiff_problem() {
    let t_end = 0.05;
    let (u0, exact) = heat_initial_and_exact(t_end);
    let mut last = f64::INFINITY;
    for tol in [1e-3, 1e-5, 1e-7] {
        let spec = IntegratorSpec::Rkc(AdaptiveOptions {
            rtol: tol,
            atol: tol,
            ..Default::default()
        });
        let mut m = spec.build(HEAT_N);
        m.reset(0.0, &u0);
        m.advance(&Heat, t_end, &mut |_, _| false).unwrap();
        assert_eq!(m.t(), t_end);
        let err = common::max_diff(m.state(), &exact);
        assert!(err < last, "tol {tol}: error {err} not below {last}");
        assert!(err < 100.0 * tol, "tol {tol}: error {err}");
        last = err;
    }
}

#[test]
fn rkc_steps_are_not_bound_by_explicit_stability() {
    // ρ ≈ 4·61² ≈ 14 900: an explicit Runge–Kutta method needs h < 3.3/ρ, i.e. about 225
    // steps to t = 0.05 at any tolerance. RKC takes the steps its accuracy asks for.
    let rho = -heat_mode(HEAT_N).0;
    let t_end = 0.05;
    let (u0, _) = heat_initial_and_exact(t_end);
    let mut m = shepherd::integrate::Rkc::new(
        AdaptiveOptions {
            rtol: 1e-4,
            atol: 1e-4,
            ..Default::default()
        },
        HEAT_N,
    );
    m.reset(0.0, &u0);
    m.advance(&Heat, t_end, &mut |_, _| false).unwrap();
    let (accepted, _) = m.steps();
    let explicit_steps = (rho * t_end / 3.3) as u64;
    assert!(
        accepted * 4 < explicit_steps,
        "{accepted} RKC steps vs {explicit_steps} for an explicit method"
    );
    // The stage count followed a spectral radius estimate that is neither low (unstable)
    // nor far above the true one (wasted stages): 1.2·ρ with the power iteration's error.
    let est = m.spectral_radius();
    assert!(
        est > rho && est < 1.3 * rho,
        "estimated ρ {est} vs true {rho}"
    );
}
