//! Random losses from an isostatic 3D formation in the core alone (`Framework::lose`):
//! per-loss median, 90th percentile and largest, and the total, for the kept pinned
//! system (bordered between losses) and, with `--fresh`, for a fresh elimination at
//! every loss (the framework cloned before each loss: a copy starts without the kept
//! system). The geometric family of benchmarks/run.py (Henneberg, nearest choices,
//! link splits with probability 0.3).
//!
//! Usage: `cargo run --release --bin losses3d -- n losses [--fresh]`.

use std::time::Instant;

use closeranks_core::framework::{Framework, Oracle};
use closeranks_core::henneberg::random_henneberg;
use closeranks_core::Interrupt;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let losses: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let fresh = args.iter().any(|a| a == "--fresh");
    let stop = Interrupt::never();
    let built = random_henneberg(n, 3, 0.3, true, 1, &stop).expect("formation");
    let mut fw = Framework::new(3, 7).expect("framework");
    fw.add_vertices(n).expect("vertices");
    fw.add_edges(&built.edges, None, &stop).expect("links");
    fw.rank(&stop).expect("rank");
    let mut alive: Vec<u32> = (0..n as u32).collect();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let (mut times, t0) = (Vec::with_capacity(losses), Instant::now());
    for _ in 0..losses.min(n / 2) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let v = alive.swap_remove((state % alive.len() as u64) as usize);
        if fresh {
            fw = fw.clone();
        }
        let candidates = fw.candidate_pairs(v).expect("candidates");
        let t = Instant::now();
        let loss = fw.lose(v, &candidates, Oracle::Auto, &stop).expect("loss");
        times.push(t.elapsed().as_secs_f64());
        assert_eq!(loss.missing, 0, "every candidate together closes ranks");
    }
    let total = t0.elapsed().as_secs_f64();
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let at = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize] * 1e3;
    println!(
        "n = {n}, {} losses ({}): median {:.2} ms, p90 {:.2} ms, max {:.1} ms, total {:.2} s",
        times.len(),
        if fresh {
            "fresh elimination"
        } else {
            "kept system"
        },
        at(0.5),
        at(0.9),
        at(1.0),
        total
    );
}
