//! The team of an experiment: how many shepherds and targets, which sheep the targets are,
//! where everyone starts and where each target must go (`scenario.n_shepherds`,
//! `n_targets`, `shepherd_starts`, `targets`, `target_starts`, `goals`, `goal_circle`,
//! `goal_line`), resolved and checked.
//!
//! One shepherd and one target is the paper's problem and today's placement: the target is
//! sheep `scenario.target`, placed at `target_start`, the shepherd at `shepherd_start`, the
//! goal the origin. For a team:
//! - the targets are `scenario.targets` if given, else the K sheep `target`, `target + 1`, …
//!   (modulo N);
//! - a random placement puts them at `target_starts` if given, else the first at
//!   `target_start` and the others where the placement puts any sheep;
//! - the shepherds start at `shepherd_starts` if given, else the first at `shepherd_start` and
//!   the others on the far edges of the square (x = side or y = side, the far half of each,
//!   chosen uniformly by a PCG64 stream of the placement's seed that the sheep's placement
//!   does not use, so adding shepherds never moves a sheep);
//! - `random_target_start` places the targets as any sheep, and `random_shepherd_start` puts
//!   every shepherd (the first too) on those far edges: episodes of an environment, one per
//!   seed, then vary where the target and the shepherd begin, not only the other sheep;
//! - every goal is `goals[k]` if given; else, for a layout that serves any K (so that a sweep
//!   can vary `n_targets` alone), the k-th of K points evenly on the circle of radius
//!   `goal_circle` about the origin (angle 2πk/K), or at x = (k − (K − 1)/2)·`goal_line` on
//!   the x axis; else the origin.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::spec::{ExperimentSpec, ScenarioSpec};
use crate::control::Target;
use crate::error::{ConfigError, Num};
use crate::model::Vec2;

/// The most shepherds, and the most targets, a team may have.
pub const MAX_TEAM: u64 = 1_000;

/// The seed offset of the stream that places the shepherds after the first.
const SHEPHERD_STREAM: u64 = 0x5be0_cd19_137e_2179;

/// A team resolved for a swarm of N sheep.
#[derive(Debug, Clone, PartialEq)]
pub struct Team {
    /// The targets: each sheep's index and goal.
    pub targets: Vec<Target>,
    /// Where a random placement puts target sheep: (index, start), the first target first.
    pub target_starts: Vec<(usize, Vec2)>,
    /// Every shepherd's start.
    pub shepherd_starts: Vec<Vec2>,
}

fn at(key: &str, msg: String) -> ConfigError {
    ConfigError::at(key, msg)
}

fn finite(key: &str, points: &[Vec2]) -> Result<(), ConfigError> {
    match points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        Some(i) => Err(at(
            key,
            format!(
                "{key}[{i}] must be finite, got [{}, {}]",
                points[i][0], points[i][1]
            ),
        )),
        None => Ok(()),
    }
}

/// A list of `want` points under `key`, or the one-line refusal of another length.
fn points<'a>(
    key: &str,
    list: &'a Option<Vec<Vec2>>,
    want: usize,
    count: &str,
) -> Result<Option<&'a [Vec2]>, ConfigError> {
    let Some(list) = list else { return Ok(None) };
    if list.len() != want {
        return Err(at(
            key,
            format!(
                "{key} has {} point{}, but {count} = {want} (give one per {})",
                list.len(),
                if list.len() == 1 { "" } else { "s" },
                if key.ends_with("shepherd_starts") {
                    "shepherd"
                } else {
                    "target"
                }
            ),
        ));
    }
    finite(key, list)?;
    Ok(Some(list))
}

/// The count under `key`: 1 … its largest ([`super::COUNTS`]).
fn count(key: &str, v: u64) -> Result<usize, ConfigError> {
    let max = super::count_max(key).unwrap_or(MAX_TEAM);
    if (1..=max).contains(&v) {
        Ok(v as usize)
    } else {
        Err(at(
            key,
            format!("{key} must be between 1 and {max}, got {v}"),
        ))
    }
}

/// The numbers of shepherds and targets, (M, K), each checked to lie in 1 … [`MAX_TEAM`].
pub fn counts(spec: &ExperimentSpec) -> Result<(usize, usize), ConfigError> {
    let s = &spec.scenario;
    Ok((
        count("scenario.n_shepherds", s.n_shepherds)?,
        count("scenario.n_targets", s.n_targets)?,
    ))
}

