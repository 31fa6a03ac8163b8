//! Losing a vertex and closing ranks: the pebble game judges the candidates in 2D, the
//! motion oracle (from the kept system or a fresh elimination) otherwise.

use super::local::LocalDecision;
use super::{Framework, Loss, Oracle};
use crate::bordered::Bordered;
use crate::closing::{greedy, IndependenceOracle};
use crate::error::{CoreError, Result};
use crate::graph::RemovedVertex;
use crate::interrupt::Interrupt;
use crate::motions::MotionOracle;

impl Framework {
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
    /// or interrupted repair is undone exactly. A small rigid piece around `v`, when
    /// there is one, decides instead (see [`super::local`]).
    fn lose_with_pebbles(
        &mut self,
        v: u32,
        candidates: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Loss> {
        if let Some(decided) = self.decide_in_piece(v, candidates, stop)? {
            return self.lose_as_decided(v, decided);
        }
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

    /// Applies a piece's decision: `v` goes and its links come, each covered by a
    /// pebble from inside the piece; nothing changes when some are missing.
    fn lose_as_decided(&mut self, v: u32, decided: LocalDecision) -> Result<Loss> {
        let LocalDecision {
            added,
            deficiency,
            missing,
            piece,
        } = decided;
        if missing > 0 {
            return Ok(Loss {
                neighbors: self.graph.neighbors(v).to_vec(),
                added: Vec::new(),
                deficiency,
                missing,
            });
        }
        let neighbors = self.graph.remove_vertex(v)?;
        let pg = self
            .pebble
            .as_mut()
            .ok_or_else(|| CoreError::Invalid("no pebble game".into()))?;
        pg.remove_vertex(&self.graph, v, &neighbors)?;
        for &(a, b) in &added {
            self.graph.add_edge(a, b)?;
            let independent = pg.insert_within(a, b, &piece)?;
            debug_assert!(independent, "the piece took the dependent ({a}, {b})");
        }
        Ok(Loss {
            neighbors,
            added,
            deficiency,
            missing: 0,
        })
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
