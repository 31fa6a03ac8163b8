//! Incremental (2,3) pebble game (Jacobs–Hendrickson) for generic rigidity in the plane.
//!
//! Every live vertex holds two pebbles. Each independent edge is directed and covered
//! by one pebble of its tail, so `out-degree + free pebbles = 2` at every live vertex.
//! An edge is independent exactly when four pebbles can be gathered on its endpoints.
//! Edges that are not independent are kept in a redundant list so that removing an
//! independent edge can promote one of them and keep the rank of the whole edge set.
//!
//! The game keeps only the pebble directions: the undirected graph it plays on (all
//! edges, independent and redundant) is the caller's, read through [`Adjacency`]
//! (a [`Graph`] is one). The caller validates edges against its graph; the game checks
//! only that endpoints are live. Vertices are `u32` slots: a removed vertex leaves a
//! dead slot and the other slots never move. The pebbles, their directions and the
//! search live in `crate::pebbling`, shared with the greedy of [`crate::operations`].

use std::collections::HashMap;

use crate::error::{CoreError, Result};
use crate::graph::{edge_key, Graph};
use crate::interrupt::Interrupt;
pub use crate::pebbling::Adjacency;
use crate::pebbling::{Marks, Pebbling, Visit, NONE};

impl Adjacency for Graph {
    fn degree(&self, v: u32) -> usize {
        Graph::degree(self, v)
    }
    fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        Graph::neighbors(self, v).iter().copied()
    }
}

#[derive(Clone, Debug, Default)]
pub struct PebbleGame {
    /// Pebbles, directions and the search (`crate::pebbling`).
    pebbles: Pebbling,
    n_alive: usize,
    n_independent: usize,
    total_free: usize,
    redundant: Vec<(u32, u32)>,
    redundant_pos: HashMap<(u32, u32), usize>,
}

impl PebbleGame {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `count` isolated vertices with two pebbles each; returns the slot of the first.
    pub fn add_vertices(&mut self, count: usize) -> Result<u32> {
        let first = self.pebbles.n_slots();
        self.pebbles.add_slots(count)?;
        self.n_alive += count;
        self.total_free += 2 * count;
        Ok(first as u32)
    }

    /// Reserves room for `count` more vertices (so that adding them cannot fail).
    pub fn reserve_vertices(&mut self, count: usize) -> Result<()> {
        self.pebbles.reserve_slots(count)
    }

    fn check_vertex(&self, v: u32) -> Result<()> {
        if self.pebbles.is_alive(v) {
            Ok(())
        } else {
            Err(CoreError::NoSuchVertex(v))
        }
    }

    fn check_pair(&self, u: u32, v: u32) -> Result<()> {
        self.check_vertex(u)?;
        self.check_vertex(v)?;
        if u == v {
            return Err(CoreError::SelfLoop(u));
        }
        Ok(())
    }

    /// A non-edge (u, v) at a vertex of degree at most 1 lies in no circuit once added,
    /// so it needs no search (this keeps Henneberg vertex additions constant time).
    fn obviously_independent(g: &impl Adjacency, u: u32, v: u32) -> bool {
        g.degree(u) <= 1 || g.degree(v) <= 1
    }

    /// Which of the `pairs` (distinct live unlinked vertices) would be independent
    /// first found: searches all of them with a budget that grows fourfold per round,
    /// so a pair that is independent near its ends is found without paying for the
    /// dependent ones, whose failing searches sweep a whole rigid region. Returns the
    /// index of an independent pair, or `None` if every pair is dependent.
    pub fn first_independent(
        &mut self,
        g: &impl Adjacency,
        pairs: &[(u32, u32)],
    ) -> Result<Option<usize>> {
        for &(a, b) in pairs {
            self.check_pair(a, b)?;
        }
        let mut open: Vec<usize> = (0..pairs.len()).collect();
        let mut limit = 64usize;
        while !open.is_empty() {
            let mut i = 0;
            while i < open.len() {
                let (a, b) = pairs[open[i]];
                let verdict = if Self::obviously_independent(g, a, b) {
                    Some(true)
                } else {
                    let mut budget = limit;
                    self.pebbles.gather_limited(a, b, 4, &mut budget)
                };
                match verdict {
                    Some(true) => return Ok(Some(open[i])),
                    Some(false) => {
                        open.swap_remove(i);
                    }
                    None => i += 1,
                }
            }
            limit = limit.saturating_mul(4);
        }
        Ok(None)
    }

    /// Covers the independent edge (u, v) with a free pebble of one endpoint: four
    /// pebbles were gathered on {u, v} just before, or one end had degree at most 1.
    fn insert_independent(&mut self, u: u32, v: u32) {
        // Prefer the endpoint with more pebbles so the other keeps its own.
        let (t, h) = if self.pebbles.free(u) >= self.pebbles.free(v) {
            (u, v)
        } else {
            (v, u)
        };
        self.pebbles.cover(t, h);
        self.total_free -= 1;
        self.n_independent += 1;
    }

