//! A run's MCAP read back ([`read_mcap`]): the samples of `/metrics` (f64, as the run gave
//! them), the positions of `/scene` (as the file keeps them: float32), the located events of
//! `/events`, the resolved experiment of the `shepherd` metadata record and a finished run's
//! `shepherd.summary` record, into a [`Recorded`].

use std::path::Path;

use serde_json::Value as Json;

use super::rrd::lead_names;
use super::saved::{Recorded, RecordedEvent};
use crate::config::spec::ExperimentSpec;
use crate::config::team;
use crate::error::ConfigError;
use crate::model::Vec2;

fn bad(path: &Path, what: impl std::fmt::Display) -> ConfigError {
    ConfigError::new(format!(
        "{}: not a shepherd run's MCAP ({what})",
        path.display()
    ))
}

/// The spheres' (x, y) of a scene entity: float32, as written, widened.
fn spheres(entity: &Json) -> Vec<Vec2> {
    let f32_of = |v: &Json| v.as_f64().map_or(f64::NAN, |x| f64::from(x as f32));
    entity["spheres"]
        .as_array()
        .map(|s| {
            s.iter()
                .map(|p| {
                    let q = &p["pose"]["position"];
                    [f32_of(&q["x"]), f32_of(&q["y"])]
                })
                .collect()
        })
        .unwrap_or_default()
}

/// `[kind] t = {t}: {message}` back into its parts.
fn event(text: &str) -> Option<RecordedEvent> {
    let (kind, rest) = text.strip_prefix('[')?.split_once("] t = ")?;
    let (t, message) = rest.split_once(": ")?;
    Some(RecordedEvent {
        t: t.parse().ok()?,
        kind: kind.to_string(),
        message: message.to_string(),
    })
}

/// Reads the MCAP `shepherd run` wrote at `path`. A file that is not one is a one-line
/// [`ConfigError`] naming what is missing.
pub fn read_mcap(path: &Path) -> Result<Recorded, ConfigError> {
    let bytes = std::fs::read(path)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", path.display())))?;
    let mut r = Recorded::default();
    let records = mcap::read::LinearReader::new(&bytes).map_err(|e| bad(path, e))?;
    for rec in records {
        if let mcap::records::Record::Metadata(m) = rec.map_err(|e| bad(path, e))? {
            if m.name == "shepherd" {
                r.meta = m.metadata.into_iter().collect();
            } else if m.name == super::mcap::SUMMARY_RECORD {
                r.summary_record = m.metadata.into_iter().collect();
            }
        }
    }
    let toml_text = r
        .meta
        .get("experiment_toml")
        .ok_or_else(|| bad(path, "no shepherd metadata"))?;
    let spec: ExperimentSpec = toml::from_str(toml_text).map_err(|e| bad(path, e))?;
    let n: usize = r
        .meta
        .get("n_sheep")
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad(path, "no n_sheep"))?;
    let team = team::resolve(&spec, n, false).map_err(|e| bad(path, e))?;
    let (k, m) = (team.targets.len(), team.shepherd_starts.len());
    let leads = lead_names(k, m);
    let mut is_target = vec![false; n];
    for t in &team.targets {
        is_target[t.index] = true;
    }
    for msg in mcap::MessageStream::new(&bytes).map_err(|e| bad(path, e))? {
        let msg = msg.map_err(|e| bad(path, e))?;
        let data: Json = serde_json::from_slice(&msg.data).map_err(|e| bad(path, e))?;
        match msg.channel.topic.as_str() {
            "/metrics" => {
                let num = |k: &str| data[k].as_f64().unwrap_or(f64::NAN);
                r.t.push(num("t"));
                r.v.push(num("V"));
                r.target_distance.push(num("target_distance"));
                r.tracking_error.push(num("tracking_error"));
                r.min_pair_distance.push(num("min_pair_distance"));
                r.steps.push(data["step"].as_u64().unwrap_or(0));
                r.rhs_evals.push(data["rhs_evals"].as_u64().unwrap_or(0));
                r.sliding.push(data["mode"] == "sliding");
            }
            "/scene" => {
                let entities = data["entities"].as_array().cloned().unwrap_or_default();
                let by_id = |id: &str| entities.iter().find(|e| e["id"] == id).map(spheres);
                let others = by_id("sheep").unwrap_or_default();
                let at: Vec<Vec2> = leads
                    .iter()
                    .map(|id| {
                        by_id(id)
                            .and_then(|s| s.first().copied())
                            .unwrap_or([f64::NAN; 2])
                    })
                    .collect();
                let mut rest = others.into_iter();
                // The sheep entity lists the non-target sheep in index order.
                let mut sheep = vec![[f64::NAN; 2]; n];
                for (slot, _) in sheep.iter_mut().zip(&is_target).filter(|(_, t)| !**t) {
                    *slot = rest.next().unwrap_or([f64::NAN; 2]);
                }
                for (t, p) in team.targets.iter().zip(&at) {
                    sheep[t.index] = *p;
                }
                r.sheep.push(sheep);
                r.targets.push(at[..k].to_vec());
                r.shepherds.push(at[k..].to_vec());
            }
            "/events" => {
                if let Some(e) = data["message"].as_str().and_then(event) {
                    r.events.push(e);
                }
            }
            _ => {}
        }
    }
    if r.t.is_empty() {
        return Err(bad(path, "no /metrics samples"));
    }
    if r.sheep.len() != r.t.len() {
        return Err(bad(
            path,
            format!("{} scenes for {} samples", r.sheep.len(), r.t.len()),
        ));
    }
    Ok(r)
}
