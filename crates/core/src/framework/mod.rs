//! A formation's graph together with its rigidity state: the incremental pebble game in
//! 2D, random generic coordinates over F_p (with a cached exact rank) in every dimension.
//! Both are brought up to date when a question needs them: a bulk load only records its
//! edges in the graph, and the pebble game takes them on the first call that reads or
//! changes it ([`Framework::settle`]), as the rank in higher dimensions is computed on
//! the first call that asks for it.

use std::collections::HashSet;

use crate::bordered::Bordered;
use crate::error::{CoreError, Result};
use crate::field::extend_random_coords;
use crate::generic::{redundant_edges, rigidity_rank, trivial_motions};
use crate::graph::{edge_key, Graph};
use crate::interrupt::Interrupt;
use crate::memory::{check_slots, reserve, with_capacity};
use crate::order::{edge_order_by_rank, hilbert_vertex_rank};
use pebbles::Pebbles;

/// Which independence test closing ranks uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Oracle {
    /// Pebble game in 2D, motion vectors otherwise.
    Auto,
    /// The exact motion-vector oracle (any dimension).
    Motions,
}

/// The outcome of losing one vertex.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loss {
    pub neighbors: Vec<u32>,
    pub added: Vec<(u32, u32)>,
    /// How many links the repair needed.
    pub deficiency: usize,
    /// How many of those could not be found among the candidates; when nonzero the
    /// loss was refused and the framework is exactly as before (same slot, same links
    /// in the same order, same coordinates).
    pub missing: usize,
}

#[derive(Clone, Debug)]
pub struct Framework {
    dim: usize,
    graph: Graph,
    pebble: Option<Pebbles>,
    /// A bulk load's edges, in the graph but not yet in the pebble game.
    pending: Option<Box<Pending>>,
    coords: Vec<u64>,
    seed: u64,
    rank: Option<usize>,
    kept: Kept,
}

/// The edges of a 2D bulk load that the pebble game has not taken yet (they are in the
/// graph), in the order it takes them. Reading a formation then costs no pebble search:
/// the game was most of a load of 10^6 vehicles.
#[derive(Clone, Debug)]
struct Pending {
    edges: Vec<(u32, u32)>,
    /// How many of them the game has taken.
    next: usize,
}

/// The pinned rigidity system kept between losses ([`Bordered`]) while nothing else
/// changes the formation. A copy of the framework starts without one: it is rebuilt on
/// the copy's next loss rather than duplicated (it can hold tens of megabytes).
#[derive(Default)]
struct Kept(Option<Box<Bordered>>);

impl Clone for Kept {
    fn clone(&self) -> Self {
        Kept(None)
    }
}

impl std::fmt::Debug for Kept {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            Some(b) => write!(f, "Kept(border {} of {})", b.border_size(), b.capacity()),
            None => write!(f, "Kept(none)"),
        }
    }
}

