//! Running a comparison: every run of every placement on the ensemble, timed as a benchmark
//! (a warm-up run whose trace gives the errors, then the timed repeats), the first placement's
//! runs recorded into `compare.rrd`; and the errors of a run against its reference.

use std::path::{Path, PathBuf};

use super::{CompareOptions, Errors, GridPoint, Repeats};
use crate::config::Experiment;
use crate::error::Error;
use crate::integrate::IntegratorSpec;
use crate::observe::{Observer, SampleKind, Trace};
use crate::record::{
    close, lead_names, open_stream, overlay_layout, Bounds, Partial, RrdRecorder, RrdSink,
};
use crate::run::{simulate, Limits, Summary};
use crate::study::admit;
use crate::study::ensemble::Ensemble;
use crate::style::method_color;

/// Wall time the automatic repeats of a cell add up to at least (unless five come first).
const TIMED_SECONDS: f64 = 0.2;
/// Most automatic repeats of a cell.
const MAX_REPEATS: usize = 5;

/// What one task of the ensemble runs.
#[derive(Debug, Clone)]
enum Job {
    Reference,
    Check,
    Point(usize),
}

/// A run measured: its trace (for errors), summary (with the method's counts) and timed repeats.
pub(super) struct Measured {
    pub summary: Summary,
    pub trace: Trace,
    pub walls: Vec<f64>,
}

/// Runs `spec` on `problem`: a warm-up run with a trace (and the recording, if any), then the
/// timed repeats, each with a fresh integrator and no observer.
fn measure(
    problem: &crate::Problem,
    spec: &IntegratorSpec,
    limits: &Limits,
    repeats: Repeats,
    recorder: Option<RrdRecorder>,
) -> Result<Option<Measured>, Error> {
    let mut trace = Trace::with_states();
    let mut integrator = problem.integrator(spec)?;
    let summary = {
        let mut obs: Vec<Box<dyn Observer + '_>> = vec![Box::new(&mut trace)];
        if let Some(r) = recorder {
            obs.push(Box::new(r));
        }
        simulate(problem, integrator.as_mut(), &mut obs, limits)?
    };
    let Some(summary) = admit(summary)? else {
        return Ok(None);
    };
    let mut walls = Vec::new();
    if summary.stop_reason.is_complete() {
        loop {
            let mut integrator = problem.integrator(spec)?;
            let Some(s) = admit(simulate(problem, integrator.as_mut(), &mut (), limits)?)? else {
                return Ok(None);
            };
            walls.push(s.wall_s);
            let done = match repeats {
                Repeats::Fixed(n) => walls.len() >= n.max(1) as usize,
                Repeats::Auto => {
                    walls.iter().sum::<f64>() >= TIMED_SECONDS || walls.len() >= MAX_REPEATS
                }
            };
            if done {
                break;
            }
        }
    } else {
        walls.push(summary.wall_s);
    }
    Ok(Some(Measured {
        summary,
        trace,
        walls,
    }))
}

/// (t, sample index) of a trace's output-grid samples.
fn grid_samples(t: &Trace) -> Vec<(f64, usize)> {
    t.samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.kind == SampleKind::Grid)
        .map(|(i, s)| (s.t, i))
        .collect()
}

