//! Pebbles and their directions on slots, with the one breadth-first search of the
//! (2,3) pebble game (Jacobs–Hendrickson) and the rigid-component growth built on it
//! (Lee & Streinu). Shared by the incremental game ([`crate::pebble`]) and the one-run
//! greedy with rigid-block labels ([`crate::operations`]); each decides what a search
//! stops at, so the walk itself is written once.
//!
//! Every live slot holds two pebbles. Each independent edge is directed and covered by
//! one pebble of its tail, so `out-degree + free pebbles = 2` at every live slot: a
//! slot's free pebbles are its empty out-places, and a record is 16 bytes (four to a
//! cache line, one line per search step).

use crate::error::Result;
use crate::memory::{check_slots, filled, grow};

/// Marks an empty place (no edge, no parent).
pub(crate) const NONE: u32 = u32::MAX;

/// The undirected graph of a pebble game, in the game's vertex numbering.
pub trait Adjacency {
    fn degree(&self, v: u32) -> usize;
    fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_;
}

/// How a breadth-first search treats a vertex it sees for the first time.
pub(crate) enum Visit {
    /// Not entered (its out-edges are not followed).
    Skip,
    /// Queued: its out-edges will be followed.
    Enter,
    /// The search ends here.
    Stop,
}

/// Outcome of a search.
pub(crate) enum Search {
    /// Stopped at this vertex.
    Stopped(u32),
    Exhausted,
    OutOfBudget,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Heads of the independent edges leaving this slot (`NONE` marks an empty place,
    /// where a free pebble lies).
    out: [u32; 2],
    /// Search stamp and the predecessor on the search tree.
    seen: u32,
    parent: u32,
}

impl Node {
    /// Free pebbles of a live slot: its empty out-places.
    fn free(&self) -> u8 {
        u8::from(self.out[0] == NONE) + u8::from(self.out[1] == NONE)
    }
}

const NEW_NODE: Node = Node {
    out: [NONE, NONE],
    seen: 0,
    parent: NONE,
};

/// Round marks of a rigid-component search: slot `x` is known to be inside the
/// component of round `r` when `inside[x] == r`, known to reach a free pebble when
/// `outside[x] == r`. Rounds count up from 1, so nothing needs clearing between them.
pub(crate) struct Marks {
    inside: Vec<u32>,
    outside: Vec<u32>,
}

impl Marks {
    pub(crate) fn new(n: usize) -> Result<Self> {
        Ok(Marks {
            inside: filled(n, 0)?,
            outside: filled(n, 0)?,
        })
    }

    /// Forgets every round (before round numbers are used again).
    pub(crate) fn clear(&mut self) {
        self.inside.iter_mut().for_each(|m| *m = 0);
        self.outside.iter_mut().for_each(|m| *m = 0);
    }
}

/// Per-slot pebbles and directions (one record per slot, so a search step touches one
/// cache line), with reusable search buffers so that a search costs only what it visits.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pebbling {
    nodes: Vec<Node>,
    /// Live slots (searches never read it: dead slots have no edges).
    alive: Vec<bool>,
    stamp: u32,
    queue: Vec<u32>,
}

impl Pebbling {
    /// Adds `count` live slots with two free pebbles each.
    pub(crate) fn add_slots(&mut self, count: usize) -> Result<()> {
        check_slots(self.nodes.len(), count)?;
        crate::memory::reserve(&mut self.alive, count)?;
        grow(&mut self.nodes, count, NEW_NODE)?;
        grow(&mut self.alive, count, true)
    }

    /// Reserves room for `count` more slots (so that adding them cannot fail).
    pub(crate) fn reserve_slots(&mut self, count: usize) -> Result<()> {
        crate::memory::reserve(&mut self.nodes, count)?;
        crate::memory::reserve(&mut self.alive, count)
    }

    pub(crate) fn n_slots(&self) -> usize {
        self.nodes.len()
    }