/// The team of `spec` for `n` sheep, checked: M ≥ 1 and K ≥ 1, K ≤ N, distinct target
/// indices below N, and one point per shepherd or target in every list given. `random` says
/// whether the placement is random (target starts apply only then); `side` and `seed` are the
/// placement's, for the shepherds' default starts.
pub fn resolve(spec: &ExperimentSpec, n: usize, random: bool) -> Result<Team, ConfigError> {
    let s = &spec.scenario;
    let (m, k) = counts(spec)?;
    if k > n {
        return Err(at(
            "scenario.n_targets",
            format!("scenario.n_targets = {k} is more than the {n} sheep"),
        ));
    }
    let indices = target_indices(s, k, n)?;
    let goals = goals(spec, k)?;
    let targets = indices
        .iter()
        .enumerate()
        .map(|(j, &index)| Target {
            index,
            goal: goals.as_ref().map_or([0.0, 0.0], |g| g[j]),
        })
        .collect();
    let starts = points(
        "scenario.target_starts",
        &s.target_starts,
        k,
        "scenario.n_targets",
    )?;
    one_of(
        "the targets",
        &[
            ("scenario.random_target_start", s.random_target_start),
            ("scenario.target_starts", starts.is_some()),
        ],
    )?;
    let target_starts = if !random || s.random_target_start {
        Vec::new()
    } else if let Some(starts) = starts {
        indices
            .iter()
            .copied()
            .zip(starts.iter().copied())
            .collect()
    } else {
        finite("scenario.target_start", &[s.target_start])?;
        vec![(indices[0], s.target_start)]
    };
    let shepherd_starts = shepherd_starts(s, m)?;
    Ok(Team {
        targets,
        target_starts,
        shepherd_starts,
    })
}

/// At most one of the keys `given` (each with whether the file sets it) that place `what`:
/// two are refused, naming the first.
fn one_of(what: &str, given: &[(&str, bool)]) -> Result<(), ConfigError> {
    let mut named = given.iter().filter(|g| g.1).map(|g| g.0);
    match (named.next(), named.next()) {
        (Some(a), Some(b)) => Err(at(a, format!("{a} and {b} both place {what}; give one"))),
        _ => Ok(()),
    }
}

/// A team's size in words, as every report spells it: `3 shepherds, 2 targets`,
/// `1 shepherd, 4 targets`.
pub fn size_text(m: usize, k: usize) -> String {
    let s = |n: usize| if n == 1 { "" } else { "s" };
    format!("{m} shepherd{}, {k} target{}", s(m), s(k))
}

/// The keys that place the goals, one at a time.
pub const GOAL_KEYS: [&str; 3] = [
    "scenario.goals",
    "scenario.goal_circle",
    "scenario.goal_line",
];

/// The K goals: `scenario.goals`, or a layout (`goal_circle`, `goal_line`), or none (every
/// goal the origin). At most one of the three; a layout's size must be positive and leave its
/// neighbouring goals at least 2·`run.stop_radius` apart (sheep keep apart, so two targets
/// could not both come within the stop radius of goals closer than that).
fn goals(spec: &ExperimentSpec, k: usize) -> Result<Option<Vec<Vec2>>, ConfigError> {
    let s = &spec.scenario;
    one_of(
        "the goals",
        &[
            (GOAL_KEYS[0], s.goals.is_some()),
            (GOAL_KEYS[1], s.goal_circle.is_some()),
            (GOAL_KEYS[2], s.goal_line.is_some()),
        ],
    )?;
    let (key, size, gap) = match (s.goal_circle, s.goal_line) {
        (Some(r), _) => (
            "scenario.goal_circle",
            r,
            2.0 * r * (std::f64::consts::PI / k as f64).sin(),
        ),
        (_, Some(d)) => ("scenario.goal_line", d, d),
        _ => {
            let given = points("scenario.goals", &s.goals, k, "scenario.n_targets")?;
            return Ok(given.map(<[Vec2]>::to_vec));
        }
    };
    if !(size.is_finite() && size > 0.0) {
        return Err(at(
            key,
            format!("{key} must be a positive finite number, got {}", Num(size)),
        ));
    }
    let stop = spec.run.stop_radius;
    if k > 1 && gap < 2.0 * stop {
        return Err(at(
            key,
            format!(
                "{key} = {} puts neighbouring goals {} apart for {k} targets, within \
                 2·run.stop_radius = {}: sheep keep apart, so two targets cannot both come that \
                 close; make it larger",
                Num(size),
                Num(gap),
                Num(2.0 * stop)
            ),
        ));
    }
    Ok(Some(
        (0..k)
            .map(|j| match s.goal_circle {
                Some(r) => {
                    let (sin, cos) = (2.0 * std::f64::consts::PI * j as f64 / k as f64).sin_cos();
                    [r * cos, r * sin]
                }
                None => [(j as f64 - (k as f64 - 1.0) / 2.0) * size, 0.0],
            })
            .collect(),
    ))
}

