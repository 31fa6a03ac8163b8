//! Geometric nested dissection: an elimination order of the vertices of a framework
//! for a sparse factorisation of its (pinned) rigidity matrix. Each part is split at
//! the median of its widest coordinate; a minimum vertex cover of the edges between
//! the two halves (König's construction from a maximum matching) is the separator,
//! ordered after both halves, which are ordered the same way down to small parts.

use crate::error::{CoreError, Result};

/// A part of the vertices with the edges that have both ends in it.
struct Part {
    vertices: Vec<u32>,
    edges: Vec<(u32, u32)>,
}

/// A maximum matching of the bipartite graph `adjacency` (left vertex -> right
/// vertices) by augmenting paths, then a minimum vertex cover from it (König): the left
/// vertices not reached by alternating paths from the unmatched left vertices, and the
/// right vertices reached. Returns the cover as two masks.
fn minimum_cover(adjacency: &[Vec<u32>], right: usize) -> (Vec<bool>, Vec<bool>) {
    let left = adjacency.len();
    let mut left_of = vec![u32::MAX; right];
    let mut right_of = vec![u32::MAX; left];
    let mut seen = vec![usize::MAX; right];
    for start in 0..left {
        // Iterative depth-first search for an augmenting path from `start`.
        let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
        let mut path: Vec<usize> = Vec::new();
        let mut found = false;
        while let Some(top) = stack.last_mut() {
            let (u, next) = *top;
            if let Some(&r) = adjacency[u].get(next) {
                top.1 += 1;
                let r = r as usize;
                if seen[r] == start {
                    continue;
                }
                seen[r] = start;
                path.push(r);
                if left_of[r] == u32::MAX {
                    found = true;
                    break;
                }
                stack.push((left_of[r] as usize, 0));
            } else {
                stack.pop();
                path.pop();
            }
        }
        if found {
            for (&(u, _), &r) in stack.iter().zip(&path) {
                right_of[u] = r as u32;
                left_of[r] = u as u32;
            }
        }
    }
    let mut reached_left: Vec<bool> = right_of.iter().map(|&r| r == u32::MAX).collect();
    let mut reached_right = vec![false; right];
    let mut queue: Vec<usize> = (0..left).filter(|&u| reached_left[u]).collect();
    while let Some(u) = queue.pop() {
        for &r in &adjacency[u] {
            let r = r as usize;
            if !reached_right[r] {
                reached_right[r] = true;
                let w = left_of[r] as usize; // matched: the matching is maximum
                if !reached_left[w] {
                    reached_left[w] = true;
                    queue.push(w);
                }
            }
        }
    }
    let cover_left = reached_left.iter().map(|&z| !z).collect();
    (cover_left, reached_right)
}

/// Splits `part` at the median of its widest coordinate into (low, high, separator).
fn split(dim: usize, points: &[f64], part: &Part, side: &mut [u8], local: &mut [u32]) -> [Part; 3] {
    let coordinate = |v: u32, a: usize| points[v as usize * dim + a];
    let widest = (0..dim)
        .map(|a| {
            let (lo, hi) = part
                .vertices
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(coordinate(v, a)), hi.max(coordinate(v, a)))
                });
            hi - lo
        })
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (a, w)| {
            if w > best.1 {
                (a, w)
            } else {
                best
            }
        })
        .0;
    let mut sorted = part.vertices.clone();
    let half = sorted.len() / 2;
    sorted.select_nth_unstable_by(half, |&a, &b| {
        coordinate(a, widest).total_cmp(&coordinate(b, widest))
    });
    let (low, high) = sorted.split_at(half);
    for (code, half_vertices) in [(0u8, low), (1u8, high)] {
        for (i, &v) in half_vertices.iter().enumerate() {
            side[v as usize] = code;
            local[v as usize] = i as u32;
        }
    }
    let mut adjacency = vec![Vec::new(); low.len()];
    for &(a, b) in &part.edges {
        let (a, b) = if side[a as usize] == 0 {
            (a, b)
        } else {
            (b, a)
        };
        if side[a as usize] == 0 && side[b as usize] == 1 {
            adjacency[local[a as usize] as usize].push(local[b as usize]);
        }
    }
    let (cover_low, cover_high) = minimum_cover(&adjacency, high.len());
    let mut separator = Vec::new();
    for (half_vertices, cover) in [(low, &cover_low), (high, &cover_high)] {
        for (&v, &c) in half_vertices.iter().zip(cover.iter()) {
            if c {
                side[v as usize] = 2;
                separator.push(v);
            }
        }
    }
    let [low_part, high_part] = [0u8, 1].map(|code| Part {
        vertices: part
            .vertices
            .iter()
            .copied()
            .filter(|&v| side[v as usize] == code)
            .collect(),
        edges: Vec::new(),
    });
    let separator = Part {
        vertices: separator,
        edges: Vec::new(),
    };
    let mut parts = [low_part, high_part, separator];
    for &(a, b) in &part.edges {
        let (sa, sb) = (side[a as usize], side[b as usize]);
        if sa == sb && sa < 2 {
            parts[sa as usize].edges.push((a, b));
        }
    }
    parts
}

