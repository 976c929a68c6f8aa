use shepherd::model::{pair_forces, pair_forces_chunked, team};
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let mut x = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut r = 12345u64;
    let side = 17.0 * (n as f64 / 200.0).sqrt();
    for i in 0..n {
        r = r
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        x[i] = (r >> 11) as f64 / (1u64 << 53) as f64 * side;
        r = r
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        y[i] = (r >> 11) as f64 / (1u64 << 53) as f64 * side;
    }
    let (l_b, m_b) = (1.0, 5.0);
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    let reps = (4e9 / (n * n) as f64).max(3.0) as usize;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        pair_forces(&x, &y, &mut a, &mut b, l_b, m_b);
    }
    let whole = t.elapsed().as_secs_f64() / reps as f64;
    let pairs = (n * (n - 1) / 2) as f64;
    print!("n {n} whole {:.3} ns/pair;", whole * 1e9 / pairs);
    for th in [1usize, 2] {
        let t = std::time::Instant::now();
        for _ in 0..reps {
            pair_forces_chunked(&x, &y, &mut a, &mut b, l_b, m_b, team::team(th));
        }
        let tm = t.elapsed().as_secs_f64() / reps as f64;
        print!(
            " split {th} thr {:.3} ns/pair ({:.2}x whole);",
            tm * 1e9 / pairs,
            whole / tm
        );
    }
    println!();
}
