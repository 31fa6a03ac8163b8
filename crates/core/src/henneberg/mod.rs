//! Random Henneberg formations and recovery of a Henneberg sequence (2D).
//!
//! A Henneberg sequence starts from the complete graph on `dim` vertices and either
//! adds a vertex linked to `dim` existing ones or splits a link (a, b): the link goes
//! and a new vertex is linked to a, b and `dim - 1` others. Every such graph is
//! isostatic, with `dim n - dim (dim + 1) / 2` links.

mod builder;
mod geometry;
mod grid;
mod recover;
#[cfg(test)]
mod tests;

pub use recover::recover_sequence_2d;

use std::collections::HashSet;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{CoreError, Result};
use crate::graph::edge_key;
use crate::interrupt::Interrupt;
use crate::memory::{check_fits, with_capacity, MAX_SLOTS};
use builder::Builder;
use grid::Grid;

#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// The complete graph on the first `dim` vertices (2D: one link; 3D: a triangle).
    Start { vertices: Vec<u32> },
    /// Vertex addition: a new vertex linked to `dim` existing ones.
    Add { vertex: u32, links: Vec<u32> },
    /// Link split: `link` is removed and a new vertex is linked to `link.0`, `link.1`
    /// and `dim - 1` others; `links` lists all `dim + 1`, the ends of `link` first.
    Split {
        vertex: u32,
        link: (u32, u32),
        links: Vec<u32>,
    },
}

/// A generated formation: vertices `0..n` in placement order.
#[derive(Clone, Debug, PartialEq)]
pub struct Built {
    pub dim: usize,
    /// `n * dim` coordinates, row-major.
    pub points: Vec<f64>,
    /// Links as (min, max): in creation order (links removed by a split left out), or
    /// for geometric 2D formations along a Hilbert curve. Both orders keep the searches
    /// of an incremental pebble game fed with them short.
    pub edges: Vec<(u32, u32)>,
    pub steps: Vec<Step>,
}

/// About how many bytes `random_henneberg` holds for `n` vehicles in dimension `dim`
/// (points, links with their bookkeeping, steps).
pub fn estimated_bytes(n: usize, dim: usize) -> u128 {
    let per_vehicle = 8 * dim + 30 * dim + 16 + 64 + 4 * (dim + 1);
    n as u128 * per_vehicle as u128
}

fn check_parameters(n: usize, dim: usize, split_probability: f64) -> Result<()> {
    if dim < 2 {
        return Err(CoreError::Invalid(format!(
            "a Henneberg formation needs dimension at least 2, got {dim}"
        )));
    }
    if n < dim {
        return Err(CoreError::Invalid(format!(
            "a Henneberg formation in dimension {dim} needs at least {dim} vehicles, got {n}"
        )));
    }
    if n > MAX_SLOTS
        || n.checked_mul(dim + 1)
            .is_none_or(|x| x > isize::MAX as usize / 8)
    {
        return Err(CoreError::TooLarge(format!(
            "{n} vehicles in dimension {dim} (at most {MAX_SLOTS} vehicles)"
        )));
    }
    if !(0.0..=1.0).contains(&split_probability) {
        return Err(CoreError::Invalid(format!(
            "split probability must lie in [0, 1], got {split_probability}"
        )));
    }
    check_fits(
        &format!("a Henneberg formation of {n} vehicles in dimension {dim}"),
        estimated_bytes(n, dim),
    )
}

/// Uniform points in the unit cube, for geometric formations sorted by distance from
/// the centre (ties by draw order).
fn random_points(rng: &mut ChaCha8Rng, n: usize, dim: usize, geometric: bool) -> Result<Vec<f64>> {
    let mut points: Vec<f64> = with_capacity(n * dim)?;
    points.extend((0..n * dim).map(|_| rng.random::<f64>()));
    if !geometric {
        return Ok(points);
    }
    let dist2 = |i: usize| -> f64 {
        points[i * dim..(i + 1) * dim]
            .iter()
            .map(|x| (x - 0.5) * (x - 0.5))
            .sum()
    };
    let mut order: Vec<(f64, usize)> = with_capacity(n)?;
    order.extend((0..n).map(|i| (dist2(i), i)));
    order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut sorted = with_capacity(n * dim)?;
    for &(_, i) in &order {
        sorted.extend_from_slice(&points[i * dim..(i + 1) * dim]);
    }
    Ok(sorted)
}

/// A random isostatic formation on `n` vertices in R^`dim` built by Henneberg steps.
///
/// Points are uniform in the unit cube (ChaCha8 seeded by `seed`, deterministic).
/// With `geometric`, points are placed by distance from the centre and each vehicle
/// links to its nearest placed ones (or, with probability `split_probability`, splits
/// a link between two of its nearest); otherwise all choices are uniform. Sizes that
/// cannot fit in memory are refused before any work.
pub fn random_henneberg(
    n: usize,
    dim: usize,
    split_probability: f64,
    geometric: bool,
    seed: u64,
    stop: &Interrupt,
) -> Result<Built> {
    let choice = if geometric {
        Choice::Nearest
    } else {
        Choice::Uniform
    };
    random_henneberg_with(n, dim, split_probability, choice, seed, stop)
}

/// How a random Henneberg formation chooses the vehicles a new one links to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Uniform at random among all placed vehicles (points in random order).
    Uniform,
    /// The nearest placed vehicles (points placed by distance from the centre).
    Nearest,
    /// Among the 8 nearest placed vehicles, the best-conditioned attachment (see
    /// `Builder::choose_conditioned`); points placed by distance from the centre.
    Conditioned,
}

