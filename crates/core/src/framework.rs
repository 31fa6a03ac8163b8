//! A formation's graph together with its rigidity state: the incremental pebble game in
//! 2D, random generic coordinates over F_p (with a cached exact rank) in every dimension.
//! Both are brought up to date when a question needs them: a bulk load only records its
//! edges in the graph, and the pebble game takes them on the first call that reads or
//! changes it ([`Framework::settle`]), as the rank in higher dimensions is computed on
//! the first call that asks for it.

use std::collections::HashSet;

use crate::bordered::Bordered;
use crate::closing::{greedy, IndependenceOracle};
use crate::error::{CoreError, Result};
use crate::field::extend_random_coords;
use crate::generic::{redundant_edges, rigidity_rank, trivial_motions};
use crate::graph::{edge_key, Graph, RemovedVertex};
use crate::interrupt::Interrupt;
use crate::memory::{check_slots, reserve, with_capacity};
use crate::motions::MotionOracle;
use crate::order::{edge_order_by_rank, hilbert_vertex_rank};
use crate::pebble::{Adjacency, PebbleGame};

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

    /// Loses `v` and closes ranks with the cheapest independent `candidates` (sorted by
    /// cost by the caller). The formation must be rigid. If the candidates cannot make up
    /// the deficiency, or the work is interrupted, nothing changes: `missing` says how
    /// many links were lacking (an interruption is an error).
    pub fn lose(
        &mut self,
        v: u32,
        candidates: &[(u32, u32)],
        oracle: Oracle,
        stop: &Interrupt,
    ) -> Result<Loss> {
        self.check_candidates(v, candidates)?;
        self.require_rigid(stop)?;
        if self.pebble.is_some() && oracle == Oracle::Auto {
            self.lose_with_pebbles(v, candidates, stop)
        } else {
            self.lose_with_motions(v, candidates, stop)
        }
    }

    fn check_candidates(&self, v: u32, candidates: &[(u32, u32)]) -> Result<()> {
        self.graph.check_vertex(v)?;
        let nbrs = self.graph.neighbors(v);
        for &(a, b) in candidates {
            let former = |x: u32| x != v && nbrs.contains(&x);
            if a == b || !former(a) || !former(b) || self.graph.has_edge(a, b) {
                return Err(CoreError::Invalid(format!(
                    "candidate ({a}, {b}) is not a pair of unlinked former neighbours of {v}"
                )));
            }
        }
        Ok(())
    }

    fn require_rigid(&mut self, stop: &Interrupt) -> Result<()> {
        let rank = self.rank(stop)?;
        if rank != self.rigid_rank() {
            return Err(CoreError::NotRigid(format!(
                "{} degree(s) of freedom before the loss",
                self.rigid_rank() - rank
            )));
        }
        Ok(())
    }

    /// The motion oracle judges the candidates before anything changes; the loss is
    /// applied only if they make up the deficiency.
    fn lose_with_motions(
        &mut self,
        v: u32,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Loss> {
        match self.lose_with_kept_system(v, candidates, stop) {
            Ok(Some(loss)) => return Ok(loss),
            Ok(None) => {}
            Err(CoreError::Interrupted) => return Err(CoreError::Interrupted),
            // The kept system is only a faster way to the same motions: on any other
            // trouble it is dropped and the loss is judged from a fresh elimination.
            Err(_) => self.kept.0 = None,
        }
        let neighbors = self.graph.neighbors(v).to_vec();
        let mut mo = MotionOracle::for_loss(
            self.dim,
            &self.coords,
            &self.graph.vertices(),
            &self.graph.edges(),
            v,
            stop,
        )?;
        self.judge_and_lose(v, neighbors, &mut mo, candidates, stop)
    }

    /// The motion oracle of an isostatic formation in dimension 3 and up, from the kept
    /// system (built on the first such loss and updated by each one after); `None`
    /// when it does not apply (2D, over-braced, tiny, or the lost vertex holds a pinned
    /// column of a fresh system). Nothing changes before the motions are known, so an
    /// error leaves the framework as it was.
    fn lose_with_kept_system(
        &mut self,
        v: u32,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Option<Loss>> {
        let (dim, n) = (self.dim, self.graph.n_vertices());
        if self.pebble.is_some() || n <= dim + 1 || self.graph.n_edges() != self.rigid_rank() {
            self.kept.0 = None;
            return Ok(None);
        }
        let neighbors = self.graph.neighbors(v).to_vec();
        let mut kept = match self.kept.0.take() {
            Some(k) if k.can_lose(v, neighbors.len()) => k,
            _ => match self.build_kept_system(stop)? {
                Some(k) if k.can_lose(v, neighbors.len()) => k,
                _ => return Ok(None),
            },
        };
        let mut solved = kept.motions(v, &neighbors, &self.coords, stop)?;
        let lost = solved.freed.clone();
        let kept_rank = self.graph.n_edges() - neighbors.len();
        // The oracle takes the motions; `apply` needs only the rest of the solves.
        let motions = std::mem::take(&mut solved.motions);
        let mut mo = MotionOracle::from_motions(
            dim,
            &self.coords,
            &neighbors,
            v,
            kept_rank,
            lost,
            motions,
            n,
        )?;
        let loss = self.judge_and_lose(v, neighbors, &mut mo, candidates, stop)?;
        // A failed update only costs the next loss a fresh system.
        if loss.missing > 0
            || kept
                .apply(v, &loss.neighbors, solved, &loss.added, &self.coords)
                .is_ok()
        {
            self.kept.0 = Some(kept);
        }
        Ok(Some(loss))
    }

    /// The greedy over `candidates` judged by `mo`; if they make up its deficiency, `v`
    /// (with former `neighbors`) is lost and they are added; nothing changes when some
    /// are missing.
    fn judge_and_lose(
        &mut self,
        v: u32,
        neighbors: Vec<u32>,
        mo: &mut MotionOracle,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Loss> {
        let deficiency = mo.deficiency();
        let mut added = greedy(mo, candidates, deficiency, stop)?;
        let missing = deficiency - added.len();
        if missing == 0 {
            self.remove_vertex(v)?;
            for &(a, b) in &added {
                self.add_edge(a, b)?;
            }
            if self.pebble.is_none() {
                self.rank = Some(self.rigid_rank());
            }
        } else {
            added.clear();
        }
        Ok(Loss {
            neighbors,
            added,
            deficiency,
            missing,
        })
    }

    fn build_kept_system(&self, stop: &Interrupt) -> Result<Option<Box<Bordered>>> {
        let edges = self.graph.edges();
        let built = Bordered::build(self.dim, &self.coords, &edges, stop)?;
        Ok(built.map(Box::new))
    }

    /// The pebble game judges candidates by inserting them after the loss; a refused
    /// or interrupted repair is undone exactly.
    fn lose_with_pebbles(
        &mut self,
        v: u32,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Loss> {
        let removed = self.graph.remove_vertex_undoable(v)?;
        let pg = self
            .pebble
            .as_mut()
            .ok_or_else(|| CoreError::Invalid("no pebble game".into()))?;
        pg.remove_vertex(&self.graph, v, &removed.neighbors)?;
        let rank = pg.rank();
        let deficiency = self.rigid_rank() - rank;
        let mut oracle = PebbleOracle {
            fw: self,
            added: Vec::new(),
        };
        let outcome = greedy(&mut oracle, candidates, deficiency, stop);
        let added = oracle.added;
        match outcome {
            Ok(_) if added.len() == deficiency => Ok(Loss {
                neighbors: removed.neighbors,
                added,
                deficiency,
                missing: 0,
            }),
            Ok(_) => {
                let (neighbors, missing) = (removed.neighbors.clone(), deficiency - added.len());
                self.undo_loss(removed, &added)?;
                Ok(Loss {
                    neighbors,
                    added: Vec::new(),
                    deficiency,
                    missing,
                })
            }
            Err(e) => {
                self.undo_loss(removed, &added)?;
                Err(e)
            }
        }
    }

    /// Takes back the links a repair added (latest first) and restores the lost vertex
    /// with its links where they were.
    fn undo_loss(&mut self, removed: RemovedVertex, added: &[(u32, u32)]) -> Result<()> {
        for &(a, b) in added.iter().rev() {
            self.undo_add_edge(a, b)?;
        }
        let (v, nbrs) = (removed.vertex, removed.neighbors.clone());
        self.graph.restore_vertex(removed)?;
        if let Some(pg) = self.pebble.as_mut() {
            pg.restore_vertex(v)?;
            for &w in &nbrs {
                pg.add_edge(&self.graph, v, w)?;
            }
        }
        Ok(())
    }
}

/// The pebble game on slots, through a numbering of its own: renumbered along a
/// Hilbert curve before a bulk load, graph neighbours sit close in memory (the searches
/// are cache-bound: 4.4 s -> 2.9 s at 10^6 vehicles). The edges are the framework's
/// graph, read through [`InGame`].
#[derive(Clone, Debug, Default)]
struct Pebbles {
    game: PebbleGame,
    to_game: Vec<u32>,
    to_slot: Vec<u32>,
}

/// The framework's graph in the pebble game's numbering.
struct InGame<'a> {
    graph: &'a Graph,
    to_game: &'a [u32],
    to_slot: &'a [u32],
}

impl Adjacency for InGame<'_> {
    fn degree(&self, v: u32) -> usize {
        self.to_slot
            .get(v as usize)
            .map_or(0, |&s| self.graph.degree(s))
    }
    fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        let slot = self.to_slot.get(v as usize).copied().unwrap_or(u32::MAX);
        self.graph
            .neighbors(slot)
            .iter()
            .map(|&w| self.to_game[w as usize])
    }
}

