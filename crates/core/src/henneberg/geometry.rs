//! Small vector geometry in at most three dimensions for the well-conditioned choices
//! (vectors padded to length 3): dot products, norms and smallest singular values.

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(super) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

pub(super) fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = norm(a);
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        a
    }
}

/// Smallest singular value of the square `dim` x `dim` matrix with rows `rows` (2 or 3).
pub(super) fn smallest_singular(rows: &[[f64; 3]], dim: usize) -> f64 {
    if dim == 2 {
        let (a, b, c, d) = (rows[0][0], rows[0][1], rows[1][0], rows[1][1]);
        let det = (a * d - b * c).abs();
        let s = a * a + b * b + c * c + d * d;
        let big = ((s + (s * s - 4.0 * det * det).max(0.0).sqrt()) / 2.0).sqrt();
        return if big > 0.0 { det / big } else { 0.0 };
    }
    // Smallest eigenvalue of the Gram matrix G = A^T A (symmetric 3 x 3, closed form).
    let mut g = [[0.0; 3]; 3];
    for (i, gi) in g.iter_mut().enumerate() {
        for (j, gij) in gi.iter_mut().enumerate() {
            *gij = rows.iter().map(|r| r[i] * r[j]).sum();
        }
    }
    let q = (g[0][0] + g[1][1] + g[2][2]) / 3.0;
    let off = g[0][1] * g[0][1] + g[0][2] * g[0][2] + g[1][2] * g[1][2];
    let p2 = (g[0][0] - q).powi(2) + (g[1][1] - q).powi(2) + (g[2][2] - q).powi(2) + 2.0 * off;
    if p2 <= 1e-30 * q * q {
        return q.max(0.0).sqrt();
    }
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (g[i][j] - if i == j { q } else { 0.0 }) / p;
    let det_b = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det_b / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let lam = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    lam.max(0.0).sqrt()
}

/// How well unit directions `c` (dim - 1 of them) hold a vehicle across the unit
/// direction `u`: the smallest singular value of their components orthogonal to `u`.
pub(super) fn lateral_support(c: &[[f64; 3]], u: [f64; 3], dim: usize) -> f64 {
    if dim == 2 {
        return (c[0][0] * u[1] - c[0][1] * u[0]).abs();
    }
    // An orthonormal basis (e1, e2) of the plane orthogonal to u.
    let pick = if u[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let d = dot(pick, u);
    let e1 = unit([pick[0] - d * u[0], pick[1] - d * u[1], pick[2] - d * u[2]]);
    let e2 = [
        u[1] * e1[2] - u[2] * e1[1],
        u[2] * e1[0] - u[0] * e1[2],
        u[0] * e1[1] - u[1] * e1[0],
    ];
    let rows = [
        [dot(c[0], e1), dot(c[0], e2), 0.0],
        [dot(c[1], e1), dot(c[1], e2), 0.0],
    ];
    smallest_singular(&rows, 2)
}
