//! What an agent observes of an episode: the layouts of the environments' observations
//! (`shepherd.gym`'s centralised "full" and "paper", the multi-agent "full", "paper" and
//! "local"), each the one rule of its rows ([`Observation::rows`]) and of what they hold
//! ([`Observation::write`]), in float32 as the environments hand them out. Rust users and
//! the Python environments call the same code.

use crate::config::ConfigError;
use crate::control::assigned;
use crate::model::Vec2;
use crate::problem::Problem;

use super::{Episode, Snapshot};

/// The observation layouts, each the one rule of its rows. The centralised ones (`Full`,
/// `Paper`) are one observation per episode; the per-agent ones (the multi-agent
/// environment's) one per shepherd, shepherd after shepherd.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observation {
    /// Target, shepherd, then every sheep (N + 2 rows); a team: every target, every shepherd,
    /// then every sheep (K + M + N rows).
    Full,
    /// x_T, y, w_T, ẋ_T (4 rows): what the paper's shepherd knows; a team: those of each
    /// shepherd on its assigned target, shepherd after shepherd (4M rows).
    Paper,
    /// One agent: its own position, then every target, every shepherd and every sheep
    /// (1 + K + M + N rows, the field's coordinates).
    AgentFull,
    /// One agent: x_T, y, w_T, ẋ_T on its assigned target (in the frame of that target's
    /// goal, as the laws see it), then the other shepherds in shepherd order, in the same
    /// frame (4 + M − 1 rows).
    AgentPaper,
    /// One agent that senses within a radius (4 + N + M rows): its position y, its target's
    /// goal g, (sheep seen, shepherds seen), (1 if its target is seen else 0, the target's
    /// number k), the target's offset x_T − y (zeros unless seen), then the offsets of the
    /// sheep seen (nearest first, the target among them) and of the other shepherds seen
    /// (nearest first), each list padded with zero rows to N and M − 1.
    AgentLocal(f64),
}

impl Observation {
    /// The layout named `name`: centralised, or per agent (`agents`), the latter `"local"`
    /// with a `sensing_radius`.
    pub fn parse(
        name: &str,
        agents: bool,
        sensing_radius: Option<f64>,
    ) -> Result<Observation, ConfigError> {
        if let Some(r) = sensing_radius {
            if name != "local" {
                return Err(ConfigError::new(format!(
                    "sensing_radius is for obs=\"local\", not obs={name:?}"
                )));
            }
            if !(r.is_finite() && r > 0.0) {
                return Err(ConfigError::new(format!(
                    "sensing_radius must be a positive number, not {r}"
                )));
            }
        }
        match (name, agents) {
            ("full", false) => Ok(Observation::Full),
            ("paper", false) => Ok(Observation::Paper),
            ("full", true) => Ok(Observation::AgentFull),
            ("paper", true) => Ok(Observation::AgentPaper),
            ("local", true) => match sensing_radius {
                Some(r) => Ok(Observation::AgentLocal(r)),
                None => Err(ConfigError::new(
                    "obs=\"local\" needs sensing_radius (how far each shepherd senses)",
                )),
            },
            ("local", false) => Err(ConfigError::new(
                "obs=\"local\" is per agent: use shepherd.gym.multi.parallel_env",
            )),
            (other, false) => Err(ConfigError::new(format!(
                "obs must be \"full\" or \"paper\", not {other:?}"
            ))),
            (other, true) => Err(ConfigError::new(format!(
                "obs must be \"paper\", \"full\" or \"local\", not {other:?}"
            ))),
        }
    }

    /// Whether the layout is one observation per shepherd (`shepherd.gym.multi`).
    pub fn per_agent(self) -> bool {
        !matches!(self, Observation::Full | Observation::Paper)
    }

    /// Rows of an observation of `n` sheep, `m` shepherds and `k` targets (of every agent,
    /// for the per-agent layouts).
    pub fn rows(self, n: usize, m: usize, k: usize) -> usize {
        match self {
            Observation::Full => n + k + m,
            Observation::Paper => 4 * m,
            _ => m * self.agent_rows(n, m, k),
        }
    }

    /// Rows of one agent's observation (a centralised layout: of the whole).
    pub fn agent_rows(self, n: usize, m: usize, k: usize) -> usize {
        match self {
            Observation::Full | Observation::Paper => self.rows(n, m, k),
            Observation::AgentFull => 1 + k + m + n,
            Observation::AgentPaper => 4 + m - 1,
            Observation::AgentLocal(_) => 4 + n + m,
        }
    }
}

