//! Tests of random Henneberg formations, their replay and sequence recovery.

use super::*;
use crate::graph::Graph;
use crate::pebble::PebbleGame;

fn sorted(mut e: Vec<(u32, u32)>) -> Vec<(u32, u32)> {
    e.sort_unstable();
    e
}

#[test]
fn edge_counts_and_determinism() {
    for dim in [2usize, 3] {
        for geometric in [false, true] {
            for &p in &[0.0, 0.3, 1.0] {
                for n in [dim, dim + 1, dim + 2, 50] {
                    let b = random_henneberg(n, dim, p, geometric, 5, &Interrupt::never()).unwrap();
                    assert_eq!(b.edges.len(), dim * n - dim * (dim + 1) / 2);
                    assert_eq!(b.points.len(), n * dim);
                    assert!(b.points.iter().all(|&x| (0.0..1.0).contains(&x)));
                    assert_eq!(b.steps.len(), n - dim + 1);
                    assert_eq!(replay(dim, &b.steps).unwrap(), sorted(b.edges.clone()));
                    let again =
                        random_henneberg(n, dim, p, geometric, 5, &Interrupt::never()).unwrap();
                    assert_eq!(again, b);
                }
            }
        }
    }
}

#[test]
fn splits_happen_and_geometric_order_is_by_distance_from_centre() {
    let b = random_henneberg(400, 2, 0.5, true, 9, &Interrupt::never()).unwrap();
    let splits = b
        .steps
        .iter()
        .filter(|s| matches!(s, Step::Split { .. }))
        .count();
    assert!(splits > 100, "{splits} splits");
    let r: Vec<f64> = b
        .points
        .chunks(2)
        .map(|p| (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2))
        .collect();
    assert!(r.windows(2).all(|w| w[0] <= w[1]));
    let u = random_henneberg(400, 3, 0.5, false, 9, &Interrupt::never()).unwrap();
    assert!(
        u.steps
            .iter()
            .filter(|s| matches!(s, Step::Split { .. }))
            .count()
            > 100
    );
}

#[test]
fn geometric_links_are_to_nearest_vehicles() {
    let b = random_henneberg(300, 2, 0.0, true, 2, &Interrupt::never()).unwrap();
    let d2 = |i: u32, j: u32| {
        let (p, q) = (&b.points[2 * i as usize..], &b.points[2 * j as usize..]);
        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)
    };
    for s in &b.steps[1..] {
        let Step::Add { vertex, links } = s else {
            panic!("unexpected split")
        };
        let mut all: Vec<u32> = (0..*vertex).collect();
        all.sort_by(|&x, &y| d2(*vertex, x).total_cmp(&d2(*vertex, y)));
        assert_eq!(links, &all[..2].to_vec());
    }
}

#[test]
fn built_2d_graphs_are_laman() {
    for geometric in [false, true] {
        let b = random_henneberg(3000, 2, 0.3, geometric, 4, &Interrupt::never()).unwrap();
        let mut pg = PebbleGame::new();
        let mut g = Graph::new();
        pg.add_vertices(3000).unwrap();
        g.add_vertices(3000).unwrap();
        for &(u, v) in &b.edges {
            g.add_edge(u, v).unwrap();
            assert!(pg.add_edge(&g, u, v).unwrap());
        }
        assert_eq!(pg.rank(), 2 * 3000 - 3);
    }
}

