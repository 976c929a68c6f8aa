//! What a study's records say: the summaries per swarm size, `thresholds.csv`,
//! `quantiles.csv`, and the strip plot with its medians and Theorem 1's reference line.

use super::*;
use crate::study::folder::files;

/// A threshold study's placements of one swarm size, summarised.
pub struct SizeSummary {
    /// N.
    pub n_sheep: usize,
    /// Placements of this size.
    pub placements: usize,
    /// Placements per verdict: found, below the range, above it, failed.
    pub verdicts: [usize; 4],
    /// Placements whose outcome flipped more than once over the scan.
    pub non_monotone: usize,
    /// The thresholds found, in placement order.
    pub found: Vec<f64>,
    /// Every placement's threshold but the failed ones', censored at the range's ends (a
    /// placement below the range is [`Censored::Below`], above it [`Censored::Above`]): what
    /// the quantiles are taken over.
    pub censored: Vec<Censored>,
    /// Runs per placement, on average.
    pub runs_mean: f64,
}

impl SizeSummary {
    /// The q-quantile of the thresholds of every placement (but the failed), the censored
    /// counted at their ends ([`censored_quantile`]).
    pub fn quantile(&self, q: f64) -> Option<Censored> {
        censored_quantile(&self.censored, q)
    }
}

impl ThresholdRecord {
    /// The placement's threshold, censored at the range's ends; `None` for a failed one.
    pub fn censored(&self) -> Option<Censored> {
        match self.verdict {
            Verdict::Found => self.threshold.map(Censored::Value),
            Verdict::BelowRange => Some(Censored::Below),
            Verdict::AboveRange => Some(Censored::Above),
            Verdict::Failed => None,
        }
    }

    /// The intervals of the parameter where the outcome holds, from the scan's flips: from LO
    /// if it holds there, from each rising flip's upper end to the next falling flip's lower
    /// end, the last one up to HI.
    pub fn windows(&self, range: (f64, f64)) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let mut from = (self.verdict == Verdict::BelowRange).then_some(range.0);
        for f in &self.flips {
            match (f.rising, from) {
                (true, None) => from = Some(f.b),
                (false, Some(start)) => {
                    out.push((start, f.a));
                    from = None;
                }
                _ => {}
            }
        }
        if let Some(start) = from {
            out.push((start, range.1));
        }
        out
    }
}

/// The study's placements summarised per swarm size, in the definition's order.
pub fn by_size(def: &ThresholdDef, records: &[ThresholdRecord]) -> Vec<SizeSummary> {
    def.sizes
        .iter()
        .map(|&n| {
            let rs: Vec<&ThresholdRecord> = records
                .iter()
                .filter(|r| r.placement.n_sheep == n)
                .collect();
            let count = |v: Verdict| rs.iter().filter(|r| r.verdict == v).count();
            SizeSummary {
                n_sheep: n,
                placements: rs.len(),
                verdicts: [
                    Verdict::Found,
                    Verdict::BelowRange,
                    Verdict::AboveRange,
                    Verdict::Failed,
                ]
                .map(count),
                non_monotone: rs.iter().filter(|r| r.flips.len() > 1).count(),
                found: rs
                    .iter()
                    .filter(|r| r.verdict == Verdict::Found)
                    .filter_map(|r| r.threshold)
                    .collect(),
                censored: rs.iter().filter_map(|r| r.censored()).collect(),
                runs_mean: rs.iter().map(|r| r.runs as f64).sum::<f64>() / rs.len().max(1) as f64,
            }
        })
        .collect()
}

/// The confidence of a `--rate` study's intervals (the adaptive sweeps' default).
const RATE_CONFIDENCE: f64 = 0.95;

/// What a `--rate` study found at one swarm size: the smallest value at which the outcome holds
/// on at least the rate's share of the placements, with the confidence sequence's interval
/// there and one below (the anytime-valid interval of the adaptive sweeps, so a study resumed
/// with more seeds stays valid).
#[derive(Debug, Clone, PartialEq)]
pub struct Smallest {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Placements whose outcome is known at every value (failed ones are left out).
    pub placements: u64,
    /// The smallest value whose observed rate is at least the study's rate (None: none in the
    /// range).
    pub value: Option<f64>,
    /// (holding, interval) there.
    pub at: Option<(u64, (f64, f64))>,
    /// (holding, interval) one below it, if it is inside the range.
    pub below: Option<(u64, (f64, f64))>,
    /// `decided` (the interval there lies above the rate, and one below lies under it or the
    /// value is the range's low end), or `undecided` (more placements would tell), or `none`.
    pub verdict: &'static str,
}