impl Observation {
    /// Appends the observation of the episode at `state` (`snap` its snapshot there) to
    /// `rows`, x and y per row as float32: one observation, or every agent's, agent after
    /// agent.
    pub fn write(self, p: &Problem, s: &[f64], snap: &Snapshot, rows: &mut Vec<f32>) {
        let l = p.layout();
        let push = |v: &mut Vec<f32>, q: Vec2| v.extend([q[0] as f32, q[1] as f32]);
        rows.reserve(2 * self.rows(l.n, l.m, p.n_targets()));
        match self {
            Observation::AgentFull | Observation::AgentPaper | Observation::AgentLocal(_) => {
                for j in 0..l.m {
                    agent_obs(p, s, self, j, rows);
                }
            }
            Observation::Paper if p.is_single() => {
                for q in [snap.x_t, snap.y, snap.w_t, snap.xdot_t] {
                    push(rows, q);
                }
            }
            Observation::Paper => {
                for j in 0..l.m {
                    let c = p.input_of(s, j);
                    for q in [c.x_t, c.y, c.w_t, c.xdot_t] {
                        push(rows, q);
                    }
                }
            }
            Observation::Full => field_rows(p, s, rows),
        }
    }

    /// The observation of `episode` now (see [`Observation::write`]).
    pub fn of(self, episode: &Episode) -> Vec<f32> {
        let mut rows = Vec::new();
        self.write(
            episode.problem(),
            episode.state(),
            &episode.snapshot(),
            &mut rows,
        );
        rows
    }
}

/// Appends the whole field's rows to `rows`: every target, every shepherd, then every sheep
/// (the centralised "full" observation and the multi-agent `state()`). With one shepherd and
/// one target the target is x_T and the shepherd y, as the paper writes them.
pub fn field_rows(p: &Problem, s: &[f64], rows: &mut Vec<f32>) {
    let l = p.layout();
    let push = |v: &mut Vec<f32>, q: Vec2| v.extend([q[0] as f32, q[1] as f32]);
    for t in &p.targets {
        push(rows, l.sheep(s, t.index));
    }
    for j in 0..l.m {
        push(rows, l.shepherd_at(s, j));
    }
    for (x, y) in l.xs(s).iter().zip(l.ys(s)) {
        rows.extend([*x as f32, *y as f32]);
    }
}

/// Appends agent `j`'s rows of a per-agent layout `obs` to `rows`.
fn agent_obs(p: &Problem, s: &[f64], obs: Observation, j: usize, rows: &mut Vec<f32>) {
    let l = p.layout();
    let push = |v: &mut Vec<f32>, q: Vec2| v.extend([q[0] as f32, q[1] as f32]);
    let k = assigned(j, p.n_targets());
    let goal = p.targets[k].goal;
    let y = l.shepherd_at(s, j);
    let others = (0..l.m).filter(|&i| i != j);
    match obs {
        Observation::Full | Observation::Paper => {
            unreachable!("a centralised layout has no agent rows")
        }
        Observation::AgentFull => {
            push(rows, y);
            field_rows(p, s, rows);
        }
        Observation::AgentPaper => {
            let c = p.input_of(s, j);
            for q in [c.x_t, c.y, c.w_t, c.xdot_t] {
                push(rows, q);
            }
            for i in others {
                let q = l.shepherd_at(s, i);
                push(rows, [q[0] - goal[0], q[1] - goal[1]]);
            }
        }
        Observation::AgentLocal(r) => {
            let off = |q: Vec2| [q[0] - y[0], q[1] - y[1]];
            let seen = |q: Vec2| {
                let d = off(q);
                let d2 = d[0] * d[0] + d[1] * d[1];
                (d2 <= r * r).then_some((d2, d))
            };
            // Nearest first, equal distances in index order; sorted in place in buffers this
            // thread keeps (no allocation per agent and step).
            let (mut sheep, mut shepherds) = SCRATCH.take();
            nearest(&mut sheep, (0..l.n).map(|i| (i, l.sheep(s, i))), &seen);
            nearest(
                &mut shepherds,
                others.map(|i| (i, l.shepherd_at(s, i))),
                &seen,
            );
            let target = seen(l.sheep(s, p.targets[k].index));
            push(rows, y);
            push(rows, goal);
            push(rows, [sheep.len() as f64, shepherds.len() as f64]);
            push(rows, [f64::from(u8::from(target.is_some())), k as f64]);
            push(rows, target.map_or([0.0, 0.0], |t| t.1));
            for (list, slots) in [(&sheep, l.n), (&shepherds, l.m - 1)] {
                for &(_, _, d) in list.iter() {
                    push(rows, d);
                }
                rows.resize(rows.len() + 2 * (slots - list.len()), 0.0);
            }
            SCRATCH.set((sheep, shepherds));
        }
    }
}

/// What a "local" observation sorts: (squared distance, index, offset) of what is seen.
type Seen = Vec<(f64, usize, Vec2)>;

thread_local! {
    /// The sheep and shepherds a "local" observation sorts, kept by each worker thread.
    static SCRATCH: std::cell::Cell<(Seen, Seen)> = const { std::cell::Cell::new((Vec::new(), Vec::new())) };
}

/// Fills `out` with what `seen` keeps of `items` ((index, position) pairs), nearest first,
/// equal distances in index order.
fn nearest(
    out: &mut Seen,
    items: impl Iterator<Item = (usize, Vec2)>,
    seen: &impl Fn(Vec2) -> Option<(f64, Vec2)>,
) {
    out.clear();
    out.extend(items.filter_map(|(i, q)| seen(q).map(|(d2, d)| (d2, i, d))));
    out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
}
