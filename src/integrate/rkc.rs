//! RKC: the damped second-order Runge–Kutta–Chebyshev method of Sommeijer, Shampine and
//! Verwer (1997), for stiff systems whose Jacobian has its eigenvalues near the negative real
//! axis, with their error estimate and step control.
//!
//! An explicit method with s stages, built on Chebyshev polynomials, whose real stability
//! interval grows as β(s) ≈ 0.65·s² (damping ε = 2/13). Where a Runge–Kutta method of fixed
//! stages needs hρ/3 evaluations to cross one step of size h on a spectrum of radius ρ, RKC
//! needs s ≈ √(1.54·hρ): on the swarm, whose sheep block is a gradient field (the Jacobian is
//! symmetric, its spectrum real, ρ ≈ m_a·N and more), steps are no longer bound by 2/(m_a·N).
//! Each step costs s evaluations, nothing is factorised, and the C⁰ kinks of the force laws at
//! ℓ_b and ℓ_y cost nothing but accuracy.
//!
//! ρ comes from a power iteration on difference quotients of f, warm-started from the last dominant
//! direction, every [`RHO_EVERY`] steps and after a step that failed badly; the stage count uses 1.2·ρ.

use super::spec::describe_adaptive;
use super::{
    AdaptiveOptions, IntegrateError, Integrator, Rhs, SolverStats, StepMonitor, StepState,
};

/// Damping of the Chebyshev stability polynomial.
const DAMPING: f64 = 2.0 / 13.0;
/// Accepted steps between spectral radius estimates.
pub const RHO_EVERY: u64 = 25;
/// Safety factor on the estimated spectral radius.
const RHO_SAFETY: f64 = 1.2;
/// Most stages per step; longer steps are cut so that this suffices.
const MAX_STAGES: usize = 400;
/// Power iterations per estimate, at most.
const POWER_ITERATIONS: usize = 50;

/// The RKC method with tolerances `opts` (`h_max` bounds steps; `stiffness_check` does not
/// apply).
#[derive(Debug, Clone)]
pub struct Rkc {
    opts: AdaptiveOptions,
    state: StepState,
    /// f(t, y) at the current state, reused as the first stage of the next step.
    f: Vec<f64>,
    f_prev: Vec<f64>,
    have_f: bool,
    /// After a soft restart from the state `f` belongs to: `f` needs only the held input's
    /// rows rewritten ([`Rhs::refresh_held`]), not a new evaluation.
    f_held: bool,
    // Stage buffers.
    y_new: Vec<f64>,
    f_new: Vec<f64>,
    stage_a: Vec<f64>,
    stage_b: Vec<f64>,
    work: Vec<f64>,
    /// Dominant direction of the Jacobian, for warm starts.
    eig: Vec<f64>,
    rho: f64,
    rho_age: u64,
    h_next: f64,
    /// Error and size of the last accepted step, for the predictive step control.
    err_prev: f64,
    h_prev: f64,
    rejected_last: bool,
    coef: Coefficients,
    stages_total: u64,
    evals_rho: u64,
    rho_estimates: u64,
}

impl Rkc {
    /// RKC with options `opts` for a system of dimension `dim`.
    pub fn new(opts: AdaptiveOptions, dim: usize) -> Self {
        let z = vec![0.0; dim];
        Rkc {
            opts,
            state: StepState::new(dim),
            f: z.clone(),
            f_prev: z.clone(),
            have_f: false,
            f_held: false,
            y_new: z.clone(),
            f_new: z.clone(),
            stage_a: z.clone(),
            stage_b: z.clone(),
            work: z.clone(),
            eig: z,
            rho: 0.0,
            rho_age: u64::MAX,
            h_next: 0.0,
            err_prev: 0.0,
            h_prev: 0.0,
            rejected_last: false,
            coef: Coefficients::default(),
            stages_total: 0,
            evals_rho: 0,
            rho_estimates: 0,
        }
    }