impl Framework {
    pub fn new(dim: usize, seed: u64) -> Result<Self> {
        if dim < 2 {
            return Err(CoreError::BadDimension(dim));
        }
        Ok(Self {
            dim,
            graph: Graph::new(),
            pebble: (dim == 2).then(Pebbles::default),
            pending: None,
            coords: Vec::new(),
            seed,
            rank: Some(0),
            kept: Kept::default(),
        })
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Random generic coordinates, `dim` per slot.
    pub fn coords(&self) -> &[u64] {
        &self.coords
    }

    /// Adds `count` vertices; returns the slot of the first. All memory is reserved
    /// first, so an impossible size is an error and changes nothing.
    pub fn add_vertices(&mut self, count: usize) -> Result<u32> {
        let first = self.graph.n_slots();
        check_slots(first, count)?;
        self.settle(&Interrupt::never())?;
        self.kept.0 = None;
        let n_coords = count.checked_mul(self.dim).ok_or_else(|| {
            CoreError::TooLarge(format!("{count} vehicles in dimension {}", self.dim))
        })?;
        reserve(&mut self.coords, n_coords)?;
        self.graph.reserve_vertices(count)?;
        if let Some(pg) = self.pebble.as_mut() {
            pg.reserve_vertices(count)?;
            pg.add_vertices(count)?;
        }
        self.graph.add_vertices(count)?;
        // Each batch draws from its own stream so coordinates do not depend on batching.
        let seed = self.seed ^ (first as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        extend_random_coords(&mut self.coords, n_coords, seed);
        Ok(first as u32)
    }

    pub fn add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        self.settle(&Interrupt::never())?;
        self.graph.add_edge(u, v)?;
        self.kept.0 = None;
        match self.pebble.as_mut() {
            Some(pg) => {
                pg.add_edge(&self.graph, u, v)?;
            }
            None => self.rank = None,
        }
        Ok(())
    }

    /// Undoes the latest `add_edge(u, v)` (nothing else changed since): the framework
    /// is exactly as before it.
    fn undo_add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        self.graph.undo_add_edge(u, v)?;
        self.kept.0 = None;
        match self.pebble.as_mut() {
            Some(pg) => pg.undo_add_edge(u, v),
            None => {
                self.rank = None;
                Ok(())
            }
        }
    }

    /// Adds all edges or none: every pair is validated against the graph first; a pair
    /// given twice, or an interruption, takes back those added. `points` (2D, `dim` per
    /// slot), when given, set the order the graph and the pebble game take them in (see
    /// `order`); in 2D the game takes them on the first call that needs it
    /// ([`settle`](Self::settle)).
    pub fn add_edges(
        &mut self,
        edges: &[(u32, u32)],
        points: Option<&[f64]>,
        stop: &Interrupt,
    ) -> Result<()> {
        for &(u, v) in edges {
            self.graph.check_new_edge(u, v)?;
        }
        if edges.is_empty() {
            return Ok(());
        }
        self.settle(stop)?;
        let (order, along_curve) = self.insertion_order(edges, points);
        let mut ordered = with_capacity(edges.len())?;
        ordered.extend(order.into_iter().map(|i| edges[i]));
        // Along the curve a repeated pair comes right after its copy, so into an empty
        // graph the pairs are known new without searching the adjacency lists (a quarter
        // of a bulk load at 10^6 vertices).
        let known_new = along_curve && self.graph.n_edges() == 0 && !repeats_a_neighbour(&ordered);
        for (done, &(u, v)) in ordered.iter().enumerate() {
            // Otherwise a repeated pair is found by the graph when its second copy comes.
            let step = stop.check().and_then(|_| {
                if known_new {
                    self.graph.push_new_edge(u, v);
                    Ok(())
                } else {
                    self.graph.add_edge(u, v)
                }
            });
            if let Err(e) = step {
                for &(u, v) in ordered[..done].iter().rev() {
                    self.graph.undo_add_edge(u, v)?;
                }
                return Err(match e {
                    CoreError::DuplicateEdge(..) => first_repeated(edges).unwrap_or(e),
                    e => e,
                });
            }
        }
        self.kept.0 = None;
        match self.pebble {
            Some(_) => {
                self.pending = Some(Box::new(Pending {
                    edges: ordered,
                    next: 0,
                }))
            }
            None => self.rank = None,
        }
        Ok(())
    }

    /// The order a bulk load feeds edges in, and whether it is along the curve: along a
    /// Hilbert curve through the points (renumbering a fresh pebble game along it too),
    /// shuffled without points, as given in higher dimensions.
    fn insertion_order(
        &mut self,
        edges: &[(u32, u32)],
        points: Option<&[f64]>,
    ) -> (Vec<usize>, bool) {
        let fresh = self.graph.n_edges() == 0 && self.graph.n_vertices() == self.graph.n_slots();
        match (self.pebble.as_mut(), points) {
            (Some(pg), Some(p)) if p.len() == self.dim * self.graph.n_slots() => {
                let rank = hilbert_vertex_rank(p);
                let order = edge_order_by_rank(&rank, edges);
                if fresh {
                    pg.renumber(rank);
                }
                (order, true)
            }
            (Some(_), _) => (shuffled_order(edges.len(), self.seed), false),
            (None, _) => ((0..edges.len()).collect(), false),
        }
    }