    /// Drops the directed edge between u and v if there is one; true if it was there.
    fn remove_independent(&mut self, u: u32, v: u32) -> bool {
        if self.pebbles.uncover(u, v) || self.pebbles.uncover(v, u) {
            self.total_free += 1;
            self.n_independent -= 1;
            true
        } else {
            false
        }
    }

    fn push_redundant(&mut self, u: u32, v: u32) {
        let k = edge_key(u, v);
        self.redundant_pos.insert(k, self.redundant.len());
        self.redundant.push(k);
    }

    fn remove_redundant_at(&mut self, i: usize) {
        let k = self.redundant.swap_remove(i);
        self.redundant_pos.remove(&k);
        if i < self.redundant.len() {
            self.redundant_pos.insert(self.redundant[i], i);
        }
    }

    fn remove_redundant(&mut self, u: u32, v: u32) -> bool {
        match self.redundant_pos.get(&edge_key(u, v)) {
            Some(&i) => {
                self.remove_redundant_at(i);
                true
            }
            None => false,
        }
    }

    /// Drops the edge (u, v), redundant or independent, without promoting anything;
    /// false if the game has no such edge.
    fn drop_edge(&mut self, u: u32, v: u32) -> bool {
        self.remove_redundant(u, v) || self.remove_independent(u, v)
    }

    /// Promotes the redundant edges that have become independent, in list order. After
    /// one independent edge is removed the rank drops by at most one, so
    /// `stop_after_one` is exact then.
    ///
    /// The first edge that stays dependent has its rigid component grown (as in
    /// [`rigid_components`](Self::rigid_components)); later edges with both ends in a
    /// component found are dependent without a search (the component spans a rigid
    /// graph, and promotions only add edges, so it stays rigid). An over-braced
    /// formation then costs about one sweep per rigid component, not one per redundant
    /// edge (a sweep of the whole formation each, 230 ms for a loss at n = 1,000).
    fn promote(&mut self, g: &impl Adjacency, stop_after_one: bool) {
        let mut found: Option<(Marks, Membership)> = None;
        let mut rounds = 0u32;
        let mut i = 0;
        while i < self.redundant.len() {
            let (a, b) = self.redundant[i];
            if found.as_ref().is_some_and(|(_, m)| m.share_one(a, b)) {
                i += 1;
            } else if self.pebbles.gather(a, b, 4) {
                self.remove_redundant_at(i);
                self.insert_independent(a, b);
                if stop_after_one {
                    return;
                }
            } else {
                if found.is_none() {
                    // The labels only save searches: without memory for them, every
                    // redundant edge is tested.
                    let n = self.pebbles.n_slots();
                    found = Marks::new(n).ok().map(|m| (m, Membership::new(n)));
                }
                if let Some((marks, member)) = found.as_mut() {
                    rounds += 1;
                    let members = self.pebbles.grow_component(g, a, b, rounds, marks);
                    member.record(&members, rounds - 1);
                }
                i += 1;
            }
        }
    }

    /// Removes `v` with its edges to `nbrs` (its former neighbours), as
    /// [`remove_edge`](Self::remove_edge) would, then `v` itself. `g` is the graph
    /// without `v` (besides at least the game's remaining edges).
    pub fn remove_vertex(&mut self, g: &impl Adjacency, v: u32, nbrs: &[u32]) -> Result<()> {
        self.check_vertex(v)?;
        let mut lost_independent = false;
        for &w in nbrs {
            if !self.remove_redundant(v, w) {
                lost_independent |= self.remove_independent(v, w);
            }
        }
        self.total_free -= self.pebbles.kill(v) as usize;
        self.n_alive -= 1;
        // Independent edges minus the star of v, extended greedily by the remaining
        // redundant edges, is a basis of what is left: one pass promotes them all.
        if lost_independent {
            self.promote(g, false);
        }
        Ok(())
    }

    /// Brings back a vertex removed by [`remove_vertex`](Self::remove_vertex), with two
    /// free pebbles and no edges (add them back with [`add_edge`](Self::add_edge)).
    pub fn restore_vertex(&mut self, v: u32) -> Result<()> {
        if !self.pebbles.revive(v) {
            return Err(CoreError::Invalid(format!("slot {v} cannot be restored")));
        }
        self.n_alive += 1;
        self.total_free += 2;
        Ok(())
    }

