//! # shepherd
//!
//! Simulate one shepherd guiding a target sheep through a swarm, as in Deng, Li, Ogura and
//! Wakamiya, *Collision-free shepherding* (equation labels in the docs are the paper's).
//!
//! Data flows one way: an experiment file ([`config::Experiment`]) becomes a [`Problem`]
//! (model + controller + initial state), which [`simulate()`] solves with an integrator
//! ([`integrate::IntegratorSpec`]) while observers ([`observe::Observer`]) record samples and
//! events; the result is a [`Summary`].
//!
//! ```
//! use shepherd::{config::Experiment, observe::Trace, simulate};
//! let mut exp = Experiment::default_experiment().unwrap();
//! exp.t_max = 1.0;
//! let problem = exp.problem().unwrap();
//! let mut trace = Trace::default();
//! let summary = simulate(&problem, &exp.integrator, &mut trace).unwrap();
//! assert_eq!(summary.stop_reason.as_str(), "t_max");
//! assert!(summary.V_final < summary.V_initial);
//! ```
#![warn(missing_docs)]

pub mod conditions;
pub mod config;
pub mod control;
pub mod integrate;
pub mod model;
pub mod observe;
pub mod plot;
pub mod problem;
pub mod simulate;
pub mod study;

pub use problem::{Mode, Problem, ShepherdDynamics};
pub use simulate::{simulate, simulate_with, Limits, SimError, StopReason, Summary};
