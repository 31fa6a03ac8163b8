//! The 2D pebble game on the framework's slots, through a numbering of its own.

use crate::error::{CoreError, Result};
use crate::graph::{edge_key, Graph};
use crate::interrupt::Interrupt;
use crate::memory::reserve;
use crate::pebble::{Adjacency, PebbleGame};

/// The pebble game on slots, through a numbering of its own: renumbered along a
/// Hilbert curve before a bulk load, graph neighbours sit close in memory (the searches
/// are cache-bound: 4.4 s -> 2.9 s at 10^6 vehicles). The edges are the framework's
/// graph, read through [`InGame`].
#[derive(Clone, Debug, Default)]
pub(super) struct Pebbles {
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
    pub(super) fn reserve_vertices(&mut self, count: usize) -> Result<()> {
        self.game.reserve_vertices(count)?;
        reserve(&mut self.to_game, count)?;
        reserve(&mut self.to_slot, count)
    }

    pub(super) fn add_vertices(&mut self, count: usize) -> Result<()> {
        let first = self.game.add_vertices(count)?;
        self.to_game.extend(first..first + count as u32);
        let next = self.to_slot.len() as u32;
        self.to_slot.extend(next..next + count as u32);
        Ok(())
    }

    /// New numbering `rank[slot]`; only while the game has no edges (its vertices are
    /// then interchangeable).
    pub(super) fn renumber(&mut self, rank: Vec<u32>) {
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

    pub(super) fn add_edge(&mut self, graph: &Graph, u: u32, v: u32) -> Result<bool> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.add_edge(&view, a, b)
    }

    /// [`PebbleGame::insert_within`] for the slots `u`, `v` and `region`.
    pub(super) fn insert_within(&mut self, u: u32, v: u32, region: &[u32]) -> Result<bool> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let mut inside: Vec<u32> = region.iter().map(|&w| self.g(w)).collect::<Result<_>>()?;
        inside.sort_unstable();
        self.game.insert_within(a, b, &inside)
    }

    /// Does any of the `slots` hold a free pebble?
    pub(super) fn holds_free(&self, slots: &[u32]) -> bool {
        slots
            .iter()
            .any(|&s| self.g(s).is_ok_and(|a| self.game.free_pebbles_on(a) > 0))
    }

    /// Is the game isostatic: every edge independent, on `rigid_rank` of them?
    pub(super) fn is_isostatic(&self, rigid_rank: usize) -> bool {
        self.game.rank() == rigid_rank && self.game.n_edges() == rigid_rank
    }

    pub(super) fn undo_add_edge(&mut self, u: u32, v: u32) -> Result<()> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        self.game.undo_add_edge(a, b)
    }

    pub(super) fn remove_edge(&mut self, graph: &Graph, u: u32, v: u32) -> Result<()> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.remove_edge(&view, a, b)
    }

    pub(super) fn remove_vertex(&mut self, graph: &Graph, v: u32, nbrs: &[u32]) -> Result<()> {
        let a = self.g(v)?;
        let nbrs: Vec<u32> = nbrs.iter().map(|&w| self.g(w)).collect::<Result<_>>()?;
        let (game, view) = self.split(graph);
        game.remove_vertex(&view, a, &nbrs)
    }

    pub(super) fn restore_vertex(&mut self, v: u32) -> Result<()> {
        let a = self.g(v)?;
        self.game.restore_vertex(a)
    }

    pub(super) fn is_independent(&mut self, graph: &Graph, u: u32, v: u32) -> Result<bool> {
        let (a, b) = (self.g(u)?, self.g(v)?);
        let (game, view) = self.split(graph);
        game.is_independent(&view, a, b)
    }

    pub(super) fn rank(&self) -> usize {
        self.game.rank()
    }

    pub(super) fn rigid_components(
        &mut self,
        graph: &Graph,
        stop: &Interrupt,
    ) -> Result<Vec<Vec<u32>>> {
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

    pub(super) fn redundant_edges(&mut self, stop: &Interrupt) -> Result<Vec<(u32, u32)>> {
        let found = self.game.redundant_edges(stop)?;
        let mut e: Vec<(u32, u32)> = found
            .into_iter()
            .map(|(a, b)| edge_key(self.s(a), self.s(b)))
            .collect();
        e.sort_unstable();
        Ok(e)
    }
}
