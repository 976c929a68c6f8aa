//! `shepherd summary`: what a study folder (a sweep, a threshold study, a comparison, a claims
//! report), a run's CSV or its MCAP holds, and whether it is complete, read from the folder alone and
//! written nowhere.

use std::fmt::Write as _;
use std::path::Path;

use super::sweep::{self, Manifest};
use super::threshold;
use crate::error::{ConfigError, Error};
use crate::record::Values;
use crate::study::folder::files;

/// The summary of `path`, as text for a terminal.
pub fn summary(path: &Path) -> Result<String, Error> {
    if !path.exists() {
        return Err(ConfigError::new(format!("{}: no such file or folder", path.display())).into());
    }
    if path.is_file() {
        return match path.extension().and_then(|e| e.to_str()) {
            Some("mcap") => run_mcap(path),
            Some("rrd") => Err(ConfigError::new(format!(
                "{}: a Rerun recording, which `shepherd summary` does not read (open it with \
                 `rerun {}`); give the run's CSV or MCAP, or a study folder",
                path.display(),
                path.display()
            ))
            .into()),
            // A run's CSV, under its final name or a killed run's `.<name>.csv.partial`.
            _ => run_csv(path),
        };
    }
    match super::StudyKind::of(path) {
        Some(super::StudyKind::Sweep) => sweep_folder(path),
        Some(super::StudyKind::Threshold) => threshold_folder(path),
        Some(super::StudyKind::Comparison) => comparison_folder(path),
        Some(super::StudyKind::Claims) => claims_folder(path),
        _ => Err(ConfigError::new(format!(
            "{}: not a study folder (no sweep.json, threshold.json, results.csv or claims.md) nor a \
             run's CSV or MCAP",
            path.display()
        ))
        .into()),
    }
}

fn read(p: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(p)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", p.display())))
}

/// A sweep folder: how many of its runs are there, and its outcomes.
fn sweep_folder(path: &Path) -> Result<String, Error> {
    let manifest: Manifest = serde_json::from_str(&read(&path.join(files::SWEEP_MANIFEST))?)
        .map_err(|e| ConfigError::new(format!("{}: not a sweep manifest: {e}", path.display())))?;
    let (records, _) = sweep::read_runs(&path.join(files::RUNS))?;
    let missing = sweep::missing(&manifest, &records).len();
    let mut s = format!(
        "sweep {}: {} of {} runs, {}{}\n\n",
        manifest.name,
        records.len(),
        records.len() + missing,
        if missing == 0 { "complete" } else { "partial" },
        if manifest.adaptive.is_some() {
            " (adaptive: the runs its looks want)"
        } else {
            ""
        }
    );
    s.push_str(&sweep::screen_table(&sweep::outcome_values(
        &manifest, &records,
    )));
    Ok(s)
}

/// A threshold study: how many placements are done, the quantiles of the threshold, and a
/// `--rate` study's smallest value.
fn threshold_folder(path: &Path) -> Result<String, Error> {
    let (def, records) = threshold::read_study(path)?;
    let total = def.placements().len();
    let mut s = format!(
        "threshold study of {} ({}): {} of {total} placements, {}\n\n",
        def.key,
        def.until,
        records.len(),
        if records.len() >= total {
            "complete"
        } else {
            "partial"
        }
    );
    s.push_str(&threshold::quantile_values(&def, &records).text(&threshold::SCREEN_COLUMNS));
    // A `--rate` study's smallest value per size (smallest.csv), when every placement is in.
    if records.len() >= total {
        for size in threshold::smallest(&def, &records) {
            let _ = writeln!(s, "{}", size.line(&def));
        }
    }
    Ok(s)
}

/// A comparison of integrators: its results and the cheapest cell per accuracy band.
fn comparison_folder(path: &Path) -> Result<String, Error> {
    let table = |name: &str, cols: &[&str]| -> Result<String, Error> {
        let text = read(&path.join(name))?;
        let mut v = Values::from_csv(&text)
            .ok_or_else(|| ConfigError::new(format!("{}: empty", path.join(name).display())))?;
        // recommendation.csv's `error` is the median over the placements (its
        // `error_worst` the worst, which compare's table prints): shown by what it is.
        for c in &mut v.columns {
            if c == "error" {
                *c = "error_median".into();
            }
        }
        Ok(v.text(cols))
    };
    let mut s = String::from("comparison of integrators (results.csv):\n");
    s.push_str(&table(
        files::RESULTS,
        &[
            "label",
            "stops",
            "failures",
            "state_error_max",
            "x_T_error_max",
            "rhs_evals",
            "wall_s_min",
            "at_reference_accuracy",
        ],
    )?);
    s.push_str("\ncheapest cell per accuracy band (recommendation.csv):\n");
    s.push_str(&table(
        files::RECOMMENDATION,
        &[
            "band",
            "label",
            "error_median",
            "error_worst",
            "wall_s_min",
            "rhs_evals",
            "note",
        ],
    )?);
    Ok(s)
}