#[test]
fn bad_parameters_are_refused() {
    assert!(matches!(
        random_henneberg(5, 1, 0.3, true, 0, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert!(matches!(
        random_henneberg(2, 3, 0.3, true, 0, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert!(matches!(
        random_henneberg(5, 2, 1.5, true, 0, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert!(matches!(
        random_henneberg(5, 2, -0.1, false, 0, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert!(matches!(
        random_henneberg(5, 2, f64::NAN, false, 0, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
}

#[test]
fn recovery_replays_to_the_same_edges() {
    for (seed, geometric, p) in [
        (1, false, 0.0),
        (2, false, 0.5),
        (3, true, 0.3),
        (4, true, 1.0),
        (5, false, 1.0),
    ] {
        for n in [2usize, 3, 4, 10, 200, 2000] {
            let b = random_henneberg(n, 2, p, geometric, seed, &Interrupt::never()).unwrap();
            let vs: Vec<u32> = (0..n as u32).collect();
            let steps = recover_sequence_2d(n, &vs, &b.edges, &Interrupt::never()).unwrap();
            assert!(matches!(steps[0], Step::Start { .. }));
            assert_eq!(steps.len(), n - 1);
            assert_eq!(
                replay(2, &steps).unwrap(),
                sorted(b.edges.clone()),
                "n {n} seed {seed}"
            );
        }
    }
}

#[test]
fn conditioned_choices_replay_to_the_same_edges() {
    // Whatever it chooses, a conditioned construction is a Henneberg sequence.
    for (dim, seed, p) in [(2, 1, 0.3), (2, 2, 1.0), (3, 3, 0.3), (3, 4, 0.0)] {
        let b = random_henneberg_with(300, dim, p, Choice::Conditioned, seed, &Interrupt::never())
            .unwrap();
        assert_eq!(b.edges.len(), dim * 300 - dim * (dim + 1) / 2);
        assert_eq!(
            replay(dim, &b.steps).unwrap(),
            sorted(b.edges.clone()),
            "dim {dim} seed {seed}"
        );
    }
}

#[test]
fn recovery_on_sparse_slots_and_known_graphs() {
    // K_{3,3} (all degrees 3: only inverse splits) on slots 10..16 among 20.
    let vs: Vec<u32> = (10..16).collect();
    let e: Vec<(u32, u32)> = (10..13)
        .flat_map(|a| (13..16).map(move |b| (a, b)))
        .collect();
    let steps = recover_sequence_2d(20, &vs, &e, &Interrupt::never()).unwrap();
    assert!(steps.iter().any(|s| matches!(s, Step::Split { .. })));
    assert_eq!(replay(2, &steps).unwrap(), sorted(e));
    // A triangular prism: 6 vertices, 9 links, Laman.
    let prism = vec![
        (0, 1),
        (1, 2),
        (0, 2),
        (3, 4),
        (4, 5),
        (3, 5),
        (0, 3),
        (1, 4),
        (2, 5),
    ];
    let steps =
        recover_sequence_2d(6, &(0..6).collect::<Vec<_>>(), &prism, &Interrupt::never()).unwrap();
    assert_eq!(replay(2, &steps).unwrap(), sorted(prism));
}

#[test]
fn recovery_refuses_non_laman() {
    let vs: Vec<u32> = (0..5).collect();
    // Bowtie: flexible.
    let bowtie = [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4), (2, 4)];
    assert!(matches!(
        recover_sequence_2d(5, &vs, &bowtie, &Interrupt::never()),
        Err(CoreError::NotRigid(_))
    ));
    // K4 plus a degree-2 vertex: rigid with a redundant link.
    let over = [
        (0, 1),
        (0, 2),
        (0, 3),
        (1, 2),
        (1, 3),
        (2, 3),
        (3, 4),
        (2, 4),
    ];
    assert!(matches!(
        recover_sequence_2d(5, &vs, &over, &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    // 2n - 3 links but a redundant K4 and a flexible part.
    let mixed = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (3, 4)];
    assert!(matches!(
        recover_sequence_2d(5, &vs, &mixed, &Interrupt::never()),
        Err(CoreError::NotRigid(_))
    ));
    assert_eq!(
        recover_sequence_2d(5, &vs, &[(0, 9)], &Interrupt::never()),
        Err(CoreError::NoSuchVertex(9))
    );
    assert_eq!(
        recover_sequence_2d(5, &vs, &[(0, 1), (1, 0)], &Interrupt::never()),
        Err(CoreError::DuplicateEdge(1, 0))
    );
    assert_eq!(
        recover_sequence_2d(5, &vs, &[(0, 0)], &Interrupt::never()),
        Err(CoreError::SelfLoop(0))
    );
    assert!(matches!(
        recover_sequence_2d(5, &[1], &[], &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert!(matches!(
        recover_sequence_2d(5, &[1, 1], &[], &Interrupt::never()),
        Err(CoreError::Invalid(_))
    ));
    assert_eq!(
        recover_sequence_2d(5, &[1, 7], &[], &Interrupt::never()),
        Err(CoreError::NoSuchVertex(7))
    );
}

#[test]
fn replay_refuses_invalid_steps() {
    let start = Step::Start {
        vertices: vec![0, 1],
    };
    let add = |v: u32, l: Vec<u32>| Step::Add {
        vertex: v,
        links: l,
    };
    let split = |v: u32, link: (u32, u32), l: Vec<u32>| Step::Split {
        vertex: v,
        link,
        links: l,
    };
    assert!(replay(2, &[]).is_err());
    assert_eq!(
        replay(1, std::slice::from_ref(&start)),
        Err(CoreError::BadDimension(1))
    );
    assert_eq!(
        replay(2, std::slice::from_ref(&start)).unwrap(),
        vec![(0, 1)]
    );
    for bad in [
        vec![add(2, vec![0, 1])],
        vec![start.clone(), start.clone()],
        vec![Step::Start {
            vertices: vec![0, 0],
        }],
        vec![start.clone(), add(1, vec![0, 1])],
        vec![start.clone(), add(2, vec![0])],
        vec![start.clone(), add(2, vec![0, 0])],
        vec![start.clone(), add(2, vec![0, 5])],
        vec![
            start.clone(),
            add(2, vec![0, 1]),
            add(3, vec![0, 1]),
            split(4, (0, 2), vec![0, 1, 3]),
        ],
        vec![
            start.clone(),
            add(2, vec![0, 1]),
            add(3, vec![1, 2]),
            split(4, (0, 3), vec![0, 3, 1]),
        ],
    ] {
        assert!(
            matches!(replay(2, &bad), Err(CoreError::InvalidStep(_))),
            "{bad:?}"
        );
    }
    let ok = vec![start, add(2, vec![0, 1]), split(3, (1, 2), vec![1, 2, 0])];
    assert_eq!(
        replay(2, &ok).unwrap(),
        vec![(0, 1), (0, 2), (0, 3), (1, 3), (2, 3)]
    );
}
