//! Studies: ensembles of runs with a reduction to tables, plots and recordings. Each builds
//! its task list from typed experiments, runs it on the [`ensemble::Ensemble`] runner, and
//! reduces the results: integrator comparisons ([`compare`]), parameter sweeps ([`sweep`]),
//! the paper's Fig. 1 ([`figures`]), thresholds of one parameter ([`threshold`]) and the
//! paper's claims ([`claims`]).

pub mod claims;
pub mod compare;
pub mod ensemble;
pub mod figures;
pub mod stats;
pub mod sweep;
pub mod threshold;

pub use ensemble::{Ensemble, WorkerScope};
