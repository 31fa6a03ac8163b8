//! A uniform grid over the unit cube: the nearest placed vehicles of a new one, for
//! the geometric choices of a random Henneberg formation.

/// Uniform grid over the unit cube for nearest placed neighbours. Vertices are placed
/// in id order, so "placed" means an id below the query's, and each cell lists its
/// vertices by increasing id.
pub(super) struct Grid {
    dim: usize,
    side: usize,
    cell: f64,
    start: Vec<u32>,
    items: Vec<u32>,
    /// Coordinates of `items` in the same order, so a cell is read contiguously.
    coords: Vec<f64>,
}

impl Grid {
    pub(super) fn new(points: &[f64], dim: usize) -> Grid {
        let n = points.len() / dim;
        // About two points per cell.
        let side = (((n as f64) / 2.0).powf(1.0 / dim as f64).floor() as usize).max(1);
        let n_cells = side.pow(dim as u32);
        let mut g = Grid {
            dim,
            side,
            cell: 1.0 / side as f64,
            start: vec![0; n_cells + 1],
            items: vec![0; n],
            coords: Vec::new(),
        };
        let cells: Vec<usize> = (0..n)
            .map(|i| g.cell_index(&points[i * dim..(i + 1) * dim]))
            .collect();
        for &c in &cells {
            g.start[c + 1] += 1;
        }
        for c in 0..n_cells {
            g.start[c + 1] += g.start[c];
        }
        let mut fill: Vec<u32> = g.start[..n_cells].to_vec();
        for (i, &c) in cells.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g.coords = g
            .items
            .iter()
            .flat_map(|&i| {
                points[i as usize * dim..(i as usize + 1) * dim]
                    .iter()
                    .copied()
            })
            .collect();
        g
    }

    fn coord(&self, x: f64) -> usize {
        ((x * self.side as f64).floor().max(0.0) as usize).min(self.side - 1)
    }

    fn cell_index(&self, p: &[f64]) -> usize {
        p.iter()
            .rev()
            .fold(0, |acc, &x| acc * self.side + self.coord(x))
    }

    /// The `k` nearest vertices with id below `w` to vertex `w`, nearest first
    /// (ties by id), into `best` as (squared distance, id).
    pub(super) fn nearest(&self, points: &[f64], w: usize, k: usize, best: &mut Vec<(f64, u32)>) {
        best.clear();
        let dim = self.dim;
        let k = k.min(w);
        if k == 0 {
            return;
        }
        let q = &points[w * dim..(w + 1) * dim];
        let c: Vec<usize> = q.iter().map(|&x| self.coord(x)).collect();
        let mut lo = vec![0usize; dim];
        let mut hi = vec![0usize; dim];
        let mut idx = vec![0usize; dim];
        for r in 0.. {
            for i in 0..dim {
                lo[i] = c[i].saturating_sub(r);
                hi[i] = (c[i] + r).min(self.side - 1);
            }
            idx.copy_from_slice(&lo);
            'cells: loop {
                let on_shell = (0..dim).any(|i| idx[i].abs_diff(c[i]) == r);
                if on_shell {
                    let cell = idx.iter().rev().fold(0, |acc, &x| acc * self.side + x);
                    for j in self.start[cell] as usize..self.start[cell + 1] as usize {
                        let v = self.items[j];
                        if v as usize >= w {
                            break;
                        }
                        let p = &self.coords[j * dim..(j + 1) * dim];
                        let d2: f64 = p.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum();
                        if best.len() == k && (d2, v) >= best[k - 1] {
                            continue;
                        }
                        let pos = best.partition_point(|&e| e < (d2, v));
                        best.insert(pos, (d2, v));
                        best.truncate(k);
                    }
                }
                // Odometer over the cube of cells [lo, hi].
                let mut i = 0;
                loop {
                    if i == dim {
                        break 'cells;
                    }
                    if idx[i] < hi[i] {
                        idx[i] += 1;
                        break;
                    }
                    idx[i] = lo[i];
                    i += 1;
                }
            }
            // Any vertex not seen yet lies outside the cube of rings 0..=r.
            let mut bound = f64::INFINITY;
            for i in 0..dim {
                if c[i] > r {
                    bound = bound.min(q[i] - (c[i] - r) as f64 * self.cell);
                }
                if c[i] + r + 1 < self.side {
                    bound = bound.min((c[i] + r + 1) as f64 * self.cell - q[i]);
                }
            }
            if bound == f64::INFINITY || (best.len() == k && best[k - 1].0 <= bound * bound) {
                return;
            }
        }
    }
}