    /// Stages taken so far, summed over accepted and rejected steps.
    pub fn stages_total(&self) -> u64 {
        self.stages_total
    }

    /// Evaluations spent on spectral radius estimates.
    pub fn evals_rho(&self) -> u64 {
        self.evals_rho
    }

    /// The last spectral radius estimate (with its safety factor).
    pub fn spectral_radius(&self) -> f64 {
        self.rho
    }

    fn weight(&self, a: f64, b: f64) -> f64 {
        self.opts.atol + self.opts.rtol * a.abs().max(b.abs())
    }

    /// Power iteration on the Jacobian at (t, y), |J v| / |v| for the dominant direction v,
    /// with J·v as a difference quotient of f (one evaluation per iteration, as in the
    /// paper's code: cheaper than an analytic product, and 1 % is all the stage count needs).
    fn estimate_rho(&mut self, rhs: &dyn Rhs) {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm(&self.eig) == 0.0 {
            // A fixed start with a component along every direction, so the dominant mode is
            // found whatever the state.
            for (i, e) in self.eig.iter_mut().enumerate() {
                *e = 1.0 + 0.5 * ((i as f64) * 0.618_033_988_749_895).sin();
            }
        }
        let ny = norm(&self.state.y);
        // Perturbations of relative size √ε: small against the state, large against rounding.
        let delta = f64::EPSILON.sqrt() * ny.max(1.0);
        let mut rho = 0.0;
        for it in 0..POWER_ITERATIONS {
            let scale = delta / norm(&self.eig);
            for ((p, y), e) in self.y_new.iter_mut().zip(&self.state.y).zip(&self.eig) {
                *p = y + scale * e;
            }
            rhs.eval(self.state.t, &self.y_new, &mut self.work);
            for ((w, f), e) in self.work.iter().zip(&self.f).zip(self.eig.iter_mut()) {
                *e = w - f;
            }
            let nj = norm(&self.eig);
            if nj == 0.0 || !nj.is_finite() {
                // No dominant direction (a linear-free f) or a bad state: start afresh later.
                self.eig.fill(0.0);
                break;
            }
            let next = nj / delta;
            self.evals_rho += 1;
            let settled = it > 0 && (next - rho).abs() <= 0.01 * next;
            rho = next;
            if settled {
                break;
            }
        }
        self.rho = RHO_SAFETY * rho;
        self.rho_age = 0;
        self.rho_estimates += 1;
    }

    /// Stages for a step of size h: the fewest with β(s) ≥ h·ρ, as in the paper,
    /// s = 1 + ⌊√(1 + 1.54·hρ)⌋, at least two.
    fn stages(&self, h: f64) -> usize {
        let s = 1.0 + (1.0 + 1.54 * h * self.rho).sqrt().floor();
        (s as usize).clamp(2, MAX_STAGES)
    }

    /// The longest step that [`MAX_STAGES`] stages keep stable.
    fn h_stable_max(&self) -> f64 {
        let s = MAX_STAGES as f64 - 1.0;
        if self.rho > 0.0 {
            (s * s - 1.0) / (1.54 * self.rho)
        } else {
            f64::INFINITY
        }
    }