impl Pebbles {
    fn reserve_vertices(&mut self, count: usize) -> Result<()> {
        self.game.reserve_vertices(count)?;
        reserve(&mut self.to_game, count)?;
        reserve(&mut self.to_slot, count)
    }

    fn add_vertices(&mut self, count: usize) -> Result<()> {
        let first = self.game.add_vertices(count)?;
        self.to_game.extend(first..first + count as u32);
        let next = self.to_slot.len() as u32;
        self.to_slot.extend(next..next + count as u32);
        Ok(())
    }

    /// New numbering `rank[slot]`; only while the game has no edges (its vertices are
    /// then interchangeable).
    fn renumber(&mut self, rank: Vec<u32>) {
        debug_assert_eq!(self.game.n_edges(), 0);
        for (slot, &r) in rank.iter().enumerate() {
            self.to_slot[r as usize] = slot as u32;
        }
        self.to_game = rank;
    }

    fn g(&self, v: u32) -> Result<u32> {
        self.to_game
            .get(v as usize)
            .copied()
            .ok_or(CoreError::NoSuchVertex(v))
    }

    fn s(&self, v: u32) -> u32 {
        self.to_slot[v as usize]
    }

    /// The game and the graph in its numbering, borrowed together.
    fn split<'a>(&'a mut self, graph: &'a Graph) -> (&'a mut PebbleGame, InGame<'a>) {
        let Pebbles {
            game,
            to_game,
            to_slot,
        } = self;
        (
            game,
            InGame {
                graph,
                to_game,
                to_slot,
            },
        )
    }

    fn add_edge(&mut self, graph: &Graph, u: u32, v: u32) -> Result<bool> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.add_edge(&view, a, b)
    }

    fn undo_add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        self.game.undo_add_edge(a, b)
    }

    fn remove_edge(&mut self, graph: &Graph, u: u32, v: u32) -> Result<()> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.remove_edge(&view, a, b)
    }

    fn remove_vertex(&mut self, graph: &Graph, v: u32, nbrs: &[u32]) -> Result<()> {
        let a = self.g(v)?;
        let nbrs: Vec<u32> = nbrs.iter().map(|&w| self.g(w)).collect::<Result<_>>()?;
        let (game, view) = self.split(graph);
        game.remove_vertex(&view, a, &nbrs)
    }

    fn restore_vertex(&mut self, v: u32) -> Result<()> {
        let a = self.g(v)?;
        self.game.restore_vertex(a)
    }

    fn is_independent(&mut self, graph: &Graph, u: u32, v: u32) -> Result<bool> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.is_independent(&view, a, b)
    }

    fn rank(&self) -> usize {
        self.game.rank()
    }

    fn rigid_components(&mut self, graph: &Graph, stop: &Interrupt) -> Result<Vec<Vec<u32>>> {
        let (game, view) = self.split(graph);
        let found = game.rigid_components(&view, stop)?;
        let mut comps: Vec<Vec<u32>> = found
            .into_iter()
            .map(|c| {
                let mut c: Vec<u32> = c.into_iter().map(|v| self.s(v)).collect();
                c.sort_unstable();
                c
            })
            .collect();
        comps.sort_unstable_by_key(|c| c.first().copied());
        Ok(comps)
    }

    fn redundant_edges(&mut self, stop: &Interrupt) -> Result<Vec<(u32, u32)>> {
        let found = self.game.redundant_edges(stop)?;
        let mut e: Vec<(u32, u32)> = found
            .into_iter()
            .map(|(a, b)| edge_key(self.s(a), self.s(b)))
            .collect();
        e.sort_unstable();
        Ok(e)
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

/// The pebble game as closing-ranks oracle: a candidate is accepted by inserting it
/// (recorded in `added`, so that a refused repair can be undone).
struct PebbleOracle<'a> {
    fw: &'a mut Framework,
    added: Vec<(u32, u32)>,
}

