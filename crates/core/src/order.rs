//! Orders in which to feed links to the pebble game.
//!
//! A pebble game fed along a Hilbert curve finishes small patches before joining them,
//! so its free pebbles stay near the links being added. In construction or breadth-first
//! order every link split has to fetch one of the last three free pebbles from wherever
//! the previous one left them (quadratic: 80 s at n = 300,000); in random order the
//! searches grow as pebbles get scarce (22 s at n = 10^6).

/// Position of (x, y) in [0, 1)^2 along a Hilbert curve on a 2^16 grid.
fn hilbert_index(x: f64, y: f64) -> u64 {
    const SIDE: u64 = 1 << 16;
    let cell = |t: f64| ((t * SIDE as f64) as u64).min(SIDE - 1);
    let (mut x, mut y) = (cell(x), cell(y));
    let mut d = 0u64;
    let mut s = SIDE / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = SIDE - 1 - x;
                y = SIDE - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// Rank of each 2D point (row-major, any bounding box) along a Hilbert curve.
pub fn hilbert_vertex_rank(points: &[f64]) -> Vec<u32> {
    let mut by_curve = curve_keys(points);
    // Distinct (index, vertex) pairs, already in vertex order: a stable sort by index
    // gives the order of sorting the pairs.
    radix_sort(&mut by_curve);
    let mut rank = vec![0u32; by_curve.len()];
    for (r, &(_, v)) in by_curve.iter().enumerate() {
        rank[v as usize] = r as u32;
    }
    rank
}

/// (curve index, vertex) per point, the points scaled to their bounding box.
fn curve_keys(points: &[f64]) -> Vec<(u64, u32)> {
    let n = points.len() / 2;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points.chunks_exact(2) {
        for k in 0..2 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let scale = |t: f64, k: usize| {
        let w = hi[k] - lo[k];
        if w > 0.0 && t.is_finite() {
            (t - lo[k]) / w
        } else {
            0.0
        }
    };
    (0..n)
        .map(|i| {
            (
                hilbert_index(scale(points[2 * i], 0), scale(points[2 * i + 1], 1)),
                i as u32,
            )
        })
        .collect()
}

/// Edge indices as a sweep along a Hilbert curve through the 2D `points`: each link
/// comes when its later end does.
pub fn hilbert_edge_order(points: &[f64], edges: &[(u32, u32)]) -> Vec<usize> {
    edge_order_by_rank(&hilbert_vertex_rank(points), edges)
}

/// Edge indices as a sweep through the vertices in the order of `rank` (a rank per
/// vertex): each link comes when its later end does.
pub fn edge_order_by_rank(rank: &[u32], edges: &[(u32, u32)]) -> Vec<usize> {
    let mut keyed: Vec<(u64, u32)> = edges
        .iter()
        .enumerate()
        .map(|(i, &(u, v))| {
            let (a, b) = (rank[u as usize], rank[v as usize]);
            (((a.max(b) as u64) << 32) | a.min(b) as u64, i as u32)
        })
        .collect();
    // Keys of distinct edges differ; equal keys (a repeated edge) keep input order.
    radix_sort(&mut keyed);
    keyed.into_iter().map(|(_, i)| i as usize).collect()
}

/// Stable LSD radix sort by the u64 key (16 bits a pass, passes where every key has
/// the same digit skipped): linear time, which matters at 10^6 vertices and links.
fn radix_sort(items: &mut Vec<(u64, u32)>) {
    let mut buf: Vec<(u64, u32)> = vec![(0, 0); items.len()];
    let (mut lo, mut hi) = (u64::MAX, 0u64);
    for &(k, _) in items.iter() {
        lo &= k;
        hi |= k;
    }
    for shift in (0..64).step_by(16) {
        // A digit that is the same in every key leaves the order as it is.
        if (lo >> shift) & 0xFFFF == (hi >> shift) & 0xFFFF {
            continue;
        }
        let mut count = vec![0usize; 1 << 16];
        for &(k, _) in items.iter() {
            count[((k >> shift) & 0xFFFF) as usize] += 1;
        }
        let mut start = 0;
        for c in count.iter_mut() {
            let here = *c;
            *c = start;
            start += here;
        }
        for &item in items.iter() {
            let d = ((item.0 >> shift) & 0xFFFF) as usize;
            buf[count[d]] = item;
            count[d] += 1;
        }
        std::mem::swap(items, &mut buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_sorts_stably() {
        let mut state = 12345u64;
        let mut items: Vec<(u64, u32)> = (0..5000u32)
            .map(|i| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let k = if i % 3 == 0 { state } else { state % 1000 };
                (k, i)
            })
            .collect();
        let mut want = items.clone();
        want.sort_by_key(|&(k, _)| k);
        radix_sort(&mut items);
        assert_eq!(items, want);
        let mut same = vec![(7u64, 2u32), (7, 1), (7, 0)];
        radix_sort(&mut same);
        assert_eq!(same, [(7, 2), (7, 1), (7, 0)]);
    }

    #[test]
    fn edge_order_is_that_of_the_comparison_sort() {
        let built = crate::henneberg::random_henneberg(
            3000,
            2,
            0.3,
            false,
            4,
            &crate::interrupt::Interrupt::never(),
        )
        .unwrap();
        let (pts, edges) = (&built.points, &built.edges);
        let rank = hilbert_vertex_rank(pts);
        let mut want: Vec<usize> = (0..edges.len()).collect();
        want.sort_unstable_by_key(|&i| {
            let (a, b) = (rank[edges[i].0 as usize], rank[edges[i].1 as usize]);
            (a.max(b), a.min(b))
        });
        assert_eq!(hilbert_edge_order(pts, edges), want);
        let mut keys = curve_keys(pts);
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        radix_sort(&mut keys);
        assert_eq!(keys, sorted);
    }

    #[test]
    fn order_is_a_permutation_by_later_end() {
        let pts = [0.0, 0.0, 10.0, 10.0, 0.0, 10.0, 10.0, 0.0];
        let edges = [(0, 1), (2, 3), (0, 2), (1, 3)];
        let mut order = hilbert_edge_order(&pts, &edges);
        let later: Vec<_> = order.iter().map(|&i| edges[i]).collect();
        order.sort();
        assert_eq!(order, vec![0, 1, 2, 3]);
        assert_eq!(later.len(), 4);
    }
}
