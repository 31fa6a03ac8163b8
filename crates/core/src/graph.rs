//! Undirected simple graph on vertex *slots*: a removed vertex leaves a dead slot, so
//! the indices of the others never move (the Python layer maps ids to slots).

use crate::error::{CoreError, Result};
use crate::memory::{grow, grow_with};

/// The key of an undirected edge: its ends as (min, max). The one normalisation of
/// the core, so that every map or set of edges agrees.
#[inline]
pub fn edge_key(u: u32, v: u32) -> (u32, u32) {
    if u < v {
        (u, v)
    } else {
        (v, u)
    }
}

/// What [`Graph::remove_vertex_undoable`] removed, enough to put it back exactly.
#[derive(Clone, Debug)]
pub struct RemovedVertex {
    pub vertex: u32,
    /// Former neighbours in adjacency order.
    pub neighbors: Vec<u32>,
    /// Per neighbour, where the vertex stood in that neighbour's adjacency.
    positions: Vec<usize>,
}

#[derive(Clone, Debug, Default)]
pub struct Graph {
    adj: Vec<Vec<u32>>,
    alive: Vec<bool>,
    n_alive: usize,
    n_edges: usize,
}

impl Graph {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `count` vertices; returns the slot of the first. Slots are `u32` below
    /// `u32::MAX`; more is refused, and so is memory that cannot be had.
    pub fn add_vertices(&mut self, count: usize) -> Result<u32> {
        let first = self.adj.len();
        crate::memory::check_slots(first, count)?;
        grow_with(&mut self.adj, count, Vec::new)?;
        grow(&mut self.alive, count, true)?;
        self.n_alive += count;
        Ok(first as u32)
    }

    /// Reserves room for `count` more vertices (so that adding them cannot fail).
    pub fn reserve_vertices(&mut self, count: usize) -> Result<()> {
        crate::memory::reserve(&mut self.adj, count)?;
        crate::memory::reserve(&mut self.alive, count)
    }

    pub fn check_vertex(&self, v: u32) -> Result<()> {
        if self.is_alive(v) {
            Ok(())
        } else {
            Err(CoreError::NoSuchVertex(v))
        }
    }

    pub fn is_alive(&self, v: u32) -> bool {
        self.alive.get(v as usize).copied().unwrap_or(false)
    }

    /// Number of slots, dead ones included.
    pub fn n_slots(&self) -> usize {
        self.adj.len()
    }

    pub fn n_vertices(&self) -> usize {
        self.n_alive
    }

    pub fn n_edges(&self) -> usize {
        self.n_edges
    }

    /// Neighbours of a slot (none for a dead or unknown slot).
    pub fn neighbors(&self, v: u32) -> &[u32] {
        self.adj.get(v as usize).map_or(&[], |a| a.as_slice())
    }

    /// Degree of a slot (0 for a dead or unknown slot).
    pub fn degree(&self, v: u32) -> usize {
        self.neighbors(v).len()
    }

    pub fn has_edge(&self, u: u32, v: u32) -> bool {
        if !self.is_alive(u) || !self.is_alive(v) {
            return false;
        }
        // Scan the shorter list: formation degrees are small, hubs are rare.
        let (a, b) = if self.adj[u as usize].len() <= self.adj[v as usize].len() {
            (u, v)
        } else {
            (v, u)
        };
        self.adj[a as usize].contains(&b)
    }

    /// Checks that (u, v) could be added as a new link.
    pub fn check_new_edge(&self, u: u32, v: u32) -> Result<()> {
        self.check_vertex(u)?;
        self.check_vertex(v)?;
        if u == v {
            return Err(CoreError::SelfLoop(u));
        }
        if self.has_edge(u, v) {
            return Err(CoreError::DuplicateEdge(u, v));
        }
        Ok(())
    }

