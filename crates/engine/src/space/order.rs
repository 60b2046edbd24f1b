//! A spatial order of the grains (Morton, Z-order, over fractional coordinates), so that grains
//! near in space are near in memory and the pair loop reads its neighbours from cache.

use super::Cell;
use nalgebra::Vector3;

/// Bits per axis of the Morton key: 2^10 = 1024 slabs per cell edge.
const BITS: u32 = 10;

/// Spread the low `BITS` bits of `v` so that two zero bits follow each one.
fn spread(v: u64) -> u64 {
    (0..BITS).fold(0, |acc, b| acc | (((v >> b) & 1) << (3 * b)))
}

/// The Morton key of a point: its fractional coordinates (wrapped into the cell) cut into 1024
/// slabs per axis, the three slab numbers interleaved bit by bit.
pub fn morton_key(cell: &Cell, x: &Vector3<f64>) -> u64 {
    let s = cell.to_frac(&cell.wrap(x));
    let slab = |c: f64| ((c * (1u64 << BITS) as f64) as u64).min((1 << BITS) - 1);
    spread(slab(s[0])) | (spread(slab(s[1])) << 1) | (spread(slab(s[2])) << 2)
}

/// The grain indices in Morton order; grains with the same key keep their relative order.
pub fn morton_order(cell: &Cell, pos: &[Vector3<f64>]) -> Vec<usize> {
    let keys: Vec<u64> = pos.iter().map(|x| morton_key(cell, x)).collect();
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by_key(|&i| keys[i]);
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_interleave_the_axes_bit_by_bit() {
        let cell = Cell::orthorhombic([1.0, 2.0, 4.0]).unwrap();
        // slab 1 on x is bit 0, on y bit 1, on z bit 2; slab 2 on x is bit 3
        let slab = 1.0 / 1024.0;
        let key = |s: [f64; 3]| {
            morton_key(
                &cell,
                &Vector3::new(
                    (s[0] + 0.5) * slab,
                    (s[1] + 0.5) * slab * 2.0,
                    (s[2] + 0.5) * slab * 4.0,
                ),
            )
        };
        assert_eq!(key([0.0, 0.0, 0.0]), 0);
        assert_eq!(key([1.0, 0.0, 0.0]), 1);
        assert_eq!(key([0.0, 1.0, 0.0]), 2);
        assert_eq!(key([0.0, 0.0, 1.0]), 4);
        assert_eq!(key([2.0, 0.0, 0.0]), 8);
        assert_eq!(key([1023.0, 1023.0, 1023.0]), (1 << 30) - 1);
        // a point outside the cell takes the key of its image inside
        let x = Vector3::new(0.3, 0.7, 1.1);
        assert_eq!(
            morton_key(&cell, &(x + Vector3::new(1.0, -2.0, 4.0))),
            morton_key(&cell, &x)
        );
    }

    #[test]
    fn the_order_is_a_permutation_that_keeps_neighbours_close() {
        use rand::{Rng, SeedableRng};
        let cell = Cell::orthorhombic([1.0, 1.0, 1.0]).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let pos: Vec<Vector3<f64>> = (0..4096)
            .map(|_| Vector3::new(rng.gen(), rng.gen(), rng.gen()))
            .collect();
        let order = morton_order(&cell, &pos);
        let mut seen = order.clone();
        seen.sort();
        assert_eq!(seen, (0..pos.len()).collect::<Vec<_>>());
        // consecutive grains in the order lie a few mean spacings apart, not half a cell
        let mean_step = |o: &[usize]| {
            o.windows(2)
                .map(|w| (pos[w[0]] - pos[w[1]]).norm())
                .sum::<f64>()
                / (o.len() - 1) as f64
        };
        let random = mean_step(&(0..pos.len()).collect::<Vec<_>>());
        let sorted = mean_step(&order);
        let spacing = (pos.len() as f64).powf(-1.0 / 3.0);
        assert!(random > 0.5, "random order steps {random}");
        assert!(
            sorted < 2.0 * spacing,
            "Morton order steps {sorted} against a mean spacing {spacing}"
        );
    }
}