    pub(crate) fn is_alive(&self, v: u32) -> bool {
        self.alive.get(v as usize).copied().unwrap_or(false)
    }

    /// Free pebbles of `v` (0 for a dead slot).
    pub(crate) fn free(&self, v: u32) -> u8 {
        if self.alive[v as usize] {
            self.nodes[v as usize].free()
        } else {
            0
        }
    }

    /// Heads of the independent edges leaving `v` (`NONE` for an empty place).
    pub(crate) fn out(&self, v: u32) -> [u32; 2] {
        self.nodes[v as usize].out
    }

    /// Kills the live slot `v`, whose edges are all gone; returns the free pebbles it
    /// took with it (2).
    pub(crate) fn kill(&mut self, v: u32) -> u8 {
        let took = self.free(v);
        self.alive[v as usize] = false;
        took
    }

    /// Brings the dead slot `v` back with two free pebbles; false if it is not dead.
    pub(crate) fn revive(&mut self, v: u32) -> bool {
        if self.alive.get(v as usize) != Some(&false) {
            return false;
        }
        self.alive[v as usize] = true;
        let node = &mut self.nodes[v as usize];
        *node = Node {
            seen: node.seen,
            ..NEW_NODE
        };
        true
    }

    /// Covers the edge `tail -> head` with a free pebble of `tail`.
    pub(crate) fn cover(&mut self, tail: u32, head: u32) {
        let node = &mut self.nodes[tail as usize];
        debug_assert!(node.free() > 0, "no free pebble on {tail}");
        let j = usize::from(node.out[0] != NONE);
        node.out[j] = head;
    }

    /// Drops the directed edge `tail -> head` if there is one, its pebble back on
    /// `tail`; true if it was there.
    pub(crate) fn uncover(&mut self, tail: u32, head: u32) -> bool {
        let Some(node) = self.nodes.get_mut(tail as usize) else {
            return false;
        };
        let Some(k) = node.out.iter().position(|&h| h == head) else {
            return false;
        };
        node.out[k] = NONE;
        true
    }

    /// Vertices the latest search queued: its starts, then the vertices it entered.
    pub(crate) fn queued(&self) -> &[u32] {
        &self.queue
    }

    fn next_stamp(&mut self) -> u32 {
        if self.stamp == u32::MAX {
            self.nodes.iter_mut().for_each(|x| x.seen = 0);
            self.stamp = 0;
        }
        self.stamp += 1;
        self.stamp
    }

    /// The one breadth-first search of the game, along the pebble directions from
    /// `starts`, never entering `blocked`. Each vertex seen for the first time gets its
    /// search-tree parent and is judged by `visit(vertex, its free pebbles)`. Charges
    /// one unit of `budget` per vertex expanded. Afterwards [`queued`](Self::queued)
    /// holds the starts and the entered vertices.
    pub(crate) fn bfs(
        &mut self,
        starts: &[u32],
        blocked: &[u32],
        budget: &mut usize,
        mut visit: impl FnMut(u32, u8) -> Visit,
    ) -> Search {
        let s = self.next_stamp();
        for &b in blocked.iter().chain(starts) {
            self.nodes[b as usize].seen = s;
        }
        self.queue.clear();
        for &x in starts {
            self.nodes[x as usize].parent = NONE;
            self.queue.push(x);
        }
        let mut head = 0;
        while head < self.queue.len() {
            if *budget == 0 {
                return Search::OutOfBudget;
            }
            *budget -= 1;
            let x = self.queue[head];
            head += 1;
            for k in 0..2 {
                let y = self.nodes[x as usize].out[k];
                if y == NONE || self.nodes[y as usize].seen == s {
                    continue;
                }
                let node = &mut self.nodes[y as usize];
                node.seen = s;
                node.parent = x;
                match visit(y, node.free()) {
                    Visit::Skip => {}
                    Visit::Enter => {
                        let out = node.out;
                        self.queue.push(y);
                        for z in out {
                            if z != NONE {
                                prefetch(&self.nodes, z);
                            }
                        }
                    }
                    Visit::Stop => return Search::Stopped(y),
                }
            }
        }
        Search::Exhausted
    }

