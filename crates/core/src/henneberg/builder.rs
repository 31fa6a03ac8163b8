//! The construction of a random Henneberg formation, one vehicle at a time: the links
//! so far and the uniform, nearest and well-conditioned choices of a new vehicle's links.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::geometry::{dot, lateral_support, norm, smallest_singular, unit};
use super::Step;
use crate::error::Result;
use crate::graph::edge_key;
use crate::memory::with_capacity;

/// Edge list in creation order with deletions, plus what each mode needs to find a
/// link to split: the live edges (uniform choice) or adjacency with edge ids.
pub(super) struct Builder {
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
    pub(super) fn new(n: usize, dim: usize, geometric: bool) -> Result<Builder> {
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
    pub(super) fn choose_geometric(
        &mut self,
        best: &[(f64, u32)],
        split: bool,
    ) -> Option<(u32, u32)> {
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
    pub(super) fn choose_conditioned(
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
    pub(super) fn choose_uniform(
        &mut self,
        rng: &mut ChaCha8Rng,
        w: u32,
        split: bool,
    ) -> Option<(u32, u32)> {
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
    pub(super) fn place(&mut self, w: u32, split: Option<(u32, u32)>) -> Step {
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
    pub(super) fn live_edges(&self) -> Result<Vec<(u32, u32)>> {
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