    /// Records the new edge (u, v), which `g` must already hold (besides at least the
    /// game's edges); `Ok(true)` if it is independent (raises the rank), `Ok(false)` if
    /// it is redundant. The caller checks that it is new.
    pub fn add_edge(&mut self, g: &impl Adjacency, u: u32, v: u32) -> Result<bool> {
        self.check_pair(u, v)?;
        // `g` holds (u, v): a degree of at most 2 there is at most 1 before it.
        let independent = g.degree(u) <= 2 || g.degree(v) <= 2 || self.pebbles.gather(u, v, 4);
        if independent {
            self.insert_independent(u, v);
        } else {
            self.push_redundant(u, v);
        }
        Ok(independent)
    }

    /// Records the new edge (u, v), which the caller knows to be independent, covered
    /// by a free pebble found inside `region` (sorted vertices) when one is in reach
    /// there, else as [`add_edge`](Self::add_edge) would; `Ok(true)` if independent.
    ///
    /// A tight set T (|E(T)| = 2|T| - 3) spends at most three pebbles on edges leaving
    /// it, so once a vertex of T is removed, a free pebble of T - v is in reach from
    /// the ends of any independent edge inside T - v without leaving it: a closed set
    /// R without one would count |E(R)| = 2|R| - 3 or more with the edge.
    pub fn insert_within(&mut self, u: u32, v: u32, region: &[u32]) -> Result<bool> {
        self.check_pair(u, v)?;
        let independent =
            self.pebbles.pebble_within(u, v, region).is_some() || self.pebbles.gather(u, v, 4);
        if independent {
            self.insert_independent(u, v);
        } else {
            self.push_redundant(u, v);
        }
        Ok(independent)
    }

    /// Undoes the latest `add_edge(u, v)` (nothing removed since): no redundant edge
    /// can become independent, so none is promoted.
    pub fn undo_add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        self.check_pair(u, v)?;
        if self.drop_edge(u, v) {
            Ok(())
        } else {
            Err(CoreError::NoSuchEdge(u, v))
        }
    }

    /// Removes the edge; if it was independent, a redundant edge that has become
    /// independent (if any) is promoted, so the rank is that of the remaining edges.
    /// `g` is the graph without the edge (besides at least the game's other edges).
    pub fn remove_edge(&mut self, g: &impl Adjacency, u: u32, v: u32) -> Result<()> {
        self.check_vertex(u)?;
        self.check_vertex(v)?;
        if self.remove_redundant(u, v) {
            return Ok(());
        }
        if u == v || !self.remove_independent(u, v) {
            return Err(CoreError::NoSuchEdge(u, v));
        }
        self.promote(g, true);
        Ok(())
    }

    /// For distinct live `u`, `v` that `g` does not link: would the edge raise the
    /// rank? May reorient pebbles; never changes the edge set.
    pub fn is_independent(&mut self, g: &impl Adjacency, u: u32, v: u32) -> Result<bool> {
        self.check_pair(u, v)?;
        Ok(Self::obviously_independent(g, u, v) || self.pebbles.gather(u, v, 4))
    }

    /// Number of independent edges (the rank of the rigidity matroid on the edges).
    pub fn rank(&self) -> usize {
        self.n_independent
    }

    /// Free pebbles on `v` (0 for a dead or unknown vertex).
    pub fn free_pebbles_on(&self, v: u32) -> u8 {
        if self.pebbles.is_alive(v) {
            self.pebbles.free(v)
        } else {
            0
        }
    }

    /// Total free pebbles over live vertices (`2 n - rank`).
    pub fn free_pebbles(&self) -> usize {
        self.total_free
    }

    pub fn n_vertices(&self) -> usize {
        self.n_alive
    }

    pub fn n_edges(&self) -> usize {
        self.n_independent + self.redundant.len()
    }

    /// Vertex sets (sorted) of the maximal rigid subgraphs with at least one edge,
    /// sorted. Every edge lies in exactly one of them. May reorient pebbles.
    pub fn rigid_components(
        &mut self,
        g: &impl Adjacency,
        stop: &Interrupt,
    ) -> Result<Vec<Vec<u32>>> {
        let n = self.pebbles.n_slots();
        let mut marks = Marks::new(n)?;
        let mut member = Membership::new(n);
        let mut comps: Vec<Vec<u32>> = Vec::new();
        for u in 0..n as u32 {
            for v in g.neighbors(u) {
                if v < u || member.share_one(u, v) {
                    continue;
                }
                stop.check()?;
                let r = comps.len() as u32 + 1;
                let mut members = self.pebbles.grow_component(g, u, v, r, &mut marks);
                members.sort_unstable();
                member.record(&members, r - 1);
                comps.push(members);
            }
        }
        comps.sort_unstable();
        Ok(comps)
    }

    /// The vertices (sorted) of the rigid component that holds the edge or implied
    /// pair (u, v). May reorient pebbles.
    pub fn component_of(&mut self, g: &impl Adjacency, u: u32, v: u32) -> Result<Vec<u32>> {
        self.check_vertex(u)?;
        self.check_vertex(v)?;
        let mut marks = Marks::new(self.pebbles.n_slots())?;
        let mut members = self.pebbles.grow_component(g, u, v, 1, &mut marks);
        members.sort_unstable();
        Ok(members)
    }

    /// Edges that lie in some rigidity circuit (removing one keeps the rank), as
    /// (min, max), sorted. May reorient pebbles.
    pub fn redundant_edges(&mut self, stop: &Interrupt) -> Result<Vec<(u32, u32)>> {
        let mut out: Vec<(u32, u32)> = Vec::new();
        for i in 0..self.redundant.len() {
            stop.check()?;
            let (a, b) = self.redundant[i];
            out.push((a, b));
            self.pebbles.gather(a, b, 3);
            // The vertices reachable from {a, b} form the minimal tight set containing
            // both; its independent edges and (a, b) are the fundamental circuit.
            let mut unlimited = usize::MAX;
            self.pebbles
                .bfs(&[a, b], &[], &mut unlimited, |_, _| Visit::Enter);
            for &x in self.pebbles.queued() {
                let o = self.pebbles.out(x);
                out.extend(o.iter().filter(|&&y| y != NONE).map(|&y| edge_key(x, y)));
            }
        }
        out.sort_unstable();
        out.dedup();
        Ok(out)
    }
}