impl IndependenceOracle for PebbleOracle<'_> {
    fn try_add(&mut self, a: u32, b: u32) -> Result<bool> {
        let fw = &mut *self.fw;
        let pg = fw
            .pebble
            .as_mut()
            .ok_or_else(|| CoreError::Invalid("the pebble game exists in 2D only".into()))?;
        if !pg.is_independent(&fw.graph, a, b)? {
            return Ok(false);
        }
        fw.add_edge(a, b)?;
        self.added.push((a, b));
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::henneberg::random_henneberg;
    use std::cell::Cell;

    /// A rigid Henneberg framework (uniform choices), with the positions it was built at.
    fn henneberg(dim: usize, n: usize, seed: u64) -> (Framework, Vec<f64>) {
        let built = random_henneberg(n, dim, 0.4, true, seed, &Interrupt::never()).unwrap();
        let mut fw = Framework::new(dim, seed).unwrap();
        fw.add_vertices(n).unwrap();
        fw.add_edges(&built.edges, Some(&built.points), &Interrupt::never())
            .unwrap();
        (fw, built.points)
    }

    fn never() -> Interrupt<'static> {
        Interrupt::never()
    }

    /// Everything observable: adjacency of every slot in order, counts, coordinates,
    /// rank, and the answers of the rigidity queries.
    #[derive(Debug, PartialEq)]
    struct Snapshot {
        adj: Vec<Vec<u32>>,
        alive: Vec<bool>,
        n_edges: usize,
        coords: Vec<u64>,
        rank: usize,
        redundant: Vec<(u32, u32)>,
    }

    fn snapshot(fw: &mut Framework) -> Snapshot {
        let g = fw.graph();
        Snapshot {
            adj: (0..g.n_slots() as u32)
                .map(|v| g.neighbors(v).to_vec())
                .collect(),
            alive: (0..g.n_slots() as u32).map(|v| g.is_alive(v)).collect(),
            n_edges: g.n_edges(),
            coords: fw.coords().to_vec(),
            rank: fw.rank(&never()).unwrap(),
            redundant: fw.redundant_edges(&never()).unwrap(),
        }
    }

    /// An interruption asked for at once (the first look at the poll function).
    fn asked_at_once() -> impl Fn() -> bool {
        || true
    }

    #[test]
    fn losses_keep_the_framework_rigid_and_both_oracles_agree() {
        for dim in [2, 3] {
            let (mut fw, _) = henneberg(dim, 60, 3);
            let mut other = fw.clone();
            for v in [5u32, 17, 30, 31, 44] {
                let cand = fw.candidate_pairs(v).unwrap();
                let a = fw.lose(v, &cand, Oracle::Auto, &never()).unwrap();
                let b = other.lose(v, &cand, Oracle::Motions, &never()).unwrap();
                assert_eq!(a, b, "dim {dim}, vertex {v}");
                assert_eq!(a.missing, 0);
                assert_eq!(fw.dof(&never()).unwrap(), 0);
                assert!(!fw.graph().is_alive(v));
            }
            assert_eq!(fw.graph().edges(), other.graph().edges());
        }
    }

    #[test]
    fn a_refused_repair_leaves_the_framework_exactly_as_it_was() {
        for dim in [2, 3] {
            for oracle in [Oracle::Auto, Oracle::Motions] {
                let (mut fw, _) = henneberg(dim, 40, 5);
                let busy: Vec<u32> = (0..40)
                    .filter(|&v| fw.graph().degree(v) >= dim + 2)
                    .take(3)
                    .collect();
                assert_eq!(busy.len(), 3);
                for v in busy {
                    let before = snapshot(&mut fw);
                    let cand = fw.candidate_pairs(v).unwrap();
                    // Too few candidates: the first one only.
                    let loss = fw.lose(v, &cand[..1], oracle, &never()).unwrap();
                    assert!(loss.missing > 0 && loss.added.is_empty(), "{loss:?}");
                    assert_eq!(snapshot(&mut fw), before, "dim {dim} {oracle:?} vertex {v}");
                    // And it still works afterwards, with the same answers as a fresh copy.
                    let mut fresh = fw.clone();
                    let a = fw.lose(v, &cand, oracle, &never()).unwrap();
                    let b = fresh.lose(v, &cand, Oracle::Motions, &never()).unwrap();
                    assert_eq!(a, b);
                }
            }
        }
    }

    #[test]
    fn an_interrupted_repair_is_rolled_back() {
        for dim in [2, 3] {
            let (mut fw, _) = henneberg(dim, 200, 8);
            let v = (0..200).find(|&v| fw.graph().degree(v) >= dim + 3).unwrap();
            let cand = fw.candidate_pairs(v).unwrap();
            let before = snapshot(&mut fw);
            // Asked at every unit of work, stop at the second: inside the greedy, after
            // the first candidate.
            let asked = Cell::new(0);
            let poll = || {
                asked.set(asked.get() + 1);
                asked.get() >= 2
            };
            let stop = Interrupt::every(1, &poll);
            let mut copy = fw.clone();
            // 3D: the elimination polls too; a budget of one poll lets it finish.
            let outcome = copy.lose(v, &cand, Oracle::Auto, &stop);
            assert_eq!(outcome, Err(CoreError::Interrupted), "dim {dim}");
            assert_eq!(snapshot(&mut copy), before, "dim {dim}");
            assert_eq!(
                copy.lose(v, &cand, Oracle::Auto, &never()),
                fw.lose(v, &cand, Oracle::Auto, &never())
            );
        }
    }

    #[test]
    fn bulk_links_are_all_or_nothing() {
        let built = random_henneberg(500, 2, 0.3, true, 2, &Interrupt::never()).unwrap();
        let mut fw = Framework::new(2, 1).unwrap();
        fw.add_vertices(500).unwrap();
        let mut bad = built.edges.clone();
        let (a, b) = bad[7];
        bad.insert(100, (b, a));
        bad.push(bad[3]);
        for points in [None, Some(&built.points[..])] {
            let mut copy = fw.clone();
            assert_eq!(
                copy.add_edges(&bad, points, &never()),
                Err(CoreError::DuplicateEdge(b, a))
            );
            assert_eq!(copy.graph().n_edges(), 0);
            assert_eq!(copy.rank(&never()).unwrap(), 0);
        }
        // Interrupted part-way: taken back.
        let asked = Cell::new(0);
        let poll = || {
            asked.set(asked.get() + 1);
            asked.get() > 1
        };
        let stop = Interrupt::new(&poll);
        let t = std::time::Instant::now();
        let mut outcome = Ok(());
        while outcome.is_ok() && t.elapsed().as_secs() < 10 {
            let mut copy = fw.clone();
            outcome = copy.add_edges(&built.edges, Some(&built.points), &stop);
            if outcome.is_err() {
                assert_eq!(copy.graph().n_edges(), 0);
                assert_eq!(copy.rank(&never()).unwrap(), 0);
                assert!((0..500).all(|v| copy.graph().degree(v) == 0));
            }
        }
        assert_eq!(outcome, Err(CoreError::Interrupted));
        fw.add_edges(&built.edges, Some(&built.points), &never())
            .unwrap();
        assert_eq!(fw.dof(&never()).unwrap(), 0);
        // 3D likewise.
        let built = random_henneberg(300, 3, 0.3, true, 2, &Interrupt::never()).unwrap();
        let mut fw = Framework::new(3, 1).unwrap();
        fw.add_vertices(300).unwrap();
        let poll = asked_at_once();
        assert_eq!(
            fw.add_edges(&built.edges, None, &Interrupt::new(&poll)),
            Err(CoreError::Interrupted)
        );
        assert_eq!(fw.graph().n_edges(), 0);
        assert_eq!(fw.rank(&never()).unwrap(), 0);
    }

    /// A 2D bulk load leaves the pebble game to the first call that needs it; however
    /// that call comes (a query, an interrupted query resumed, a change to the graph),
    /// the state is that of the game taking the load at once, in the same order.
    #[test]
    fn a_bulk_load_is_pebbled_on_the_first_call_that_needs_it() {
        let built = random_henneberg(400, 2, 0.3, true, 9, &Interrupt::never()).unwrap();
        let mut extra = built.edges.clone();
        extra.extend([(0, 399), (5, 200), (17, 333), (100, 101)]);
        extra.retain({
            let mut seen = HashSet::new();
            move |&(u, v)| seen.insert(edge_key(u, v))
        });
        for (edges, points) in [
            (&built.edges, Some(&built.points[..])),
            (&extra, Some(&built.points[..])),
            (&extra, None),
        ] {
            let load = || {
                let mut fw = Framework::new(2, 3).unwrap();
                fw.add_vertices(400).unwrap();
                fw.add_edges(edges, points, &never()).unwrap();
                fw
            };
            let mut at_once = load();
            at_once.settle(&never()).unwrap();
            let expected = snapshot(&mut at_once);
            let fw = load();
            assert!(!fw.is_settled());
            assert_eq!(fw.graph().n_edges(), edges.len());
            // Interrupted again and again: each call takes some edges, none is lost.
            let mut resumed = fw.clone();
            let asked = Cell::new(0u32);
            let poll = || {
                asked.set(asked.get() + 1);
                asked.get().is_multiple_of(3)
            };
            let mut interruptions = 0;
            while resumed.rank(&Interrupt::every(1, &poll)) == Err(CoreError::Interrupted) {
                interruptions += 1;
            }
            assert!(interruptions > 10, "{interruptions}");
            assert!(resumed.is_settled());
            assert_eq!(snapshot(&mut resumed), expected);
            // A change first: the load is taken before it, then the change.
            let mut changed = fw.clone();
            changed.add_vertices(1).unwrap();
            changed.add_edge(400, 7).unwrap();
            changed.remove_edge(edges[10].0, edges[10].1).unwrap();
            let mut reference = at_once.clone();
            reference.add_vertices(1).unwrap();
            reference.add_edge(400, 7).unwrap();
            reference.remove_edge(edges[10].0, edges[10].1).unwrap();
            assert_eq!(snapshot(&mut changed), snapshot(&mut reference));
            // A loss judged on the pending load equals the one on the settled copy.
            let mut lost = fw.clone();
            let cand = lost.candidate_pairs(50).unwrap();
            let mut reference = at_once.clone();
            assert_eq!(
                lost.lose(50, &cand, Oracle::Auto, &never()),
                reference.lose(50, &cand, Oracle::Auto, &never())
            );
            assert_eq!(snapshot(&mut lost), snapshot(&mut reference));
        }
    }

    #[test]
    fn interrupted_rank_and_queries_report_it() {
        let (mut fw, _) = henneberg(3, 400, 4);
        let poll = asked_at_once();
        let stop = Interrupt::new(&poll);
        assert_eq!(fw.rank(&stop), Err(CoreError::Interrupted));
        assert_eq!(fw.dof(&never()), Ok(0));
    }

    #[test]
    fn bad_input_is_an_error_and_changes_nothing() {
        assert_eq!(Framework::new(1, 0).err(), Some(CoreError::BadDimension(1)));
        let (mut fw, _) = henneberg(2, 12, 1);
        let before = snapshot(&mut fw);
        assert!(matches!(
            fw.add_vertices(usize::MAX),
            Err(CoreError::TooLarge(_))
        ));
        let mut big = Framework::new(1 << 40, 0).unwrap();
        assert!(matches!(
            big.add_vertices(1 << 30),
            Err(CoreError::TooLarge(_))
        ));
        assert_eq!(big.graph().n_slots(), 0);
        let cand = fw.candidate_pairs(4).unwrap();
        assert!(matches!(
            fw.lose(4, &[(4, cand[0].0)], Oracle::Auto, &never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            fw.lose(4, &[(99, 98)], Oracle::Auto, &never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            fw.lose(99, &[], Oracle::Auto, &never()),
            Err(CoreError::NoSuchVertex(99))
        );
        assert_eq!(fw.add_edge(0, 0), Err(CoreError::SelfLoop(0)));
        assert_eq!(fw.add_edge(0, 99), Err(CoreError::NoSuchVertex(99)));
        assert_eq!(
            fw.is_independent(0, 99, &never()),
            Err(CoreError::NoSuchVertex(99))
        );
        assert_eq!(snapshot(&mut fw), before);
        // A flexible formation refuses to close ranks.
        let (a, b) = fw.graph().edges()[0];
        fw.remove_edge(a, b).unwrap();
        assert!(matches!(
            fw.lose(4, &cand, Oracle::Auto, &never()),
            Err(CoreError::NotRigid(_))
        ));
        assert_eq!(fw.dof(&never()).unwrap(), 1);
        assert!(fw.is_independent(a, b, &never()).unwrap());
    }

    #[test]
    fn components_and_redundancy_in_slot_numbering() {
        // Two triangles sharing vertex 2 (a bowtie), loaded with positions (renumbered).
        let mut fw = Framework::new(2, 0).unwrap();
        fw.add_vertices(5).unwrap();
        let pts = [0.0, 0.0, 1.0, 0.0, 0.5, 1.0, 0.0, 2.0, 1.0, 2.0];
        let e = [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (2, 4)];
        fw.add_edges(&e, Some(&pts), &never()).unwrap();
        assert_eq!(
            fw.rigid_components(&never()).unwrap(),
            vec![vec![0, 1, 2], vec![2, 3, 4]]
        );
        assert!(fw.redundant_edges(&never()).unwrap().is_empty());
        fw.add_edge(1, 3).unwrap();
        fw.add_edge(0, 4).unwrap();
        assert_eq!(
            fw.rigid_components(&never()).unwrap(),
            vec![vec![0, 1, 2, 3, 4]]
        );
        assert_eq!(fw.redundant_edges(&never()).unwrap().len(), 8);
        let mut nbrs = fw.remove_vertex(2).unwrap();
        nbrs.sort_unstable();
        assert_eq!(nbrs, vec![0, 1, 3, 4]);
        assert_eq!(fw.dof(&never()).unwrap(), 1);
        let mut three = Framework::new(3, 0).unwrap();
        three.add_vertices(3).unwrap();
        assert!(three.rigid_components(&never()).is_err());
    }
}