    pub fn add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        self.check_new_edge(u, v)?;
        self.adj[u as usize].push(v);
        self.adj[v as usize].push(u);
        self.n_edges += 1;
        Ok(())
    }

    /// `add_edge` for a pair the caller has checked (`check_new_edge`, and not repeated
    /// among the pairs it adds since): no search of the adjacency lists.
    pub(crate) fn push_new_edge(&mut self, u: u32, v: u32) {
        debug_assert!(self.check_new_edge(u, v).is_ok());
        self.adj[u as usize].push(v);
        self.adj[v as usize].push(u);
        self.n_edges += 1;
    }

    /// Undoes the latest `add_edge(u, v)` still in effect (when nothing touched `u` or
    /// `v` since, the adjacency is exactly as before it).
    pub fn undo_add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        let last = |g: &Self, a: u32, b: u32| g.adj[a as usize].last() == Some(&b);
        if self.has_edge(u, v) && last(self, u, v) && last(self, v, u) {
            self.adj[u as usize].pop();
            self.adj[v as usize].pop();
            self.n_edges -= 1;
            Ok(())
        } else {
            self.remove_edge(u, v)
        }
    }

    pub fn remove_edge(&mut self, u: u32, v: u32) -> Result<()> {
        if !self.has_edge(u, v) {
            return Err(CoreError::NoSuchEdge(u, v));
        }
        self.adj[u as usize].retain(|&w| w != v);
        self.adj[v as usize].retain(|&w| w != u);
        self.n_edges -= 1;
        Ok(())
    }

    /// Removes a vertex and its links; returns its former neighbours.
    pub fn remove_vertex(&mut self, v: u32) -> Result<Vec<u32>> {
        Ok(self.remove_vertex_undoable(v)?.neighbors)
    }

    /// Removes a vertex and its links, keeping what [`restore_vertex`](Self::restore_vertex)
    /// needs to put them back as they were.
    pub fn remove_vertex_undoable(&mut self, v: u32) -> Result<RemovedVertex> {
        self.check_vertex(v)?;
        let nbrs = std::mem::take(&mut self.adj[v as usize]);
        let mut positions = Vec::with_capacity(nbrs.len());
        for &w in &nbrs {
            let a = &mut self.adj[w as usize];
            let at = a.iter().position(|&x| x == v).unwrap_or(a.len());
            if at < a.len() {
                a.remove(at);
            }
            positions.push(at);
        }
        self.n_edges -= nbrs.len();
        self.alive[v as usize] = false;
        self.n_alive -= 1;
        Ok(RemovedVertex {
            vertex: v,
            neighbors: nbrs,
            positions,
        })
    }

    /// Puts back a vertex removed by [`remove_vertex_undoable`](Self::remove_vertex_undoable),
    /// with its links where they were in every adjacency, provided the neighbours'
    /// adjacencies are as the removal left them.
    pub fn restore_vertex(&mut self, removed: RemovedVertex) -> Result<()> {
        let v = removed.vertex;
        if self.is_alive(v) || v as usize >= self.adj.len() {
            return Err(CoreError::Invalid(format!("slot {v} cannot be restored")));
        }
        for &w in &removed.neighbors {
            self.check_vertex(w)?;
        }
        for (&w, &at) in removed.neighbors.iter().zip(&removed.positions).rev() {
            let a = &mut self.adj[w as usize];
            a.insert(at.min(a.len()), v);
        }
        self.n_edges += removed.neighbors.len();
        self.adj[v as usize] = removed.neighbors;
        self.alive[v as usize] = true;
        self.n_alive += 1;
        Ok(())
    }

    /// Live vertex slots in increasing order.
    pub fn vertices(&self) -> Vec<u32> {
        (0..self.adj.len() as u32)
            .filter(|&v| self.alive[v as usize])
            .collect()
    }

    /// Every link once, as (u, v) with u < v, ordered by u.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut out = Vec::with_capacity(self.n_edges);
        for (u, nbrs) in self.adj.iter().enumerate() {
            let u = u as u32;
            out.extend(nbrs.iter().filter(|&&w| w > u).map(|&w| edge_key(u, w)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_remove() {
        let mut g = Graph::new();
        g.add_vertices(4).unwrap();
        g.add_edge(0, 1).unwrap();
        g.add_edge(1, 2).unwrap();
        g.add_edge(2, 0).unwrap();
        assert_eq!(g.add_edge(1, 0), Err(CoreError::DuplicateEdge(1, 0)));
        assert_eq!(g.add_edge(3, 3), Err(CoreError::SelfLoop(3)));
        assert_eq!(g.n_edges(), 3);
        let mut nb = g.remove_vertex(1).unwrap();
        nb.sort();
        assert_eq!(nb, vec![0, 2]);
        assert_eq!(g.edges(), vec![(0, 2)]);
        assert_eq!(g.add_edge(1, 3), Err(CoreError::NoSuchVertex(1)));
        assert_eq!(g.vertices(), vec![0, 2, 3]);
    }

    #[test]
    fn removal_undone_exactly() {
        let mut g = Graph::new();
        g.add_vertices(5).unwrap();
        for (u, v) in [(0, 1), (1, 2), (2, 0), (3, 1), (3, 2), (4, 1)] {
            g.add_edge(u, v).unwrap();
        }
        let before = g.clone();
        let removed = g.remove_vertex_undoable(1).unwrap();
        g.add_edge(0, 3).unwrap();
        g.undo_add_edge(0, 3).unwrap();
        g.restore_vertex(removed).unwrap();
        for v in 0..5 {
            assert_eq!(g.neighbors(v), before.neighbors(v));
        }
        assert_eq!((g.n_vertices(), g.n_edges()), (5, 6));
        assert!(g.add_vertices(usize::MAX).is_err());
        assert!(g.neighbors(99).is_empty());
    }
}