/// Whether a placement's outcome holds at `v`, from its record: where it holds at LO (below
/// the range) and every flip up to v (a `--rate` study runs every value, so no flip is missed).
fn holds_at(r: &ThresholdRecord, v: f64) -> bool {
    r.flips
        .iter()
        .rfind(|f| f.b <= v)
        .map_or(r.verdict == Verdict::BelowRange, |f| f.rising)
}

/// The smallest value reaching the study's rate, per swarm size (empty unless `--rate`).
pub fn smallest(def: &ThresholdDef, records: &[ThresholdRecord]) -> Vec<Smallest> {
    let Some(p) = def.rate else {
        return Vec::new();
    };
    let values = def.scan_values();
    def.sizes
        .iter()
        .map(|&n| {
            let rs: Vec<&ThresholdRecord> = records
                .iter()
                .filter(|r| r.placement.n_sheep == n && r.verdict != Verdict::Failed)
                .collect();
            let total = rs.len() as u64;
            // How many placements hold at each value of the range, counted once.
            let holding: Vec<u64> = values
                .iter()
                .map(|&v| rs.iter().filter(|r| holds_at(r, v)).count() as u64)
                .collect();
            let with_ci = |s: u64| (s, sequential::interval(s, total, RATE_CONFIDENCE));
            let first = holding
                .iter()
                .position(|&s| total > 0 && s as f64 >= p * total as f64);
            let at = first.map(|i| with_ci(holding[i]));
            let below = first.filter(|&i| i > 0).map(|i| with_ci(holding[i - 1]));
            let verdict = match (at, below) {
                (None, _) => "none",
                (Some((_, (lo, _))), b) if lo >= p && b.is_none_or(|(_, (_, hi))| hi < p) => {
                    "decided"
                }
                _ => "undecided",
            };
            Smallest {
                n_sheep: n,
                placements: total,
                value: first.map(|i| values[i]),
                at,
                below,
                verdict,
            }
        })
        .collect()
}

impl Smallest {
    /// One line for a terminal: `N = 20: smallest scenario.n_shepherds = 3, its rate ≥ 0.9
    /// with 95 % confidence: 20 of 20 hold there [0.84, 1.00]; at 2: 4 [0.03, 0.55]`.
    pub fn line(&self, def: &ThresholdDef) -> String {
        let rate = def.rate.unwrap_or(f64::NAN);
        let conf = Num(100.0 * RATE_CONFIDENCE);
        let (Some(v), Some((s, (lo, hi)))) = (self.value, self.at) else {
            return format!(
                "N = {}: no {} in {}..{} reaches a rate of {rate} ({} placements)",
                self.n_sheep,
                def.key,
                def.show(def.range.0),
                def.show(def.range.1),
                self.placements
            );
        };
        let how = if self.verdict == "decided" {
            format!("its rate ≥ {rate} with {conf} % confidence")
        } else {
            format!("not decided at {conf} % confidence (give more placements)")
        };
        let below = self
            .below
            .map(|(s, (lo, hi))| format!("; at {}: {s} [{lo:.2}, {hi:.2}]", def.show(v - 1.0)))
            .unwrap_or_default();
        format!(
            "N = {}: smallest {} = {}, {how}: {s} of {} hold there [{lo:.2}, {hi:.2}]{below}",
            self.n_sheep,
            def.key,
            def.show(v),
            self.placements
        )
    }
}

/// `smallest.csv`: one row per swarm size.
fn smallest_csv(def: &ThresholdDef, rows: &[Smallest]) -> String {
    let part = |k: usize, below: bool| {
        move |r: &Smallest| {
            let x = if below { r.below } else { r.at };
            match (k, x) {
                (0, Some((s, _))) => Cell::Int(s),
                (1, Some((_, (lo, _)))) => Cell::Num(lo),
                (2, Some((_, (_, hi)))) => Cell::Num(hi),
                _ => Cell::Empty,
            }
        }
    };
    let rate = def.rate.unwrap_or(f64::NAN);
    Table::new()
        .column("n_sheep", |r: &Smallest| Cell::Int(r.n_sheep as u64))
        .column("rate", move |_: &Smallest| Cell::Num(rate))
        .column("placements", |r: &Smallest| Cell::Int(r.placements))
        .column("smallest", |r: &Smallest| Cell::sci_or_empty(r.value))
        .column("holding", part(0, false))
        .column("lo", part(1, false))
        .column("hi", part(2, false))
        .column("holding_below", part(0, true))
        .column("lo_below", part(1, true))
        .column("hi_below", part(2, true))
        .column("verdict", |r: &Smallest| r.verdict.into())
        .render(rows)
}

