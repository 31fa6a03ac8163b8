//! Robustness maps: what every single loss would need, by lose, record, undo on one
//! working copy of the incremental state (no copy per vehicle).
//!
//! Undoing a vehicle loss removes the links the repair added and brings the vehicle back
//! with its former links; the core gives it a new slot (slots are never reused), so the
//! working copy keeps a map from the caller's slots to its own. The rigidity matroid
//! does not depend on the numbering or the pebble orientation, so every later loss sees
//! the same matroid as on a fresh copy and the greedy picks the same links.

use crate::closing::greedy;
use crate::error::{CoreError, Result};
use crate::framework::{Framework, Oracle};
use crate::instance::Instance;
use crate::interrupt::Interrupt;
use crate::motions::MotionOracle;
use crate::order::hilbert_vertex_rank;
use crate::redundancy::{vertex_safety, Method};

/// What one loss needs: the links the repair adds (caller's slots, in the order taken),
/// how many were needed and how many the candidates could not supply.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LossRecord {
    pub added: Vec<(u32, u32)>,
    pub deficiency: usize,
    pub missing: usize,
}

/// Slot translation between the caller's framework and the working copy.
struct Slots {
    cur: Vec<u32>,
    orig: Vec<u32>,
}

impl Slots {
    fn new(n: usize) -> Self {
        Slots {
            cur: (0..n as u32).collect(),
            orig: (0..n as u32).collect(),
        }
    }

    fn to_work(&self, v: u32) -> Result<u32> {
        self.cur
            .get(v as usize)
            .copied()
            .ok_or(CoreError::NoSuchVertex(v))
    }

    fn to_caller(&self, v: u32) -> u32 {
        self.orig.get(v as usize).copied().unwrap_or(u32::MAX)
    }

    fn moved(&mut self, caller: u32, work: u32) {
        self.cur[caller as usize] = work;
        if self.orig.len() <= work as usize {
            self.orig.resize(work as usize + 1, u32::MAX);
        }
        self.orig[work as usize] = caller;
    }
}

fn check_lists<T>(what: &str, items: &[T], candidates: &[Vec<(u32, u32)>]) -> Result<()> {
    if items.len() != candidates.len() {
        return Err(CoreError::Invalid(format!(
            "{} {what} but {} candidate lists",
            items.len(),
            candidates.len()
        )));
    }
    Ok(())
}

/// For each vehicle slot in `vehicles`, what `fw.lose(v, candidates[i], oracle)` does
/// on `fw` as it is (each loss on its own). `fw` is not changed.
///
/// Vehicles whose loss leaves the formation rigid need nothing (`safe_vehicles`). For
/// the others there are two ways, with the same answers (the greedy over the same
/// matroid):
/// - a formation without redundant links in 2D (auto oracle): lose, record, undo on one
///   working copy with the pebble game. `points` (two per slot), when given, sets the
///   order: a sweep along a Hilbert curve, so the pebble game's last three free pebbles
///   (the trivial motions) stay near the vehicle being tried instead of being fetched
///   from wherever the previous one left them (10^5 vehicles: 340 s in slot order,
///   17 s along the curve);
/// - otherwise the motion oracle per vehicle, on the formation as it is (no change to
///   undo): one sparse elimination each. Changing an over-braced pebble game costs a
///   pass over all its redundant links per removal (230 ms per loss at n = 1000).
pub fn vehicle_loss_map(
    fw: &Framework,
    vehicles: &[u32],
    candidates: &[Vec<(u32, u32)>],
    oracle: Oracle,
    points: Option<&[f64]>,
    stop: &Interrupt,
) -> Result<Vec<LossRecord>> {
    check_lists("vehicles", vehicles, candidates)?;
    let g = fw.graph();
    let order = visit_order(g.n_slots(), vehicles, points)?;
    let mut work = fw.clone();
    if work.dof(stop)? != 0 {
        return Err(CoreError::NotRigid(format!(
            "{} degree(s) of freedom",
            work.dof(stop)?
        )));
    }
    let pebble = fw.dim() == 2 && oracle == Oracle::Auto && work.rank(stop)? == g.n_edges();
    // `work`'s rigidity state is up to date: its copies need not bring theirs.
    let safe = safe_vehicles(&work, stop)?;
    let (live, all) = (g.vertices(), g.edges());
    let mut slots = Slots::new(g.n_slots());
    let mut out = vec![LossRecord::default(); vehicles.len()];
    for i in order {
        let (v, cands) = (vehicles[i], &candidates[i]);
        g.check_vertex(v)?;
        check_candidates(fw, v, cands)?;
        if safe[v as usize] {
            continue;
        }
        if !pebble {
            out[i] = motion_loss(fw, v, cands, (&live, &all), stop)?;
            continue;
        }
        let wv = slots.to_work(v)?;
        let wc = cands
            .iter()
            .map(|&(a, b)| Ok((slots.to_work(a)?, slots.to_work(b)?)))
            .collect::<Result<Vec<_>>>()?;
        let loss = work.lose(wv, &wc, oracle, stop)?;
        let added: Vec<(u32, u32)> = loss
            .added
            .iter()
            .map(|&(a, b)| (slots.to_caller(a), slots.to_caller(b)))
            .collect();
        out[i] = LossRecord {
            added,
            deficiency: loss.deficiency,
            missing: loss.missing,
        };
        if loss.missing > 0 {
            // A refused loss leaves the working copy exactly as it was.
            continue;
        }
        for &(a, b) in &loss.added {
            work.remove_edge(a, b)?;
        }
        let back = work.add_vertices(1)?;
        for &u in &loss.neighbors {
            work.add_edge(back, u)?;
        }
        slots.moved(v, back);
    }
    Ok(out)
}