    /// One RKC step of size `h` with the stages of `c` from (t0, y0), f0 = f(t0, y0), into
    /// `out`.
    #[allow(clippy::too_many_arguments)]
    fn step(
        rhs: &dyn Rhs,
        c: &Coefficients,
        t0: f64,
        h: f64,
        y0: &[f64],
        f0: &[f64],
        out: &mut [f64],
        a: &mut Vec<f64>,
        b: &mut Vec<f64>,
        fj: &mut [f64],
    ) {
        let s = c.s;
        // Y₁ = Y₀ + μ̃₁·h·F₀; then the three-term recurrence
        // Y_j = (1 − μ_j − ν_j)Y₀ + μ_j Y_{j−1} + ν_j Y_{j−2} + μ̃_j h F_{j−1} + γ̃_j h F₀.
        // `b` holds Y_{j−1}, `a` Y_{j−2}.
        a.copy_from_slice(y0);
        let m1 = c.mu_tilde_1 * h;
        for ((bi, &yi), &fi) in b.iter_mut().zip(y0).zip(f0) {
            *bi = yi + m1 * fi;
        }
        for j in 2..=s {
            let mu = 2.0 * c.w0 * c.b[j] / c.b[j - 1];
            let nu = -c.b[j] / c.b[j - 2];
            let mu_t = 2.0 * c.w1 * c.b[j] / c.b[j - 1];
            let gamma_t = -c.a[j - 1] * mu_t;
            rhs.eval(t0 + c.c[j - 1] * h, b, fj);
            let (k0, hm, hg) = (1.0 - mu - nu, h * mu_t, h * gamma_t);
            // Y_j overwrites Y_{j−2}, then the roles swap.
            for i in 0..a.len() {
                a[i] = k0 * y0[i] + mu * b[i] + nu * a[i] + hm * fj[i] + hg * f0[i];
            }
            std::mem::swap(a, b);
        }
        out.copy_from_slice(b);
    }

    /// Try one step of size `h`, ending at `t_new`; true if accepted.
    fn attempt(&mut self, rhs: &dyn Rhs, h: f64, t_new: f64) -> Result<bool, IntegrateError> {
        let s = self.stages(h);
        self.coef.set(s);
        Self::step(
            rhs,
            &self.coef,
            self.state.t,
            h,
            &self.state.y,
            &self.f,
            &mut self.y_new,
            &mut self.stage_a,
            &mut self.stage_b,
            &mut self.work,
        );
        rhs.eval(t_new, &self.y_new, &mut self.f_new);
        self.stages_total += s as u64;
        // Error estimate of the paper: (12(y_n − y_{n+1}) + 6h(F_n + F_{n+1}))/15, RMS-scaled.
        let mut sum = 0.0;
        for i in 0..self.state.y.len() {
            let est = (12.0 * (self.state.y[i] - self.y_new[i])
                + 6.0 * h * (self.f[i] + self.f_new[i]))
                / 15.0;
            let w = self.weight(self.state.y[i], self.y_new[i]);
            sum += (est / w) * (est / w);
        }
        let err = (sum / self.state.y.len() as f64).sqrt();
        if err <= 1.0 {
            // Step control of the paper: the basic 0.8·err^(−1/3), limited by the
            // predictive estimate from the previous accepted step.
            let mut fac = 0.8 * err.max(1e-10).powf(-1.0 / 3.0);
            if self.err_prev > 0.0 && self.h_prev > 0.0 {
                let pred = 0.8 * (h / self.h_prev) * self.err_prev.powf(1.0 / 3.0)
                    / err.max(1e-10).powf(2.0 / 3.0);
                fac = fac.min(pred);
            }
            // No growth right after a rejection.
            let fac = fac.clamp(0.1, if self.rejected_last { 1.0 } else { 10.0 });
            self.rejected_last = false;
            std::mem::swap(&mut self.state.y_prev, &mut self.state.y);
            std::mem::swap(&mut self.state.y, &mut self.y_new);
            std::mem::swap(&mut self.f_prev, &mut self.f);
            std::mem::swap(&mut self.f, &mut self.f_new);
            self.state.t_prev = self.state.t;
            self.state.t = t_new;
            self.state.h_last = h;
            self.h_prev = h;
            self.err_prev = err.max(1e-10);
            self.h_next = fac * h;
            self.state.accepted += 1;
            self.rho_age += 1;
            Ok(true)
        } else {
            self.state.rejected += 1;
            self.rejected_last = true;
            let fac = if err.is_finite() {
                (0.8 * err.powf(-1.0 / 3.0)).clamp(0.1, 0.9)
            } else {
                0.1
            };
            self.h_next = fac * h;
            // A step that failed badly may mean the spectrum grew past the stages: estimate
            // again (unless just done). Errors near 1 are accuracy, not stability.
            if err > 10.0 && self.rho_age > 0 {
                self.rho_age = RHO_EVERY;
            }
            if self.h_next <= 1e-14 * self.state.t.abs().max(1.0) {
                return Err(IntegrateError::StepSizeUnderflow { t: self.state.t });
            }
            Ok(false)
        }
    }