/// `thresholds.csv`, `quantiles.csv` (and a `--rate` study's `smallest.csv`) and the plot;
/// the files and the values of `quantiles.csv`.
pub(super) fn write_tables(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    out: &Path,
) -> Result<(Vec<PathBuf>, Values), Error> {
    let bracket =
        |k: usize| move |r: &ThresholdRecord| Cell::sci_or_empty(r.bracket.map(|b| [b.0, b.1][k]));
    let csv = Table::new()
        .column("n_sheep", |r: &ThresholdRecord| {
            Cell::Int(r.placement.n_sheep as u64)
        })
        .column("seed", |r: &ThresholdRecord| Cell::Int(r.placement.seed))
        .column("verdict", |r: &ThresholdRecord| r.verdict.as_str().into())
        .column("threshold", |r: &ThresholdRecord| {
            Cell::sci_or_empty(r.threshold)
        })
        .column("bracket_lo", bracket(0))
        .column("bracket_hi", bracket(1))
        .column("flips", |r: &ThresholdRecord| {
            let flips: Vec<String> = r
                .flips
                .iter()
                .map(|f| format!("{}[{:e};{:e}]", if f.rising { "+" } else { "-" }, f.a, f.b))
                .collect();
            flips.join(" ").into()
        })
        .column("runs", |r: &ThresholdRecord| Cell::Int(r.runs as u64))
        .column("failure", |r: &ThresholdRecord| {
            Cell::quoted(r.failure.as_deref().unwrap_or(""))
        })
        .render(records);
    let t_csv = out.join(files::THRESHOLDS);
    write_atomic(&t_csv, csv.as_bytes())?;
    let q = quantile_values(def, records);
    let q_csv = out.join(files::QUANTILES);
    write_atomic(&q_csv, q.csv().as_bytes())?;
    let mut files = vec![t_csv, q_csv];
    if def.rate.is_some() {
        let s_csv = out.join(files::SMALLEST);
        write_atomic(
            &s_csv,
            smallest_csv(def, &smallest(def, records)).as_bytes(),
        )?;
        files.push(s_csv);
    }
    files.extend(plot_thresholds(def, records, &out.join("thresholds"))?);
    Ok((files, q))
}

/// The values of `quantiles.csv`: per swarm size, the verdicts' counts and the thresholds'
/// quantiles.
pub fn quantile_values(def: &ThresholdDef, records: &[ThresholdRecord]) -> Values {
    let rows = by_size(def, records);
    let verdicts = |k: usize| move |r: &SizeSummary| Cell::Int(r.verdicts[k] as u64);
    let (lo, hi) = def.range;
    // A key of whole numbers (a team size) reads as whole numbers: `3`, `>6`, not `3e0`.
    let whole = |v: f64| def.integer && v.fract() == 0.0 && v >= 0.0;
    let bound = move |v: f64| {
        if whole(v) {
            format!("{v}")
        } else {
            format!("{v:e}")
        }
    };
    let q = |p: f64| {
        move |r: &SizeSummary| match r.quantile(p) {
            None => Cell::Empty,
            Some(Censored::Value(v)) if whole(v) => Cell::Int(v as u64),
            Some(Censored::Value(v)) => Cell::Sci(v),
            Some(Censored::Below) => Cell::text(&format!("<{}", bound(lo))),
            Some(Censored::Above) => Cell::text(&format!(">{}", bound(hi))),
        }
    };
    Table::new()
        .column("n_sheep", |r: &SizeSummary| Cell::Int(r.n_sheep as u64))
        .column("placements", |r: &SizeSummary| {
            Cell::Int(r.placements as u64)
        })
        .column("found", verdicts(0))
        .column("below_range", verdicts(1))
        .column("above_range", verdicts(2))
        .column("failed", verdicts(3))
        .column("non_monotone", |r: &SizeSummary| {
            Cell::Int(r.non_monotone as u64)
        })
        .column("q10", q(0.1))
        .column("median", q(0.5))
        .column("q90", q(0.9))
        .column("runs_mean", |r: &SizeSummary| {
            format!("{:.1}", r.runs_mean).into()
        })
        .values(&rows)
}

