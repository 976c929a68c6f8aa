//! One placement's search: the scan of the range, the bisection of every bracket where the
//! outcome flips, and the record it leaves.

use super::*;

/// One placement of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub struct Placement {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Placement seed.
    pub seed: u64,
}

/// Where a placement's outcome starts to hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// It holds at the smallest value found, within the tolerance.
    Found,
    /// It already holds at LO.
    BelowRange,
    /// It holds nowhere in the range.
    AboveRange,
    /// A run failed numerically (the outcome at that value is unknown).
    Failed,
}

impl Verdict {
    pub(super) fn as_str(self) -> &'static str {
        match self {
            Verdict::Found => "found",
            Verdict::BelowRange => "below-range",
            Verdict::AboveRange => "above-range",
            Verdict::Failed => "failed",
        }
    }
}

/// A refined flip of the outcome: it does not hold at `a` and holds at `b` (`rising`), or the
/// other way round.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Flip {
    /// Lower end of the bracket.
    pub a: f64,
    /// Upper end.
    pub b: f64,
    /// Whether the outcome starts to hold going up.
    pub rising: bool,
}

/// The result for one placement (a line of `thresholds.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThresholdRecord {
    /// Which placement.
    #[serde(flatten)]
    pub placement: Placement,
    /// What was found.
    pub verdict: Verdict,
    /// The smallest value where the outcome holds (upper end of the first rising bracket; LO
    /// below range; none above range).
    pub threshold: Option<f64>,
    /// The first rising bracket.
    pub bracket: Option<(f64, f64)>,
    /// Every flip found, refined, in increasing order.
    pub flips: Vec<Flip>,
    /// Runs it took.
    pub runs: usize,
    /// For a failed placement, the value and the run's failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

/// The record of a placement whose run failed numerically (its outcome there is unknown).
pub(super) fn failed(
    p: Placement,
    flips: Vec<Flip>,
    runs: usize,
    failure: Option<String>,
) -> ThresholdRecord {
    ThresholdRecord {
        placement: p,
        verdict: Verdict::Failed,
        threshold: None,
        bracket: None,
        flips,
        runs,
        failure,
    }
}

/// Finds the threshold of one placement: the coarse scan, then each flip bisected.
pub fn find(
    def: &ThresholdDef,
    p: Placement,
    limits: &Limits,
) -> Result<Option<ThresholdRecord>, Error> {
    let mut runs = 0usize;
    let mut failure: Option<String> = None;
    let mut eval = |v: f64| -> Result<Option<Option<bool>>, Error> {
        let exp = def.experiment_at(p.n_sheep, p.seed, v)?;
        let r = run_experiment(
            &exp,
            RunRequest {
                limits: limits.clone(),
                ..RunRequest::default()
            },
        )?;
        runs += 1;
        let Some(summary) = crate::study::admit(r.summary)? else {
            return Ok(None);
        };
        let h = def.until.holds(&summary);
        if h.is_none() && failure.is_none() {
            failure = Some(format!(
                "{} = {}: {}",
                def.key,
                def.show(v),
                summary
                    .failure
                    .clone()
                    .unwrap_or_else(|| summary.stop_reason.as_str().to_string())
            ));
        }
        Ok(Some(h))
    };
    let values = def.scan_values();
    let mut holds = Vec::with_capacity(values.len());
    for &v in &values {
        match eval(v)? {
            None => return Ok(None),
            Some(None) => return Ok(Some(failed(p, Vec::new(), runs, failure.take()))),
            Some(Some(h)) => holds.push(h),
        }
    }
    let mut flips = Vec::new();
    for i in 0..values.len() - 1 {
        if holds[i] == holds[i + 1] {
            continue;
        }
        let (mut a, mut b) = (values[i], values[i + 1]);
        let rising = holds[i + 1];
        while !def.narrow_enough(a, b) {
            let m = def.middle(a, b);
            if !(m > a && m < b) {
                break; // the floating-point grid is finer than this bracket's values
            }
            match eval(m)? {
                None => return Ok(None),
                Some(None) => return Ok(Some(failed(p, flips, runs, failure.take()))),
                // Keep the flip between the ends: the end with the same outcome moves.
                Some(Some(h)) if h == rising => b = m,
                Some(Some(_)) => a = m,
            }
        }
        flips.push(Flip { a, b, rising });
    }
    let first_rise = flips.iter().find(|f| f.rising).copied();
    let (verdict, threshold, bracket) = if holds[0] {
        (Verdict::BelowRange, Some(def.range.0), None)
    } else if let Some(f) = first_rise {
        (Verdict::Found, Some(f.b), Some((f.a, f.b)))
    } else {
        (Verdict::AboveRange, None, None)
    };
    Ok(Some(ThresholdRecord {
        placement: p,
        verdict,
        threshold,
        bracket,
        flips,
        runs,
        failure: None,
    }))
}
