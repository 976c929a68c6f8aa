//! A settled start (`scenario.settle`): the placed swarm relaxed without a shepherd before
//! the task begins.

use crate::integrate::{IntegratorSpec, Rhs};
use crate::model::{ModelParams, Swarm, Vec2};

/// The sheep alone, no shepherd: the swarm a settled start relaxes (eqs. `dot xi` without
/// the f_y terms), state `[xs, ys]`.
struct Unherded<'a>(&'a Swarm);

impl Rhs for Unherded<'_> {
    fn dim(&self) -> usize {
        2 * self.0.layout.n
    }

    fn eval(&self, _t: f64, state: &[f64], d: &mut [f64]) {
        let (dxs, dys) = d.split_at_mut(self.0.layout.n);
        self.0.sheep_velocity(state, dxs, dys);
    }

    fn jac_vec(&self, _t: f64, state: &[f64], v: &[f64], out: &mut [f64]) {
        self.0.jac_vec(state, v, out);
    }
}

/// Where the sheep at `sheep` are after relaxing for `duration` without a shepherd (attraction
/// and repulsion only), integrated by `integrator`: a settled start (`scenario.settle`). The
/// swarm placed uniformly at random first contracts fast, by a contraction rate of about
/// m_a·N; a settled start begins the task after that, near the swarm's own equilibrium.
/// Deterministic: the same sheep, duration and method give the same positions.
pub fn settle(
    params: ModelParams,
    sheep: &[Vec2],
    duration: f64,
    integrator: &IntegratorSpec,
) -> Result<Vec<Vec2>, String> {
    let n = sheep.len();
    let swarm = Swarm::herded(params, n, 0);
    let rhs = Unherded(&swarm);
    let mut y0: Vec<f64> = sheep.iter().map(|p| p[0]).collect();
    y0.extend(sheep.iter().map(|p| p[1]));
    let mut method = integrator.build(2 * n);
    method.reset(0.0, &y0);
    method
        .advance(&rhs, duration, &mut |_, _| false)
        .map_err(|e| super::explain(&e))?;
    let y = &method.step_state().y;
    Ok((0..n).map(|i| [y[i], y[n + i]]).collect())
}
