//! The right-hand side of a problem ([`ShepherdingRhs`]): the sheep's eq. `dot xi` under the
//! shepherds' pushes and the shepherds' ẏ = u (or a sliding shepherd's equivalent control),
//! for one shepherd (the paper's hot path) and for a team.

use crate::control::{assigned, ControlInput, SwarmView, TeamInput};
use crate::integrate::Rhs;
use crate::model::Vec2;

use super::{LawFaults, Mode, Modes, Problem, TeamScratch};

thread_local! {
    /// The right-hand side's [`TeamScratch`] (a team's only; one per thread).
    static RHS_SCRATCH: std::cell::RefCell<TeamScratch> = std::cell::RefCell::default();
}

impl Problem {
    /// The right-hand side with every shepherd in `mode`.
    pub fn rhs(&self, mode: Mode) -> ShepherdingRhs<'_> {
        self.rhs_in(Modes::All(mode), None)
    }

    /// The right-hand side with the shepherds' velocities held at `held` (sampled-data
    /// control, one per shepherd), or each shepherd in its mode if `held` is `None`.
    pub fn rhs_in<'a>(&'a self, modes: Modes<'a>, held: Option<&'a [Vec2]>) -> ShepherdingRhs<'a> {
        ShepherdingRhs {
            problem: self,
            modes,
            held,
            faults: None,
        }
    }
}

/// ẋ_i = f_ai + f_bi + Σ_j f_yi(y_j) (eq. `dot xi`, summed over a team's shepherds) and
/// ẏ_j = u_j (eq. `u_y`) or its equivalent control.
#[derive(Debug, Clone, Copy)]
pub struct ShepherdingRhs<'a> {
    problem: &'a Problem,
    modes: Modes<'a>,
    /// Held controls (zero-order hold between sample instants), one per shepherd.
    held: Option<&'a [Vec2]>,
    /// Where the law's faults are kept (a run's), if anywhere.
    faults: Option<&'a LawFaults>,
}

impl<'a> ShepherdingRhs<'a> {
    /// The same right-hand side, keeping the law's faults in `faults` ([`Problem::law`]).
    pub fn watching(mut self, faults: &'a LawFaults) -> Self {
        self.faults = Some(faults);
        self
    }

    /// The paper's right-hand side: one shepherd, one target (the hot path, as it always was).
    fn eval_single(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let n = l.n;
        let (xs, ys) = (l.xs(state), l.ys(state));
        let y = l.shepherd(state);
        let target = p.targets[0];
        let (dsheep, dshepherd) = d.split_at_mut(2 * n);
        let (dxs, dys) = dsheep.split_at_mut(n);
        p.swarm.interactions(xs, ys, dxs, dys);
        let w_t = [dxs[target.index], dys[target.index]];
        p.swarm.add_shepherd(xs, ys, y, dxs, dys);
        let xdot_t = [dxs[target.index], dys[target.index]];
        let g = target.goal;
        let x_t = [xs[target.index] - g[0], ys[target.index] - g[1]];
        let u = match (self.held, self.modes.of(0), p.controller.surface_of(0)) {
            (Some(u), _, _) => u[0],
            (None, Mode::Sliding, Some(s)) => s.equivalent_control(x_t, xdot_t),
            _ => p.law(
                t,
                &ControlInput {
                    x_t,
                    y: [y[0] - g[0], y[1] - g[1]],
                    w_t,
                    xdot_t,
                    swarm: SwarmView {
                        xs,
                        ys,
                        target: target.index,
                        origin: g,
                    },
                },
                self.faults,
            ),
        };
        dshepherd[0] = u[0];
        dshepherd[1] = u[1];
    }

