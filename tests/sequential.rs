//! The anytime-valid statistics adaptive studies stop on (`stats::sequential`), checked by
//! simulation: the confidence sequence covers the true rate at every look in at least 95 % of
//! streams, where the fixed-n Wilson interval looked at after every batch does not, and the
//! paired test's error under equal laws stays below its level at every look.
//!
//! `cargo test --release --test sequential -- --nocapture` prints the rates the studies guide
//! quotes.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use shepherd::stats::sequential::{excludes, paired_e_value};
use shepherd::stats::wilson95;

const STREAMS: usize = 10_000;
const LONGEST: u64 = 2_000;
const BATCH: u64 = 10;
const LEVEL: f64 = 0.95;

/// The margin of a simulated rate of 5 %: three standard errors over `STREAMS` streams.
fn margin() -> f64 {
    3.0 * (0.05f64 * 0.95 / STREAMS as f64).sqrt()
}

/// Fractions of streams in which the confidence sequence, and the Wilson interval, missed `p`
/// at some look (after every batch, up to `LONGEST` trials).
fn miss_rates(p: f64, seed: u64) -> (f64, f64) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let (mut cs_miss, mut wilson_miss) = (0usize, 0usize);
    for _ in 0..STREAMS {
        let (mut s, mut n) = (0u64, 0u64);
        let (mut cs, mut wilson) = (false, false);
        while n < LONGEST && !(cs && wilson) {
            for _ in 0..BATCH {
                s += u64::from(rng.random_bool(p));
            }
            n += BATCH;
            cs = cs || excludes(s, n, p, LEVEL);
            let (lo, hi) = wilson95(s as usize, n as usize);
            wilson = wilson || !(lo <= p && p <= hi);
        }
        cs_miss += usize::from(cs);
        wilson_miss += usize::from(wilson);
    }
    (
        cs_miss as f64 / STREAMS as f64,
        wilson_miss as f64 / STREAMS as f64,
    )
}

#[test]
fn the_confidence_sequence_covers_at_every_look_and_the_repeated_wilson_interval_does_not() {
    for (k, p) in [0.02, 0.3, 0.5, 0.9].into_iter().enumerate() {
        let (cs, wilson) = miss_rates(p, 17 + k as u64);
        println!(
            "p = {p}: missed at some look in {:.2} % of streams (confidence sequence), {:.2} % \
             (Wilson 95 % looked at every {BATCH})",
            100.0 * cs,
            100.0 * wilson
        );
        assert!(
            cs <= 0.05 + margin(),
            "p = {p}: the sequence missed in {cs}"
        );
        // Peeking at a fixed-n interval 200 times inflates its error far past 5 %.
        assert!(
            wilson > 0.05 + 3.0 * margin(),
            "p = {p}: Wilson missed in {wilson}"
        );
    }
}

#[test]
fn the_paired_test_under_equal_laws_errs_at_most_at_its_level() {
    // Two laws with the same success rate, run on the same placements: independent, and
    // correlated (a placement that is easy for one is easy for the other).
    for (k, (p, shared)) in [(0.3, 0.0), (0.5, 0.0), (0.3, 0.6), (0.8, 0.9)]
        .into_iter()
        .enumerate()
    {
        let mut rng = Pcg64::seed_from_u64(100 + k as u64);
        let mut wrong = 0usize;
        for _ in 0..STREAMS {
            let (mut wins, mut losses, mut n) = (0u64, 0u64, 0u64);
            let mut decided = false;
            while n < LONGEST && !decided {
                for _ in 0..BATCH {
                    let common = rng.random_bool(shared);
                    let u = rng.random_bool(p);
                    let (a, b) = if common {
                        (u, u)
                    } else {
                        (u, rng.random_bool(p))
                    };
                    wins += u64::from(a && !b);
                    losses += u64::from(b && !a);
                }
                n += BATCH;
                decided = paired_e_value(wins, losses) >= 1.0 / (1.0 - LEVEL);
            }
            wrong += usize::from(decided);
        }
        let rate = wrong as f64 / STREAMS as f64;
        println!(
            "equal laws p = {p}, shared {shared}: decided (wrongly) in {:.2} % of streams",
            100.0 * rate
        );
        assert!(rate <= 0.05 + margin(), "p = {p}: decided in {rate}");
    }
}

#[test]
fn the_paired_test_decides_a_real_difference() {
    // 0.5 against 0.3, independent: about 40 % of pairs discordant, 5 : 3 for the first law.
    let mut rng = Pcg64::seed_from_u64(7);
    let mut decided_right = 0;
    for _ in 0..1_000 {
        let (mut wins, mut losses) = (0u64, 0u64);
        for _ in 0..1_000 {
            let (a, b) = (rng.random_bool(0.5), rng.random_bool(0.3));
            wins += u64::from(a && !b);
            losses += u64::from(b && !a);
            if paired_e_value(wins, losses) >= 20.0 {
                break;
            }
        }
        decided_right += usize::from(wins > losses && paired_e_value(wins, losses) >= 20.0);
    }
    assert!(decided_right > 990, "{decided_right} of 1000");
}
