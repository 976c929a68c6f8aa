//! The paper's Fig. 1: four trajectory panels (proposed and baseline, N = 10 and N = 50, the
//! same placement within each N), each run recorded, drawn as one 2×2 figure.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rayon::prelude::*;

use crate::config::{parse_table, ConfigError, Experiment};
use crate::observe::{recorders, ObserveError, Observer, Outputs, RunFiles, Sample};
use crate::plot::{self, Panel};
use crate::simulate::{simulate_with, Limits, Summary};

/// The panels of Fig. 1, as embedded experiment files (a)–(d).
pub const FIG1: [(&str, &str); 4] = [
    ("fig1a", include_str!("../../experiments/fig1a.toml")),
    ("fig1b", include_str!("../../experiments/fig1b.toml")),
    ("fig1c", include_str!("../../experiments/fig1c.toml")),
    ("fig1d", include_str!("../../experiments/fig1d.toml")),
];

/// Collects the paths a trajectory panel draws.
#[derive(Default)]
pub struct Paths {
    /// Target path.
    pub target: Vec<[f64; 2]>,
    /// Shepherd path.
    pub shepherd: Vec<[f64; 2]>,
    /// Paths of the other sheep.
    pub others: Vec<Vec<[f64; 2]>>,
}

impl Observer for Paths {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let l = s.layout;
        let n = l.n;
        if self.others.is_empty() {
            self.others = vec![Vec::new(); n.saturating_sub(1)];
        }
        self.target.push(l.sheep(s.state, s.target));
        self.shepherd.push(l.shepherd(s.state));
        for (k, i) in (0..n).filter(|&i| i != s.target).enumerate() {
            self.others[k].push(l.sheep(s.state, i));
        }
        Ok(())
    }
}

/// One panel's run.
pub struct PanelRun {
    /// The experiment.
    pub experiment: Experiment,
    /// Its summary.
    pub summary: Summary,
    /// Its recordings.
    pub files: RunFiles,
    /// The drawn panel.
    pub panel: Panel,
}

/// The four experiments of Fig. 1 with `overrides` applied to each.
pub fn fig1_experiments(overrides: &[String]) -> Result<Vec<Experiment>, ConfigError> {
    FIG1.iter()
        .map(|(stem, text)| {
            let mut t = parse_table(text, stem)?;
            for o in overrides {
                crate::config::apply_override(&mut t, o)?;
            }
            Experiment::from_table(t, stem, Path::new("experiments"))
        })
        .collect()
}

/// Runs the panels in parallel, records each under `out`, and draws `out/fig1.{png,svg}`.
pub fn fig1(
    experiments: &[Experiment],
    out: &Path,
    outputs: &Outputs,
    interrupt: Arc<AtomicBool>,
) -> Result<(Vec<PanelRun>, Vec<PathBuf>), String> {
    let limits = Limits {
        interrupt: Some(interrupt),
        max_wall: None,
    };
    let runs: Vec<Result<PanelRun, String>> = experiments
        .par_iter()
        .map(|exp| {
            let problem = exp.problem().map_err(|e| e.to_string())?;
            let (files_observers, files) =
                recorders(out, &exp.name, &exp.to_commented_toml(), outputs)
                    .map_err(|e| e.to_string())?;
            let mut paths = Paths::default();
            let mut observers: Vec<Box<dyn Observer + '_>> = Vec::new();
            observers.extend(
                files_observers
                    .into_iter()
                    .map(|o| o as Box<dyn Observer + '_>),
            );
            observers.push(Box::new(&mut paths));
            let summary = simulate_with(&problem, &exp.integrator, &mut observers, &limits)
                .map_err(|e| e.to_string())?;
            drop(observers);
            let law = problem.controller.name();
            let outcome = match summary.stop_reason {
                crate::StopReason::TargetReached => {
                    format!("reached at t = {:.2}", summary.t_end)
                }
                crate::StopReason::TMax => format!(
                    "|x_T| = {:.2} at t = {}",
                    summary.x_T_norm_final, summary.t_end
                ),
                other => format!("{} at t = {:.2}", other.as_str(), summary.t_end),
            };
            let title = format!(
                "({}) {}, N = {}: {outcome}",
                exp.name.chars().last().unwrap_or('?'),
                if law == "lyapunov" {
                    "proposed"
                } else {
                    "baseline"
                },
                exp.n_sheep(),
            );
            Ok(PanelRun {
                experiment: exp.clone(),
                summary,
                files,
                panel: Panel {
                    title,
                    target: paths.target,
                    shepherd: paths.shepherd,
                    others: paths.others,
                    stop_radius: exp.stop_radius,
                },
            })
        })
        .collect();
    let runs: Vec<PanelRun> = runs.into_iter().collect::<Result<_, _>>()?;
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create output folder {}: {e}", out.display()))?;
    let panels: Vec<Panel> = runs.iter().map(|r| r.panel.clone()).collect();
    let images = plot::trajectories(&out.join("fig1"), &panels, 2)?;
    Ok((runs, images))
}
