//! Random Henneberg formations and recovery of a Henneberg sequence (2D).
//!
//! A Henneberg sequence starts from the complete graph on `dim` vertices and either
//! adds a vertex linked to `dim` existing ones or splits a link (a, b): the link goes
//! and a new vertex is linked to a, b and `dim - 1` others. Every such graph is
//! isostatic, with `dim n - dim (dim + 1) / 2` links.

use std::collections::HashSet;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{CoreError, Result};
use crate::graph::{edge_key, Graph};
use crate::interrupt::Interrupt;
use crate::memory::{check_fits, filled, with_capacity, MAX_SLOTS};
use crate::pebble::PebbleGame;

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

/// Uniform grid over the unit cube for nearest placed neighbours. Vertices are placed
/// in id order, so "placed" means an id below the query's, and each cell lists its
/// vertices by increasing id.
struct Grid {
    dim: usize,
    side: usize,
    cell: f64,
    start: Vec<u32>,
    items: Vec<u32>,
    /// Coordinates of `items` in the same order, so a cell is read contiguously.
    coords: Vec<f64>,
}

impl Grid {
    fn new(points: &[f64], dim: usize) -> Grid {
        let n = points.len() / dim;
        // About two points per cell.
        let side = (((n as f64) / 2.0).powf(1.0 / dim as f64).floor() as usize).max(1);
        let n_cells = side.pow(dim as u32);
        let mut g = Grid {
            dim,
            side,
            cell: 1.0 / side as f64,
            start: vec![0; n_cells + 1],
            items: vec![0; n],
            coords: Vec::new(),
        };
        let cells: Vec<usize> = (0..n)
            .map(|i| g.cell_index(&points[i * dim..(i + 1) * dim]))
            .collect();
        for &c in &cells {
            g.start[c + 1] += 1;
        }
        for c in 0..n_cells {
            g.start[c + 1] += g.start[c];
        }
        let mut fill: Vec<u32> = g.start[..n_cells].to_vec();
        for (i, &c) in cells.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g.coords = g
            .items
            .iter()
            .flat_map(|&i| {
                points[i as usize * dim..(i as usize + 1) * dim]
                    .iter()
                    .copied()
            })
            .collect();
        g
    }

    fn coord(&self, x: f64) -> usize {
        ((x * self.side as f64).floor().max(0.0) as usize).min(self.side - 1)
    }

    fn cell_index(&self, p: &[f64]) -> usize {
        p.iter()
            .rev()
            .fold(0, |acc, &x| acc * self.side + self.coord(x))
    }

    /// The `k` nearest vertices with id below `w` to vertex `w`, nearest first
    /// (ties by id), into `best` as (squared distance, id).
    fn nearest(&self, points: &[f64], w: usize, k: usize, best: &mut Vec<(f64, u32)>) {
        best.clear();
        let dim = self.dim;
        let k = k.min(w);
        if k == 0 {
            return;
        }
        let q = &points[w * dim..(w + 1) * dim];
        let c: Vec<usize> = q.iter().map(|&x| self.coord(x)).collect();
        let mut lo = vec![0usize; dim];
        let mut hi = vec![0usize; dim];
        let mut idx = vec![0usize; dim];
        for r in 0.. {
            for i in 0..dim {
                lo[i] = c[i].saturating_sub(r);
                hi[i] = (c[i] + r).min(self.side - 1);
            }
            idx.copy_from_slice(&lo);
            'cells: loop {
                let on_shell = (0..dim).any(|i| idx[i].abs_diff(c[i]) == r);
                if on_shell {
                    let cell = idx.iter().rev().fold(0, |acc, &x| acc * self.side + x);
                    for j in self.start[cell] as usize..self.start[cell + 1] as usize {
                        let v = self.items[j];
                        if v as usize >= w {
                            break;
                        }
                        let p = &self.coords[j * dim..(j + 1) * dim];
                        let d2: f64 = p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum();
                        if best.len() == k && (d2, v) >= best[k - 1] {
                            continue;
                        }
                        let pos = best.partition_point(|&e| e < (d2, v));
                        best.insert(pos, (d2, v));
                        best.truncate(k);
                    }
                }
                // Odometer over the cube of cells [lo, hi].
                let mut i = 0;
                loop {
                    if i == dim {
                        break 'cells;
                    }
                    if idx[i] < hi[i] {
                        idx[i] += 1;
                        break;
                    }
                    idx[i] = lo[i];
                    i += 1;
                }
            }
            // Any vertex not seen yet lies outside the cube of rings 0..=r.
            let mut bound = f64::INFINITY;
            for i in 0..dim {
                if c[i] > r {
                    bound = bound.min(q[i] - (c[i] - r) as f64 * self.cell);
                }
                if c[i] + r + 1 < self.side {
                    bound = bound.min((c[i] + r + 1) as f64 * self.cell - q[i]);
                }
            }
            if bound == f64::INFINITY || (best.len() == k && best[k - 1].0 <= bound * bound) {
                return;
            }
        }
    }
}

