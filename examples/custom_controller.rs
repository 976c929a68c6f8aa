//! Bring your own controller: a law defined outside the crate, registered by name, then run
//! with recordings and in a small sweep beside the paper's law, exactly as the built-in laws
//! are.
//!
//! `cargo run --release --example custom_controller -- [OUT_DIR]` (default `recordings/custom`)
//!
//! The law ("behind"): stand `d` behind the target on the ray from the goal (the origin)
//! through it, y_d = x_T + d·x_T/|x_T|, and go there proportionally, u = k·(y_d − y). Its
//! parameters are the experiment keys `controller.k` and `controller.d`. It has no sliding
//! surface, so it is integrated raw, like the farthest baseline.

use std::path::PathBuf;
use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::control::{self, ControlInput, Controller, Domain, FnLaw, Param};
use shepherd::model::Vec2;
use shepherd::record::Outputs;
use shepherd::run::{run_experiment, RunRequest};
use shepherd::study::{sweep, Ensemble};

/// The law with its constants fixed: what one run uses.
#[derive(Debug)]
struct Behind {
    k: f64,
    d: f64,
}

impl Controller for Behind {
    fn name(&self) -> &str {
        "behind"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        let r = s.x_t[0].hypot(s.x_t[1]);
        if r == 0.0 {
            return [0.0, 0.0]; // at the goal: stay
        }
        let y_d = [s.x_t[0] * (1.0 + self.d / r), s.x_t[1] * (1.0 + self.d / r)];
        // `s.swarm` would give every sheep position here, for laws that need them.
        [self.k * (y_d[0] - s.y[0]), self.k * (y_d[1] - s.y[1])]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "recordings/custom".into()),
    );
    // The named law: its parameters (the keys controller.k and controller.d, with defaults and
    // domains) and how to build a `Behind` from their values. A type of your own implementing
    // `control::ControlLaw` does the same.
    let params = vec![
        Param::new("k", 2.0, "gain of the approach to y_d", Domain::Positive),
        Param::new("d", 1.0, "standoff behind the target", Domain::Positive),
    ];
    control::register(Arc::new(FnLaw::new(
        "behind",
        "go to d behind the target, proportionally (an example law)",
        params,
        |v, _ctx| {
            Ok(Arc::new(Behind {
                k: v.get("k"),
                d: v.get("d"),
            }))
        },
    )))?;

    // One run of Fig. 1a's placement under the new law, with every recording.
    let exp = Experiment::load(
        None,
        &[
            "name=\"behind\"".into(),
            "controller.law=\"behind\"".into(),
            "run.t_max=60".into(),
        ],
    )?;
    let run = run_experiment(
        &exp,
        RunRequest {
            outputs: Outputs {
                csv: true,
                rrd: true,
                mcap: true,
                viewer: None,
                force: true,
                ..Default::default()
            },
            dir: Some(out.clone()),
            ..RunRequest::default()
        },
    )?;
    let s = &run.summary;
    println!(
        "run: controller {} ({}), {} at t = {:.3}, |x_T| = {:.4}, {} RHS calls",
        s.controller,
        s.shepherd_dynamics,
        s.stop_reason,
        s.t_end,
        s.x_T_norm_final,
        s.stats.rhs_evals
    );
    for f in run.files.iter() {
        println!("wrote {}", f.display());
    }

    // A small sweep: the paper's law against this one on four placements of ten sheep.
    let sets: Vec<String> = [
        "sweep.controllers=[\"lyapunov\", \"behind\"]",
        "sweep.n_sheep=[10]",
        "sweep.seeds=[1, 4]",
        "run.t_max=60",
        "name=\"custom-sweep\"",
    ]
    .map(String::from)
    .to_vec();
    let def = sweep::SweepDef::load(None, &sets)?;
    let folder = out.join("custom-sweep");
    if folder.exists() {
        std::fs::remove_dir_all(&folder)?;
    }
    let ensemble = Ensemble::new(None, Ensemble::no_interrupt());
    let report = sweep::run_sweep(&def, &folder, (1, 1), &ensemble)?;
    println!("sweep: {} runs in {}", report.ran, folder.display());
    for line in std::fs::read_to_string(folder.join("outcomes.csv"))?.lines() {
        println!("  {line}");
    }
    Ok(())
}
