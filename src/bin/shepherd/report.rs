//! What the command line prints: the human summary of a run, and `out!`, the report's
//! `println!`.

use shepherd::conditions::Conditions;
use shepherd::config::Experiment;
use shepherd::record::RunFiles;
use shepherd::run::Summary;
use shepherd::study::figures::PanelRun;

/// `println!` that goes on when stdout is closed (`shepherd run | head`): the work and its
/// files matter more than the rest of the report.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// What `run` is about to do, and the conditions of the paper's theorems for it.
pub fn run_header(exp: &Experiment, conditions: &Conditions) {
    out!(
        "shepherd run: {} — {} ({}), {}, N = {}{}",
        exp.name,
        exp.law,
        exp.dynamics.name(),
        exp.integrator.describe(),
        exp.n_sheep(),
        exp.seed()
            .map(|s| format!(", seed {s}"))
            .unwrap_or_default()
    );
    out!("{}", conditions.report().trim_end());
}

/// One line per panel of `figure`, with the files it recorded.
pub fn panels(runs: &[PanelRun]) {
    for r in runs {
        let s = &r.summary;
        out!(
            "{:<6} {:<9} N = {:<3} {:<15} t = {:<9.3} |x_T| = {:.4}  min pair distance {:.4}",
            r.experiment.name,
            s.controller,
            s.n_sheep,
            s.stop_reason.as_str(),
            s.t_end,
            s.x_T_norm_final,
            s.min_pair_distance
        );
        for f in r.files.iter() {
            out!("       wrote {}", f.display());
        }
    }
}

/// The summary of a run for people.
pub fn human(exp: &Experiment, s: &Summary, files: &RunFiles) {
    out!("stop:               {} at t = {}", s.stop_reason, s.t_end);
    if let Some(f) = &s.failure {
        out!("failure:            {f}");
    }
    out!(
        "target x_T:         ({:.6}, {:.6}), |x_T| = {:.6} (stop radius {})",
        s.x_T_final[0],
        s.x_T_final[1],
        s.x_T_norm_final,
        exp.stop_radius
    );
    out!("Lyapunov V:         {:.6} → {:.6}", s.V_initial, s.V_final);
    out!("min pair distance:  {:.6}", s.min_pair_distance);
    match s.sliding_entry_time {
        Some(t) => out!(
            "sliding:            entered at t = {t:.6e}, {} exits",
            s.sliding_exits
        ),
        None if exp.dynamics.name() == "ideal_sliding" => {
            out!("sliding:            never reached")
        }
        None => {}
    }
    out!(
        "solver:             {} RHS evaluations, {} accepted / {} rejected steps, {:.3} s wall",
        s.stats.rhs_evals,
        s.stats.steps_accepted,
        s.stats.steps_rejected,
        s.wall_s
    );
    if let Some(line) = method_counts(&s.stats) {
        out!("                    {line}");
    }
    for p in files.iter() {
        out!("wrote:              {}", p.display());
    }
}

/// The counts only some methods have (rkc's stages and ρ estimates, bdf's Jacobians and
/// factorisations), as one line; none for the others.
fn method_counts(s: &shepherd::run::SolverStats) -> Option<String> {
    let attempts = s.steps_accepted + s.steps_rejected;
    let mut parts = Vec::new();
    if let Some(stages) = s.stages {
        parts.push(if attempts > 0 {
            format!(
                "{stages} stages ({:.1} per step)",
                stages as f64 / attempts as f64
            )
        } else {
            format!("{stages} stages")
        });
    }
    if let Some(k) = s.rho_estimates {
        parts.push(format!("{k} spectral-radius estimates"));
    }
    if let Some(k) = s.jacobian_evals {
        parts.push(format!("{k} Jacobians"));
    }
    if let Some(k) = s.lu_factorisations {
        parts.push(format!("{k} LU factorisations"));
    }
    (!parts.is_empty()).then(|| parts.join(", "))
}