    /// A first step: bounded by h_max and by the curvature of the solution, estimated from
    /// an Euler trial step.
    fn initial_step(&mut self, rhs: &dyn Rhs, room: f64) -> f64 {
        let mut h = room.min(self.h_max(room));
        if self.rho > 0.0 {
            h = h.min(1.0 / self.rho);
        }
        for i in 0..self.state.y.len() {
            self.y_new[i] = self.state.y[i] + h * self.f[i];
        }
        rhs.eval(self.state.t + h, &self.y_new, &mut self.f_new);
        let mut sum = 0.0;
        for i in 0..self.state.y.len() {
            let d = (self.f_new[i] - self.f[i]) / self.weight(self.state.y[i], self.state.y[i]);
            sum += d * d;
        }
        let curvature = (sum / self.state.y.len() as f64).sqrt() / h;
        if curvature > 0.0 && curvature.is_finite() {
            // Euler's local error h²/2·|y''| at a tenth of the tolerance.
            h = h.min((0.2 / curvature).sqrt());
        }
        h.max(1e-12 * self.state.t.abs().max(1.0))
    }

    fn h_max(&self, room: f64) -> f64 {
        if self.opts.h_max > 0.0 {
            self.opts.h_max
        } else {
            room
        }
    }
}

/// The RKC coefficients for s stages, from the Chebyshev polynomials T_j and their first two
/// derivatives at w₀ = 1 + ε/s². Kept between steps and recomputed (without allocating, once
/// grown) only when s changes.
#[derive(Debug, Clone, Default)]
struct Coefficients {
    s: usize,
    w0: f64,
    w1: f64,
    mu_tilde_1: f64,
    /// b_j = T''_j(w₀)/T'_j(w₀)², j ≥ 2; b₀ = b₁ = b₂.
    b: Vec<f64>,
    /// a_j = 1 − b_j·T_j(w₀).
    a: Vec<f64>,
    /// Stage times c_j as fractions of h.
    c: Vec<f64>,
    t: Vec<f64>,
    dt: Vec<f64>,
    ddt: Vec<f64>,
}

impl Coefficients {
    fn set(&mut self, s: usize) {
        if s == self.s {
            return;
        }
        self.s = s;
        let w0 = 1.0 + DAMPING / (s * s) as f64;
        for v in [
            &mut self.t,
            &mut self.dt,
            &mut self.ddt,
            &mut self.b,
            &mut self.a,
            &mut self.c,
        ] {
            v.clear();
            v.resize(s + 1, 0.0);
        }
        let (t, dt, ddt) = (&mut self.t, &mut self.dt, &mut self.ddt);
        t[0] = 1.0;
        t[1] = w0;
        dt[1] = 1.0;
        for j in 2..=s {
            t[j] = 2.0 * w0 * t[j - 1] - t[j - 2];
            dt[j] = 2.0 * t[j - 1] + 2.0 * w0 * dt[j - 1] - dt[j - 2];
            ddt[j] = 4.0 * dt[j - 1] + 2.0 * w0 * ddt[j - 1] - ddt[j - 2];
        }
        let w1 = dt[s] / ddt[s];
        for j in 2..=s {
            self.b[j] = ddt[j] / (dt[j] * dt[j]);
            self.c[j] = w1 * ddt[j] / dt[j];
        }
        self.b[0] = self.b[2];
        self.b[1] = self.b[2];
        self.c[1] = self.c[2] / dt[2];
        for ((a, b), tj) in self.a.iter_mut().zip(&self.b).zip(t.iter()) {
            *a = 1.0 - b * tj;
        }
        self.w0 = w0;
        self.w1 = w1;
        self.mu_tilde_1 = self.b[1] * w1;
    }
}