/// The sheep indices of the K targets: `scenario.targets` checked (K distinct indices below N),
/// or K consecutive sheep from `scenario.target` on.
fn target_indices(s: &ScenarioSpec, k: usize, n: usize) -> Result<Vec<usize>, ConfigError> {
    Ok(match &s.targets {
        Some(list) => {
            if list.len() != k {
                return Err(at(
                    "scenario.targets",
                    format!(
                        "scenario.targets has {} indices, but scenario.n_targets = {k}",
                        list.len()
                    ),
                ));
            }
            for (i, &t) in list.iter().enumerate() {
                if t >= n as u64 {
                    return Err(at(
                        "scenario.targets",
                        format!(
                            "scenario.targets[{i}] = {t} is out of range for {n} sheep (0..{})",
                            n - 1
                        ),
                    ));
                }
                if list[..i].contains(&t) {
                    return Err(at(
                    "scenario.targets",
                    format!("scenario.targets lists sheep {t} twice; the targets are distinct sheep"),
                ));
                }
            }
            list.iter().map(|&t| t as usize).collect()
        }
        None => {
            if s.target >= n as u64 {
                return Err(at(
                    "scenario.target",
                    format!(
                        "scenario.target = {} is out of range for {n} sheep (0..{})",
                        s.target,
                        n - 1
                    ),
                ));
            }
            (0..k).map(|j| (s.target as usize + j) % n).collect()
        }
    })
}

/// The M shepherds' starts: `scenario.shepherd_starts`, random on the far edges, or the
/// first at `scenario.shepherd_start` and the others on the far edges.
fn shepherd_starts(s: &ScenarioSpec, m: usize) -> Result<Vec<Vec2>, ConfigError> {
    let given = points(
        "scenario.shepherd_starts",
        &s.shepherd_starts,
        m,
        "scenario.n_shepherds",
    )?;
    one_of(
        "the shepherds",
        &[
            ("scenario.random_shepherd_start", s.random_shepherd_start),
            ("scenario.shepherd_starts", given.is_some()),
        ],
    )?;
    Ok(match given {
        Some(list) => list.to_vec(),
        None if s.random_shepherd_start => far_edges(m, s.seed, s.side),
        None => {
            finite("scenario.shepherd_start", &[s.shepherd_start])?;
            let mut all = vec![s.shepherd_start];
            all.extend(far_edges(m - 1, s.seed, s.side));
            all
        }
    })
}

/// `count` points on the far edges of the square [0, side]² (the far half of x = side and of
/// y = side), from the placement seed's own stream.
fn far_edges(count: usize, seed: u64, side: f64) -> Vec<Vec2> {
    let mut rng = Pcg64::seed_from_u64(seed ^ SHEPHERD_STREAM);
    (0..count)
        .map(|_| {
            let along = side * (0.5 + 0.5 * rng.random::<f64>());
            if rng.random::<bool>() {
                [side, along]
            } else {
                [along, side]
            }
        })
        .collect()
}

/// Refuses shepherds that start on a sheep or on each other (within `min_dist`): the laws
/// are singular there (the one-line message names the shepherd and what it is on).
pub fn check_starts(sheep: &[Vec2], team: &Team, min_dist: f64) -> Result<(), ConfigError> {
    let dist = |a: Vec2, b: Vec2| (a[0] - b[0]).hypot(a[1] - b[1]);
    let m = team.shepherd_starts.len();
    let key = if m == 1 && team.targets.len() == 1 {
        "scenario.shepherd_start"
    } else {
        "scenario.shepherd_starts"
    };
    for (j, &y) in team.shepherd_starts.iter().enumerate() {
        if let Some(t) = team
            .targets
            .iter()
            .find(|t| dist(sheep[t.index], y) <= min_dist)
        {
            return Err(at(
                key,
                if m == 1 {
                    "the shepherd starts on the target, where the control laws are singular".into()
                } else {
                    format!(
                        "shepherd {j} starts on target sheep {}, where the control laws are singular",
                        t.index
                    )
                },
            ));
        }
        if let Some(i) = sheep.iter().position(|&x| dist(x, y) <= min_dist) {
            return Err(at(
                key,
                format!("shepherd {j} starts on sheep {i} ({} apart, not more than run.collision_distance = {})", Num(dist(sheep[i], y)), Num(min_dist)),
            ));
        }
        if let Some(l) = team.shepherd_starts[..j]
            .iter()
            .position(|&z| dist(z, y) <= min_dist)
        {
            return Err(at(
                key,
                format!("shepherds {l} and {j} start at the same point"),
            ));
        }
    }
    Ok(())
}

/// What to warn of in a team: targets that share a goal (within 2·`stop_radius` of each other)
/// cannot both come within the stop radius of it, as sheep keep apart (the equilibrium
/// distance of two sheep is √(m_b/m_a), 0.71 with the paper's constants), so the run would
/// never stop as reached.
pub fn warnings(team: &Team, stop_radius: f64) -> Vec<String> {
    let t = &team.targets;
    for a in 0..t.len() {
        for b in a + 1..t.len() {
            let d = (t[a].goal[0] - t[b].goal[0]).hypot(t[a].goal[1] - t[b].goal[1]);
            if d < 2.0 * stop_radius {
                return vec![format!(
                    "scenario.goals: targets {a} and {b} share a goal ({} apart, within 2·run.stop_radius): sheep keep apart, so both cannot come within {stop_radius} of it and the run will not stop as reached; give each target its own goal",
                    Num(d)
                )];
            }
        }
    }
    Vec::new()
}
