//! Initial sheep positions: seeded random placements and CSV files.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::Vec2;
use crate::error::ConfigError;

fn err<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError::new(msg.into()))
}

/// Read sheep positions from a CSV file with header `x,y`.
pub fn read_positions(path: &Path) -> Result<Vec<Vec2>, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ConfigError::new(format!("cannot read scenario CSV {}: {e}", path.display()))
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(["x", "y"]) => {}
        Some((_, h)) => {
            return err(format!(
                "{}: header must be `x,y`, got `{h}`",
                path.display()
            ))
        }
        None => return err(format!("{}: empty scenario CSV", path.display())),
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parse = |f: &str| f.parse::<f64>().ok().filter(|v| v.is_finite());
        match fields.as_slice() {
            [x, y] => match (parse(x), parse(y)) {
                (Some(x), Some(y)) => out.push([x, y]),
                _ => {
                    return err(format!(
                        "{}:{}: expected two finite numbers, got `{line}`",
                        path.display(),
                        i + 1
                    ))
                }
            },
            _ => {
                return err(format!(
                    "{}:{}: expected `x,y`, got `{line}`",
                    path.display(),
                    i + 1
                ))
            }
        }
    }
    if out.is_empty() {
        return err(format!(
            "{}: no sheep (rows after the header)",
            path.display()
        ));
    }
    Ok(out)
}

/// N sheep uniform in [0, side]², no two closer than `min_sep`, sheep `target` at `target_start`.
pub fn place_random(
    n: usize,
    target: usize,
    seed: u64,
    side: f64,
    min_sep: f64,
    target_start: Vec2,
) -> Result<Vec<Vec2>, ConfigError> {
    place_random_fixing(n, &[(target, target_start)], seed, side, min_sep)
}

/// N sheep uniform in [0, side]², no two closer than `min_sep`, each sheep of `fixed`
/// (index, start) at its start: the fixed ones are placed first, in order, the others drawn
/// around them in index order (with one fixed sheep, [`place_random`]'s placement).
pub fn place_random_fixing(
    n: usize,
    fixed: &[(usize, Vec2)],
    seed: u64,
    side: f64,
    min_sep: f64,
) -> Result<Vec<Vec2>, ConfigError> {
    const ATTEMPTS_PER_SHEEP: usize = 100_000;
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut placed: Vec<Vec2> = Vec::with_capacity(n);
    placed.extend(fixed.iter().map(|(_, p)| *p));
    let min2 = min_sep * min_sep;
    while placed.len() < n {
        let mut ok = false;
        for _ in 0..ATTEMPTS_PER_SHEEP {
            let p = [rng.random::<f64>() * side, rng.random::<f64>() * side];
            if placed
                .iter()
                .all(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= min2)
            {
                placed.push(p);
                ok = true;
                break;
            }
        }
        if !ok {
            // Random sequential placement has room to spare while the sheep's exclusion
            // disks (diameter min_sep) cover at most a fifth of the square.
            let roomy = (min_sep * (n as f64 * std::f64::consts::PI / 0.8).sqrt()).ceil();
            return err(format!(
                "cannot place {n} sheep at least {min_sep} apart in [0, {side}]² (placed {}); \
                 raise scenario.side (to about {roomy} for N = {n}), or lower \
                 scenario.min_separation or n_sheep",
                placed.len()
            ));
        }
    }
    // The fixed sheep were placed first; the others fill the remaining indices in order.
    let mut drawn = placed.split_off(fixed.len()).into_iter();
    let mut out = vec![[0.0; 2]; n];
    let mut is_fixed = vec![false; n];
    for (&(i, p), _) in fixed.iter().zip(&placed) {
        out[i] = p;
        is_fixed[i] = true;
    }
    for (i, slot) in out.iter_mut().enumerate() {
        if !is_fixed[i] {
            *slot = drawn.next().expect("one drawn sheep per free index");
        }
    }
    Ok(out)
}