/// The columns of `quantiles.csv` a terminal shows.
pub const SCREEN_COLUMNS: [&str; 9] = [
    "n_sheep",
    "placements",
    "found",
    "below_range",
    "above_range",
    "failed",
    "q10",
    "median",
    "q90",
];

/// The reference value of a threshold where one is known, with its label: for γ1 and a
/// collision, Theorem 1's bound γ1 = M_b·ℓ_y (f_y^max = γ1/ℓ_y < M_b is sufficient for no
/// collision), M_b·ℓ_y/M for a team of M ([`gamma1_bound`]).
pub fn reference(def: &ThresholdDef) -> Option<(f64, String)> {
    let base = def.base.as_ref()?;
    let collision_like = matches!(
        def.until,
        Until::Collision
            | Until::Value {
                field: Field::MinPairDistance | Field::MinPairDistanceSettled,
                below: true,
                ..
            }
    );
    let m = def.n_shepherds();
    let label = if m == 1 {
        "Theorem 1: γ1 = M_b·ℓ_y".to_string()
    } else {
        format!("Theorem 1 for M = {m} shepherds: γ1 = M_b·ℓ_y/M")
    };
    (def.key == "model.gamma1" && collision_like).then(|| (gamma1_bound(&base.model, m), label))
}

/// Where the strip plot puts a placement: against its seed for one size, else against N,
/// spread a little so that equal values do not hide each other.
pub(super) struct Strip<'d> {
    def: &'d ThresholdDef,
    by_seed: bool,
    /// The x range the plot's reference lines span.
    ends: (f64, f64),
}

impl<'d> Strip<'d> {
    fn new(def: &'d ThresholdDef) -> Self {
        let by_seed = def.sizes.len() == 1;
        let span = |v: &mut dyn Iterator<Item = f64>| {
            v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
        };
        let ends = if by_seed {
            let (a, b) = span(&mut def.seeds.iter().map(|&s| s as f64));
            (a - 0.5, b + 0.5)
        } else {
            let (a, b) = span(&mut def.sizes.iter().map(|&n| n as f64));
            (a * 0.9, b * 1.1)
        };
        Strip { def, by_seed, ends }
    }

    fn x(&self, p: &Placement) -> f64 {
        if self.by_seed {
            return p.seed as f64;
        }
        let k = self
            .def
            .seeds
            .iter()
            .position(|&s| s == p.seed)
            .unwrap_or(0);
        p.n_sheep as f64 * (1.0 + 0.04 * ((k % 9) as f64 - 4.0) / 4.0)
    }

    /// A median's points: a level across the plot for one size, one point per size else.
    fn level(&self, n: usize, y: f64) -> Vec<(f64, f64)> {
        if self.by_seed {
            vec![(self.ends.0, y), (self.ends.1, y)]
        } else {
            vec![(n as f64, y)]
        }
    }
}

pub(super) fn strip_curve(
    label: String,
    color: [u8; 3],
    dash: Dash,
    points: Vec<(f64, f64)>,
) -> Curve {
    Curve {
        label,
        color,
        dash,
        markers: dash != Dash::Points && dash != Dash::Bars,
        points,
        bars: Vec::new(),
        band: Vec::new(),
        notes: Vec::new(),
    }
}

/// The strip plot: each placement's threshold, every window where its outcome holds (several
/// for a placement whose outcome flips more than once), the median per size over every placement (censored at the range's
/// ends, [`censored_quantile`]), the placements beyond either end drawn at it, and Theorem
/// 1's bound where it applies.
/// The median over every placement per N (censored at the range's ends: dotted where it lies
/// beyond them) and, where one is known, the reference value ([`reference`]).
pub(super) fn median_curves(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    strip: &Strip<'_>,
) -> Vec<Curve> {
    let (lo, hi) = def.range;
    let mut curves = Vec::new();
    let (mut medians, mut beyond) = (Vec::new(), Vec::new());
    for s in by_size(def, records) {
        match s.quantile(0.5) {
            Some(Censored::Value(m)) => medians.extend(strip.level(s.n_sheep, m)),
            Some(Censored::Below) => beyond.extend(strip.level(s.n_sheep, lo)),
            Some(Censored::Above) => beyond.extend(strip.level(s.n_sheep, hi)),
            None => {}
        }
    }
    let red = [214, 39, 40];
    curves.push(strip_curve(
        "median over all placements (censored at the range's ends)".into(),
        red,
        Dash::Solid,
        medians,
    ));
    if !beyond.is_empty() {
        curves.push(strip_curve(
            "median beyond the range (drawn at its end)".into(),
            red,
            Dash::Dotted,
            beyond,
        ));
    }
    if let Some((v, label)) = reference(def) {
        let (x0, x1) = strip.ends;
        curves.push(strip_curve(
            format!("{label} = {v}"),
            [44, 160, 44],
            Dash::Dashed,
            vec![(x0, v), (x1, v)],
        ));
        curves.last_mut().expect("pushed").markers = false;
    }
    curves
}

