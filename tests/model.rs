//! Force laws (Section II), parameter resolution and the RHS kernel against the reference laws.

mod common;

use shepherd::model::forces::{f_y, g, phi_a, phi_b};
use shepherd::model::{ModelParams, ModelSpec, Swarm};

fn p() -> ModelParams {
    ModelParams::default()
}

fn close(a: f64, b: f64, rtol: f64) -> bool {
    (a - b).abs() <= rtol * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn section_v_constants_resolve_with_derived_l_b_and_gamma2() {
    let p = p();
    assert_eq!(
        (p.m_a, p.m_b, p.big_m_b, p.gamma1, p.l_y, p.k1),
        (10.0, 5.0, 10.0, 1.0, 0.5, 1.5)
    );
    assert!(close(p.l_b, 0.5, 1e-15));
    assert!(close(p.gamma2, std::f64::consts::E.powi(2), 1e-15));
}

#[test]
fn any_two_of_m_b_big_m_b_l_b_fix_the_third_and_inconsistent_triples_are_refused() {
    let r = |m_b, big, l_b| {
        ModelParams::resolve(&ModelSpec {
            m_b,
            big_m_b: big,
            l_b,
            ..Default::default()
        })
    };
    assert!(close(
        r(Some(4.0), Some(8.0), None).unwrap().l_b,
        0.5,
        1e-15
    ));
    assert!(close(
        r(Some(4.0), None, Some(0.25)).unwrap().big_m_b,
        16.0,
        1e-15
    ));
    assert!(close(
        r(None, Some(8.0), Some(0.25)).unwrap().m_b,
        2.0,
        1e-15
    ));
    assert!(r(Some(5.0), Some(10.0), Some(0.5)).is_ok());
    let e = r(Some(5.0), Some(10.0), Some(0.4)).unwrap_err().to_string();
    assert!(e.contains("inconsistent"), "{e}");
    let g2 = ModelParams::resolve(&ModelSpec {
        gamma2: Some(7.0),
        ..Default::default()
    })
    .unwrap_err()
    .to_string();
    assert!(g2.contains("gamma_epsilon"), "{g2}");
    assert!(ModelParams::resolve(&ModelSpec {
        m_a: Some(-1.0),
        ..Default::default()
    })
    .is_err());
}

#[test]
fn force_laws_match_hand_computed_values() {
    let p = p();
    assert_eq!(phi_a(&p, [1.0, -2.0]), [-10.0, 20.0]);
    // Far repulsion: m_b x/|x|² at |x| = 2 → 5·(2,0)/4.
    assert_eq!(phi_b(&p, [2.0, 0.0]), [2.5, 0.0]);
    // Near repulsion: M_b x/|x| at |x| = 0.25 → (10, 0).
    assert_eq!(phi_b(&p, [0.25, 0.0]), [10.0, 0.0]);
    assert_eq!(phi_b(&p, [0.0, 0.0]), [0.0, 0.0]);
    // Shepherd far: γ1 x/|x|² at |x| = 2 → (0.5, 0).
    assert_eq!(f_y(&p, [2.0, 0.0]), [0.5, 0.0]);
    // Shepherd near: γ2 x/|x|² e^{−1/|x|} at |x| = 0.25 → e²·4·e⁻⁴ = 4e⁻².
    let near = f_y(&p, [0.0, 0.25]);
    assert!(near[0] == 0.0 && close(near[1], 4.0 * (-2.0f64).exp(), 1e-14));
    assert_eq!(g(0.0), 0.0);
    assert_eq!(f_y(&p, [0.0, 0.0]), [0.0, 0.0]);
}

#[test]
fn repulsion_and_shepherd_laws_are_continuous_at_their_switching_radii() {
    let p = p();
    for (law, r) in [
        (phi_b as fn(&ModelParams, [f64; 2]) -> [f64; 2], p.l_b),
        (f_y, p.l_y),
    ] {
        let inside = law(&p, [r * (1.0 - 1e-12), 0.0])[0];
        let outside = law(&p, [r * (1.0 + 1e-12), 0.0])[0];
        assert!(
            close(inside, outside, 1e-10),
            "jump at {r}: {inside} vs {outside}"
        );
    }
}

#[test]
fn f_y_max_is_the_true_supremum_of_the_shepherd_force() {
    for l_y in [0.25, 0.5, 1.0, 2.0, 4.0] {
        let p = ModelParams::resolve(&ModelSpec {
            l_y: Some(l_y),
            gamma1: Some(1.3),
            ..Default::default()
        })
        .unwrap();
        let scan = (1..200_000)
            .map(|k| k as f64 * 1e-4)
            .map(|d| f_y(&p, [d, 0.0])[0])
            .fold(0.0, f64::max);
        assert!(
            scan <= p.f_y_max() * (1.0 + 1e-12),
            "l_y = {l_y}: scan {scan} > {}",
            p.f_y_max()
        );
        assert!(
            scan >= p.f_y_max() * (1.0 - 1e-3),
            "l_y = {l_y}: scan {scan} ≪ {}",
            p.f_y_max()
        );
        if l_y <= 1.0 {
            assert!(close(p.f_y_max(), 1.3 / l_y, 1e-12));
        } else {
            assert!(
                p.f_y_max() > 1.3 / l_y,
                "near peak exceeds γ1/ℓ_y for ℓ_y > 1"
            );
            assert!(close(p.f_y_max(), 1.3 * (1.0 / l_y - 1.0).exp(), 1e-12));
        }
    }
}

fn random_swarm(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let pos = shepherd::model::place_random(n, 0, seed, 4.0, 0.01, [1.0, 1.0]).unwrap();
    pos.iter().map(|q| (q[0], q[1])).unzip()
}

#[test]
fn kernel_matches_the_reference_laws_pair_by_pair() {
    let p = p();
    for n in [1usize, 2, 3, 7, 64, 65, 131] {
        let (xs, ys) = random_swarm(n, n as u64);
        let sw = Swarm::new(p, n);
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        sw.interactions(&xs, &ys, &mut fx, &mut fy);
        for i in 0..n {
            let (mut rx, mut ry) = (0.0, 0.0);
            for j in 0..n {
                if i != j {
                    let d = [xs[i] - xs[j], ys[i] - ys[j]];
                    let (a, b) = (phi_a(&p, d), phi_b(&p, d));
                    rx += a[0] + b[0];
                    ry += a[1] + b[1];
                }
            }
            let scale = 1.0 + rx.abs().max(ry.abs());
            assert!(
                (fx[i] - rx).abs() < 1e-11 * scale && (fy[i] - ry).abs() < 1e-11 * scale,
                "n = {n}, i = {i}"
            );
            let w = sw.interaction_on(&xs, &ys, i);
            assert!((w[0] - rx).abs() < 1e-11 * scale && (w[1] - ry).abs() < 1e-11 * scale);
        }
    }
}

#[test]
fn interaction_forces_sum_to_zero_so_the_centroid_moves_with_the_mean_shepherd_force() {
    let p = p();
    let n = 50;
    let (xs, ys) = random_swarm(n, 7);
    let sw = Swarm::new(p, n);
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    sw.interactions(&xs, &ys, &mut fx, &mut fy);
    let scale: f64 = fx.iter().chain(&fy).map(|v| v.abs()).sum();
    assert!(fx.iter().sum::<f64>().abs() < 1e-12 * scale);
    assert!(fy.iter().sum::<f64>().abs() < 1e-12 * scale);
    // With the shepherd, the centroid velocity is the mean shepherd force.
    let y = [5.0, -1.0];
    sw.add_shepherd(&xs, &ys, y, &mut fx, &mut fy);
    let mean_fy: f64 = (0..n)
        .map(|i| f_y(&p, [xs[i] - y[0], ys[i] - y[1]])[0])
        .sum::<f64>()
        / n as f64;
    assert!((fx.iter().sum::<f64>() / n as f64 - mean_fy).abs() < 1e-12 * (1.0 + scale));
}

#[test]
fn min_pair_distance_is_the_brute_force_minimum() {
    for n in [2usize, 5, 9, 70] {
        let (xs, ys) = random_swarm(n, 100 + n as u64);
        let mut brute = f64::INFINITY;
        for i in 0..n {
            for j in i + 1..n {
                brute = brute.min((xs[i] - xs[j]).hypot(ys[i] - ys[j]));
            }
        }
        for d in [
            shepherd::model::min_pair_distance(&xs, &ys),
            shepherd::model::min_pair_distance_portable(&xs, &ys),
        ] {
            assert!(close(d, brute, 1e-15), "n = {n}: {d} vs {brute}");
        }
    }
}

#[test]
fn the_avx2_pair_kernel_gives_the_portable_loops_bits_and_every_kernel_agrees_with_it() {
    let p = p();
    let kernels = shepherd::model::kernels();
    assert_eq!(kernels[0].0, "portable");
    assert!(kernels
        .iter()
        .any(|(name, _)| *name == shepherd::model::kernel_name()));
    // Sizes around the four-lane tails and the portable loop's 64-pair blocks, with two
    // coincident sheep, and the forces added into nonzero values (as after the attraction).
    for n in [2usize, 3, 4, 5, 7, 63, 64, 65, 66, 129, 200] {
        let (mut xs, mut ys) = random_swarm(n, 900 + n as u64);
        xs[1] = xs[0];
        ys[1] = ys[0];
        let start: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let run = |kernel: shepherd::model::PairKernel| {
            let (mut fx, mut fy) = (start.clone(), start.clone());
            kernel(&xs, &ys, &mut fx, &mut fy, p.l_b, p.m_b);
            (fx, fy)
        };
        let (px, py) = run(kernels[0].1);
        for &(name, kernel) in &kernels[1..] {
            let (kx, ky) = run(kernel);
            for i in 0..n {
                if name == "avx2" {
                    assert!(
                        kx[i].to_bits() == px[i].to_bits() && ky[i].to_bits() == py[i].to_bits(),
                        "avx2, n = {n}, i = {i}: ({}, {}) vs ({}, {})",
                        kx[i],
                        ky[i],
                        px[i],
                        py[i]
                    );
                } else {
                    let scale = 1.0 + px[i].abs().max(py[i].abs());
                    assert!(
                        (kx[i] - px[i]).abs() < 1e-12 * scale
                            && (ky[i] - py[i]).abs() < 1e-12 * scale,
                        "{name}, n = {n}, i = {i}: {} vs {}",
                        kx[i],
                        px[i]
                    );
                }
            }
        }
    }
}

#[test]
fn dispatched_and_portable_pair_kernels_agree_even_for_coincident_sheep() {
    let p = p();
    for n in [2usize, 9, 17, 200] {
        let (mut xs, mut ys) = random_swarm(n, 40 + n as u64);
        // Two coincident sheep: no direction, so no force between them (and no NaN).
        xs[1] = xs[0];
        ys[1] = ys[0];
        let sw = Swarm::new(p, n);
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        sw.interactions(&xs, &ys, &mut fx, &mut fy);
        let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
        shepherd::model::pair_forces_portable(&xs, &ys, &mut px, &mut py, p.l_b, p.m_b);
        // `interactions` adds the attraction first; take it off again.
        let (sx, sy): (f64, f64) = (xs.iter().sum(), ys.iter().sum());
        for i in 0..n {
            let ax = -p.m_a * (n as f64 * xs[i] - sx);
            let ay = -p.m_a * (n as f64 * ys[i] - sy);
            let (kx, ky) = (fx[i] - ax, fy[i] - ay);
            assert!(kx.is_finite() && ky.is_finite());
            let scale = 1.0 + px[i].abs().max(py[i].abs()) + ax.abs().max(ay.abs());
            assert!(
                (kx - px[i]).abs() < 1e-12 * scale && (ky - py[i]).abs() < 1e-12 * scale,
                "{} kernel, n = {n}, i = {i}: {kx} vs {}",
                shepherd::model::kernel_name(),
                px[i]
            );
        }
    }
}