    /// Brings one free pebble to `from` along a directed path that avoids `blocked`
    /// (breadth first, so the reversed path is short), within `budget`.
    fn find_pebble(&mut self, from: u32, blocked: u32, budget: &mut usize) -> Search {
        let found = self.bfs(&[from], &[blocked], budget, |_, free| {
            if free > 0 {
                Visit::Stop
            } else {
                Visit::Enter
            }
        });
        if let Search::Stopped(y) = found {
            self.reverse_path(from, y);
        }
        found
    }

    /// Moves a free pebble of `to` back to `from` by reversing the parent path.
    fn reverse_path(&mut self, from: u32, to: u32) {
        let mut c = to;
        while c != from {
            let p = self.nodes[c as usize].parent;
            let op = &mut self.nodes[p as usize].out;
            let k = usize::from(op[0] != c);
            op[k] = NONE;
            let oc = &mut self.nodes[c as usize].out;
            let j = usize::from(oc[0] != NONE);
            oc[j] = p;
            c = p;
        }
    }

    /// Tries to hold `need` (3 or 4) free pebbles on {u, v}: two on u if it can (never
    /// taking v's), then v's up to `need` in all (u's kept); true on success. On failure
    /// as many as possible are held and no other free pebble is reachable (with
    /// `need == 4`: three, as component growth wants).
    pub(crate) fn gather(&mut self, u: u32, v: u32, need: u8) -> bool {
        let mut unlimited = usize::MAX;
        self.gather_limited(u, v, need, &mut unlimited) == Some(true)
    }

    /// [`gather`](Self::gather) within a budget of visited vertices: `None` if the
    /// budget ran out first (the pebbles moved so far stay valid).
    pub(crate) fn gather_limited(
        &mut self,
        u: u32,
        v: u32,
        need: u8,
        budget: &mut usize,
    ) -> Option<bool> {
        let (ui, vi) = (u as usize, v as usize);
        let on = |p: &Self, i: usize| p.nodes[i].free();
        while on(self, ui) < 2 && on(self, ui) + on(self, vi) < need {
            match self.find_pebble(u, v, budget) {
                Search::Stopped(_) => {}
                Search::Exhausted => break,
                Search::OutOfBudget => return None,
            }
        }
        while on(self, ui) + on(self, vi) < need {
            match self.find_pebble(v, u, budget) {
                Search::Stopped(_) => {}
                Search::Exhausted => return Some(false),
                Search::OutOfBudget => return None,
            }
        }
        Some(true)
    }

    /// Brings a free pebble onto `u` or `v` along a path inside `region` (sorted slots,
    /// besides `u` and `v`); the slot that holds it, or `None` if none is in reach there.
    pub(crate) fn pebble_within(&mut self, u: u32, v: u32, region: &[u32]) -> Option<u32> {
        if let Some(&end) = [u, v].iter().find(|&&x| self.nodes[x as usize].free() > 0) {
            return Some(end);
        }
        let mut unlimited = usize::MAX;
        let found = self.bfs(&[u, v], &[], &mut unlimited, |y, free| {
            if region.binary_search(&y).is_err() {
                Visit::Skip
            } else if free > 0 {
                Visit::Stop
            } else {
                Visit::Enter
            }
        });
        let Search::Stopped(y) = found else {
            return None;
        };
        let mut root = y;
        while self.nodes[root as usize].parent != NONE {
            root = self.nodes[root as usize].parent;
        }
        self.reverse_path(root, y);
        Some(root)
    }

