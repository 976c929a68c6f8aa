//! The step state every integrator keeps the same way: where it is, where its last accepted
//! step started, that step's size, and the step counts. The [`super::Integrator`] trait reads
//! its accessors from here, so no method writes them again.

/// Current and step-start (t, y), the last step size and the step counters.
#[derive(Debug, Clone, Default)]
pub struct StepState {
    /// Current time.
    pub t: f64,
    /// Current state.
    pub y: Vec<f64>,
    /// Start time of the last accepted step.
    pub t_prev: f64,
    /// State at the start of the last accepted step.
    pub y_prev: Vec<f64>,
    /// Size of the last accepted step.
    pub h_last: f64,
    /// Accepted steps so far.
    pub accepted: u64,
    /// Rejected steps so far.
    pub rejected: u64,
}

impl StepState {
    /// A state of dimension `dim` at t = 0, no steps taken.
    pub fn new(dim: usize) -> Self {
        StepState {
            y: vec![0.0; dim],
            y_prev: vec![0.0; dim],
            ..StepState::default()
        }
    }

    /// Restart from `y0` at `t0` (after an event): the last step becomes empty; the counters
    /// carry on.
    pub fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.t = t0;
        self.t_prev = t0;
        self.y.copy_from_slice(y0);
        self.y_prev.copy_from_slice(y0);
    }

    /// Make the current point the start of the next step (before the step overwrites `y`).
    pub fn begin_step(&mut self) {
        self.t_prev = self.t;
        self.y_prev.copy_from_slice(&self.y);
    }
}
