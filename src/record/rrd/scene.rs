//! What a run's recording holds before it is sent: the samples buffered as rows per entity,
//! the trails cut into segments, the region covered and the grid drawn over it. Plain data: the
//! recorder ([`super::RrdRecorder`]) turns it into Rerun columns and sends them.

use crate::observe::Sample;

/// Samples per trail segment of the target and shepherd (re-sent while they grow).
pub(super) const LEAD_SEGMENT: usize = 64;
/// Samples per trail segment of the other sheep (sent once, when complete).
pub(super) const OTHERS_SEGMENT: usize = 16;

/// The scalar series, in the order they are buffered.
pub(super) const SERIES: [&str; 7] = [
    "metrics/V",
    "metrics/min_pair_distance",
    "metrics/target_distance",
    "metrics/tracking_error",
    "metrics/shepherd_speed",
    "solver/step_size",
    "solver/rhs_evals",
];

/// The region the agents covered, in field coordinates (+y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest x and y.
    pub min: [f64; 2],
    /// Largest x and y.
    pub max: [f64; 2],
}

impl Default for Bounds {
    /// The goal alone.
    fn default() -> Self {
        Bounds {
            min: [0.0, 0.0],
            max: [0.0, 0.0],
        }
    }
}

impl Bounds {
    /// Widens the bounds to include `p`.
    pub fn include(&mut self, p: [f64; 2]) {
        for (k, v) in p.into_iter().enumerate().filter(|(_, v)| v.is_finite()) {
            self.min[k] = self.min[k].min(v);
            self.max[k] = self.max[k].max(v);
        }
    }

    /// The union of two regions.
    pub fn union(mut self, other: Bounds) -> Bounds {
        self.include(other.min);
        self.include(other.max);
        self
    }

    /// A square around the region with a margin, in view coordinates (y flipped, as the field
    /// is shown with +y up): x and y ranges.
    pub fn view_ranges(&self) -> ([f64; 2], [f64; 2]) {
        let c = [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        ];
        let half = 0.5
            * (self.max[0] - self.min[0])
                .max(self.max[1] - self.min[1])
                .max(1.0)
            * 1.12;
        ([c[0] - half, c[0] + half], [-c[1] - half, -c[1] + half])
    }

    /// A grid step giving 5–12 lines across the region: 1, 2 or 5 times a power of ten.
    pub(super) fn grid_step(&self) -> f64 {
        let span = (self.max[0] - self.min[0])
            .max(self.max[1] - self.min[1])
            .max(1.0)
            * 1.12;
        let raw = span / 8.0;
        let p = 10f64.powf(raw.log10().floor());
        [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * p)
            .find(|s| span / s <= 12.0)
            .unwrap_or(10.0 * p)
    }
}

/// The light grid over a region: its lines, and the coordinates written along the bottom and
/// left edges (in view coordinates: y is field −y).
pub(super) struct Grid {
    pub lines: Vec<Vec<[f32; 2]>>,
    pub label_at: Vec<[f32; 2]>,
    pub labels: Vec<String>,
}

impl Bounds {
    /// The grid over the region: 5–12 lines across, labelled on the first lines inside the
    /// framed region (bottom and left), where the view does not clip them.
    pub(super) fn grid(&self) -> Grid {
        let step = self.grid_step();
        let (xr, yr) = self.view_ranges();
        // View y is field −y.
        let (x0, x1) = ((xr[0] / step).floor() * step, (xr[1] / step).ceil() * step);
        let (y0, y1) = (
            (-yr[1] / step).floor() * step,
            (-yr[0] / step).ceil() * step,
        );
        let ticks = |a: f64, b: f64| {
            let n = ((b - a) / step).round() as i64;
            (0..=n).map(move |k| a + k as f64 * step)
        };
        let label = |v: f64| {
            let r = (v / step).round() * step;
            if step >= 1.0 {
                format!("{r:.0}")
            } else {
                format!("{r}")
            }
        };
        let mut g = Grid {
            lines: Vec::new(),
            label_at: Vec::new(),
            labels: Vec::new(),
        };
        let above = ((-yr[1] / step).ceil() * step + 0.2 * step) as f32;
        let inside = ((xr[0] / step).ceil() * step + 0.2 * step) as f32;
        for x in ticks(x0, x1) {
            g.lines
                .push(vec![[x as f32, y0 as f32], [x as f32, y1 as f32]]);
            g.label_at.push([x as f32, above]);
            g.labels.push(label(x));
        }
        for y in ticks(y0, y1) {
            g.lines
                .push(vec![[x0 as f32, y as f32], [x1 as f32, y as f32]]);
            g.label_at.push([inside, y as f32]);
            g.labels.push(label(y));
        }
        g
    }
}

