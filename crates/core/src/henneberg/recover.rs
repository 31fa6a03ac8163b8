//! Recovery of a Henneberg sequence that builds a given 2D Laman graph, by peeling
//! vertices of degree 2 and 3 against an incremental pebble game.

use super::Step;
use crate::error::{CoreError, Result};
use crate::graph::{edge_key, Graph};
use crate::interrupt::Interrupt;
use crate::memory::filled;
use crate::pebble::PebbleGame;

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
