//! Where each quantity lives in the flat state vector: structure-of-arrays,
//! `[x₁…x_N, y₁…y_N, shepherd_x, shepherd_y]`, so that the pair loop reads and writes
//! unit-stride slices the compiler can vectorise.

use super::forces::Vec2;

/// Where each quantity lives in the flat state vector of a swarm of `n` sheep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of sheep N.
    pub n: usize,
}

impl Layout {
    /// Length of the state vector, 2N + 2.
    pub fn len(&self) -> usize {
        2 * self.n + 2
    }

    /// Always false: a swarm has a shepherd.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Sheep x-coordinates.
    pub fn xs<'a>(&self, s: &'a [f64]) -> &'a [f64] {
        &s[..self.n]
    }

    /// Sheep y-coordinates.
    pub fn ys<'a>(&self, s: &'a [f64]) -> &'a [f64] {
        &s[self.n..2 * self.n]
    }

    /// Position of sheep `i`.
    pub fn sheep(&self, s: &[f64], i: usize) -> Vec2 {
        [s[i], s[self.n + i]]
    }

    /// Position of the shepherd y.
    pub fn shepherd(&self, s: &[f64]) -> Vec2 {
        [s[2 * self.n], s[2 * self.n + 1]]
    }

    /// Overwrite the shepherd's position.
    pub fn set_shepherd(&self, s: &mut [f64], y: Vec2) {
        s[2 * self.n] = y[0];
        s[2 * self.n + 1] = y[1];
    }

    /// Pack sheep positions and the shepherd into a state vector.
    pub fn pack(&self, sheep: &[Vec2], shepherd: Vec2) -> Vec<f64> {
        assert_eq!(sheep.len(), self.n, "sheep count does not match the layout");
        let mut s = vec![0.0; self.len()];
        for (i, p) in sheep.iter().enumerate() {
            s[i] = p[0];
            s[self.n + i] = p[1];
        }
        self.set_shepherd(&mut s, shepherd);
        s
    }
}
