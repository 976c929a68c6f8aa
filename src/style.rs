//! Colours, shared by the figures (`plot`) and the recordings (`record`) so that a run or a
//! group looks the same in a PNG, in the Rerun viewer and in Foxglove: the agents as in the
//! paper's Fig. 1, and one colour per group of a study.

use crate::integrate::Method;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The target sheep: red, as in the paper's Fig. 1.
pub const TARGET: Rgb = [214, 39, 40];
/// The shepherd: blue.
pub const SHEPHERD: Rgb = [31, 119, 180];
/// The other sheep: grey.
pub const SHEEP: Rgb = [150, 150, 150];
/// The goal and its stop radius: green.
pub const GOAL: Rgb = [44, 160, 44];

/// A team's targets, one colour each (the first red, as the one target's), then again.
const TARGETS: [Rgb; 5] = [
    TARGET,
    [255, 127, 14],
    [227, 119, 194],
    [140, 86, 75],
    [188, 189, 34],
];
/// A team's shepherds, one colour each (the first blue, as the one shepherd's), then again.
const SHEPHERDS: [Rgb; 5] = [
    SHEPHERD,
    [148, 103, 189],
    [23, 190, 207],
    [20, 60, 120],
    [40, 40, 40],
];

/// The colour of target `k` of a team (target 0: [`TARGET`]).
pub fn target_color(k: usize) -> Rgb {
    TARGETS[k % TARGETS.len()]
}

/// The colour of shepherd `j` of a team (shepherd 0: [`SHEPHERD`]).
pub fn shepherd_color(j: usize) -> Rgb {
    SHEPHERDS[j % SHEPHERDS.len()]
}

/// Colours for up to ten groups (swarm sizes or methods), then again from the start.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// `c` lightened for the `rank`-th law of a study (0: as is; 1: half-way to white; then
/// closer still), so that the laws of one group share a hue.
pub fn lighter(c: Rgb, rank: usize) -> Rgb {
    let r = rank as u32;
    c.map(|v| (u32::from(v) + (255 - u32::from(v)) * r / (r + 1)) as u8)
}

/// The colour of swarm size `n` among a study's `sizes` (in their order).
pub fn size_color(sizes: &[usize], n: usize) -> Rgb {
    PALETTE[sizes.iter().position(|m| *m == n).unwrap_or(0) % PALETTE.len()]
}

/// The colour of a study's (swarm size, law) group: the size's colour, each law after the
/// study's first (`law_rank` > 0) a shade lighter.
pub fn group_color(sizes: &[usize], n: usize, law_rank: usize) -> Rgb {
    lighter(size_color(sizes, n), law_rank)
}

/// One colour per integration method, the same in every comparison.
pub fn method_color(m: Method) -> Rgb {
    let c = Method::ALL.iter().position(|n| *n == m).unwrap_or(0);
    PALETTE[c % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_of_one_size_share_a_hue_and_methods_differ() {
        let sizes = [10, 50, 200];
        assert_eq!(group_color(&sizes, 50, 0), PALETTE[1]);
        // The second law: half-way to white, channel by channel.
        assert_eq!(group_color(&sizes, 50, 1), [255, 191, 134]);
        let colors: Vec<Rgb> = Method::ALL.iter().map(|m| method_color(*m)).collect();
        for (i, a) in colors.iter().enumerate() {
            assert!(colors[i + 1..].iter().all(|b| b != a), "{colors:?}");
        }
    }
}