    /// Whether the rigidity state holds every edge of the graph (no bulk load waits for
    /// the pebble game).
    pub fn is_settled(&self) -> bool {
        self.pending.is_none()
    }

    /// Brings the pebble game up to the graph: it takes the edges of a bulk load in
    /// their order. Every call that reads or changes the game does this first; an
    /// interruption keeps the edges taken, and the next call goes on from there.
    pub fn settle(&mut self, stop: &Interrupt) -> Result<()> {
        let (Some(pending), Some(pg)) = (self.pending.as_deref_mut(), self.pebble.as_mut()) else {
            return Ok(());
        };
        while let Some(&(u, v)) = pending.edges.get(pending.next) {
            stop.check()?;
            pg.add_edge(&self.graph, u, v)?;
            pending.next += 1;
        }
        self.pending = None;
        Ok(())
    }

    pub fn remove_edge(&mut self, u: u32, v: u32) -> Result<()> {
        self.settle(&Interrupt::never())?;
        self.graph.remove_edge(u, v)?;
        self.kept.0 = None;
        match self.pebble.as_mut() {
            Some(pg) => pg.remove_edge(&self.graph, u, v)?,
            None => self.rank = None,
        }
        Ok(())
    }

    /// Removes a vertex and its links (no repair); returns its former neighbours.
    pub fn remove_vertex(&mut self, v: u32) -> Result<Vec<u32>> {
        self.settle(&Interrupt::never())?;
        let nbrs = self.graph.remove_vertex(v)?;
        self.kept.0 = None;
        match self.pebble.as_mut() {
            Some(pg) => pg.remove_vertex(&self.graph, v, &nbrs)?,
            None => self.rank = None,
        }
        Ok(nbrs)
    }

    /// Generic rank of the rigidity matrix.
    pub fn rank(&mut self, stop: &Interrupt) -> Result<usize> {
        self.settle(stop)?;
        if let Some(pg) = self.pebble.as_ref() {
            return Ok(pg.rank());
        }
        if let Some(r) = self.rank {
            return Ok(r);
        }
        let r = rigidity_rank(self.dim, &self.coords, &self.graph.edges(), stop)?.rank;
        self.rank = Some(r);
        Ok(r)
    }

    /// The rank a rigid formation on the live vertices has.
    pub fn rigid_rank(&self) -> usize {
        let n = self.graph.n_vertices();
        self.dim * n - trivial_motions(self.dim, n)
    }

    /// Degrees of freedom beyond the trivial motions.
    pub fn dof(&mut self, stop: &Interrupt) -> Result<usize> {
        Ok(self.rigid_rank() - self.rank(stop)?)
    }

    /// Probability bound of a wrong "flexible" verdict (0 for the pebble game).
    pub fn error_bound(&self) -> f64 {
        if self.pebble.is_some() {
            0.0
        } else {
            (self.dim * self.graph.n_vertices()) as f64 / crate::field::P as f64
        }
    }

    /// Would the non-link (u, v) raise the rank?
    pub fn is_independent(&mut self, u: u32, v: u32, stop: &Interrupt) -> Result<bool> {
        self.graph.check_new_edge(u, v)?;
        self.settle(stop)?;
        if let Some(pg) = self.pebble.as_mut() {
            return pg.is_independent(&self.graph, u, v);
        }
        let r = self.rank(stop)?;
        let mut edges = self.graph.edges();
        edges.push((u, v));
        Ok(rigidity_rank(self.dim, &self.coords, &edges, stop)?.rank > r)
    }