/// The order the map visits `vehicles` in: along a Hilbert curve through the 2D
/// `points` (one loss after another then finds the free pebbles nearby), else as given.
fn visit_order(n_slots: usize, vehicles: &[u32], points: Option<&[f64]>) -> Result<Vec<usize>> {
    match points {
        Some(p) if p.len() == 2 * n_slots => {
            let rank = hilbert_vertex_rank(p);
            let mut o: Vec<usize> = (0..vehicles.len()).collect();
            o.sort_by_key(|&i| rank.get(vehicles[i] as usize).copied().unwrap_or(u32::MAX));
            Ok(o)
        }
        Some(p) => Err(CoreError::Invalid(format!(
            "{} point coordinates for {} slots (two per slot)",
            p.len(),
            n_slots
        ))),
        None => Ok((0..vehicles.len()).collect()),
    }
}

/// The loss of `v` judged by the motion oracle on the formation as it is (`graph`: its
/// live vertices and edges); nothing to undo.
fn motion_loss(
    fw: &Framework,
    v: u32,
    cands: &[(u32, u32)],
    graph: (&[u32], &[(u32, u32)]),
    stop: &Interrupt,
) -> Result<LossRecord> {
    let (live, all) = graph;
    let mut mo = MotionOracle::for_loss(fw.dim(), fw.coords(), live, all, v, stop)?;
    let deficiency = mo.deficiency();
    let added = greedy(&mut mo, cands, deficiency, stop)?;
    let missing = deficiency - added.len();
    Ok(LossRecord {
        added: if missing == 0 { added } else { Vec::new() },
        deficiency,
        missing,
    })
}

/// Per slot: is the formation rigid without that vehicle? Certain verdicts only (the
/// others are tried with `lose`): isostatic formations by degree, others by the
/// stress columns (`redundancy::vertex_safety`, whose "rigid" answers are certain).
/// A `lose` in an over-braced formation costs a pass of the pebble game over all its
/// redundant links, so skipping the vehicles that need nothing matters (n = 1000
/// Delaunay: 40 s -> under 1 s).
fn safe_vehicles(fw: &Framework, stop: &Interrupt) -> Result<Vec<bool>> {
    let g = fw.graph();
    let mut safe = vec![false; g.n_slots()];
    let inst = Instance::new(fw.dim(), fw.coords(), &g.vertices(), &g.edges())?;
    let n = inst.n();
    if n == 0 {
        return Ok(safe);
    }
    let drop = inst.rigid_rank() - inst.rigid_rank_of(n - 1);
    let mut work = fw.clone();
    if work.rank(stop)? == g.n_edges() {
        for v in g.vertices() {
            safe[v as usize] = g.degree(v) == drop;
        }
        return Ok(safe);
    }
    let s = vertex_safety(&inst, Method::Stress, 0x726f_6275_7374, stop)?;
    for (i, &ok) in s.safe.iter().enumerate() {
        safe[inst.slot(i as u32) as usize] = ok;
    }
    Ok(safe)
}

