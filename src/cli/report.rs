//! What the command line prints: the human summary of a run, and `out!`, the report's
//! `println!`.

use crate::config::Experiment;
use crate::model::conditions::Conditions;
use crate::record::RunFiles;
use crate::run::Summary;
use crate::study::figures::PanelRun;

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
        exp.integrator_description(),
        exp.n_sheep(),
        exp.seed()
            .map(|s| format!(", seed {s}"))
            .unwrap_or_default()
    );
    out!("{}", conditions.report(exp.uses_k1()).trim_end());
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
    if s.n_targets == 1 && s.n_shepherds == 1 {
        out!(
            "target x_T:         ({:.6}, {:.6}), |x_T| = {:.6} (stop radius {})",
            s.x_T_final[0],
            s.x_T_final[1],
            s.x_T_norm_final,
            exp.stop_radius
        );
    } else {
        team(exp, s);
    }
    // V (eq. V) is the proposed law's Lyapunov function: a baseline's run reports it in its
    // JSON summary only.
    if exp.uses_k1() {
        out!("Lyapunov V:         {:.6} → {:.6}", s.V_initial, s.V_final);
    }
    out!("min pair distance:  {:.6}", s.min_pair_distance);
    if s.n_shepherds > 1 {
        return finish(s, files);
    }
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
    finish(s, files);
}

/// A team's targets (where each ended, how far from its goal, when it came in) and shepherds
/// (where each ended, when it slid).
fn team(exp: &Experiment, s: &Summary) {
    for (k, (x, t)) in s.targets_final.iter().zip(&exp.team.targets).enumerate() {
        let d = t.distance(*x);
        let when = match s.target_reached_times.get(k).copied().flatten() {
            Some(at) => format!(", in at t = {at:.6}"),
            None if s.n_targets > 1 => ", never in".to_string(),
            None => String::new(),
        };
        let head = if k == 0 { "targets:" } else { "" };
        out!(
            "{head:<20}{k} (sheep {}): ({:.6}, {:.6}), {d:.6} from its goal{when} (stop radius {})",
            t.index,
            x[0],
            x[1],
            exp.stop_radius
        );
    }
    let sliding = exp.dynamics.name() == "ideal_sliding";
    for (j, y) in s.shepherds_final.iter().enumerate() {
        let slid = match s.sliding_entry_times.get(j).copied().flatten() {
            Some(t) => format!(
                ", sliding from t = {t:.6e}, {} exits",
                s.sliding_exits_each.get(j).copied().unwrap_or(0)
            ),
            None if sliding && s.n_shepherds > 1 => ", never sliding".to_string(),
            None => String::new(),
        };
        let head = if j == 0 { "shepherds:" } else { "" };
        out!("{head:<20}{j}: ({:.6}, {:.6}){slid}", y[0], y[1]);
    }
}

/// The solver's work and the files written.
fn finish(s: &Summary, files: &RunFiles) {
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
fn method_counts(s: &crate::run::SolverStats) -> Option<String> {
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
