//! Bulk load (`Framework::add_edges`) of a 2D formation and the pebble game it waits
//! for (`Framework::rank`), CPU and wall time, best of `reps`: the families of
//! benchmarks/run.py (geometric, unrelated, uniform).
//!
//! Usage: `cargo run --release --bin bulk -- n family [reps]`.

use std::time::Instant;

use closeranks_core::framework::Framework;
use closeranks_core::henneberg::random_henneberg;
use closeranks_core::Interrupt;

struct XorShift(u64);

impl XorShift {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n as u64) as usize
    }
}

fn shuffle<T>(xs: &mut [T], rng: &mut XorShift) {
    for i in (1..xs.len()).rev() {
        xs.swap(i, rng.below(i + 1));
    }
}

#[path = "../cpu.rs"]
mod cpu;
use cpu::cpu;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(100_000, |s| s.parse().expect("n"));
    let family = args.get(2).map_or("geometric", String::as_str);
    let reps: usize = args.get(3).map_or(3, |s| s.parse().expect("reps"));
    let built = random_henneberg(n, 2, 0.3, family != "uniform", 1, &Interrupt::never())
        .expect("formation");
    let mut rng = XorShift(88_172_645_463_325_252);
    let mut points = built.points.clone();
    if family == "unrelated" {
        let mut perm: Vec<usize> = (0..n).collect();
        shuffle(&mut perm, &mut rng);
        points = perm
            .iter()
            .flat_map(|&i| [built.points[2 * i], built.points[2 * i + 1]])
            .collect();
    }
    let mut edges = built.edges.clone();
    shuffle(&mut edges, &mut rng);
    // The load only records the links; the pebble game takes them on the first
    // question (`rank`), so the two are timed apart.
    let (mut load, mut game, mut wall) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut rank = 0;
    for _ in 0..reps {
        let (c, t) = (cpu(), Instant::now());
        let mut fw = Framework::new(2, 7).expect("2D");
        fw.add_vertices(n).expect("vertices");
        fw.add_edges(&edges, Some(&points), &Interrupt::never())
            .expect("valid edges");
        let c_loaded = cpu();
        rank = fw.rank(&Interrupt::never()).expect("rank");
        let c_done = cpu();
        wall = wall.min(t.elapsed().as_secs_f64());
        load = load.min(c_loaded - c);
        game = game.min(c_done - c_loaded);
    }
    println!(
        "{family} n={n} rank={rank}, best of {reps}: cpu load {load:.3} s + pebble game {game:.3} s, wall (both) {wall:.3} s"
    );
}