/// The candidate checks of `Framework::lose`, for a vehicle that is not lost.
fn check_candidates(fw: &Framework, v: u32, cands: &[(u32, u32)]) -> Result<()> {
    let g = fw.graph();
    let nbrs = g.neighbors(v);
    for &(a, b) in cands {
        if a == v
            || b == v
            || a == b
            || !nbrs.contains(&a)
            || !nbrs.contains(&b)
            || g.has_edge(a, b)
        {
            return Err(CoreError::Invalid(format!(
                "candidate ({a}, {b}) is not a pair of unlinked former neighbours of {v}"
            )));
        }
    }
    Ok(())
}

/// For each link in `links`, the repair of its failure alone: the links (from
/// `candidates[i]`, in order, greedily) that restore the rank it leaves. A redundant
/// link needs none. `fw` must be rigid and is not changed. In 2D every test is a pebble
/// search; in 3D and up each is a rank computation (small formations).
pub fn link_loss_map(
    fw: &Framework,
    links: &[(u32, u32)],
    candidates: &[Vec<(u32, u32)>],
    stop: &Interrupt,
) -> Result<Vec<LossRecord>> {
    check_lists("links", links, candidates)?;
    let mut work = fw.clone();
    if work.dof(stop)? != 0 {
        return Err(CoreError::NotRigid(format!(
            "{} degree(s) of freedom",
            work.dof(stop)?
        )));
    }
    let full = work.rigid_rank();
    let mut out = Vec::with_capacity(links.len());
    for (&(a, b), cands) in links.iter().zip(candidates) {
        if !work.graph().has_edge(a, b) {
            return Err(CoreError::NoSuchEdge(a, b));
        }
        work.remove_edge(a, b)?;
        let deficiency = full - work.rank(stop)?;
        let mut added = Vec::new();
        let mut result = Ok(());
        for &(x, y) in cands {
            if added.len() == deficiency {
                break;
            }
            if (x.min(y), x.max(y)) == (a.min(b), a.max(b)) {
                result = Err(CoreError::Invalid(format!(
                    "the failed link ({a}, {b}) is among its own candidates"
                )));
                break;
            }
            match work.is_independent(x, y, stop) {
                Ok(true) => {
                    if let Err(e) = work.add_edge(x, y) {
                        result = Err(e);
                        break;
                    }
                    added.push((x, y));
                }
                Ok(false) => {}
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        for &(x, y) in &added {
            work.remove_edge(x, y)?;
        }
        work.add_edge(a, b)?;
        result?;
        let missing = deficiency - added.len();
        out.push(LossRecord {
            added,
            deficiency,
            missing,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generic::testutil::henneberg;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn framework(dim: usize, n: usize, edges: &[(u32, u32)]) -> Framework {
        let mut fw = Framework::new(dim, 42).unwrap();
        fw.add_vertices(n).unwrap();
        fw.add_edges(edges, None, &Interrupt::never()).unwrap();
        fw
    }

    /// Candidates of v: unlinked pairs of its neighbours, in a seeded random order
    /// (keeping only some, so that repairs can fail).
    fn cands(fw: &Framework, v: u32, rng: &mut ChaCha8Rng, keep: f64) -> Vec<(u32, u32)> {
        let mut c = fw.candidate_pairs(v).unwrap();
        for i in (1..c.len()).rev() {
            c.swap(i, rng.random_range(0..=i));
        }
        c.retain(|_| rng.random_bool(keep));
        c
    }

    #[test]
    fn vehicle_map_equals_lose_on_a_copy() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut failures = 0;
        for trial in 0..24 {
            let dim = 2 + trial % 2;
            let n = rng.random_range(dim + 2..25);
            let mut edges = henneberg(dim, n, 0.4, &mut rng);
            // Some extra links so that some losses need nothing (half of the trials:
            // isostatic formations take the pebble path in 2D).
            let extra = if trial % 4 >= 2 { n / 3 } else { 0 };
            for _ in 0..extra {
                let a = rng.random_range(0..n as u32);
                let b = rng.random_range(0..n as u32);
                if a != b
                    && !edges.contains(&(a.min(b), a.max(b)))
                    && !edges.contains(&(a.max(b), a.min(b)))
                {
                    edges.push((a.min(b), a.max(b)));
                }
            }
            let fw = framework(dim, n, &edges);
            let vehicles: Vec<u32> = (0..n as u32).collect();
            let keep = if trial % 3 == 0 { 0.5 } else { 1.0 };
            let lists: Vec<Vec<(u32, u32)>> = vehicles
                .iter()
                .map(|&v| cands(&fw, v, &mut rng, keep))
                .collect();
            for oracle in [Oracle::Auto, Oracle::Motions] {
                let pts: Vec<f64> = (0..2 * n).map(|_| rng.random::<f64>()).collect();
                let p = (dim == 2 && trial % 2 == 0).then_some(&pts[..]);
                let map = vehicle_loss_map(&fw, &vehicles, &lists, oracle, p, &Interrupt::never())
                    .unwrap();
                for (i, &v) in vehicles.iter().enumerate() {
                    let mut copy = fw.clone();
                    let loss = copy
                        .lose(v, &lists[i], oracle, &Interrupt::never())
                        .unwrap();
                    assert_eq!(map[i].added, loss.added, "trial {trial} v {v}");
                    assert_eq!(
                        (map[i].deficiency, map[i].missing),
                        (loss.deficiency, loss.missing)
                    );
                    failures += (loss.missing > 0) as usize;
                }
            }
            assert_eq!(
                fw.graph().edges(),
                framework(dim, n, &edges).graph().edges()
            );
        }
        assert!(failures > 0);
    }

    #[test]
    fn link_map_matches_remove_and_rank() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..12 {
            let dim = 2 + trial % 2;
            let n = rng.random_range(dim + 2..16);
            let mut edges = henneberg(dim, n, 0.3, &mut rng);
            edges.push((0, n as u32 - 1));
            edges.sort();
            edges.dedup();
            let fw = framework(dim, n, &edges);
            let links = fw.graph().edges();
            let lists: Vec<Vec<(u32, u32)>> = links
                .iter()
                .map(|&(a, b)| {
                    let mut c: Vec<(u32, u32)> = Vec::new();
                    for &x in fw
                        .graph()
                        .neighbors(a)
                        .iter()
                        .chain(fw.graph().neighbors(b))
                    {
                        for y in [a, b] {
                            if x != y
                                && !fw.graph().has_edge(x, y)
                                && !c.contains(&(x.min(y), x.max(y)))
                            {
                                c.push((x.min(y), x.max(y)));
                            }
                        }
                    }
                    c
                })
                .collect();
            let map = link_loss_map(&fw, &links, &lists, &Interrupt::never()).unwrap();
            let red = fw.clone().redundant_edges(&Interrupt::never()).unwrap();
            for (i, &(a, b)) in links.iter().enumerate() {
                let r = &map[i];
                assert_eq!(r.deficiency == 0, red.contains(&(a, b)), "trial {trial}");
                let mut copy = fw.clone();
                copy.remove_edge(a, b).unwrap();
                for &(x, y) in &r.added {
                    copy.add_edge(x, y).unwrap();
                }
                assert_eq!(copy.dof(&Interrupt::never()).unwrap(), r.missing);
            }
            assert_eq!(fw.graph().edges(), links);
        }
    }

    #[test]
    fn bad_input() {
        let fw = framework(2, 4, &[(0, 1), (1, 2), (2, 0), (2, 3), (3, 0)]);
        assert!(matches!(
            vehicle_loss_map(&fw, &[0], &[], Oracle::Auto, None, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            vehicle_loss_map(
                &fw,
                &[9],
                &[vec![]],
                Oracle::Auto,
                None,
                &Interrupt::never()
            ),
            Err(CoreError::NoSuchVertex(9))
        );
        assert!(matches!(
            vehicle_loss_map(
                &fw,
                &[0],
                &[vec![(2, 2)]],
                Oracle::Auto,
                None,
                &Interrupt::never()
            ),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            link_loss_map(&fw, &[(1, 3)], &[vec![]], &Interrupt::never()),
            Err(CoreError::NoSuchEdge(1, 3))
        );
        assert!(matches!(
            link_loss_map(&fw, &[(0, 1)], &[vec![(1, 0)]], &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        let flex = framework(2, 4, &[(0, 1), (1, 2), (2, 3)]);
        assert!(matches!(
            vehicle_loss_map(
                &flex,
                &[0],
                &[vec![]],
                Oracle::Auto,
                None,
                &Interrupt::never()
            ),
            Err(CoreError::NotRigid(_))
        ));
        assert!(matches!(
            link_loss_map(&flex, &[(0, 1)], &[vec![]], &Interrupt::never()),
            Err(CoreError::NotRigid(_))
        ));
    }
}
