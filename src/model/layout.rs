//! Where each quantity lives in the flat state vector: the sheep as structure-of-arrays, then
//! the shepherds in order, `[x₁…x_N, y₁…y_N, y₁ₓ, y₁ᵧ, …, y_Mₓ, y_Mᵧ]`, so that the pair loop
//! reads and writes unit-stride slices the compiler can vectorise. With one shepherd (M = 1)
//! this is `[x₁…x_N, y₁…y_N, shepherd_x, shepherd_y]`, the layout of a one-shepherd run.

use super::forces::Vec2;

/// Where each quantity lives in the flat state vector of `n` sheep and `m` shepherds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of sheep N.
    pub n: usize,
    /// Number of shepherds M (at least 1).
    pub m: usize,
}

impl Layout {
    /// The layout of `n` sheep and one shepherd.
    pub fn new(n: usize) -> Self {
        Layout { n, m: 1 }
    }

    /// The layout of `n` sheep and `m` shepherds.
    pub fn team(n: usize, m: usize) -> Self {
        Layout { n, m }
    }

    /// Length of the state vector, 2N + 2M.
    pub fn len(&self) -> usize {
        2 * self.n + 2 * self.m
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

    /// The shepherds' positions, `(x, y)` of each in order (2M numbers).
    pub fn shepherds<'a>(&self, s: &'a [f64]) -> &'a [f64] {
        &s[2 * self.n..2 * self.n + 2 * self.m]
    }

    /// Position of the first shepherd (the only one of a one-shepherd run).
    pub fn shepherd(&self, s: &[f64]) -> Vec2 {
        self.shepherd_at(s, 0)
    }

    /// Position of shepherd `j`.
    pub fn shepherd_at(&self, s: &[f64], j: usize) -> Vec2 {
        let k = 2 * self.n + 2 * j;
        [s[k], s[k + 1]]
    }

    /// Overwrite the first shepherd's position.
    pub fn set_shepherd(&self, s: &mut [f64], y: Vec2) {
        self.set_shepherd_at(s, 0, y);
    }

    /// Overwrite shepherd `j`'s position.
    pub fn set_shepherd_at(&self, s: &mut [f64], j: usize, y: Vec2) {
        let k = 2 * self.n + 2 * j;
        s[k] = y[0];
        s[k + 1] = y[1];
    }

    /// Pack sheep positions and the shepherd into a state vector (one shepherd).
    pub fn pack(&self, sheep: &[Vec2], shepherd: Vec2) -> Vec<f64> {
        self.pack_team(sheep, &[shepherd])
    }

    /// Pack sheep positions and every shepherd's into a state vector.
    pub fn pack_team(&self, sheep: &[Vec2], shepherds: &[Vec2]) -> Vec<f64> {
        assert_eq!(sheep.len(), self.n, "sheep count does not match the layout");
        assert_eq!(
            shepherds.len(),
            self.m,
            "shepherd count does not match the layout"
        );
        let mut s = vec![0.0; self.len()];
        for (i, p) in sheep.iter().enumerate() {
            s[i] = p[0];
            s[self.n + i] = p[1];
        }
        for (j, y) in shepherds.iter().enumerate() {
            self.set_shepherd_at(&mut s, j, *y);
        }
        s
    }
}