/// Component ids of each vertex: the first inline, any further ones in a map (a vertex
/// is in several components only where flexible parts meet).
struct Membership {
    first: Vec<u32>,
    more: HashMap<u32, Vec<u32>>,
}

impl Membership {
    fn new(n: usize) -> Self {
        Membership {
            first: vec![NONE; n],
            more: HashMap::new(),
        }
    }

    fn of(&self, x: u32) -> impl Iterator<Item = u32> + '_ {
        let first = self.first[x as usize];
        std::iter::once(first)
            .filter(|&c| c != NONE)
            .chain(self.more.get(&x).into_iter().flatten().copied())
    }

    /// Do u and v lie in a common component already?
    fn share_one(&self, u: u32, v: u32) -> bool {
        self.of(u).any(|c| self.of(v).any(|d| d == c))
    }

    fn record(&mut self, members: &[u32], id: u32) {
        for &x in members {
            if self.first[x as usize] == NONE {
                self.first[x as usize] = id;
            } else {
                self.more.entry(x).or_default().push(id);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The game with its graph, validated like the framework does.
    #[derive(Default)]
    struct Game {
        pg: PebbleGame,
        g: Graph,
    }

    impl Game {
        fn new() -> Self {
            Self::default()
        }
        fn add_vertices(&mut self, n: usize) -> u32 {
            self.g.add_vertices(n).unwrap();
            self.pg.add_vertices(n).unwrap()
        }
        fn add_edge(&mut self, u: u32, v: u32) -> Result<bool> {
            self.g.add_edge(u, v)?;
            self.pg.add_edge(&self.g, u, v)
        }
        fn remove_edge(&mut self, u: u32, v: u32) -> Result<()> {
            self.g.check_vertex(u)?;
            self.g.check_vertex(v)?;
            self.g.remove_edge(u, v)?;
            self.pg.remove_edge(&self.g, u, v)
        }
        fn remove_vertex(&mut self, v: u32) -> Result<()> {
            let nbrs = self.g.remove_vertex(v)?;
            self.pg.remove_vertex(&self.g, v, &nbrs)
        }
        fn is_independent(&mut self, u: u32, v: u32) -> Result<bool> {
            self.g.check_new_edge(u, v)?;
            self.pg.is_independent(&self.g, u, v)
        }
        fn rigid_components(&mut self) -> Vec<Vec<u32>> {
            self.pg
                .rigid_components(&self.g, &Interrupt::never())
                .unwrap()
        }
        fn redundant_edges(&mut self) -> Vec<(u32, u32)> {
            self.pg.redundant_edges(&Interrupt::never()).unwrap()
        }
        fn rank(&self) -> usize {
            self.pg.rank()
        }
        fn free_pebbles(&self) -> usize {
            self.pg.free_pebbles()
        }
        fn n_vertices(&self) -> usize {
            assert_eq!(self.pg.n_vertices(), self.g.n_vertices());
            self.pg.n_vertices()
        }
        fn n_edges(&self) -> usize {
            assert_eq!(self.pg.n_edges(), self.g.n_edges());
            self.pg.n_edges()
        }
    }

    fn build(n: usize, edges: &[(u32, u32)]) -> Game {
        let mut g = Game::new();
        g.add_vertices(n);
        for &(u, v) in edges {
            g.add_edge(u, v).unwrap();
        }
        g
    }

    fn k(n: u32) -> Vec<(u32, u32)> {
        let mut e = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                e.push((i, j));
            }
        }
        e
    }

    #[test]
    fn triangle() {
        let mut g = build(3, &[(0, 1), (1, 2), (0, 2)]);
        assert_eq!(g.rank(), 3);
        assert_eq!(g.free_pebbles(), 3);
        assert_eq!(g.rigid_components(), vec![vec![0, 1, 2]]);
        assert!(g.redundant_edges().is_empty());
    }

    #[test]
    fn k4_has_one_redundant_edge_and_all_edges_in_its_circuit() {
        let mut g = Game::new();
        g.add_vertices(4);
        let results: Vec<bool> = k(4)
            .iter()
            .map(|&(u, v)| g.add_edge(u, v).unwrap())
            .collect();
        assert_eq!(results.iter().filter(|&&b| !b).count(), 1);
        assert!(!results[5]);
        assert_eq!(g.rank(), 5);
        assert_eq!(g.n_edges(), 6);
        assert_eq!(g.free_pebbles(), 3);
        assert_eq!(g.redundant_edges(), k(4));
        assert_eq!(g.rigid_components(), vec![vec![0, 1, 2, 3]]);
        // Removing any edge of the circuit keeps the rank.
        g.remove_edge(0, 1).unwrap();
        assert_eq!(g.rank(), 5);
        assert!(g.redundant_edges().is_empty());
        assert!(!g.is_independent(0, 1).unwrap());
    }

    #[test]
    fn bowtie_is_flexible_with_two_components() {
        let mut g = build(5, &[(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (2, 4)]);
        assert_eq!(g.rank(), 6);
        assert_eq!(g.free_pebbles(), 4); // dof = 4 - 3 = 1
        assert_eq!(g.rigid_components(), vec![vec![0, 1, 2], vec![2, 3, 4]]);
        assert!(g.redundant_edges().is_empty());
        assert!(g.is_independent(0, 4).unwrap());
        assert_eq!(g.n_edges(), 6);
        g.add_edge(1, 3).unwrap();
        assert_eq!(g.rank(), 7);
        assert_eq!(g.rigid_components(), vec![vec![0, 1, 2, 3, 4]]);
        assert!(!g.is_independent(0, 4).unwrap());
    }

    #[test]
    fn square_and_diamond() {
        let mut g = build(4, &[(0, 1), (1, 2), (2, 3), (3, 0)]);
        assert_eq!(g.rank(), 4);
        assert_eq!(
            g.rigid_components(),
            vec![vec![0, 1], vec![0, 3], vec![1, 2], vec![2, 3]]
        );
        g.add_edge(0, 2).unwrap();
        assert_eq!(g.rigid_components(), vec![vec![0, 1, 2, 3]]);
        assert!(!g.is_independent(1, 3).unwrap());
    }

    #[test]
    fn k33_is_isostatic_and_k5_has_three_redundant() {
        let k33: Vec<(u32, u32)> = (0..3).flat_map(|a| (3..6).map(move |b| (a, b))).collect();
        let mut g = build(6, &k33);
        assert_eq!(g.rank(), 9);
        assert_eq!(g.free_pebbles(), 3);
        assert!(g.redundant_edges().is_empty());
        let g5 = build(5, &k(5));
        assert_eq!(g5.rank(), 7);
        assert_eq!(g5.n_edges(), 10);
    }

    #[test]
    fn errors_do_not_panic() {
        let mut g = build(3, &[(0, 1)]);
        assert_eq!(g.add_edge(0, 1), Err(CoreError::DuplicateEdge(0, 1)));
        assert_eq!(g.add_edge(1, 0), Err(CoreError::DuplicateEdge(1, 0)));
        assert_eq!(g.add_edge(2, 2), Err(CoreError::SelfLoop(2)));
        assert_eq!(g.add_edge(0, 9), Err(CoreError::NoSuchVertex(9)));
        assert_eq!(g.remove_edge(1, 2), Err(CoreError::NoSuchEdge(1, 2)));
        assert_eq!(g.remove_edge(1, 1), Err(CoreError::NoSuchEdge(1, 1)));
        assert_eq!(g.remove_edge(7, 1), Err(CoreError::NoSuchVertex(7)));
        assert_eq!(g.is_independent(0, 1), Err(CoreError::DuplicateEdge(0, 1)));
        assert_eq!(
            g.is_independent(u32::MAX, 1),
            Err(CoreError::NoSuchVertex(u32::MAX))
        );
        g.remove_vertex(1).unwrap();
        assert_eq!(g.remove_vertex(1), Err(CoreError::NoSuchVertex(1)));
        assert_eq!(g.add_edge(1, 2), Err(CoreError::NoSuchVertex(1)));
        assert_eq!(
            (g.n_vertices(), g.n_edges(), g.rank(), g.free_pebbles()),
            (2, 0, 0, 4)
        );
        assert_eq!(g.add_vertices(2), 3);
        assert_eq!(g.n_vertices(), 4);
        let mut e = Game::new();
        assert!(e.rigid_components().is_empty());
        assert!(e.redundant_edges().is_empty());
    }

    // ---- brute force on at most MAXN slots, edges as bitmasks over pair indices ----

    const MAXN: usize = 9;

    fn pair_index(u: u32, v: u32) -> usize {
        let (a, b) = edge_key(u, v);
        (b * (b - 1) / 2 + a) as usize
    }

    struct Brute {
        /// Bitmask of the pairs induced by each vertex subset.
        induced: Vec<u64>,
        pairs: Vec<(u32, u32)>,
    }

    impl Brute {
        fn new() -> Self {
            let mut pairs = vec![(0, 0); MAXN * (MAXN - 1) / 2];
            for b in 0..MAXN as u32 {
                for a in 0..b {
                    pairs[pair_index(a, b)] = (a, b);
                }
            }
            let induced = (0..1usize << MAXN)
                .map(|m| {
                    let mut bits = 0u64;
                    for (i, &(a, b)) in pairs.iter().enumerate() {
                        if m >> a & 1 == 1 && m >> b & 1 == 1 {
                            bits |= 1 << i;
                        }
                    }
                    bits
                })
                .collect();
            Brute { induced, pairs }
        }

        /// Laman's count: every vertex subset with k >= 2 vertices spans <= 2k - 3 edges.
        fn sparse(&self, edges: u64) -> bool {
            (0..1usize << MAXN).all(|m| {
                let k = m.count_ones() as i64;
                k < 2 || (edges & self.induced[m]).count_ones() as i64 <= 2 * k - 3
            })
        }

        /// Rank by matroid greedy: an edge (a, b) joins when every vertex subset through
        /// a and b (within the endpoints of `edges`) still meets the count.
        fn rank(&self, edges: u64) -> usize {
            let support = (0..self.pairs.len())
                .filter(|&i| edges >> i & 1 == 1)
                .fold(0usize, |m, i| {
                    m | 1 << self.pairs[i].0 | 1 << self.pairs[i].1
                });
            let mut ind = 0u64;
            for i in 0..self.pairs.len() {
                if edges >> i & 1 == 0 {
                    continue;
                }
                let (a, b) = self.pairs[i];
                let ends = 1usize << a | 1 << b;
                let rest = support & !ends;
                let cand = ind | 1 << i;
                let mut sub = rest;
                let ok = loop {
                    let m = sub | ends;
                    if (cand & self.induced[m]).count_ones() > 2 * m.count_ones() - 3 {
                        break false;
                    }
                    if sub == 0 {
                        break true;
                    }
                    sub = (sub - 1) & rest;
                };
                if ok {
                    ind = cand;
                }
            }
            debug_assert!(self.sparse(ind));
            ind.count_ones() as usize
        }

        fn redundant(&self, edges: u64) -> Vec<(u32, u32)> {
            let r = self.rank(edges);
            (0..self.pairs.len())
                .filter(|&i| edges >> i & 1 == 1 && self.rank(edges & !(1 << i)) == r)
                .map(|i| self.pairs[i])
                .collect::<std::collections::BTreeSet<_>>()
                .into_iter()
                .collect()
        }

        fn components(&self, edges: u64) -> Vec<Vec<u32>> {
            let rigid: Vec<usize> = (0..1usize << MAXN)
                .filter(|&m| {
                    let k = m.count_ones() as usize;
                    k >= 2 && self.rank(edges & self.induced[m]) == 2 * k - 3
                })
                .collect();
            let mut out: Vec<Vec<u32>> = rigid
                .iter()
                .filter(|&&m| !rigid.iter().any(|&o| o != m && o & m == m))
                .map(|&m| (0..MAXN as u32).filter(|&v| m >> v & 1 == 1).collect())
                .collect();
            out.sort();
            out
        }
    }

    #[test]
    fn brute_sparse_matches_known_cases() {
        let b = Brute::new();
        let mask = |e: &[(u32, u32)]| e.iter().fold(0u64, |m, &(u, v)| m | 1 << pair_index(u, v));
        assert!(b.sparse(mask(&[(0, 1), (1, 2), (0, 2)])));
        assert!(!b.sparse(mask(&k(4))));
        assert_eq!(b.rank(mask(&k(4))), 5);
        assert_eq!(b.rank(mask(&k(5))), 7);
    }

    #[test]
    fn random_sequences_agree_with_brute_force() {
        let b = Brute::new();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..120 {
            let mut g = Game::new();
            let n0 = rng.random_range(2..=7usize);
            g.add_vertices(n0);
            let mut alive: Vec<bool> = vec![true; n0];
            let mut edges = 0u64;
            let steps = rng.random_range(10..60);
            for step in 0..steps {
                let slots = alive.len() as u32;
                let op = rng.random_range(0..100);
                if op < 3 && alive.len() < MAXN {
                    assert_eq!(g.add_vertices(1), slots);
                    alive.push(true);
                } else if op < 7 {
                    let v = rng.random_range(0..slots);
                    if alive[v as usize] {
                        g.remove_vertex(v).unwrap();
                        alive[v as usize] = false;
                        for w in 0..slots {
                            if w != v {
                                edges &= !(1 << pair_index(v, w));
                            }
                        }
                    } else {
                        assert_eq!(g.remove_vertex(v), Err(CoreError::NoSuchVertex(v)));
                    }
                } else {
                    let u = rng.random_range(0..slots);
                    let v = rng.random_range(0..slots);
                    let live = alive[u as usize] && alive[v as usize];
                    let present = u != v && edges >> pair_index(u, v) & 1 == 1;
                    if op < 30 && present {
                        g.remove_edge(u, v).unwrap();
                        edges &= !(1 << pair_index(u, v));
                    } else if !live || u == v {
                        assert!(g.add_edge(u, v).is_err());
                        assert!(g.is_independent(u, v).is_err());
                    } else if present {
                        assert_eq!(g.add_edge(u, v), Err(CoreError::DuplicateEdge(u, v)));
                    } else {
                        let with = edges | 1 << pair_index(u, v);
                        let expect = b.rank(with) > b.rank(edges);
                        let before = g.rank();
                        assert_eq!(g.is_independent(u, v).unwrap(), expect);
                        assert_eq!(g.rank(), before);
                        assert_eq!(g.n_edges(), edges.count_ones() as usize);
                        assert_eq!(
                            g.add_edge(u, v).unwrap(),
                            expect,
                            "trial {trial} step {step}"
                        );
                        edges = with;
                    }
                }
                let n_live = alive.iter().filter(|&&a| a).count();
                let r = b.rank(edges);
                assert_eq!(g.rank(), r, "trial {trial} step {step}");
                assert_eq!(g.n_vertices(), n_live);
                assert_eq!(g.n_edges(), edges.count_ones() as usize);
                assert_eq!(g.free_pebbles(), 2 * n_live - r);
                if step % 8 == 7 || step + 1 == steps {
                    assert_eq!(g.redundant_edges(), b.redundant(edges), "trial {trial}");
                    assert_eq!(g.rigid_components(), b.components(edges), "trial {trial}");
                    assert_eq!(g.rank(), r);
                }
            }
        }
    }

    /// Over-braced: removals promote redundant edges, and `promote_all` skips those
    /// inside a rigid component it found; rank and redundant edges after every removal
    /// are those of a game built afresh from the remaining edges.
    fn braced_grid(side: u32) -> Vec<(u32, u32)> {
        let at = |x: u32, y: u32| y * side + x;
        let mut edges = Vec::new();
        for y in 0..side {
            for x in 0..side {
                if x + 1 < side {
                    edges.push((at(x, y), at(x + 1, y)));
                }
                if y + 1 < side {
                    edges.push((at(x, y), at(x, y + 1)));
                }
                if x + 1 < side && y + 1 < side {
                    edges.push((at(x, y), at(x + 1, y + 1)));
                    edges.push((at(x + 1, y), at(x, y + 1)));
                }
            }
        }
        edges
    }

    /// As below, for single edges removed (promotion stops after one).
    #[test]
    fn edge_removals_from_an_over_braced_grid_match_a_rebuild() {
        let n = 49;
        let mut edges = braced_grid(7);
        let mut g = build(n, &edges);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        while !edges.is_empty() {
            let (u, v) = edges.swap_remove(rng.random_range(0..edges.len()));
            g.remove_edge(u, v).unwrap();
            let mut fresh = build(n, &edges);
            assert_eq!(g.rank(), fresh.rank());
            if edges.len().is_multiple_of(5) {
                assert_eq!(g.redundant_edges(), fresh.redundant_edges());
                assert_eq!(g.rigid_components(), fresh.rigid_components());
            }
        }
    }

    #[test]
    fn removals_from_an_over_braced_grid_match_a_rebuild() {
        let side = 7u32;
        let mut edges = braced_grid(side);
        let n = (side * side) as usize;
        let mut g = build(n, &edges);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut alive = vec![true; n];
        for _ in 0..n - 3 {
            let v = loop {
                let v = rng.random_range(0..n as u32);
                if alive[v as usize] {
                    break v;
                }
            };
            g.remove_vertex(v).unwrap();
            alive[v as usize] = false;
            edges.retain(|&(a, b)| a != v && b != v);
            let mut fresh = build(n, &edges);
            assert_eq!(g.rank(), fresh.rank());
            assert_eq!(g.redundant_edges(), fresh.redundant_edges());
            assert_eq!(g.rigid_components(), fresh.rigid_components());
        }
    }

    #[test]
    fn remove_then_readd_restores_rank() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 40u32;
        let mut g = Game::new();
        g.add_vertices(n as usize);
        let mut edges = Vec::new();
        while edges.len() < 110 {
            let (u, v) = (rng.random_range(0..n), rng.random_range(0..n));
            if u != v && g.add_edge(u, v).is_ok() {
                edges.push((u, v));
            }
        }
        let r = g.rank();
        for &(u, v) in &edges {
            g.remove_edge(u, v).unwrap();
            assert!(g.rank() == r || g.rank() == r - 1);
            assert_eq!(g.is_independent(u, v).unwrap(), g.rank() < r);
            g.add_edge(u, v).unwrap();
            assert_eq!(g.rank(), r);
        }
        assert_eq!(g.free_pebbles(), 2 * n as usize - r);
    }

    /// A geometric Henneberg formation over-braced by random links and with a tenth
    /// of its links dropped (flexible, with redundant pieces), fed in Hilbert order
    /// (the bulk load's) and in a random order: which edges each game keeps as
    /// independent differs, the rank, rigid components and circuits do not (they are
    /// the matroid's: Laman 1970, decided by the pebble game, Jacobs & Hendrickson 1997).
    #[test]
    fn hilbert_and_random_orders_give_the_same_answers() {
        let n = 4000usize;
        let built =
            crate::henneberg::random_henneberg(n, 2, 0.3, true, 5, &Interrupt::never()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut edges: Vec<(u32, u32)> = built
            .edges
            .iter()
            .copied()
            .filter(|_| !rng.random_bool(0.1))
            .collect();
        let mut have: std::collections::HashSet<(u32, u32)> = edges.iter().copied().collect();
        while edges.len() < built.edges.len() + 200 {
            let (u, v) = (rng.random_range(0..n as u32), rng.random_range(0..n as u32));
            if u != v && have.insert(edge_key(u, v)) {
                edges.push(edge_key(u, v));
            }
        }
        let mut shuffled: Vec<usize> = (0..edges.len()).collect();
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, rng.random_range(0..=i));
        }
        let play = |order: &[usize]| {
            let mut g = Game::new();
            g.add_vertices(n);
            let kept = order
                .iter()
                .filter(|&&i| g.add_edge(edges[i].0, edges[i].1).unwrap())
                .count();
            assert_eq!(kept, g.rank());
            (g.rank(), g.rigid_components(), g.redundant_edges())
        };
        let want = play(&crate::order::hilbert_edge_order(&built.points, &edges));
        assert!(
            want.0 < 2 * n - 3,
            "a tenth of the links dropped leaves it flexible"
        );
        assert!(want.0 < edges.len(), "some links are redundant");
        assert_eq!(play(&shuffled), want);
    }

    #[test]
    fn henneberg_isostatic_graph_is_fast_and_rigid() {
        // Vertex additions and link splits with uniform choices.
        let n = 20_000u32;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut edges: Vec<(u32, u32)> = vec![(0, 1)];
        for w in 2..n {
            if w > 2 && rng.random_bool(0.3) {
                let i = rng.random_range(0..edges.len());
                let (a, b) = edges.swap_remove(i);
                let c = loop {
                    let c = rng.random_range(0..w);
                    if c != a && c != b {
                        break c;
                    }
                };
                edges.extend([(w, a), (w, b), (w, c)]);
            } else {
                let a = rng.random_range(0..w);
                let b = loop {
                    let b = rng.random_range(0..w);
                    if b != a {
                        break b;
                    }
                };
                edges.extend([(w, a), (w, b)]);
            }
        }
        let mut g = Game::new();
        g.add_vertices(n as usize);
        for &(u, v) in &edges {
            assert!(g.add_edge(u, v).unwrap());
        }
        assert_eq!(g.rank(), 2 * n as usize - 3);
        assert_eq!(g.free_pebbles(), 3);
        assert!(g.redundant_edges().is_empty());
        let comps = g.rigid_components();
        assert_eq!(comps.len(), 1);
        assert_eq!(comps[0].len(), n as usize);
        // One more edge is redundant, and its circuit is found.
        let (u, v) = (0..n)
            .flat_map(|u| (u + 1..n).map(move |v| (u, v)))
            .find(|&(u, v)| g.add_edge(u, v).is_ok())
            .unwrap();
        assert_eq!(g.rank(), 2 * n as usize - 3);
        assert!(g.redundant_edges().contains(&(u, v)));
    }
}