/// A claims report: each claim's heading with its verdict.
fn claims_folder(path: &Path) -> Result<String, Error> {
    let text = read(&path.join(files::CLAIMS))?;
    let mut s = String::from("claims report (claims.md):\n");
    for line in text.lines().filter_map(|l| l.strip_prefix("## ")) {
        let _ = writeln!(s, "  {}", line.replace("**", ""));
    }
    Ok(s)
}

/// A team run's size as the summaries say it (`3 shepherds, 2 targets, `; nothing for the
/// paper's one shepherd and one target), and what its |x_T| is (the farthest target's).
fn team_of(r: &crate::record::Recorded) -> (String, &'static str) {
    let m = r.shepherds.last().map_or(1, Vec::len);
    let k = r.targets.last().map_or(1, Vec::len);
    if m == 1 && k == 1 {
        return (String::new(), "|x_T|");
    }
    let x_t = if k > 1 {
        "the farthest target's |x_T|"
    } else {
        "|x_T|"
    };
    (format!("{}, ", crate::config::team::size_text(m, k)), x_t)
}

/// A run's CSV: its samples, its span, and whether it is complete (a file under its final
/// name is; a killed run's is `.<name>.partial` until `shepherd recover`).
fn run_csv(path: &Path) -> Result<String, Error> {
    let partial = path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.') && n.ends_with(".partial"));
    let r = crate::record::read_csv(path)?;
    let (team, x_t) = team_of(&r);
    let s = r.summary();
    // The CSV holds samples: their smallest pair distance, not the run's (located at every
    // step and event, in its summary and MCAP), which lies between samples and may be lower.
    Ok(format!(
        "run's CSV {}: {team}{} samples, t = 0 … {}, {x_t} at the end {}, smallest pair distance \
         over the samples {} (the run's summary, and its MCAP, give the smallest over every \
         step); {}\n",
        path.display(),
        s.samples,
        s.t_end,
        s.x_T_norm_final,
        s.min_pair_distance_sampled,
        if partial {
            "partial (a killed run's; `shepherd recover` finishes it)"
        } else {
            "complete (under its final name)"
        }
    ))
}

/// A run's MCAP: what ran, how it stopped and when, its samples, the build that made it. The
/// MCAP keeps the events, so unlike the CSV it tells the stop reason; a finished run's keeps
/// its own smallest pair distances (over every step), a killed run's only its samples'.
fn run_mcap(path: &Path) -> Result<String, Error> {
    let r = crate::record::read_mcap(path)?;
    let (team, x_t) = team_of(&r);
    let s = r.summary();
    let meta = |k: &str| r.meta.get(k).map_or("?", String::as_str);
    let mut out = format!(
        "run's MCAP {}: {}, {} sheep, {team}seed {}, {}, {}\n",
        path.display(),
        meta("name"),
        meta("n_sheep"),
        meta("seed"),
        meta("controller"),
        meta("integrator"),
    );
    if let Some(roles) = r.meta.get("roles") {
        let _ = writeln!(out, "  roles: {roles}");
    }
    if let Some(sigma) = r.meta.get("noise_sigma") {
        let _ = writeln!(
            out,
            "  noise: σ = {sigma}, σ_y = {}, on the Brownian path of seed {} (resolution {})",
            meta("noise_sigma_shepherd"),
            meta("noise_seed"),
            meta("noise_resolution")
        );
    }
    let _ = writeln!(
        out,
        "  {}",
        match r.stop() {
            Some(e) => format!("stopped: {} at t = {} ({})", e.kind, e.t, e.message),
            None => "no stop recorded (the run did not finish)".to_string(),
        }
    );
    let settled = s.run.as_ref().and_then(|run| run.min_pair_distance_settled);
    let min_pair = match settled {
        Some(settled) => format!(
            "smallest pair distance {} (over every step), {} once the placed swarm settled",
            s.min_pair_distance,
            settled.map_or("none".to_string(), |d| d.to_string())
        ),
        None => format!(
            "smallest pair distance over the samples {}",
            s.min_pair_distance_sampled
        ),
    };
    let _ = writeln!(
        out,
        "  {} samples, t = 0 … {}, {x_t} at the end {}, {}; {} events",
        s.samples,
        s.t_end,
        s.x_T_norm_final,
        min_pair,
        r.events.len(),
    );
    if let Some(p) = crate::provenance::Provenance::from_properties(&r.meta) {
        let _ = writeln!(
            out,
            "  made by build {} (`shepherd provenance` says more)",
            p.build()
        );
    }
    Ok(out)
}
