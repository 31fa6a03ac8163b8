//! The 3D check (`generic::rigidity_rank`: the elimination over F_p at random
//! coordinates) of a random Henneberg formation, CPU and wall time, best of `reps`; the
//! families of benchmarks/run.py (geometric: nearest vehicles, uniform: random ones;
//! `braced`: uniform with n/10 random links more, some rows dependent).
//!
//! Usage: `cargo run --release --bin check3d -- n family [reps] [dim]`; family `dense`
//! times the dense finish alone, one thread, on n random rows over n columns.

use std::time::Instant;

use closeranks_core::elimination::{DenseSwitch, Elimination, EliminationOptions, SparseRow};
use closeranks_core::field::random_coords;
use closeranks_core::generic::rigidity_rank;
use closeranks_core::henneberg::random_henneberg;
use closeranks_core::Interrupt;

#[path = "../cpu.rs"]
mod cpu;
use cpu::cpu;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(10_000, |s| s.parse().expect("n"));
    let family = args.get(2).map_or("uniform", String::as_str);
    let reps: usize = args.get(3).map_or(3, |s| s.parse().expect("reps"));
    let dim: usize = args.get(4).map_or(3, |s| s.parse().expect("dim"));
    if family == "dense" {
        return dense_alone(n, reps);
    }
    let geometric = family == "geometric";
    let mut built =
        random_henneberg(n, dim, 0.3, geometric, 1, &Interrupt::never()).expect("formation");
    if family == "braced" {
        let mut x = 88_172_645_463_325_252u64;
        let mut below = |m: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % m
        };
        for _ in 0..n / 10 {
            let a = below(n as u64 - 1) as u32;
            let b = a + 1 + below(n as u64 - 1 - a as u64) as u32;
            built.edges.push((a, b));
        }
    }
    let coords = random_coords(n, dim, 7);
    let (mut best_cpu, mut best_wall) = (f64::INFINITY, f64::INFINITY);
    let (mut rank, mut basis) = (0, 0u64);
    for _ in 0..reps {
        let (c, t) = (cpu(), Instant::now());
        let r = rigidity_rank(dim, &coords, &built.edges, &Interrupt::never()).expect("rank");
        rank = r.rank;
        // Which links are independent, as one FNV-1a hash: equal across builds when the
        // elimination chose the same pivot rows.
        basis = r.independent.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
        best_wall = best_wall.min(t.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu() - c);
    }
    println!(
        "{family} n={n} dim={dim} links={} rank={rank} basis {basis:016x}: best of {reps}: cpu {best_cpu:.3} s, wall {best_wall:.3} s",
        built.edges.len()
    );
}

/// The dense finish of `n` random rows over `n / 3` vertices of 3 columns, one thread.
fn dense_alone(n: usize, reps: usize) {
    let verts: Vec<u32> = (0..(n / 3) as u32).collect();
    let vals = random_coords(n, verts.len() * 3, 5);
    let rows: Vec<SparseRow> = vals
        .chunks_exact(verts.len() * 3)
        .map(|v| SparseRow {
            verts: verts.clone(),
            vals: v.to_vec(),
        })
        .collect();
    let options = || EliminationOptions {
        dense: Some(DenseSwitch {
            min_rows: 0,
            fill: 0.0,
            threads: 1,
        }),
        ..Default::default()
    };
    let mut best = f64::INFINITY;
    let mut rank = 0;
    for _ in 0..reps {
        let input = rows.clone();
        let c = cpu();
        rank = Elimination::new(3, verts.len(), input, options())
            .expect("rank")
            .rank();
        best = best.min(cpu() - c);
    }
    println!(
        "dense {n} x {} rank={rank}: best of {reps}: cpu {best:.3} s",
        verts.len() * 3
    );
}
