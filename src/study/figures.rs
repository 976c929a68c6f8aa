//! The paper's Fig. 1: four trajectory panels (proposed and baseline, N = 10 and N = 50, the
//! same placement within each N), each run recorded, drawn as one 2×2 figure.

use std::path::{Path, PathBuf};

use super::ensemble::Ensemble;
use crate::config::{ConfigError, Experiment, Override, Source};
use crate::error::Error;
use crate::observe::{ObserveError, Observer, Sample};
use crate::plot::{self, Panel};
use crate::record::{FolderLock, Outputs, RunFiles};
use crate::run::{run_experiment, RunRequest, RunResult, StopReason, Summary};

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
pub fn fig1_experiments(overrides: &[Override]) -> Result<Vec<Experiment>, ConfigError> {
    FIG1.iter()
        .map(|(stem, text)| {
            let source = Source {
                text: text.to_string(),
                origin: format!("{stem} (embedded)"),
                stem: stem.to_string(),
                base_dir: PathBuf::from("experiments"),
            };
            let (spec, _) = source.spec(overrides)?;
            Experiment::resolve(spec, stem, &source.base_dir)
        })
        .collect()
}

/// Runs the panels on `ensemble`, records each under `out`, and draws `out/fig1.{png,svg}`.
pub fn fig1(
    experiments: &[Experiment],
    out: &Path,
    outputs: &Outputs,
    ensemble: &Ensemble,
) -> Result<(Vec<PanelRun>, Vec<PathBuf>), Error> {
    let _lock = FolderLock::create(out, "figure")?;
    let mut runs: Vec<Option<PanelRun>> = (0..experiments.len()).map(|_| None).collect();
    let ran = ensemble.run(
        experiments,
        |e| e.n_sheep() as f64,
        |exp, limits| {
            let mut paths = Paths::default();
            let RunResult { summary, files, .. } = run_experiment(
                exp,
                RunRequest {
                    outputs: outputs.clone(),
                    dir: Some(out.to_path_buf()),
                    limits: limits.clone(),
                    observer: Some(&mut paths),
                    ..RunRequest::default()
                },
            )?;
            let Some(summary) = super::admit(summary)? else {
                return Ok(None);
            };
            let outcome = match summary.stop_reason {
                StopReason::TargetReached => {
                    format!("reached at t = {:.2}", summary.t_end)
                }
                StopReason::TMax => format!(
                    "|x_T| = {:.2} at t = {}",
                    summary.x_T_norm_final, summary.t_end
                ),
                other => format!("{} at t = {:.2}", other.as_str(), summary.t_end),
            };
            let title = format!(
                "({}) {}, N = {}: {outcome}",
                exp.name.chars().last().unwrap_or('?'),
                match exp.law.as_str() {
                    "lyapunov" => "proposed",
                    "farthest" => "baseline",
                    other => other,
                },
                exp.n_sheep(),
            );
            Ok(Some(PanelRun {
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
            }))
        },
        |i, r| {
            runs[i] = Some(r?);
            Ok(experiments[i].name.clone())
        },
    )?;
    if ran.interrupted {
        return Err(Error::Interrupted(
            "interrupted; the panels' recordings are finished, no figure drawn".into(),
        ));
    }
    let runs: Vec<PanelRun> = runs.into_iter().flatten().collect();
    let panels: Vec<Panel> = runs.iter().map(|r| r.panel.clone()).collect();
    let images = plot::trajectories(&out.join("fig1"), &panels, 2)?;
    Ok((runs, images))
}