/// [`random_henneberg`] with the choice of attachments spelled out: `Choice::Nearest`
/// is `geometric = true`, `Choice::Uniform` is `geometric = false`, and
/// `Choice::Conditioned` keeps the formation well conditioned at its positions.
pub fn random_henneberg_with(
    n: usize,
    dim: usize,
    split_probability: f64,
    choice: Choice,
    seed: u64,
    stop: &Interrupt,
) -> Result<Built> {
    let geometric = choice != Choice::Uniform;
    check_parameters(n, dim, split_probability)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let points = random_points(&mut rng, n, dim, geometric)?;
    let mut b = Builder::new(n, dim, geometric)?;
    let mut steps = with_capacity(n - dim + 1)?;
    steps.push(Step::Start {
        vertices: (0..dim as u32).collect(),
    });
    let grid = if geometric {
        Some(Grid::new(&points, dim))
    } else {
        None
    };
    // Candidate pool for a geometric split: the ~10 nearest placed vehicles; for a
    // conditioned choice, the 8 nearest for every step.
    let pool = 10.max(dim + 1);
    let conditioned_pool = 8.max(dim + 1);
    let spacing = (n as f64).powf(-1.0 / dim as f64);
    let mut best: Vec<(f64, u32)> = Vec::with_capacity(pool + 1);
    for w in dim..n {
        stop.check()?;
        // A split needs dim + 1 distinct placed vertices.
        let split = w > dim && rng.random_bool(split_probability);
        let link = match &grid {
            Some(grid) if choice == Choice::Conditioned => {
                grid.nearest(&points, w, conditioned_pool, &mut best);
                b.choose_conditioned(&points, w as u32, &best, split, spacing)
            }
            Some(grid) => {
                grid.nearest(&points, w, if split { pool } else { dim }, &mut best);
                b.choose_geometric(&best, split)
            }
            None => b.choose_uniform(&mut rng, w as u32, split),
        };
        steps.push(b.place(w as u32, link));
    }
    let mut edges = b.live_edges()?;
    debug_assert_eq!(edges.len(), dim * n - dim * (dim + 1) / 2);
    if geometric && dim == 2 {
        let order = crate::order::hilbert_edge_order(&points, &edges);
        edges = order.into_iter().map(|i| edges[i]).collect();
    }
    Ok(Built {
        dim,
        points,
        edges,
        steps,
    })
}

/// The edge set a Henneberg sequence builds, as (min, max), sorted. Errors on an
/// invalid sequence (no Start first, a step on missing vertices or links, an existing
/// vertex added again, wrong numbers of links, repeated links).
pub fn replay(dim: usize, steps: &[Step]) -> Result<Vec<(u32, u32)>> {
    if dim < 2 {
        return Err(CoreError::BadDimension(dim));
    }
    let bad = |i: usize, why: String| CoreError::InvalidStep(format!("step {i}: {why}"));
    let mut vertices: HashSet<u32> = HashSet::new();
    let mut edges: HashSet<(u32, u32)> = HashSet::new();
    let distinct = |xs: &[u32]| xs.iter().enumerate().all(|(i, x)| !xs[..i].contains(x));
    for (i, step) in steps.iter().enumerate() {
        match step {
            Step::Start { vertices: vs } => {
                if i != 0 {
                    return Err(bad(i, "Start must be the first step and only once".into()));
                }
                if vs.len() != dim || !distinct(vs) {
                    return Err(bad(
                        i,
                        format!("Start needs {dim} distinct vertices, got {vs:?}"),
                    ));
                }
                vertices.extend(vs.iter().copied());
                for (j, &a) in vs.iter().enumerate() {
                    for &b in &vs[j + 1..] {
                        edges.insert(edge_key(a, b));
                    }
                }
            }
            Step::Add { vertex, links } | Step::Split { vertex, links, .. } => {
                if i == 0 {
                    return Err(bad(i, "the sequence must begin with Start".into()));
                }
                let need = if matches!(step, Step::Add { .. }) {
                    dim
                } else {
                    dim + 1
                };
                if links.len() != need || !distinct(links) {
                    return Err(bad(
                        i,
                        format!("needs {need} distinct links, got {links:?}"),
                    ));
                }
                if vertices.contains(vertex) {
                    return Err(bad(i, format!("vertex {vertex} exists already")));
                }
                if let Some(x) = links.iter().find(|x| !vertices.contains(x)) {
                    return Err(bad(i, format!("vertex {x} does not exist yet")));
                }
                if let Step::Split { link: (a, b), .. } = step {
                    if !links.contains(a) || !links.contains(b) {
                        return Err(bad(
                            i,
                            format!("links must include both ends of ({a}, {b})"),
                        ));
                    }
                    if !edges.remove(&edge_key(*a, *b)) {
                        return Err(bad(i, format!("no link ({a}, {b}) to split")));
                    }
                }
                vertices.insert(*vertex);
                edges.extend(links.iter().map(|&x| edge_key(*vertex, x)));
            }
        }
    }
    if steps.is_empty() {
        return Err(CoreError::InvalidStep(
            "an empty sequence (it must begin with Start)".into(),
        ));
    }
    let mut out: Vec<(u32, u32)> = edges.into_iter().collect();
    out.sort_unstable();
    Ok(out)
}