/// Errors of `run` against `reference` on their common output grid: the state's over every
/// sheep and shepherd, x_T's the largest over the `targets` (sheep indices; one for the
/// paper's task). A run that became NaN counts as infinitely wrong, and one that did not
/// finish (a wall limit, a numerical failure) has no error (NaN): its common grid would be
/// only the part it covered.
pub(super) fn errors(n: usize, targets: &[usize], run: &Measured, reference: &Measured) -> Errors {
    if !run.summary.stop_reason.is_complete() {
        return Errors {
            state_end: f64::NAN,
            state_max: f64::NAN,
            state_rms: f64::NAN,
            x_t_end: f64::NAN,
            x_t_max: f64::NAN,
            t_end: f64::NAN,
        };
    }
    let b = grid_samples(&reference.trace);
    let mut e = Errors {
        state_end: f64::NAN,
        state_max: 0.0,
        state_rms: f64::NAN,
        x_t_end: f64::NAN,
        x_t_max: 0.0,
        t_end: (run.summary.t_end - reference.summary.t_end).abs(),
    };
    let (mut sq, mut count) = (0.0, 0usize);
    let mut j = 0;
    for (t, i) in grid_samples(&run.trace) {
        while j < b.len() && b[j].0 < t {
            j += 1;
        }
        if j >= b.len() || b[j].0 != t {
            continue;
        }
        let (ya, yb) = (&run.trace.states[i], &reference.trace.states[b[j].1]);
        let nan_inf = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
        let se = ya
            .iter()
            .zip(yb.iter())
            .map(|(p, q)| nan_inf((p - q).abs()))
            .fold(0.0, f64::max);
        for (p, q) in ya.iter().zip(yb.iter()) {
            sq += nan_inf((p - q).powi(2));
        }
        count += ya.len();
        let xe = targets
            .iter()
            .map(|&k| nan_inf((ya[k] - yb[k]).hypot(ya[n + k] - yb[n + k])))
            .fold(0.0, f64::max);
        e.x_t_max = e.x_t_max.max(xe);
        e.state_max = e.state_max.max(se);
        e.x_t_end = xe;
        e.state_end = se;
    }
    if count > 0 {
        e.state_rms = (sq / count as f64).sqrt();
    }
    e
}

/// `compare.rrd` while it is written: the partial file and the stream into it.
pub(super) struct Overlay {
    file: Partial,
    stream: rerun::RecordingStream,
    name: String,
    /// The runs' targets' and shepherds' entity names (every run has the experiment's team).
    leads: Vec<String>,
}

impl Overlay {
    pub fn open(exp: &Experiment, out: &Path) -> Result<Overlay, Error> {
        let file = Partial::create_held(&out.join("compare.rrd"))?.0;
        let name = super::study_name(exp);
        let sink = RrdSink {
            file: Some(file.partial().to_path_buf()),
            viewer: None,
        };
        let stream = open_stream(&sink, &name, &name)?;
        let _ = stream.log_static(
            "experiment",
            &rerun::TextDocument::new(exp.to_commented_toml()),
        );
        let leads = lead_names(exp.n_targets(), exp.n_shepherds());
        Ok(Overlay {
            file,
            stream,
            name,
            leads,
        })
    }

    /// A recorder of one run under `runs/<label>/`, drawn in its method's colour.
    fn recorder(&self, g: &GridPoint) -> RrdRecorder {
        RrdRecorder::on_shared(self.stream.clone(), format!("runs/{}/", g.label()))
            .in_overlay(g.label(), method_color(g.spec.method()))
    }

    pub fn discard(self) {
        self.stream.disconnect();
        self.file.discard();
    }

    /// Sends the layout (the runs `labels`, framed to `bounds`) and publishes the file.
    pub fn finish(self, labels: &[String], bounds: &Bounds) -> Result<PathBuf, Error> {
        overlay_layout(&self.name, labels, &self.leads, bounds).send(&self.stream)?;
        close(&self.stream, &self.file)?;
        Ok(self.file.path().to_path_buf())
    }
}

/// One placement's runs: its reference, the run that checks the reference, and one run per
/// grid point (in grid order).
pub(super) struct PlacementRuns {
    pub seed: Option<u64>,
    pub reference: Measured,
    pub check: Measured,
    pub cells: Vec<Measured>,
}

/// A placement's runs while the ensemble fills them in.
struct Slots {
    reference: Option<Measured>,
    check: Option<Measured>,
    cells: Vec<Option<Measured>>,
}

impl Slots {
    fn slot(&mut self, job: &Job) -> &mut Option<Measured> {
        match job {
            Job::Reference => &mut self.reference,
            Job::Check => &mut self.check,
            Job::Point(i) => &mut self.cells[*i],
        }
    }

    /// The placement's runs, if every one finished.
    fn complete(self, seed: Option<u64>) -> Option<PlacementRuns> {
        Some(PlacementRuns {
            seed,
            reference: self.reference?,
            check: self.check?,
            cells: self.cells.into_iter().collect::<Option<_>>()?,
        })
    }
}

/// The runs of a comparison: on every placement, the reference, its check and every grid
/// point.
pub(super) struct Runs<'a> {
    pub experiments: &'a [Experiment],
    pub reference: &'a GridPoint,
    pub check: &'a GridPoint,
    pub opts: &'a CompareOptions,
}