/// One trail being built from consecutive samples.
#[derive(Default)]
pub(super) struct Trail {
    pub segment: usize,
    pub points: Vec<[f32; 2]>,
}

impl Trail {
    /// Adds a point; returns true when the segment is full (the caller sends it and calls
    /// [`Trail::next_segment`]).
    fn push(&mut self, p: [f32; 2], len: usize) -> bool {
        self.points.push(p);
        self.points.len() > len
    }

    /// Starts the next segment at the last point of this one.
    pub fn next_segment(&mut self) {
        let last = *self.points.last().expect("a full segment has points");
        self.points.clear();
        self.points.push(last);
        self.segment += 1;
    }
}

/// Buffered rows of one entity: per row its time, its step and `lengths[k]` values (one, for
/// a scalar).
#[derive(Default)]
pub(super) struct Rows<T> {
    pub times: Vec<f64>,
    pub steps: Vec<i64>,
    pub values: Vec<T>,
    pub lengths: Vec<usize>,
}

impl<T> Rows<T> {
    fn clear(&mut self) {
        self.times.clear();
        self.steps.clear();
        self.values.clear();
        self.lengths.clear();
    }

    fn push_at(&mut self, t: f64, step: i64) {
        self.times.push(t);
        self.steps.push(step);
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

/// The target or the shepherd: its position and its trail, whose segments grow a row per
/// sample (each row the segment so far).
#[derive(Default)]
pub(super) struct Lead {
    pub position: Rows<[f32; 2]>,
    pub trail: Trail,
    /// Rows per segment (a flush can fall inside a segment or span two).
    pub trail_rows: Vec<(usize, Rows<[f32; 2]>)>,
}

impl Lead {
    fn push(&mut self, q: [f32; 2], t: f64, step: i64, new_segments: &mut Vec<usize>) {
        self.position.push_at(t, step);
        self.position.values.push(q);
        self.position.lengths.push(1);
        if self.trail.points.is_empty() {
            new_segments.push(self.trail.segment);
        }
        let full = self.trail.push(q, LEAD_SEGMENT);
        self.push_trail_row(t, step);
        if full {
            self.trail.next_segment();
            new_segments.push(self.trail.segment);
            self.push_trail_row(t, step);
        }
    }

    fn push_trail_row(&mut self, t: f64, step: i64) {
        let trail = &self.trail;
        if self
            .trail_rows
            .last()
            .is_none_or(|(s, _)| *s != trail.segment)
        {
            self.trail_rows.push((trail.segment, Rows::default()));
        }
        let r = &mut self.trail_rows.last_mut().expect("just pushed").1;
        r.push_at(t, step);
        r.values.extend_from_slice(&trail.points);
        r.lengths.push(trail.points.len());
    }
}

/// The leads' names, in the order of a scene's leads: the targets, then the shepherds. One
/// target and one shepherd are `target` and `shepherd` (a one-shepherd run's entities, as
/// they always were); a team's are `target_0`, … and `shepherd_0`, ….
pub fn lead_names(k: usize, m: usize) -> Vec<String> {
    if k == 1 && m == 1 {
        return vec!["target".into(), "shepherd".into()];
    }
    (0..k)
        .map(|i| format!("target_{i}"))
        .chain((0..m).map(|j| format!("shepherd_{j}")))
        .collect()
}

/// What one sample started.
#[derive(Default)]
pub(super) struct Started {
    /// Segments begun, per lead (their style is sent when they start).
    pub segments: Vec<Vec<usize>>,
    /// The other sheep's current trail segment is full: send it, then call
    /// [`Scene::next_others_segment`].
    pub others_full: bool,
}

/// Everything buffered since the last send, and what outlives a send (trails, bounds).
#[derive(Default)]
pub(super) struct Scene {
    pub n: usize,
    /// The target sheep's indices.
    pub targets: Vec<usize>,
    /// Shepherds M.
    pub m: usize,
    /// What the agents covered so far.
    pub bounds: Bounds,
    pub series: [Rows<f64>; SERIES.len()],
    pub sliding_margin: Rows<f64>,
    pub sheep: Rows<[f32; 2]>,
    /// The targets, then the shepherds ([`lead_names`]).
    pub leads: Vec<Lead>,
    /// One trail per sheep but the targets, in sheep order.
    pub others: Vec<Trail>,
    pub samples: u64,
    /// The step of the last sample: an event's place on the `step` timeline (kept apart from
    /// the rows, which a send empties).
    pub last_step: i64,
    /// What every sheep and shepherd covered at each sample of the last [`RECENT`] seconds.
    pub recent: std::collections::VecDeque<(f64, Bounds)>,
}

/// The window of the layout's "last 5 s" view (seconds).
pub(super) const RECENT: f64 = 5.0;

impl Scene {
    /// What every sheep and shepherd covered over the last [`RECENT`] seconds of samples, and
    /// the goal (where the herd is brought).
    pub fn recent_bounds(&self) -> Bounds {
        self.recent
            .iter()
            .fold(Bounds::default(), |b, &(_, r)| b.union(r))
    }

    /// A scene of `n` sheep whose targets are the sheep `targets`, herded by `m` shepherds.
    pub fn new(n: usize, targets: Vec<usize>, m: usize) -> Self {
        let others = n.saturating_sub(targets.len());
        Scene {
            n,
            leads: (0..targets.len() + m).map(|_| Lead::default()).collect(),
            targets,
            m,
            others: (0..others).map(|_| Trail::default()).collect(),
            ..Scene::default()
        }
    }

    /// Buffers one sample.
    pub fn push(&mut self, s: &Sample<'_>) -> Started {
        let (t, step) = (s.t, s.step as i64);
        self.last_step = step;
        // The fastest shepherd's speed (the one's, with one).
        let speed = s
            .shepherd_velocities
            .iter()
            .map(|u| u[0].hypot(u[1]))
            .fold(f64::NEG_INFINITY, f64::max);
        let values = [
            s.v,
            s.min_pair_distance,
            s.target_distance,
            s.tracking_error,
            speed,
            s.step_size,
            s.rhs_evals as f64,
        ];
        for (rows, v) in self.series.iter_mut().zip(values) {
            rows.push_at(t, step);
            rows.values.push(v);
        }
        if let Some(m) = s.sliding_margin {
            self.sliding_margin.push_at(t, step);
            self.sliding_margin.values.push(m);
        }
        let l = s.layout;
        let (xs, ys) = (l.xs(s.state), l.ys(s.state));
        let p = |i: usize| [xs[i] as f32, ys[i] as f32];
        let mut now = Bounds {
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        };
        for i in 0..self.n {
            now.include([xs[i], ys[i]]);
        }
        for j in 0..self.m {
            now.include(l.shepherd_at(s.state, j));
        }
        self.bounds = self.bounds.union(now);
        while self.recent.front().is_some_and(|&(t0, _)| t0 < t - RECENT) {
            self.recent.pop_front();
        }
        self.recent.push_back((t, now));
        self.sheep.push_at(t, step);
        self.sheep.values.extend((0..self.n).map(p));
        self.sheep.lengths.push(self.n);
        let mut started = Started {
            segments: vec![Vec::new(); self.leads.len()],
            others_full: false,
        };
        let k = self.targets.len();
        for (w, (lead, segments)) in self.leads.iter_mut().zip(&mut started.segments).enumerate() {
            let q = if w < k {
                p(self.targets[w])
            } else {
                let y = l.shepherd_at(s.state, w - k);
                [y[0] as f32, y[1] as f32]
            };
            lead.push(q, t, step, segments);
        }
        let targets = &self.targets;
        for (o, i) in (0..self.n).filter(|i| !targets.contains(i)).enumerate() {
            started.others_full |= self.others[o].push(p(i), OTHERS_SEGMENT);
        }
        self.samples += 1;
        started
    }

    /// The other sheep's current segment number and its strips, one per sheep.
    pub fn others_segment(&self) -> (usize, Vec<Vec<[f32; 2]>>) {
        let seg = self.others.first().map_or(0, |tr| tr.segment);
        (
            seg,
            self.others.iter().map(|tr| tr.points.clone()).collect(),
        )
    }

    /// Whether the other sheep's current segment has more than its first point.
    pub fn others_pending(&self) -> bool {
        self.others.first().is_some_and(|tr| tr.points.len() > 1)
    }

    /// Starts the other sheep's next trail segment.
    pub fn next_others_segment(&mut self) {
        self.others.iter_mut().for_each(Trail::next_segment);
    }

    /// Forgets the rows sent (trails and bounds stay).
    pub fn clear_sent(&mut self) {
        self.series.iter_mut().for_each(Rows::clear);
        self.sliding_margin.clear();
        self.sheep.clear();
        for lead in &mut self.leads {
            lead.position.clear();
            lead.trail_rows.clear();
        }
    }
}