pub(super) fn plot_thresholds(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let strip = Strip::new(def);
    let (lo, hi) = def.range;
    let of = |v: Verdict| records.iter().filter(move |r| r.verdict == v);
    let mut curves = vec![strip_curve(
        "threshold per placement".into(),
        [31, 119, 180],
        Dash::Points,
        of(Verdict::Found)
            .map(|r| (strip.x(&r.placement), r.threshold.unwrap_or(f64::NAN)))
            .collect(),
    )];
    // Where the outcome holds: every window the scan found, so that a placement whose outcome
    // flips more than once shows each (a monotone one's is its threshold up to HI).
    let mut windows = strip_curve(
        "where it holds (every window found)".into(),
        [140, 190, 225],
        Dash::Bars,
        Vec::new(),
    );
    for r in records {
        for (a, b) in r.windows(def.range) {
            windows.points.push((strip.x(&r.placement), a));
            windows.bars.push((a, b));
        }
    }
    if !windows.points.is_empty() {
        curves.push(windows);
    }
    curves.extend(median_curves(def, records, &strip));
    // Placements whose outcome never flips to holding inside the range, drawn at its ends.
    let (above, below) = (
        of(Verdict::AboveRange).count(),
        of(Verdict::BelowRange).count(),
    );
    for (verdict, y, label, color) in [
        (
            Verdict::AboveRange,
            hi,
            format!("none up to {hi} (drawn at it)"),
            [150, 150, 150],
        ),
        (
            Verdict::BelowRange,
            lo,
            format!("already at {lo} (drawn at it)"),
            [0, 0, 0],
        ),
    ] {
        let points: Vec<(f64, f64)> = of(verdict).map(|r| (strip.x(&r.placement), y)).collect();
        if !points.is_empty() {
            curves.push(strip_curve(label, color, Dash::Points, points));
        }
    }
    let flipping = records.iter().filter(|r| r.flips.len() > 1).count();
    // The counts that are not zero, short enough for the title's width.
    let counts: Vec<String> = [
        (above, format!("{above} above {hi}")),
        (below, format!("{below} below {lo}")),
        (flipping, format!("{flipping} non-monotone")),
    ]
    .into_iter()
    .filter(|(k, _)| *k > 0)
    .map(|(_, s)| s)
    .collect();
    let plot = LinePlot {
        title: format!(
            "{}: first {} ({} placements{}{})",
            def.key,
            def.until,
            records.len(),
            if counts.is_empty() { "" } else { ": " },
            counts.join(", ")
        ),
        x_label: format!(
            "{}{}",
            if strip.by_seed {
                format!("placement (seed), N = {}", def.sizes[0])
            } else {
                "swarm size N".into()
            },
            team_label(def)
        ),
        y_label: def.key.clone(),
        log_x: !strip.by_seed && decade_apart(&def.sizes),
        log_y: def.log,
        curves,
    };
    Ok(plot::lines(stem, &plot)?)
}

/// Whether the sizes span a decade or more: a log axis for them then; below that its ticks
/// fall between the sizes (20 and 50 got none) and a linear one reads as well.
fn decade_apart(sizes: &[usize]) -> bool {
    let (lo, hi) = sizes
        .iter()
        .fold((usize::MAX, 0), |(a, b), &n| (a.min(n), b.max(n)));
    hi as f64 >= 10.0 * lo as f64
}

/// The study's team for a plot's label (`, 4 shepherds, 4 targets`; nothing for one of each).
pub(super) fn team_label(def: &ThresholdDef) -> String {
    match def.base.as_ref() {
        Some(b) if b.n_shepherds() > 1 || b.n_targets() > 1 => format!(
            "; {}",
            crate::config::team::size_text(b.n_shepherds(), b.n_targets())
        ),
        _ => String::new(),
    }
}