impl Runs<'_> {
    fn point(&self, job: &Job) -> &GridPoint {
        match job {
            Job::Reference => self.reference,
            Job::Check => self.check,
            Job::Point(i) => &self.opts.grid[*i],
        }
    }

    /// Every run on the ensemble, grouped by placement (`seeds`, one per experiment); the
    /// first placement's runs (not the check, which would only repeat the reference) also go
    /// to the overlay.
    pub fn measure_all(
        &self,
        seeds: &[Option<u64>],
        ensemble: &Ensemble,
        overlay: Option<&Overlay>,
    ) -> Result<Vec<PlacementRuns>, Error> {
        let tasks: Vec<(usize, Job)> = (0..self.experiments.len())
            .flat_map(|k| {
                [(k, Job::Reference), (k, Job::Check)]
                    .into_iter()
                    .chain((0..self.opts.grid.len()).map(move |i| (k, Job::Point(i))))
            })
            .collect();
        let ensemble = ensemble.clone().with_max_wall(self.opts.max_wall);
        // The overlay records the first placement's runs: its experiment is hashed once.
        let overlay_sha256 = self
            .experiments
            .first()
            .filter(|_| overlay.is_some())
            .map(Experiment::sha256);
        let mut slots: Vec<Slots> = (0..self.experiments.len())
            .map(|_| Slots {
                reference: None,
                check: None,
                cells: (0..self.opts.grid.len()).map(|_| None).collect(),
            })
            .collect();
        let ran = ensemble.run(
            &tasks,
            |_| 0.0,
            |(k, job), limits| {
                let e = &self.experiments[*k];
                let g = self.point(job);
                let mut problem = e.problem()?;
                problem.dynamics = g.dynamics;
                let limits = e.limits_within(limits);
                let recorder = overlay
                    .filter(|_| *k == 0 && !matches!(job, Job::Check))
                    .map(|o| o.recorder(g));
                if recorder.is_some() {
                    problem.experiment_sha256 = overlay_sha256.clone();
                }
                measure(&problem, &g.spec, &limits, self.opts.repeats, recorder)
            },
            |i, m| {
                let (k, job) = &tasks[i];
                *slots[*k].slot(job) = Some(m?);
                let seed = self.experiments[*k].seed();
                Ok(format!(
                    "{} (seed {})",
                    self.point(job).label(),
                    seed.map_or("–".into(), |s| s.to_string())
                ))
            },
        )?;
        let interrupted = || Error::Interrupted("interrupted; nothing written".into());
        if ran.interrupted {
            return Err(interrupted());
        }
        slots
            .into_iter()
            .zip(seeds)
            .map(|(s, seed)| s.complete(*seed))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(interrupted)
    }

    /// The references must have covered what the cells are measured on.
    pub fn require_references(&self, placements: &[PlacementRuns]) -> Result<(), Error> {
        for p in placements {
            let r = &p.reference.summary;
            if !r.stop_reason.is_complete() || r.failure.is_some() {
                return Err(Error::study(format!(
                    "the reference run ({}, {}{}) stopped at t = {} ({}){}: there is nothing to \
                     measure errors against; give a --reference that can finish, or a larger --max-wall",
                    self.reference.spec.describe(),
                    self.reference.dynamics.name(),
                    p.seed.map(|s| format!(", seed {s}")).unwrap_or_default(),
                    r.t_end,
                    r.stop_reason.as_str(),
                    r.failure
                        .as_deref()
                        .map(|f| format!(": {f}"))
                        .unwrap_or_default()
                )));
            }
        }
        Ok(())
    }
}

impl PlacementRuns {
    /// Where the recorded runs went (the reference and every grid point): the overlay is
    /// framed to it.
    pub fn bounds(&self, n: usize) -> Bounds {
        let mut bounds = Bounds::default();
        for m in std::iter::once(&self.reference).chain(&self.cells) {
            for st in &m.trace.states {
                for i in 0..n {
                    bounds.include([st[i], st[n + i]]);
                }
                bounds.include([st[2 * n], st[2 * n + 1]]);
            }
        }
        bounds
    }
}