/// An elimination order of vertices `0..n` (`points`: `n * dim` coordinates) by
/// geometric nested dissection down to parts of `leaf` vertices; each separator comes
/// after the two halves it separates.
pub fn nested_dissection(
    dim: usize,
    points: &[f64],
    edges: &[(u32, u32)],
    leaf: usize,
) -> Result<Vec<u32>> {
    if dim == 0 || !points.len().is_multiple_of(dim) {
        return Err(CoreError::Invalid(format!(
            "nested dissection: {} coordinates are not points of dimension {dim}",
            points.len()
        )));
    }
    let n = points.len() / dim;
    if let Some(&(a, b)) = edges
        .iter()
        .find(|&&(a, b)| a as usize >= n || b as usize >= n)
    {
        return Err(CoreError::Invalid(format!(
            "nested dissection: edge ({a}, {b}) names a vertex beyond {n}"
        )));
    }
    let mut side = vec![0u8; n];
    let mut local = vec![0u32; n];
    let mut reversed: Vec<Vec<u32>> = Vec::new();
    let mut stack = vec![Part {
        vertices: (0..n as u32).collect(),
        edges: edges.to_vec(),
    }];
    // Emitted in reverse (separator, second half, first half), reversed at the end.
    while let Some(part) = stack.pop() {
        if part.vertices.len() <= leaf.max(1) {
            reversed.push(part.vertices);
            continue;
        }
        let [low, high, separator] = split(dim, points, &part, &mut side, &mut local);
        reversed.push(separator.vertices);
        stack.push(low);
        stack.push(high);
    }
    Ok(reversed.into_iter().rev().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_is_cut_in_the_middle() {
        let points: Vec<f64> = (0..80).flat_map(|x| [f64::from(x), 0.0]).collect();
        let edges: Vec<(u32, u32)> = (0..79).map(|i| (i, i + 1)).collect();
        let order = nested_dissection(2, &points, &edges, 32).unwrap();
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..80).collect::<Vec<u32>>());
        assert!(matches!(order[79], 39 | 40));
    }

    #[test]
    fn the_cover_is_minimum_and_meets_every_edge() {
        // A star from left 0 to rights 0..3 plus a matching 1-3, 2-4: cover {left 0, 1, 2}
        // or an equally small one, size 3 (König: the matching's size).
        let adjacency = vec![vec![0, 1, 2], vec![3], vec![4]];
        let (left, right) = minimum_cover(&adjacency, 5);
        let size = left.iter().chain(right.iter()).filter(|&&c| c).count();
        assert_eq!(size, 3);
        for (u, rs) in adjacency.iter().enumerate() {
            assert!(rs.iter().all(|&r| left[u] || right[r as usize]));
        }
    }

    /// Fill of a symmetric elimination in `order` (the elimination game): the edges
    /// added when each vertex's later neighbours are joined into a clique.
    fn fill(n: usize, edges: &[(u32, u32)], order: &[u32]) -> usize {
        let mut position = vec![0; n];
        for (i, &v) in order.iter().enumerate() {
            position[v as usize] = i;
        }
        let mut adjacent = vec![std::collections::BTreeSet::new(); n];
        for &(a, b) in edges {
            adjacent[a as usize].insert(b as usize);
            adjacent[b as usize].insert(a as usize);
        }
        let mut added = 0;
        for &v in order {
            let later: Vec<usize> = adjacent[v as usize]
                .iter()
                .copied()
                .filter(|&w| position[w] > position[v as usize])
                .collect();
            for (i, &a) in later.iter().enumerate() {
                for &b in &later[i + 1..] {
                    if adjacent[a].insert(b) {
                        adjacent[b].insert(a);
                        added += 1;
                    }
                }
            }
        }
        added
    }

    #[test]
    fn dissection_fills_far_less_than_a_scattered_order() {
        // A 3D grid of 6^3 vertices with its face diagonals; a scattered order (a fixed
        // stride) against the dissection.
        let w = 6u32;
        let index = |x: u32, y: u32, z: u32| x + w * (y + w * z);
        let points: Vec<f64> = (0..w * w * w)
            .flat_map(|v| {
                [
                    f64::from(v % w),
                    f64::from(v / w % w),
                    f64::from(v / (w * w)),
                ]
            })
            .collect();
        let mut edges = Vec::new();
        for z in 0..w {
            for y in 0..w {
                for x in 0..w {
                    let v = index(x, y, z);
                    for (dx, dy, dz) in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1)] {
                        if x + dx < w && y + dy < w && z + dz < w {
                            edges.push((v, index(x + dx, y + dy, z + dz)));
                        }
                    }
                }
            }
        }
        let n = (w * w * w) as usize;
        let order = nested_dissection(3, &points, &edges, 8).unwrap();
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n as u32).collect::<Vec<u32>>());
        let scattered: Vec<u32> = (0..n as u32).map(|i| (i * 97) % n as u32).collect();
        let (ours, theirs) = (fill(n, &edges, &order), fill(n, &edges, &scattered));
        assert!(2 * ours < theirs, "fill {ours} against {theirs}"); // measured 3,964 against 8,575
        assert!(nested_dissection(3, &points[..5], &edges, 8).is_err());
        assert!(nested_dissection(3, &points, &[(0, 999)], 8).is_err());
    }
}
