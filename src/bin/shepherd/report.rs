//! What the command line prints: the human summary of a run, and `out!`, the report's
//! `println!`.

use shepherd::config::Experiment;
use shepherd::record::RunFiles;
use shepherd::run::Summary;

/// `println!` that goes on when stdout is closed (`shepherd run | head`): the work and its
/// files matter more than the rest of the report.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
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
        s.rhs_evals,
        s.steps_accepted,
        s.steps_rejected,
        s.wall_s
    );
    for p in files.iter() {
        out!("wrote:              {}", p.display());
    }
}
