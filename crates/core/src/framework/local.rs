//! A 2D loss decided inside a small rigid piece around the lost vertex, when there is
//! one.
//!
//! Let G be isostatic (its edges independent, rigid) and T a vertex set with v and all
//! its neighbours whose induced graph B = G[T] is rigid. The edges R outside B are then
//! independent over every edge set X on T (r(K_T ∪ R) = r(B ∪ R) = r(B) + |R|, and
//! submodularity), and none of them meets v. So for any set F of pairs of former
//! neighbours, r(G - v + F) - r(G - v) = r(B - v + F) - r(B - v): the greedy over the
//! candidates takes the same links whether it asks the whole formation or B. Any
//! induced graph G[W] with W ⊇ T is independent too, so the same holds for it, and T
//! need not be found exactly: it is enough that v and its neighbours lie in one rigid
//! component of G[W], for W the first vertices of a breadth-first search from v.
//!
//! In the geometric family of the benchmarks, about 6 in 100 random losses are of
//! degree 2 (nothing to decide) and another 32-38 in 100 have a rigid piece of at most
//! 16 vertices (`benchmarks/loss_piece.py`); for most of the rest the smallest rigid
//! piece around the lost vertex is a fixed share of the formation (about 7%), and the
//! whole pebble game decides.

use super::Framework;
use crate::closing::{greedy, IndependenceOracle};
use crate::error::Result;
use crate::interrupt::Interrupt;
use crate::pebble::{Adjacency, PebbleGame};

/// Vertices of the breadth-first ball whose induced graph is searched for the piece
/// (46, 47 and 48 of 200 random losses at 10^5 found one with 12, 16 and 64; each
/// vertex costs cache misses).
const BALL: usize = 16;

/// What the piece decided: the links the greedy takes (and how many it lacks), and
/// the piece's vertices other than the lost one (sorted slots).
pub(super) struct LocalDecision {
    pub(super) added: Vec<(u32, u32)>,
    pub(super) deficiency: usize,
    pub(super) missing: usize,
    pub(super) piece: Vec<u32>,
}

/// The induced graph of the ball, in its own numbering (the ball's order).
struct Ball {
    slots: Vec<u32>,
    adj: Vec<Vec<u32>>,
}

impl Adjacency for Ball {
    fn degree(&self, v: u32) -> usize {
        self.adj[v as usize].len()
    }
    fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        self.adj[v as usize].iter().copied()
    }
}

impl Ball {
    /// The first `BALL` vertices of a breadth-first search from `v` (all of `v`'s
    /// neighbours among them) and the links between them.
    fn around(fw: &Framework, v: u32) -> Self {
        let mut slots = vec![v];
        let mut head = 0;
        while head < slots.len() && slots.len() < BALL {
            let x = slots[head];
            head += 1;
            for &y in fw.graph.neighbors(x) {
                if slots.len() < BALL && !slots.contains(&y) {
                    slots.push(y);
                }
            }
        }
        let adj = slots
            .iter()
            .map(|&x| {
                fw.graph
                    .neighbors(x)
                    .iter()
                    .filter_map(|y| slots.iter().position(|s| s == y).map(|i| i as u32))
                    .collect()
            })
            .collect();
        Ball { slots, adj }
    }

    fn local(&self, slot: u32) -> u32 {
        self.slots
            .iter()
            .position(|&s| s == slot)
            .unwrap_or(usize::MAX) as u32
    }

    /// The pebble game of the ball's links (all independent: G is isostatic).
    fn game(&self) -> Result<PebbleGame> {
        let mut game = PebbleGame::new();
        game.add_vertices(self.slots.len())?;
        let mut taken = Ball {
            slots: Vec::new(),
            adj: vec![Vec::new(); self.slots.len()],
        };
        for (a, list) in self.adj.iter().enumerate() {
            for &b in list.iter().filter(|&&b| b as usize > a) {
                taken.adj[a].push(b);
                taken.adj[b as usize].push(a as u32);
                game.add_edge(&taken, a as u32, b)?;
            }
        }
        Ok(game)
    }

    /// Drops vertex 0 (the lost one) from the links.
    fn without_center(&mut self) -> Vec<u32> {
        let nbrs = std::mem::take(&mut self.adj[0]);
        for &w in &nbrs {
            self.adj[w as usize].retain(|&x| x != 0);
        }
        nbrs
    }
}

/// The ball's game as the greedy's oracle, in slots.
struct BallOracle<'a> {
    ball: &'a mut Ball,
    game: &'a mut PebbleGame,
}

impl IndependenceOracle for BallOracle<'_> {
    fn try_add(&mut self, a: u32, b: u32) -> Result<bool> {
        let (la, lb) = (self.ball.local(a), self.ball.local(b));
        if !self.game.is_independent(&*self.ball, la, lb)? {
            return Ok(false);
        }
        self.ball.adj[la as usize].push(lb);
        self.ball.adj[lb as usize].push(la);
        self.game.add_edge(&*self.ball, la, lb)
    }
}

impl Framework {
    /// The greedy's verdict on the loss of `v` from a piece of the ball around it,
    /// without changing anything; `None` if the formation is not isostatic, a vertex of
    /// the ball holds a free pebble, or `v` and its neighbours lie in no rigid component
    /// of the ball.
    pub(super) fn decide_in_piece(
        &self,
        v: u32,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Option<LocalDecision>> {
        let degree = self.graph.degree(v);
        let Some(pg) = self.pebble.as_ref() else {
            return Ok(None);
        };
        if !pg.is_isostatic(self.rigid_rank()) || !(3..BALL).contains(&degree) {
            return Ok(None);
        }
        let mut ball = Ball::around(self, v);
        // A free pebble this near (as after a loss next door) makes the whole game's
        // searches short, and keeps the three of the rigid motions near the losses.
        if pg.holds_free(&ball.slots) {
            return Ok(None);
        }
        let mut game = ball.game()?;
        // v is slot 0 of the ball, its neighbours 1..=degree (the piece is sorted).
        let piece = game.component_of(&ball, 0, 1)?;
        if !piece.iter().copied().take(degree + 1).eq(0..=degree as u32) {
            return Ok(None);
        }
        let nbrs = ball.without_center();
        game.remove_vertex(&ball, 0, &nbrs)?;
        let deficiency = degree - 2;
        let mut oracle = BallOracle {
            ball: &mut ball,
            game: &mut game,
        };
        let added = greedy(&mut oracle, candidates, deficiency, stop)?;
        let mut piece: Vec<u32> = piece[1..].iter().map(|&x| ball.slots[x as usize]).collect();
        piece.sort_unstable();
        Ok(Some(LocalDecision {
            missing: deficiency - added.len(),
            added,
            deficiency,
            piece,
        }))
    }
}