    pub fn rigid_components(&mut self, stop: &Interrupt) -> Result<Vec<Vec<u32>>> {
        self.settle(stop)?;
        match self.pebble.as_mut() {
            Some(pg) => pg.rigid_components(&self.graph, stop),
            None => Err(CoreError::Invalid(
                "rigid components are computed in 2D only".into(),
            )),
        }
    }

    /// Links lying in some rigidity circuit.
    pub fn redundant_edges(&mut self, stop: &Interrupt) -> Result<Vec<(u32, u32)>> {
        self.settle(stop)?;
        if let Some(pg) = self.pebble.as_mut() {
            return pg.redundant_edges(stop);
        }
        if self.rank(stop)? == self.graph.n_edges() {
            return Ok(Vec::new());
        }
        let edges = self.graph.edges();
        let flags = redundant_edges(self.dim, &self.coords, &edges, stop)?;
        Ok(edges
            .into_iter()
            .zip(flags)
            .filter(|(_, r)| *r)
            .map(|(e, _)| e)
            .collect())
    }

    /// Non-adjacent pairs of neighbours of `v`: the candidate links of closing ranks, as
    /// (a, b) with a < b in ascending order (callers rely on it for their tie order).
    pub fn candidate_pairs(&self, v: u32) -> Result<Vec<(u32, u32)>> {
        self.graph.check_vertex(v)?;
        let mut nbrs = self.graph.neighbors(v).to_vec();
        nbrs.sort_unstable();
        let mut out = Vec::new();
        for (i, &a) in nbrs.iter().enumerate() {
            for &b in &nbrs[i + 1..] {
                if !self.graph.has_edge(a, b) {
                    out.push((a, b));
                }
            }
        }
        Ok(out)
    }

    /// [`candidate_pairs`](Self::candidate_pairs) of `v` with their lengths at
    /// `positions` (`dim` per slot), shortest first (a stable sort: ties stay in the
    /// order of the pairs). A length is the square root of the sum of the squared
    /// coordinate differences in coordinate order, as NumPy computes it for two or three
    /// coordinates, so the order is the one the Python layer would sort.
    pub fn candidates_by_length(
        &self,
        v: u32,
        positions: &[f64],
    ) -> Result<Vec<((u32, u32), f64)>> {
        let pairs = self.candidate_pairs(v)?;
        let d = self.dim;
        let at = |x: u32, c: usize| positions.get(x as usize * d + c).copied();
        let mut rows = Vec::with_capacity(pairs.len());
        for &(a, b) in &pairs {
            let mut sum = 0.0;
            for c in 0..d {
                let (pa, pb) = at(a, c).zip(at(b, c)).ok_or_else(|| {
                    CoreError::Invalid(format!("no position for slot {}", a.max(b)))
                })?;
                let diff = pa - pb;
                sum += diff * diff;
            }
            rows.push(((a, b), sum.sqrt()));
        }
        rows.sort_by(|x, y| x.1.total_cmp(&y.1));
        Ok(rows)
    }
}

/// The first pair (in input order) that repeats an earlier one, as an error.
fn first_repeated(edges: &[(u32, u32)]) -> Option<CoreError> {
    let mut seen = HashSet::new();
    edges
        .iter()
        .find(|&&(u, v)| !seen.insert(edge_key(u, v)))
        .map(|&(u, v)| CoreError::DuplicateEdge(u, v))
}

/// Whether some pair equals the one before it (either way round).
fn repeats_a_neighbour(edges: &[(u32, u32)]) -> bool {
    edges
        .windows(2)
        .any(|w| edge_key(w[0].0, w[0].1) == edge_key(w[1].0, w[1].1))
}

/// A deterministic random permutation of the edge indices.
fn shuffled_order(n: usize, seed: u64) -> Vec<usize> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    order
}

mod local;
mod loss;
mod pebbles;

#[cfg(test)]
mod tests;