impl Integrator for Rkc {
    fn name(&self) -> &'static str {
        "rkc"
    }

    fn describe(&self) -> String {
        describe_adaptive(self.name(), &self.opts)
    }

    fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.state.reset(t0, y0);
        self.have_f = false;
        self.f_held = false;
        // After an event the vector field may change (sliding entry): estimate again.
        self.rho_age = RHO_EVERY;
        self.h_next = 0.0;
        self.err_prev = 0.0;
        self.h_prev = 0.0;
        self.rejected_last = false;
    }

    fn restart(&mut self, t0: f64, y0: &[f64]) {
        // A held control adds a constant to ẏ: the Jacobian, hence ρ, is unchanged, and the
        // last proposed step is a good first guess.
        self.f_held = self.have_f && t0 == self.state.t && y0 == self.state.y.as_slice();
        self.state.reset(t0, y0);
        self.have_f = false;
    }

    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        if !self.have_f {
            if !(std::mem::take(&mut self.f_held) && rhs.refresh_held(&self.state.y, &mut self.f)) {
                rhs.eval(self.state.t, &self.state.y, &mut self.f);
            }
            self.f_prev.copy_from_slice(&self.f);
            self.have_f = true;
        }
        while self.state.t < t_target {
            let room = t_target - self.state.t;
            if room <= 1e-13 * t_target.abs().max(1.0) {
                self.state.t = t_target;
                break;
            }
            if self.rho_age >= RHO_EVERY {
                self.estimate_rho(rhs);
            }
            if self.h_next <= 0.0 {
                self.h_next = self.initial_step(rhs, room);
            }
            let mut h = self.h_next.min(self.h_max(room)).min(self.h_stable_max());
            // Land exactly on the target; avoid leaving a sliver for a last step.
            let last = h >= room || room - h < 1e-3 * h;
            if last {
                h = room;
            }
            let t_new = if last { t_target } else { self.state.t + h };
            let proposed = self.h_next;
            if self.attempt(rhs, h, t_new)? {
                if last && h < proposed {
                    // A step cut to land on the target says nothing against the proposal.
                    self.h_next = self.h_next.max(proposed);
                }
                if monitor(self.state.t, &self.state.y) {
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let h = t - self.state.t_prev;
        if h <= 0.0 {
            out.copy_from_slice(&self.state.y_prev);
            return Ok(());
        }
        self.coef.set(self.stages(h));
        Self::step(
            rhs,
            &self.coef,
            self.state.t_prev,
            h,
            &self.state.y_prev,
            &self.f_prev,
            out,
            &mut self.stage_a,
            &mut self.stage_b,
            &mut self.work,
        );
        Ok(())
    }

    fn interpolates(&self) -> bool {
        true
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> bool {
        // Cubic Hermite on the last step from (y, f) at both ends, as in the authors' RKC
        // code: its error is O(h⁴) against the method's local O(h³), and it costs no call.
        let (t0, h) = (self.state.t_prev, self.state.t - self.state.t_prev);
        if h <= 0.0 || !self.have_f {
            return false;
        }
        let th = (t - t0) / h;
        let th2 = th * th;
        let th3 = th2 * th;
        let (a0, a1) = (2.0 * th3 - 3.0 * th2 + 1.0, -2.0 * th3 + 3.0 * th2);
        let (b0, b1) = (h * (th3 - 2.0 * th2 + th), h * (th3 - th2));
        let (y0, y1) = (&self.state.y_prev, &self.state.y);
        for i in 0..out.len() {
            out[i] = a0 * y0[i] + a1 * y1[i] + b0 * self.f_prev[i] + b1 * self.f[i];
        }
        true
    }

    fn step_state(&self) -> &StepState {
        &self.state
    }

    fn stats(&self) -> SolverStats {
        SolverStats {
            steps_accepted: self.state.accepted,
            steps_rejected: self.state.rejected,
            stages: Some(self.stages_total),
            rho_estimates: Some(self.rho_estimates),
            ..SolverStats::default()
        }
    }
}
