//! Studies: ensembles of runs with a reduction to tables, plots and recordings. Each builds
//! its task list from typed experiments, runs it on the [`ensemble::Ensemble`] runner, and
//! reduces the results: integrator comparisons ([`compare`]), parameter sweeps ([`sweep`]),
//! the paper's Fig. 1 ([`figures`]), thresholds of one parameter ([`threshold`]) and the
//! paper's claims ([`claims`]).
//!
//! A study of your own is the same shape: tasks, the ensemble, a reduction.
//!
//! ```
//! use shepherd::config::Experiment;
//! use shepherd::study::Ensemble;
//! // Five placements of Fig. 1a for two seconds each, on two worker threads.
//! let exp = Experiment::load(None, &["run.t_max=2.0".into()]).unwrap();
//! let seeds: Vec<u64> = (1..=5).collect();
//! let ensemble = Ensemble::new(Some(2), Ensemble::no_interrupt());
//! let mut finals = vec![0.0; seeds.len()];
//! ensemble
//!     .run(
//!         &seeds,
//!         |_| 1.0,
//!         |seed, limits| {
//!             let e = exp.with_sets(&[format!("scenario.seed={seed}")], "example")?;
//!             let mut trace = shepherd::observe::Trace::default();
//!             Ok(Some(e.run(&mut trace, limits)?.x_T_norm_final))
//!         },
//!         |i, r| {
//!             finals[i] = r?;
//!             Ok(String::new())
//!         },
//!     )
//!     .unwrap();
//! assert!(finals.iter().all(|&d| d > 0.0 && d < 20.0));
//! ```

pub mod claims;
pub mod compare;
pub mod contents;
pub mod ensemble;
pub mod figures;
pub mod folder;
pub mod origin;
pub mod sweep;
pub mod threshold;
pub mod v_rises;

pub use ensemble::{check_jobs, Ensemble, WorkerScope};
pub use folder::StudyKind;

/// The most runs one study may ask for (placements × sizes × laws × varied values): ten
/// million, a month of one core at a quarter second each. A study holds its task list in
/// memory, so a range typed with a few digits too many is refused before it is expanded,
/// instead of failing to allocate.
pub const MAX_RUNS: u64 = 10_000_000;

/// What a study makes of one run's summary: `None` for a run the interrupt ended (it is not
/// recorded), an error for a run whose law failed (it raised or panicked: the study stops
/// there, and running it again runs that run again), the summary otherwise. Every study takes
/// its runs' summaries through here.
pub fn admit(s: crate::run::Summary) -> Result<Option<crate::run::Summary>, crate::Error> {
    use crate::run::StopReason;
    match s.stop_reason {
        StopReason::Interrupted => Ok(None),
        StopReason::ControllerError => Err(s.failure_error().expect("a failure")),
        _ => Ok(Some(s)),
    }
}

/// Refuses `what` (a sweep, a seed range) if it asks for more than [`MAX_RUNS`] runs; called
/// before its task list is made.
pub fn check_runs(what: &str, runs: u64) -> Result<(), crate::config::ConfigError> {
    if runs > MAX_RUNS {
        return Err(crate::config::ConfigError::new(format!(
            "{what} asks for {runs} runs; a study has at most {MAX_RUNS} runs"
        )));
    }
    Ok(())
}