    /// Does a free pebble lie within reach of `w` (not through the pinned `u`, `v`)?
    /// Vertices marked inside in round `r` reach none; vertices marked outside reach
    /// one. On failure the vertices it reached are left in [`queued`](Self::queued).
    fn reaches_pebble(&mut self, w: u32, pinned: [u32; 2], r: u32, marks: &Marks) -> bool {
        if self.nodes[w as usize].free() > 0 {
            return true;
        }
        let mut unlimited = usize::MAX;
        let found = self.bfs(&[w], &pinned, &mut unlimited, |y, free| {
            if marks.inside[y as usize] == r {
                Visit::Skip
            } else if marks.outside[y as usize] == r || free > 0 {
                Visit::Stop
            } else {
                Visit::Enter
            }
        });
        matches!(found, Search::Stopped(_))
    }

    /// The maximal rigid component (unsorted) containing the edge or implied pair
    /// (u, v), found as round `r` through the edges of `g`: with three pebbles pinned on
    /// u and v, a neighbour joins when no free pebble is within its reach, and
    /// everything the failed search saw joins with it.
    pub(crate) fn grow_component(
        &mut self,
        g: &impl Adjacency,
        u: u32,
        v: u32,
        r: u32,
        marks: &mut Marks,
    ) -> Vec<u32> {
        // Three pebbles on an edge or an implied pair can always be gathered.
        self.gather(u, v, 3);
        marks.inside[u as usize] = r;
        marks.inside[v as usize] = r;
        let mut members = vec![u, v];
        let mut frontier = vec![u, v];
        while let Some(x) = frontier.pop() {
            for y in g.neighbors(x) {
                if marks.inside[y as usize] == r || marks.outside[y as usize] == r {
                    continue;
                }
                if self.reaches_pebble(y, [u, v], r, marks) {
                    marks.outside[y as usize] = r;
                } else {
                    // Everything the failed search saw spans a tight set with u, v.
                    for &z in &self.queue {
                        marks.inside[z as usize] = r;
                        members.push(z);
                        frontier.push(z);
                    }
                }
            }
        }
        members
    }
}