    /// A team's right-hand side: the shepherds' pushes summed, each target's w and ẋ read off
    /// the sheep rows, the law called once for every raw shepherd.
    fn eval_team(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let n = l.n;
        let (xs, ys) = (l.xs(state), l.ys(state));
        let (dsheep, dshepherds) = d.split_at_mut(2 * n);
        let (dxs, dys) = dsheep.split_at_mut(n);
        let u: &mut [Vec2] = dshepherds.as_chunks_mut::<2>().0;
        if let Some(h) = self.held {
            p.swarm.sheep_velocity(state, dxs, dys);
            u.copy_from_slice(h);
            return;
        }
        RHS_SCRATCH.with_borrow_mut(|scratch| {
            p.swarm.interactions(xs, ys, dxs, dys);
            scratch.w.clear();
            scratch
                .w
                .extend(p.targets.iter().map(|t| [dxs[t.index], dys[t.index]]));
            p.swarm.add_shepherds(xs, ys, l.shepherds(state), dxs, dys);
            scratch.xdot.clear();
            scratch
                .xdot
                .extend(p.targets.iter().map(|t| [dxs[t.index], dys[t.index]]));
            let team = TeamInput {
                targets: &p.targets,
                w: &scratch.w,
                xdot: &scratch.xdot,
                shepherds: l.shepherds(state),
                xs,
                ys,
                model: p.params(),
            };
            p.team_velocities(t, &team, self.modes, self.faults, u);
        });
    }
}

impl Rhs for ShepherdingRhs<'_> {
    fn dim(&self) -> usize {
        self.problem.layout().len()
    }

    fn eval(&self, t: f64, state: &[f64], d: &mut [f64]) {
        if self.problem.is_single() {
            self.eval_single(t, state, d)
        } else {
            self.eval_team(t, state, d)
        }
    }

    /// Sheep rows analytic ([`crate::model::Swarm::jac_vec`]). Shepherd rows: held, zero;
    /// sliding, the surface's equivalent control of the assigned target's rows (K1 times them
    /// for ẏ = K1·ẋ_T); raw, a forward difference of the control law along v (the law's own
    /// derivative is long and is not where the stiffness is).
    fn jac_vec(&self, t: f64, state: &[f64], v: &[f64], out: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let (n, m) = (l.n, l.m);
        p.swarm.jac_vec(state, v, out);
        if self.held.is_some() {
            // ẏ = u is constant over the hold.
            out[2 * n..].fill(0.0);
            return;
        }
        let surface = |j: usize| p.controller.surface_of(j);
        let mut raw = false;
        for j in 0..m {
            match (self.modes.of(j), surface(j)) {
                (Mode::Sliding, Some(s)) => {
                    let k = assigned(j, p.targets.len());
                    let i = p.targets[k].index;
                    let jv =
                        s.equivalent_control(p.relative_to_goal(state, k), [out[i], out[n + i]]);
                    out[2 * n + 2 * j] = jv[0];
                    out[2 * n + 2 * j + 1] = jv[1];
                }
                _ => raw = true,
            }
        }
        if !raw {
            return;
        }
        let Some((eps, shifted)) = crate::integrate::difference_step(state, v) else {
            for j in (0..m).filter(|&j| self.modes.of(j) == Mode::Raw || surface(j).is_none()) {
                out[2 * n + 2 * j] = 0.0;
                out[2 * n + 2 * j + 1] = 0.0;
            }
            return;
        };
        let (mut u0, mut u1) = (vec![[0.0; 2]; m], vec![[0.0; 2]; m]);
        p.velocities(t, state, Modes::All(Mode::Raw), None, &mut u0);
        p.velocities(t, &shifted, Modes::All(Mode::Raw), None, &mut u1);
        for j in (0..m).filter(|&j| self.modes.of(j) == Mode::Raw || surface(j).is_none()) {
            out[2 * n + 2 * j] = (u1[j][0] - u0[j][0]) / eps;
            out[2 * n + 2 * j + 1] = (u1[j][1] - u0[j][1]) / eps;
        }
    }

    /// With held velocities the shepherds' rows of f are the held values and the sheep's
    /// rows depend on positions alone: a new hold rewrites the shepherds' rows, with the bits
    /// an evaluation would write.
    fn refresh_held(&self, _state: &[f64], d: &mut [f64]) -> bool {
        let Some(h) = self.held else {
            return false;
        };
        let n = self.problem.layout().n;
        for (row, u) in d[2 * n..].chunks_exact_mut(2).zip(h) {
            row.copy_from_slice(u);
        }
        true
    }
}