/// Edge list in creation order with deletions, plus what each mode needs to find a
/// link to split: the live edges (uniform choice) or adjacency with edge ids.
struct Builder {
    dim: usize,
    edges: Vec<(u32, u32)>,
    alive: Vec<bool>,
    live: Vec<u32>,
    adj: Vec<Vec<(u32, u32)>>,
    geometric: bool,
    /// Links of the vertex being placed (scratch).
    links: Vec<u32>,
}

impl Builder {
    /// The start: the complete graph on the first `dim` vertices.
    fn new(n: usize, dim: usize, geometric: bool) -> Result<Builder> {
        let n_edges = dim * n - dim * (dim + 1) / 2;
        let mut b = Builder {
            dim,
            edges: with_capacity(n_edges + n)?,
            alive: with_capacity(n_edges + n)?,
            live: Vec::new(),
            adj: if geometric {
                let mut adj = with_capacity(n)?;
                adj.resize_with(n, Vec::new);
                adj
            } else {
                Vec::new()
            },
            geometric,
            links: Vec::with_capacity(dim + 1),
        };
        for i in 0..dim as u32 {
            for j in i + 1..dim as u32 {
                b.link(i, j);
            }
        }
        Ok(b)
    }

    fn link(&mut self, a: u32, b: u32) {
        let id = self.edges.len() as u32;
        self.edges.push(edge_key(a, b));
        self.alive.push(true);
        if self.geometric {
            self.adj[a as usize].push((b, id));
            self.adj[b as usize].push((a, id));
        } else {
            self.live.push(id);
        }
    }

    fn edge_id(&self, a: u32, b: u32) -> Option<u32> {
        self.adj[a as usize].iter().find(|e| e.0 == b).map(|e| e.1)
    }

    fn unlink_geometric(&mut self, a: u32, b: u32, id: u32) {
        self.alive[id as usize] = false;
        self.adj[a as usize].retain(|e| e.1 != id);
        self.adj[b as usize].retain(|e| e.1 != id);
    }

    /// Geometric choices for vertex `w`: its `dim` nearest placed vertices, or for a
    /// split the first link among its nearest (`best` holds them) and the nearest
    /// others. Returns the split link.
    fn choose_geometric(&mut self, best: &[(f64, u32)], split: bool) -> Option<(u32, u32)> {
        let dim = self.dim;
        let found = if split { self.link_among(best) } else { None };
        match found {
            Some((x, y, id)) => {
                self.unlink_geometric(x, y, id);
                self.links.extend([x, y]);
                self.links.extend(
                    best.iter()
                        .map(|e| e.1)
                        .filter(|&z| z != x && z != y)
                        .take(dim - 1),
                );
                Some((x, y))
            }
            None => {
                self.links.extend(best.iter().take(dim).map(|e| e.1));
                None
            }
        }
    }

    /// The first link (x, y, id) between two of `best`, by the later one's rank.
    fn link_among(&self, best: &[(f64, u32)]) -> Option<(u32, u32, u32)> {
        for j in 1..best.len() {
            for i in 0..j {
                let (x, y) = (best[i].1, best[j].1);
                if let Some(id) = self.edge_id(x, y) {
                    return Some((x, y, id));
                }
            }
        }
        None
    }

    /// Well-conditioned choices for vertex `w` among its nearest placed vertices
    /// (`best`, nearest first): a vertex addition to the `dim` of them whose links from
    /// `w` are the best conditioned (largest smallest singular value of their difference
    /// vectors in units of `spacing`; halved unless they are linked to each other, so
    /// the new vehicle closes a triangle / tetrahedron), or, when `split` is drawn, the
    /// split of a link (x, y) that `w` lies along (the path x-w-y nearly straight, so it
    /// stands in for the removed bar) with the other links holding `w` across it, taken
    /// only if it scores at least `split_ratio(dim)` of the best addition. Returns the split link.
    fn choose_conditioned(
        &mut self,
        points: &[f64],
        w: u32,
        best: &[(f64, u32)],
        split: bool,
        spacing: f64,
    ) -> Option<(u32, u32)> {
        let dim = self.dim;
        let at = |v: u32| &points[v as usize * dim..(v as usize + 1) * dim];
        let pw = at(w);
        // Difference vectors w - v in units of the spacing.
        let diff: Vec<[f64; 3]> = best
            .iter()
            .map(|e| {
                let mut r = [0.0; 3];
                for (i, x) in at(e.1).iter().enumerate() {
                    r[i] = (pw[i] - x) / spacing;
                }
                r
            })
            .collect();
        let add = self.best_addition(&diff, best);
        let split_at = if split {
            self.best_split(points, &diff, best)
        } else {
            None
        };
        match split_at {
            Some((i, j, c, score)) if score >= split_ratio(dim) * add.1 => {
                let (x, y) = (best[i].1, best[j].1);
                let id = self.edge_id(x, y).expect("a linked pair");
                self.unlink_geometric(x, y, id);
                self.links.extend([x, y]);
                self.links.extend(c[..dim - 1].iter().map(|&z| best[z].1));
                Some((x, y))
            }
            _ => {
                self.links.extend(add.0[..dim].iter().map(|&z| best[z].1));
                None
            }
        }
    }

