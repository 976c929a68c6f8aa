//! The viewer layouts of a recording: one run's, and several runs' overlaid (a comparison).
//! Both open framed to the region the agents covered.

use super::scene::Bounds;
use crate::record::blueprint::{horizontal, tabs, vertical, view, Blueprint, Class};

/// The layout of one run (`leads`: the names of its targets' and shepherds' entities): the
/// field with whole paths on the left; on the right the last
/// five seconds of every agent (a window that follows the time cursor), V, the distances, and
/// the event log with the experiment and the summary in tabs. Opens framed to `bounds`, the
/// "last 5 s" view to `recent` (a close-up of where the herd and the shepherds ended, or the
/// same bounds).
pub fn run_layout(id: &str, bounds: &Bounds, recent: &Bounds, leads: &[String]) -> Blueprint {
    let (x, y) = bounds.view_ranges();
    let (rx, ry) = recent.view_ranges();
    // The targets' and shepherds' entities (`target`, `shepherd`; a team's one each).
    let leads: Vec<String> = leads
        .iter()
        .map(|w| format!("+ /world/field/{w}"))
        .collect();
    let mut recent_paths = vec!["+ /world/field", "+ /world/field/sheep"];
    recent_paths.extend(leads.iter().map(String::as_str));
    recent_paths.extend(["+ /world/field/goal", "+ /world/field/grid/**"]);
    let recent = view(Class::Spatial2D, "last 5 s", "/world", &recent_paths)
        .bounds(rx, ry)
        .window(super::scene::RECENT);
    Blueprint {
        id: id.to_string(),
        root: horizontal(vec![
            (
                view(Class::Spatial2D, "world", "/world", &["+ /world/**"])
                    .bounds(x, y)
                    .node(),
                1.25,
            ),
            (
                vertical(vec![
                    (recent.node(), 1.3),
                    (
                        view(Class::TimeSeries, "Lyapunov V", "/", &["+ /metrics/V"]).node(),
                        0.8,
                    ),
                    (
                        view(
                            Class::TimeSeries,
                            "distances",
                            "/",
                            &[
                                "+ /metrics/min_pair_distance",
                                "+ /metrics/target_distance",
                                "+ /metrics/tracking_error",
                            ],
                        )
                        .node(),
                        0.8,
                    ),
                    (
                        tabs(vec![
                            view(Class::TextLog, "events", "/events", &["+ /events"]).node(),
                            view(
                                Class::TextDocument,
                                "experiment",
                                "/experiment",
                                &["+ /experiment"],
                            )
                            .node(),
                            view(Class::TextDocument, "summary", "/summary", &["+ /summary"])
                                .node(),
                        ]),
                        0.9,
                    ),
                ]),
                1.0,
            ),
        ]),
    }
}

/// The layout of several runs under `runs/<label>/` (a comparison): the targets' and
/// shepherds' paths of every run overlaid on the first run's field, V and |x_T| of every run,
/// and their events. Each run's entities are named (`leads`: its targets' and shepherds', as
/// [`lead_names`](super::lead_names) gives them), so the views show exactly the runs.
pub fn overlay_layout(id: &str, labels: &[String], leads: &[String], bounds: &Bounds) -> Blueprint {
    let (x, y) = bounds.view_ranges();
    let per_run = |parts: &[&str]| -> Vec<String> {
        labels
            .iter()
            .flat_map(|l| parts.iter().map(move |p| format!("+ /runs/{l}/{p}")))
            .collect()
    };
    let mut parts = vec!["world/field".to_string()];
    parts.extend(leads.iter().map(|w| format!("world/field/{w}")));
    parts.extend(leads.iter().map(|w| format!("world/field/trails/{w}/**")));
    let parts: Vec<&str> = parts.iter().map(String::as_str).collect();
    let mut world = per_run(&parts);
    if let Some(first) = labels.first() {
        world.push(format!("+ /runs/{first}/world/field/goal"));
        world.push(format!("+ /runs/{first}/world/field/grid/**"));
    }
    let refs = |v: &[String]| {
        v.iter()
            .map(String::as_str)
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let as_view = |class, name: &str, contents: Vec<String>| {
        let c: Vec<&str> = contents.iter().map(String::as_str).collect();
        view(class, name, "/runs", &c)
    };
    Blueprint {
        id: id.to_string(),
        root: horizontal(vec![
            (
                as_view(Class::Spatial2D, "trajectories", refs(&world))
                    .bounds(x, y)
                    .node(),
                1.2,
            ),
            (
                vertical(vec![
                    (
                        as_view(Class::TimeSeries, "V", per_run(&["metrics/V"])).node(),
                        1.0,
                    ),
                    (
                        as_view(
                            Class::TimeSeries,
                            "|x_T|",
                            per_run(&["metrics/target_distance"]),
                        )
                        .node(),
                        1.0,
                    ),
                    (
                        as_view(Class::TextLog, "events", per_run(&["events"])).node(),
                        0.8,
                    ),
                ]),
                1.0,
            ),
        ]),
    }
}
