//! # shepherd
//!
//! Simulate one shepherd guiding a target sheep through a swarm, as in Deng, Li, Ogura and
//! Wakamiya, *Collision-free shepherding* (equation labels in the docs are the paper's).
//!
//! Data flows one way: an experiment file ([`config`]) is validated into an
//! [`config::Experiment`], which gives the [`Problem`] (model + controller + initial state),
//! the integrator ([`integrate::IntegratorSpec`]) and the output settings; [`run::simulate`]
//! integrates the problem while observers ([`observe`], the file recorders in [`record`])
//! receive samples and events; the result is a [`run::Summary`]. Studies ([`study`]) are
//! ensembles of such runs with a reduction.
//!
//! ```
//! use shepherd::{config::Experiment, observe::Trace, run::simulate};
//! let mut exp = Experiment::default_experiment().unwrap();
//! exp.t_max = 1.0;
//! let problem = exp.problem().unwrap();
//! let mut integrator = exp.integrator.build(problem.layout().len());
//! let mut trace = Trace::default();
//! let summary = simulate(&problem, integrator.as_mut(), &mut trace, &exp.limits()).unwrap();
//! assert_eq!(summary.stop_reason.as_str(), "t_max");
//! assert!(summary.V_final < summary.V_initial);
//! ```
#![warn(missing_docs)]

pub mod cli;
pub mod config;
pub mod control;
pub mod error;
pub mod integrate;
pub mod model;
mod names;
pub mod observe;
pub mod plot;
pub mod problem;
pub mod provenance;
pub mod record;
pub mod run;
pub mod stats;
pub mod study;
pub mod style;
pub mod summary;

pub use error::Error;
pub use problem::{Mode, Problem, ShepherdDynamics};
pub use run::{
    run_experiment, simulate, Limits, RunRequest, RunResult, SimError, StopReason, Summary,
};