    /// The best-conditioned vertex addition among `best` (`diff`: their difference
    /// vectors from the new vertex): the `dim` indices and their score.
    fn best_addition(&self, diff: &[[f64; 3]], best: &[(f64, u32)]) -> ([usize; 3], f64) {
        let dim = self.dim;
        let linked = |a: usize, b: usize| self.edge_id(best[a].1, best[b].1).is_some();
        let mut add: ([usize; 3], f64) = ([0, 1, 2], -1.0);
        for_subsets(best.len(), dim, |c| {
            let mut score = smallest_singular(&c.iter().map(|&i| diff[i]).collect::<Vec<_>>(), dim);
            let closed = (0..dim).all(|a| (a + 1..dim).all(|b| linked(c[a], c[b])));
            if !closed {
                score *= 0.5;
            }
            if score > add.1 {
                add.0[..dim].copy_from_slice(c);
                add.1 = score;
            }
        });
        add
    }

    /// The best split among `best`: the linked pair (i, j) the new vertex lies along,
    /// the `dim - 1` others that hold it across, and the score.
    fn best_split(
        &self,
        points: &[f64],
        diff: &[[f64; 3]],
        best: &[(f64, u32)],
    ) -> Option<(usize, usize, [usize; 2], f64)> {
        let dim = self.dim;
        let at = |v: u32| &points[v as usize * dim..(v as usize + 1) * dim];
        let linked = |a: usize, b: usize| self.edge_id(best[a].1, best[b].1).is_some();
        let k = best.len();
        let mut split_at: Option<(usize, usize, [usize; 2], f64)> = None;
        for j in 1..k {
            for i in 0..j {
                if !linked(i, j) {
                    continue;
                }
                let (px, py) = (at(best[i].1), at(best[j].1));
                let mut u = [0.0; 3];
                for a in 0..dim {
                    u[a] = py[a] - px[a];
                }
                let u = unit(u);
                let (ux, uy) = (unit(diff[i]), unit(diff[j]));
                let straight = dot(ux, u).abs().min(dot(uy, u).abs());
                let others: Vec<usize> = (0..k).filter(|&z| z != i && z != j).collect();
                for_subsets(others.len(), dim - 1, |c| {
                    let c: Vec<usize> = c.iter().map(|&z| others[z]).collect();
                    let lateral = lateral_support(
                        &c.iter().map(|&z| unit(diff[z])).collect::<Vec<_>>(),
                        u,
                        dim,
                    );
                    let shortest = [i, j]
                        .iter()
                        .chain(c.iter())
                        .map(|&z| norm(diff[z]))
                        .fold(f64::INFINITY, f64::min);
                    let score = straight * lateral * shortest.min(1.0);
                    if split_at.is_none_or(|s| score > s.3) {
                        let mut cc = [0usize; 2];
                        cc[..c.len()].copy_from_slice(&c);
                        split_at = Some((i, j, cc, score));
                    }
                });
            }
        }
        split_at
    }

    /// Uniform choices for vertex `w`: a uniform live link to split, or `dim` uniform
    /// placed vertices. Returns the split link.
    fn choose_uniform(&mut self, rng: &mut ChaCha8Rng, w: u32, split: bool) -> Option<(u32, u32)> {
        if split {
            let pos = rng.random_range(0..self.live.len());
            let id = self.live.swap_remove(pos);
            self.alive[id as usize] = false;
            let (x, y) = self.edges[id as usize];
            self.links.extend([x, y]);
            distinct_below(rng, w, self.dim - 1, &[x, y], &mut self.links);
            Some((x, y))
        } else {
            distinct_below(rng, w, self.dim, &[], &mut self.links);
            None
        }
    }

