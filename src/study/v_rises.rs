//! What the studies count along a run's samples: the intervals in which V rose, split by
//! whether the shepherd slid through them (the numbers themselves are [`crate::stats`]).

use crate::observe::TracePoint;
use crate::problem::Mode;

/// Sample intervals of a run in which V rose, split by whether the shepherd slid on e_y = 0
/// through the interval (where Theorem 2's bound does not apply) or not.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VRises {
    /// Intervals with V rising, while sliding.
    pub sliding: u64,
    /// Intervals while sliding.
    pub sliding_intervals: u64,
    /// Intervals with V rising, not sliding.
    pub raw: u64,
    /// Intervals not sliding.
    pub raw_intervals: u64,
}

/// Whether V rose from `a` to `b` by more than rounding.
pub fn v_rose(a: &TracePoint, b: &TracePoint) -> bool {
    b.v > a.v * (1.0 + 1e-12) + 1e-15
}

/// Whether the shepherd slid through the interval from `a` to `b`.
pub fn slid(a: &TracePoint, b: &TracePoint) -> bool {
    a.mode == Mode::Sliding && b.mode == Mode::Sliding
}

impl VRises {
    /// Counts over the consecutive samples of one run (intervals of zero length skipped).
    pub fn of(samples: &[TracePoint]) -> Self {
        let mut r = VRises::default();
        for w in samples.windows(2).filter(|w| w[1].t > w[0].t) {
            let rose = u64::from(v_rose(&w[0], &w[1]));
            if slid(&w[0], &w[1]) {
                r.sliding_intervals += 1;
                r.sliding += rose;
            } else {
                r.raw_intervals += 1;
                r.raw += rose;
            }
        }
        r
    }
}
