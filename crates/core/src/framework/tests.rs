//! Tests of the framework: losses with both oracles, refused and interrupted repairs
//! rolled back, bulk loads (all or nothing, the state on demand), errors that change
//! nothing, components and redundancy in slot numbering.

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

/// The losses a rigid piece around the lost vertex decides (see `local`) take the same
/// links as the motion oracle, an exact test of another kind, over a long run of random
/// losses; afterwards the pebble game still answers as one built afresh.
#[test]
fn losses_decided_in_a_piece_agree_with_the_motion_oracle() {
    let built = random_henneberg(400, 2, 0.3, true, 11, &never()).unwrap();
    let mut fw = Framework::new(2, 11).unwrap();
    fw.add_vertices(400).unwrap();
    fw.add_edges(&built.edges, Some(&built.points), &never())
        .unwrap();
    let mut alive: Vec<u32> = (0..400).collect();
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut in_piece = 0;
    for _ in 0..150 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let v = alive.swap_remove((state % alive.len() as u64) as usize);
        let cand = fw.candidate_pairs(v).unwrap();
        in_piece += usize::from(fw.decide_in_piece(v, &cand, &never()).unwrap().is_some());
        let mut other = fw.clone();
        let a = fw.lose(v, &cand, Oracle::Auto, &never()).unwrap();
        let b = other.lose(v, &cand, Oracle::Motions, &never()).unwrap();
        assert_eq!(a, b, "vertex {v}");
        assert_eq!(fw.dof(&never()).unwrap(), 0);
    }
    assert!(
        in_piece >= 30,
        "only {in_piece} losses were decided in a piece"
    );
    let mut fresh = Framework::new(2, 11).unwrap();
    fresh.add_vertices(400).unwrap();
    for v in 0..400u32 {
        if !fw.graph().is_alive(v) {
            fresh.remove_vertex(v).unwrap();
        }
    }
    fresh
        .add_edges(&fw.graph().edges(), None, &never())
        .unwrap();
    assert_eq!(fresh.rank(&never()).unwrap(), fw.rank(&never()).unwrap());
    // Flexible again, so that independence has answers of both kinds to agree on.
    for &(a, b) in fw.graph().edges().iter().step_by(37) {
        fw.remove_edge(a, b).unwrap();
        fresh.remove_edge(a, b).unwrap();
    }
    assert_eq!(fresh.rank(&never()).unwrap(), fw.rank(&never()).unwrap());
    let mut independent = 0;
    for &v in alive.iter().take(40) {
        for &w in alive.iter().rev().take(10) {
            if v != w && !fw.graph().has_edge(v, w) {
                let (x, y) = (
                    fw.is_independent(v, w, &never()),
                    fresh.is_independent(v, w, &never()),
                );
                let x = x.unwrap();
                assert_eq!(x, y.unwrap(), "pair ({v}, {w})");
                independent += usize::from(x);
            }
        }
    }
    assert!(
        independent > 0 && independent < 400,
        "{independent} of 400 pairs independent"
    );
}
