//! Arithmetic in the prime field F_p, p = 2^61 - 1 (a Mersenne prime), used for exact
//! randomised generic rank: products fit in a u128 and reduce with shifts and adds.
//!
//! Every function expects its arguments already reduced (in `[0, p)`) and returns a
//! reduced value.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The field modulus, 2^61 - 1.
pub const P: u64 = (1u64 << 61) - 1;

/// Reduces any `u64` into `[0, p)`.
#[inline]
pub fn reduce(a: u64) -> u64 {
    // a = hi * 2^61 + lo and 2^61 = 1 (mod p).
    let r = (a & P) + (a >> 61);
    if r >= P {
        r - P
    } else {
        r
    }
}

/// Reduces any u128 (e.g. a sum of up to 63 products of reduced values) into `[0, p)`.
#[inline]
pub fn reduce_u128(a: u128) -> u64 {
    // a = h * 2^122 + m * 2^61 + l and 2^61 = 1 (mod p); h < 64, so the sum fits.
    let l = (a as u64) & P;
    let m = ((a >> 61) as u64) & P;
    let h = (a >> 122) as u64;
    reduce(l + m + h)
}

#[inline]
pub fn add(a: u64, b: u64) -> u64 {
    let s = a + b;
    if s >= P {
        s - P
    } else {
        s
    }
}

#[inline]
pub fn sub(a: u64, b: u64) -> u64 {
    if a >= b {
        a - b
    } else {
        a + P - b
    }
}

#[inline]
pub fn neg(a: u64) -> u64 {
    if a == 0 {
        0
    } else {
        P - a
    }
}

#[inline]
pub fn mul(a: u64, b: u64) -> u64 {
    let prod = (a as u128) * (b as u128);
    // prod < (p-1)^2 < p * 2^61, so hi <= p - 1 and one subtraction suffices.
    let lo = (prod as u64) & P;
    let hi = (prod >> 61) as u64;
    let r = lo + hi;
    if r >= P {
        r - P
    } else {
        r
    }
}

/// `a - f * b`, the update of Gaussian elimination.
#[inline]
pub fn sub_mul(a: u64, f: u64, b: u64) -> u64 {
    sub(a, mul(f, b))
}

pub fn pow(mut base: u64, mut exp: u64) -> u64 {
    let mut acc = 1u64;
    while exp > 0 {
        if exp & 1 == 1 {
            acc = mul(acc, base);
        }
        base = mul(base, base);
        exp >>= 1;
    }
    acc
}

/// Multiplicative inverse, a^(p-2) by Fermat's little theorem; `None` for zero. About
/// 120 products with shifts and adds: several times faster than Euclid's algorithm,
/// whose 128-bit divisions took most of an elimination with one inverse per pivot.
pub fn inv(a: u64) -> Option<u64> {
    let a = reduce(a);
    (a != 0).then(|| pow(a, P - 2))
}

/// Independent vectors over F_p in row echelon form: each is 1 at its pivot position
/// and zero at the pivots of the earlier ones, so one pass in insertion order reduces a
/// vector against all of them.
#[derive(Clone, Debug, Default)]
pub struct Echelon {
    rows: Vec<(usize, Vec<u64>)>,
}

impl Echelon {
    /// How many rows it holds (the rank of what was inserted).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// `w` minus its part in the span of the rows: zero exactly when it lies in it.
    pub fn reduce(&self, w: &mut [u64]) {
        for (piv, row) in &self.rows {
            let c = w[*piv];
            if c != 0 {
                for (x, &y) in w.iter_mut().zip(row) {
                    *x = sub_mul(*x, c, y);
                }
            }
        }
    }

    /// Keeps `w` (reduced, scaled to 1 at its pivot) if it is independent of the rows;
    /// whether it was.
    pub fn insert(&mut self, mut w: Vec<u64>) -> bool {
        self.reduce(&mut w);
        let Some(piv) = w.iter().position(|&x| x != 0) else {
            return false;
        };
        let inv = inv(w[piv]).unwrap_or(0);
        w.iter_mut().for_each(|x| *x = mul(*x, inv));
        self.rows.push((piv, w));
        true
    }
}

/// Uniform element of `[0, p)` by rejection (61 random bits, reject the single value p).
#[inline]
pub fn random_element<R: Rng>(rng: &mut R) -> u64 {
    loop {
        let x = rng.next_u64() >> 3;
        if x < P {
            return x;
        }
    }
}

/// Uniform non-zero element of F_p.
#[inline]
pub fn random_nonzero<R: Rng>(rng: &mut R) -> u64 {
    loop {
        let x = random_element(rng);
        if x != 0 {
            return x;
        }
    }
}

/// Random generic coordinates: `n_slots * dim` values uniform in `[0, p)`, slot-major
/// (`coords[slot * dim + k]`), reproducible from `seed`.
pub fn random_coords(n_slots: usize, dim: usize, seed: u64) -> Vec<u64> {
    let mut out = Vec::new();
    extend_random_coords(&mut out, n_slots * dim, seed);
    out
}

/// Appends the `count` values `random_coords` draws from `seed` (room reserved by the
/// caller).
pub fn extend_random_coords(out: &mut Vec<u64>, count: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    out.extend((0..count).map(|_| random_element(&mut rng)));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul_ref(a: u64, b: u64) -> u64 {
        ((a as u128 * b as u128) % P as u128) as u64
    }

    #[test]
    fn arithmetic_matches_u128_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let edge = [0, 1, 2, P - 1, P - 2, 1 << 60, (1 << 60) + 1];
        let mut vals: Vec<u64> = edge.to_vec();
        vals.extend((0..200).map(|_| random_element(&mut rng)));
        for &a in &vals {
            for &b in &vals[..40] {
                assert_eq!(mul(a, b), mul_ref(a, b));
                assert_eq!(add(a, b), ((a as u128 + b as u128) % P as u128) as u64);
                assert_eq!(add(sub(a, b), b), a);
                assert_eq!(sub_mul(a, b, a), sub(a, mul_ref(a, b)));
            }
            assert_eq!(add(a, neg(a)), 0);
        }
        for x in [0u64, 1, P, P + 1, u64::MAX, 1 << 61, (1 << 62) + 5] {
            assert_eq!(reduce(x), x % P);
        }
        let mut acc: u128 = 0;
        for _ in 0..63 {
            acc += (P - 1) as u128 * (P - 1) as u128;
            assert_eq!(reduce_u128(acc) as u128, acc % P as u128);
        }
        for x in [
            0u128,
            1,
            P as u128,
            u128::MAX >> 1,
            (1 << 122) + 7,
            (P as u128) << 64,
        ] {
            assert_eq!(reduce_u128(x) as u128, x % P as u128);
        }
    }

    #[test]
    fn inverse() {
        assert_eq!(inv(0), None);
        assert_eq!(inv(P), None);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for a in [1, 2, P - 1, 12345]
            .into_iter()
            .chain((0..500).map(|_| random_nonzero(&mut rng)))
        {
            let i = inv(a).unwrap();
            assert!(i < P);
            assert_eq!(mul(a, i), 1);
            assert_eq!(mul_ref(a, i), 1);
        }
    }

    #[test]
    fn random_coords_reproducible_and_reduced() {
        let a = random_coords(100, 3, 42);
        let b = random_coords(100, 3, 42);
        let c = random_coords(100, 3, 43);
        assert_eq!(a.len(), 300);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|&x| x < P));
        // 300 uniform 61-bit values: all distinct with overwhelming probability.
        let mut s = a.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), 300);
    }
}