    /// Links `w` to the chosen vertices and says which step that was.
    fn place(&mut self, w: u32, split: Option<(u32, u32)>) -> Step {
        let links = std::mem::take(&mut self.links);
        for &x in &links {
            self.link(w, x);
        }
        let step = match split {
            Some((x, y)) => Step::Split {
                vertex: w,
                link: edge_key(x, y),
                links: links.clone(),
            },
            None => Step::Add {
                vertex: w,
                links: links.clone(),
            },
        };
        self.links = links;
        self.links.clear();
        step
    }

    /// The links left, in creation order.
    fn live_edges(&self) -> Result<Vec<(u32, u32)>> {
        let mut out = with_capacity(self.edges.len())?;
        out.extend(
            self.edges
                .iter()
                .zip(&self.alive)
                .filter(|e| *e.1)
                .map(|e| *e.0),
        );
        Ok(out)
    }
}

/// `count` distinct vertices below `w`, none in `exclude` (rejection sampling: `w`
/// exceeds `count + exclude.len()` by construction, so it ends quickly).
fn distinct_below(rng: &mut ChaCha8Rng, w: u32, count: usize, exclude: &[u32], out: &mut Vec<u32>) {
    let first = out.len();
    while out.len() < first + count {
        let x = rng.random_range(0..w);
        if !exclude.contains(&x) && !out[first..].contains(&x) {
            out.push(x);
        }
    }
}

/// How good a drawn split must be, as a fraction of the best vertex addition's score,
/// to be taken (see `Builder::choose_conditioned`). Measured at 1,000 vehicles, seeds 1-3:
/// in 2D half is enough (relative margin 2.6e-4..4.3e-4, 20x the triangular lattice's);
/// in 3D splits at half the score left margins of 2e-11..4e-8 (FCC lattice 3.1e-6), so
/// there a split must match the best addition (2.0e-6..1.5e-4, 7% splits).
fn split_ratio(dim: usize) -> f64 {
    if dim == 2 {
        0.5
    } else {
        1.0
    }
}