/// Asks the processor for the record of slot `z` ahead of its use: a search that
/// enters a vertex reads its out-neighbours' records when it expands it, later. Long
/// searches miss the cache at nearly every step, and these requests overlap the misses
/// (the pebble game of a 10^6-vehicle load: 5.5-5.6 s -> 4.5-4.6 s CPU geometric,
/// 2.3-2.7 s -> 1.6-1.8 s at 3·10^5 unrelated). A plain load in its place gained nothing.
#[inline(always)]
fn prefetch(nodes: &[Node], z: u32) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it never faults and reads nothing the program sees,
    // whatever the address (here one within `nodes` anyway).
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            nodes.as_ptr().wrapping_add(z as usize).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (nodes, z);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plain adjacency list, in the game's numbering.
    struct Adj(Vec<Vec<u32>>);

    impl Adjacency for Adj {
        fn degree(&self, v: u32) -> usize {
            self.0[v as usize].len()
        }
        fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
            self.0[v as usize].iter().copied()
        }
    }

    fn fresh(n: usize) -> (Pebbling, Adj) {
        let mut p = Pebbling::default();
        p.add_slots(n).unwrap();
        (p, Adj(vec![Vec::new(); n]))
    }

    /// The (2,3) pebble game's insertion: four pebbles on the ends, then one covers it.
    fn insert(p: &mut Pebbling, g: &mut Adj, u: u32, v: u32) -> bool {
        if !p.gather(u, v, 4) {
            return false;
        }
        let (tail, head) = if p.free(u) > 0 { (u, v) } else { (v, u) };
        p.cover(tail, head);
        g.0[u as usize].push(v);
        g.0[v as usize].push(u);
        true
    }

    /// The directed edges are the inserted edges, each once (so every independent
    /// edge is covered by exactly one pebble of its tail).
    fn balanced(p: &Pebbling, g: &Adj) -> bool {
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        let mut directed: Vec<(u32, u32)> = (0..p.n_slots() as u32)
            .flat_map(|v| {
                p.out(v)
                    .into_iter()
                    .filter(|&h| h != NONE)
                    .map(move |h| key(v, h))
            })
            .collect();
        let mut inserted: Vec<(u32, u32)> = (0..g.0.len() as u32)
            .flat_map(|v| {
                g.0[v as usize]
                    .iter()
                    .filter(move |&&w| v < w)
                    .map(move |&w| (v, w))
            })
            .collect();
        directed.sort_unstable();
        inserted.sort_unstable();
        directed == inserted
    }

    #[test]
    fn laman_counts_decide_insertions() {
        // K4 in the plane: 2n - 3 = 5 independent edges, the sixth closes a circuit
        // (Laman 1970; the pebble game decides it, Jacobs & Hendrickson 1997).
        let (mut p, mut g) = fresh(4);
        for (u, v) in [(0, 1), (0, 2), (1, 2), (0, 3), (1, 3)] {
            assert!(insert(&mut p, &mut g, u, v), "({u}, {v}) is independent");
            assert!(balanced(&p, &g));
        }
        assert!(!insert(&mut p, &mut g, 2, 3));
        // A refused insertion holds three pebbles on the pair, and the three free
        // pebbles of the rigid motions are all that is left.
        assert_eq!(p.free(2) + p.free(3), 3);
        assert_eq!((0..4).map(|v| u32::from(p.free(v))).sum::<u32>(), 3);
        assert!(balanced(&p, &g));
    }

    #[test]
    fn searches_respect_their_budget_and_blocked_vertices() {
        let (mut p, mut g) = fresh(3);
        for (u, v) in [(0, 1), (1, 2), (0, 2)] {
            assert!(insert(&mut p, &mut g, u, v));
        }
        let holder = (0..3)
            .find(|&v| p.free(v) == 0)
            .expect("a vertex gave both pebbles");
        let mut none = 0;
        assert!(matches!(
            p.bfs(&[holder], &[], &mut none, |_, _| Visit::Enter),
            Search::OutOfBudget
        ));
        let other = (0..3).find(|&v| v != holder).unwrap();
        let mut one = 0;
        assert_eq!(p.gather_limited(holder, other, 4, &mut one), None);
        assert!(balanced(&p, &g));
        // Blocking every other vertex leaves nothing to find.
        let rest: Vec<u32> = (0..3).filter(|&v| v != holder).collect();
        let mut plenty = 10;
        let found = p.bfs(&[holder], &rest, &mut plenty, |_, free| {
            if free > 0 {
                Visit::Stop
            } else {
                Visit::Enter
            }
        });
        assert!(matches!(found, Search::Exhausted));
    }

    #[test]
    fn rigid_component_of_a_triangle_with_a_pendant_link() {
        let (mut p, mut g) = fresh(4);
        for (u, v) in [(0, 1), (1, 2), (0, 2), (2, 3)] {
            assert!(insert(&mut p, &mut g, u, v));
        }
        let mut marks = Marks::new(4).unwrap();
        let mut c = p.grow_component(&g, 0, 1, 1, &mut marks);
        c.sort_unstable();
        assert_eq!(c, vec![0, 1, 2]);
        let mut pendant = p.grow_component(&g, 2, 3, 2, &mut marks);
        pendant.sort_unstable();
        assert_eq!(pendant, vec![2, 3]);
        assert!(balanced(&p, &g));
    }

    #[test]
    fn dead_slots_take_their_pebbles_and_come_back_fresh() {
        let (mut p, _) = fresh(2);
        assert_eq!(p.kill(1), 2);
        assert!(!p.is_alive(1) && p.free(1) == 0);
        assert!(p.revive(1) && p.is_alive(1) && p.free(1) == 2);
        assert!(!p.revive(0), "a live slot is not revived");
        assert!(!p.uncover(0, 1), "no edge 0 -> 1 to drop");
    }
}