/// Calls `f` on every increasing `r`-subset of `0..k` (r <= 3), in lexicographic order.
fn for_subsets(k: usize, r: usize, mut f: impl FnMut(&[usize])) {
    let mut c = [0usize; 3];
    match r {
        0 => f(&[]),
        1 => (0..k).for_each(|a| f(&[a])),
        2 => {
            for a in 0..k {
                for b in a + 1..k {
                    c[0] = a;
                    c[1] = b;
                    f(&c[..2]);
                }
            }
        }
        _ => {
            for a in 0..k {
                for b in a + 1..k {
                    for d in b + 1..k {
                        c[0] = a;
                        c[1] = b;
                        c[2] = d;
                        f(&c[..3]);
                    }
                }
            }
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = norm(a);
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        a
    }
}

/// Smallest singular value of the square `dim` x `dim` matrix with rows `rows` (2 or 3).
fn smallest_singular(rows: &[[f64; 3]], dim: usize) -> f64 {
    if dim == 2 {
        let (a, b, c, d) = (rows[0][0], rows[0][1], rows[1][0], rows[1][1]);
        let det = (a * d - b * c).abs();
        let s = a * a + b * b + c * c + d * d;
        let big = ((s + (s * s - 4.0 * det * det).max(0.0).sqrt()) / 2.0).sqrt();
        return if big > 0.0 { det / big } else { 0.0 };
    }
    // Smallest eigenvalue of the Gram matrix G = A^T A (symmetric 3 x 3, closed form).
    let mut g = [[0.0; 3]; 3];
    for (i, gi) in g.iter_mut().enumerate() {
        for (j, gij) in gi.iter_mut().enumerate() {
            *gij = rows.iter().map(|r| r[i] * r[j]).sum();
        }
    }
    let q = (g[0][0] + g[1][1] + g[2][2]) / 3.0;
    let off = g[0][1] * g[0][1] + g[0][2] * g[0][2] + g[1][2] * g[1][2];
    let p2 = (g[0][0] - q).powi(2) + (g[1][1] - q).powi(2) + (g[2][2] - q).powi(2) + 2.0 * off;
    if p2 <= 1e-30 * q * q {
        return q.max(0.0).sqrt();
    }
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (g[i][j] - if i == j { q } else { 0.0 }) / p;
    let det_b = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det_b / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let lam = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    lam.max(0.0).sqrt()
}

/// How well unit directions `c` (dim - 1 of them) hold a vehicle across the unit
/// direction `u`: the smallest singular value of their components orthogonal to `u`.
fn lateral_support(c: &[[f64; 3]], u: [f64; 3], dim: usize) -> f64 {
    if dim == 2 {
        return (c[0][0] * u[1] - c[0][1] * u[0]).abs();
    }
    // An orthonormal basis (e1, e2) of the plane orthogonal to u.
    let pick = if u[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let d = dot(pick, u);
    let e1 = unit([pick[0] - d * u[0], pick[1] - d * u[1], pick[2] - d * u[2]]);
    let e2 = [
        u[1] * e1[2] - u[2] * e1[1],
        u[2] * e1[0] - u[0] * e1[2],
        u[0] * e1[1] - u[1] * e1[0],
    ];
    let rows = [
        [dot(c[0], e1), dot(c[0], e2), 0.0],
        [dot(c[1], e1), dot(c[1], e2), 0.0],
    ];
    smallest_singular(&rows, 2)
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

/// A Henneberg sequence (Start first) that builds exactly the given 2D Laman graph on
/// the listed vertex slots (each below `n_slots`). Refuses graphs that are flexible
/// (`NotRigid`) or rigid with redundant links (`Invalid`).
///
/// Peels vertices of degree 2 (inverse vertex addition) or 3 (inverse split: the two
/// non-adjacent neighbours whose link is independent in the rest are linked; in a
/// Laman graph such a pair exists), down to the last link.
pub fn recover_sequence_2d(
    n_slots: usize,
    vertices: &[u32],
    edges: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Vec<Step>> {
    let n = vertices.len();
    if n < 2 {
        return Err(CoreError::Invalid(format!(
            "a Henneberg sequence needs at least 2 vehicles, got {n}"
        )));
    }
    let mut peel = Peeler::new(n_slots, vertices, edges, stop)?;
    peel.check_isostatic(edges.len())?;
    while peel.remaining > 2 {
        stop.check()?;
        let v = peel.next_vertex()?;
        peel.peel(v)?;
    }
    Ok(peel.finish())
}

/// The state of an inverse Henneberg peel: the graph left, its pebble game, and the
/// steps so far (last first).
struct Peeler<'a> {
    vertices: &'a [u32],
    graph: Graph,
    pg: PebbleGame,
    remaining: usize,
    /// Degree-2 vertices as a stack with lazy deletion (an entry counts only if the
    /// vertex is still present with degree 2); they cost no pebble moves, so they go
    /// first.
    low2: Vec<u32>,
    /// Where the last inverse split linked: a degree-3 vertex is taken nearest to it,
    /// where the pebble game left its free pebbles, so that its searches stay short.
    site: Vec<u32>,
    mark: Vec<u32>,
    round: u32,
    bfs: Vec<u32>,
    /// First listed vertex that may still be present.
    cursor: usize,
    rev: Vec<Step>,
}

impl<'a> Peeler<'a> {
    /// The graph of `edges` on the listed slots (others dead) with its pebble game.
    fn new(
        n_slots: usize,
        vertices: &'a [u32],
        edges: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Self> {
        let mut listed = filled(n_slots, false)?;
        for &v in vertices {
            match listed.get_mut(v as usize) {
                None => return Err(CoreError::NoSuchVertex(v)),
                Some(true) => {
                    return Err(CoreError::Invalid(format!(
                        "vertex slot {v} is listed twice"
                    )))
                }
                Some(seen) => *seen = true,
            }
        }
        let mut graph = Graph::new();
        let mut pg = PebbleGame::new();
        graph.add_vertices(n_slots)?;
        pg.add_vertices(n_slots)?;
        for s in 0..n_slots as u32 {
            if !listed[s as usize] {
                graph.remove_vertex(s)?;
                pg.remove_vertex(&graph, s, &[])?;
            }
        }
        for &(u, v) in edges {
            stop.check()?;
            graph.add_edge(u, v)?;
            pg.add_edge(&graph, u, v)?;
        }
        let low2 = vertices
            .iter()
            .copied()
            .filter(|&v| graph.degree(v) == 2)
            .collect();
        Ok(Peeler {
            vertices,
            graph,
            pg,
            remaining: vertices.len(),
            low2,
            site: Vec::new(),
            mark: filled(n_slots, 0)?,
            round: 0,
            bfs: Vec::new(),
            cursor: 0,
            rev: Vec::with_capacity(vertices.len()),
        })
    }

    /// Rigid with exactly 2n - 3 links.
    fn check_isostatic(&self, n_edges: usize) -> Result<()> {
        let full = 2 * self.vertices.len() - 3;
        let rank = self.pg.rank();
        if rank < full {
            return Err(CoreError::NotRigid(format!(
                "{rank} independent links of the {full} needed: {} degrees of freedom beyond rigid motions",
                full - rank
            )));
        }
        if n_edges > full {
            return Err(CoreError::Invalid(format!(
                "the formation is rigid but not isostatic: {} redundant links (a Henneberg \
                 sequence builds exactly 2n - 3 = {full})",
                n_edges - full
            )));
        }
        Ok(())
    }

    /// The next vertex to peel: a degree-2 one if any, else the degree-3 one nearest
    /// to the last split.
    fn next_vertex(&mut self) -> Result<u32> {
        while let Some(v) = self.low2.pop() {
            if self.graph.is_alive(v) && self.graph.degree(v) == 2 {
                return Ok(v);
            }
        }
        self.nearest_degree_3()
    }

    /// Breadth first from the last split site (or the first present vertex) to a
    /// vertex of degree 3.
    fn nearest_degree_3(&mut self) -> Result<u32> {
        self.round += 1;
        let round = self.round;
        self.bfs.clear();
        for &x in &self.site {
            if self.graph.is_alive(x) && self.mark[x as usize] != round {
                self.mark[x as usize] = round;
                self.bfs.push(x);
            }
        }
        if self.bfs.is_empty() {
            while !self.graph.is_alive(self.vertices[self.cursor]) {
                self.cursor += 1;
            }
            let first = self.vertices[self.cursor];
            self.mark[first as usize] = round;
            self.bfs.push(first);
        }
        let mut head = 0;
        while head < self.bfs.len() && self.graph.degree(self.bfs[head]) != 3 {
            let x = self.bfs[head];
            head += 1;
            for &y in self.graph.neighbors(x) {
                if self.mark[y as usize] != round {
                    self.mark[y as usize] = round;
                    self.bfs.push(y);
                }
            }
        }
        self.bfs.get(head).copied().ok_or_else(|| {
            CoreError::Invalid("no vertex of degree 2 or 3 left: not a Laman graph".into())
        })
    }

    /// Removes `v` and records the inverse step (for degree 3, the independent link
    /// between two of its neighbours is added).
    fn peel(&mut self, v: u32) -> Result<()> {
        let nbrs = self.graph.remove_vertex(v)?;
        self.pg.remove_vertex(&self.graph, v, &nbrs)?;
        self.remaining -= 1;
        for &w in &nbrs {
            if self.graph.degree(w) == 2 {
                self.low2.push(w);
            }
        }
        if nbrs.len() == 2 {
            let mut links = nbrs;
            links.sort_unstable();
            self.rev.push(Step::Add { vertex: v, links });
            return Ok(());
        }
        let (x, y, z) = (nbrs[0], nbrs[1], nbrs[2]);
        let triples: Vec<(u32, u32, u32)> = [(x, y, z), (x, z, y), (y, z, x)]
            .into_iter()
            .filter(|&(a, b, _)| !self.graph.has_edge(a, b))
            .collect();
        let pairs: Vec<(u32, u32)> = triples.iter().map(|&(a, b, _)| (a, b)).collect();
        let Some(i) = self.pg.first_independent(&self.graph, &pairs)? else {
            return Err(CoreError::Invalid(format!(
                "vertex {v} of degree 3 has no independent pair: not a Laman graph"
            )));
        };
        let (a, b, c) = triples[i];
        self.graph.add_edge(a, b)?;
        self.pg.add_edge(&self.graph, a, b)?;
        self.site.clear();
        self.site.extend([a, b]);
        let (a, b) = edge_key(a, b);
        self.rev.push(Step::Split {
            vertex: v,
            link: (a, b),
            links: vec![a, b, c],
        });
        Ok(())
    }

    /// The steps in building order, from the Start on the last link.
    fn finish(mut self) -> Vec<Step> {
        let mut last: Vec<u32> = self
            .vertices
            .iter()
            .copied()
            .filter(|&v| self.graph.is_alive(v))
            .collect();
        last.sort_unstable();
        self.rev.push(Step::Start { vertices: last });
        self.rev.reverse();
        self.rev
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut e: Vec<(u32, u32)>) -> Vec<(u32, u32)> {
        e.sort_unstable();
        e
    }

    #[test]
    fn edge_counts_and_determinism() {
        for dim in [2usize, 3] {
            for geometric in [false, true] {
                for &p in &[0.0, 0.3, 1.0] {
                    for n in [dim, dim + 1, dim + 2, 50] {
                        let b =
                            random_henneberg(n, dim, p, geometric, 5, &Interrupt::never()).unwrap();
                        assert_eq!(b.edges.len(), dim * n - dim * (dim + 1) / 2);
                        assert_eq!(b.points.len(), n * dim);
                        assert!(b.points.iter().all(|&x| (0.0..1.0).contains(&x)));
                        assert_eq!(b.steps.len(), n - dim + 1);
                        assert_eq!(replay(dim, &b.steps).unwrap(), sorted(b.edges.clone()));
                        let again =
                            random_henneberg(n, dim, p, geometric, 5, &Interrupt::never()).unwrap();
                        assert_eq!(again, b);
                    }
                }
            }
        }
    }

    #[test]
    fn splits_happen_and_geometric_order_is_by_distance_from_centre() {
        let b = random_henneberg(400, 2, 0.5, true, 9, &Interrupt::never()).unwrap();
        let splits = b
            .steps
            .iter()
            .filter(|s| matches!(s, Step::Split { .. }))
            .count();
        assert!(splits > 100, "{splits} splits");
        let r: Vec<f64> = b
            .points
            .chunks(2)
            .map(|p| (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2))
            .collect();
        assert!(r.windows(2).all(|w| w[0] <= w[1]));
        let u = random_henneberg(400, 3, 0.5, false, 9, &Interrupt::never()).unwrap();
        assert!(
            u.steps
                .iter()
                .filter(|s| matches!(s, Step::Split { .. }))
                .count()
                > 100
        );
    }

    #[test]
    fn geometric_links_are_to_nearest_vehicles() {
        let b = random_henneberg(300, 2, 0.0, true, 2, &Interrupt::never()).unwrap();
        let d2 = |i: u32, j: u32| {
            let (p, q) = (&b.points[2 * i as usize..], &b.points[2 * j as usize..]);
            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)
        };
        for s in &b.steps[1..] {
            let Step::Add { vertex, links } = s else {
                panic!("unexpected split")
            };
            let mut all: Vec<u32> = (0..*vertex).collect();
            all.sort_by(|&x, &y| d2(*vertex, x).total_cmp(&d2(*vertex, y)));
            assert_eq!(links, &all[..2].to_vec());
        }
    }

    #[test]
    fn built_2d_graphs_are_laman() {
        for geometric in [false, true] {
            let b = random_henneberg(3000, 2, 0.3, geometric, 4, &Interrupt::never()).unwrap();
            let mut pg = PebbleGame::new();
            let mut g = Graph::new();
            pg.add_vertices(3000).unwrap();
            g.add_vertices(3000).unwrap();
            for &(u, v) in &b.edges {
                g.add_edge(u, v).unwrap();
                assert!(pg.add_edge(&g, u, v).unwrap());
            }
            assert_eq!(pg.rank(), 2 * 3000 - 3);
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(matches!(
            random_henneberg(5, 1, 0.3, true, 0, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            random_henneberg(2, 3, 0.3, true, 0, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            random_henneberg(5, 2, 1.5, true, 0, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            random_henneberg(5, 2, -0.1, false, 0, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            random_henneberg(5, 2, f64::NAN, false, 0, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
    }

    #[test]
    fn recovery_replays_to_the_same_edges() {
        for (seed, geometric, p) in [
            (1, false, 0.0),
            (2, false, 0.5),
            (3, true, 0.3),
            (4, true, 1.0),
            (5, false, 1.0),
        ] {
            for n in [2usize, 3, 4, 10, 200, 2000] {
                let b = random_henneberg(n, 2, p, geometric, seed, &Interrupt::never()).unwrap();
                let vs: Vec<u32> = (0..n as u32).collect();
                let steps = recover_sequence_2d(n, &vs, &b.edges, &Interrupt::never()).unwrap();
                assert!(matches!(steps[0], Step::Start { .. }));
                assert_eq!(steps.len(), n - 1);
                assert_eq!(
                    replay(2, &steps).unwrap(),
                    sorted(b.edges.clone()),
                    "n {n} seed {seed}"
                );
            }
        }
    }

    #[test]
    fn conditioned_choices_replay_to_the_same_edges() {
        // Whatever it chooses, a conditioned construction is a Henneberg sequence.
        for (dim, seed, p) in [(2, 1, 0.3), (2, 2, 1.0), (3, 3, 0.3), (3, 4, 0.0)] {
            let b =
                random_henneberg_with(300, dim, p, Choice::Conditioned, seed, &Interrupt::never())
                    .unwrap();
            assert_eq!(b.edges.len(), dim * 300 - dim * (dim + 1) / 2);
            assert_eq!(
                replay(dim, &b.steps).unwrap(),
                sorted(b.edges.clone()),
                "dim {dim} seed {seed}"
            );
        }
    }

    #[test]
    fn recovery_on_sparse_slots_and_known_graphs() {
        // K_{3,3} (all degrees 3: only inverse splits) on slots 10..16 among 20.
        let vs: Vec<u32> = (10..16).collect();
        let e: Vec<(u32, u32)> = (10..13)
            .flat_map(|a| (13..16).map(move |b| (a, b)))
            .collect();
        let steps = recover_sequence_2d(20, &vs, &e, &Interrupt::never()).unwrap();
        assert!(steps.iter().any(|s| matches!(s, Step::Split { .. })));
        assert_eq!(replay(2, &steps).unwrap(), sorted(e));
        // A triangular prism: 6 vertices, 9 links, Laman.
        let prism = vec![
            (0, 1),
            (1, 2),
            (0, 2),
            (3, 4),
            (4, 5),
            (3, 5),
            (0, 3),
            (1, 4),
            (2, 5),
        ];
        let steps =
            recover_sequence_2d(6, &(0..6).collect::<Vec<_>>(), &prism, &Interrupt::never())
                .unwrap();
        assert_eq!(replay(2, &steps).unwrap(), sorted(prism));
    }

    #[test]
    fn recovery_refuses_non_laman() {
        let vs: Vec<u32> = (0..5).collect();
        // Bowtie: flexible.
        let bowtie = [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (2, 4)];
        assert!(matches!(
            recover_sequence_2d(5, &vs, &bowtie, &Interrupt::never()),
            Err(CoreError::NotRigid(_))
        ));
        // K4 plus a degree-2 vertex: rigid with a redundant link.
        let over = [
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 2),
            (1, 3),
            (2, 3),
            (3, 4),
            (2, 4),
        ];
        assert!(matches!(
            recover_sequence_2d(5, &vs, &over, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        // 2n - 3 links but a redundant K4 and a flexible part.
        let mixed = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (3, 4)];
        assert!(matches!(
            recover_sequence_2d(5, &vs, &mixed, &Interrupt::never()),
            Err(CoreError::NotRigid(_))
        ));
        assert_eq!(
            recover_sequence_2d(5, &vs, &[(0, 9)], &Interrupt::never()),
            Err(CoreError::NoSuchVertex(9))
        );
        assert_eq!(
            recover_sequence_2d(5, &vs, &[(0, 1), (1, 0)], &Interrupt::never()),
            Err(CoreError::DuplicateEdge(1, 0))
        );
        assert_eq!(
            recover_sequence_2d(5, &vs, &[(0, 0)], &Interrupt::never()),
            Err(CoreError::SelfLoop(0))
        );
        assert!(matches!(
            recover_sequence_2d(5, &[1], &[], &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            recover_sequence_2d(5, &[1, 1], &[], &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            recover_sequence_2d(5, &[1, 7], &[], &Interrupt::never()),
            Err(CoreError::NoSuchVertex(7))
        );
    }

    #[test]
    fn replay_refuses_invalid_steps() {
        let start = Step::Start {
            vertices: vec![0, 1],
        };
        let add = |v: u32, l: Vec<u32>| Step::Add {
            vertex: v,
            links: l,
        };
        assert!(replay(2, &[]).is_err());
        assert_eq!(
            replay(1, std::slice::from_ref(&start)),
            Err(CoreError::BadDimension(1))
        );
        assert_eq!(
            replay(2, std::slice::from_ref(&start)).unwrap(),
            vec![(0, 1)]
        );
        for bad in [
            vec![add(2, vec![0, 1])],
            vec![start.clone(), start.clone()],
            vec![Step::Start {
                vertices: vec![0, 0],
            }],
            vec![start.clone(), add(1, vec![0, 1])],
            vec![start.clone(), add(2, vec![0])],
            vec![start.clone(), add(2, vec![0, 0])],
            vec![start.clone(), add(2, vec![0, 5])],
            vec![
                start.clone(),
                add(2, vec![0, 1]),
                add(3, vec![0, 1]),
                Step::Split {
                    vertex: 4,
                    link: (0, 2),
                    links: vec![0, 1, 3],
                },
            ],
            vec![
                start.clone(),
                add(2, vec![0, 1]),
                add(3, vec![1, 2]),
                Step::Split {
                    vertex: 4,
                    link: (0, 3),
                    links: vec![0, 3, 1],
                },
            ],
        ] {
            assert!(
                matches!(replay(2, &bad), Err(CoreError::InvalidStep(_))),
                "{bad:?}"
            );
        }
        let ok = vec![
            start,
            add(2, vec![0, 1]),
            Step::Split {
                vertex: 3,
                link: (1, 2),
                links: vec![1, 2, 0],
            },
        ];
        assert_eq!(
            replay(2, &ok).unwrap(),
            vec![(0, 1), (0, 2), (0, 3), (1, 3), (2, 3)]
        );
    }
}
