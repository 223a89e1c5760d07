//! Candidate contact pairs for DEM.
//!
//! [`VerletList`] keeps the list of pairs whose bounding spheres, grown by a skin, overlap:
//! `|xᵢ − xⱼ| < rᵢ + rⱼ + skin`. It is rebuilt only when some body has moved more than `skin/2`
//! since the last build ([`VerletList::needs_rebuild`]), so between rebuilds no contact can be
//! missed. A build sorts the bodies into a uniform grid by counting sort (CSR arrays, no
//! `Vec<Vec<_>>`), visits each cell and its 13 "forward" neighbours (the half shell), so every
//! pair is found once, and returns the pairs sorted by `(i, j)` with `i < j`: the same order for
//! the same input, whatever the machine or thread count. [`brute_force_pairs`] is the O(N²) twin
//! the tests compare against.
//!
//! Bodies much larger than the grid's cell (the pile) should be kept out of the list and tested
//! against every body directly (the engine does this); [`VerletList::build`] sizes cells by the
//! largest radius it is given.
//!
//! ```
//! use glam::DVec3;
//! use micromorph_broadphase::{VerletList, brute_force_pairs};
//!
//! let x = vec![DVec3::ZERO, DVec3::new(1.9e-3, 0.0, 0.0), DVec3::new(0.0, 5e-3, 0.0)];
//! let r = vec![1e-3; 3];
//! let mut list = VerletList::new(0.2e-3);
//! list.build(&x, &r);
//! assert_eq!(list.pairs(), &[(0, 1)]);
//! assert_eq!(list.pairs(), brute_force_pairs(&x, &r, 0.2e-3).as_slice());
//! ```
#![forbid(unsafe_code)]

use glam::DVec3;

/// Pairs `(i, j)`, `i < j`, with `|xᵢ − xⱼ| < rᵢ + rⱼ + skin`, sorted, by checking every pair.
pub fn brute_force_pairs(positions: &[DVec3], radii: &[f64], skin: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..positions.len() {
        for j in i + 1..positions.len() {
            let reach = radii[i] + radii[j] + skin;
            if positions[i].distance_squared(positions[j]) < reach * reach {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

/// The 13 forward neighbour offsets of the half shell (plus the cell itself, handled apart).
const HALF_SHELL: [[i64; 3]; 13] = [
    [1, 0, 0],
    [-1, 1, 0],
    [0, 1, 0],
    [1, 1, 0],
    [-1, -1, 1],
    [0, -1, 1],
    [1, -1, 1],
    [-1, 0, 1],
    [0, 0, 1],
    [1, 0, 1],
    [-1, 1, 1],
    [0, 1, 1],
    [1, 1, 1],
];

/// A Verlet neighbour list over a counting-sort cell grid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VerletList {
    skin: f64,
    pairs: Vec<(u32, u32)>,
    /// Positions at the last build (m).
    reference: Vec<DVec3>,
    builds: u64,
    // Scratch kept between builds to avoid reallocation.
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl VerletList {
    /// An empty list with Verlet skin `skin` (m, ≥ 0).
    pub fn new(skin: f64) -> Self {
        VerletList {
            skin,
            ..Default::default()
        }
    }

    /// The skin (m).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Candidate pairs of the last build, sorted, `i < j`.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Positions at the last build (m), e.g. for checkpoints.
    pub fn reference_positions(&self) -> &[DVec3] {
        &self.reference
    }

    /// Restores a list saved with [`pairs`](Self::pairs) and
    /// [`reference_positions`](Self::reference_positions) (bit-exact resume).
    pub fn restore(skin: f64, pairs: Vec<(u32, u32)>, reference: Vec<DVec3>, builds: u64) -> Self {
        VerletList {
            skin,
            pairs,
            reference,
            builds,
            ..Default::default()
        }
    }

    /// True when the body count changed or some body moved more than `skin/2` since the build.
    pub fn needs_rebuild(&self, positions: &[DVec3]) -> bool {
        self.stale(positions.len())
            || positions
                .iter()
                .zip(&self.reference)
                .any(|(x, r)| self.moved_beyond_skin(*x, *r))
    }

    /// True when a build is due whatever the positions: none yet, or `n` bodies where the last
    /// build had another count.
    pub fn stale(&self, n: usize) -> bool {
        n != self.reference.len() || self.builds == 0
    }

    /// True when a body now at `x` has moved more than `skin/2` from `reference`, its position at
    /// the last build (m). With [`stale`](Self::stale), the parts of
    /// [`needs_rebuild`](Self::needs_rebuild) for a caller that scans in parallel.
    pub fn moved_beyond_skin(&self, x: DVec3, reference: DVec3) -> bool {
        x.distance_squared(reference) > 0.25 * self.skin * self.skin
    }

    /// Largest displacement since the last build (m).
    pub fn max_displacement(&self, positions: &[DVec3]) -> f64 {
        positions
            .iter()
            .zip(&self.reference)
            .map(|(x, r)| x.distance_squared(*r))
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Rebuilds the pair list for bodies at `positions` with bounding radii `radii` (m).
    pub fn build(&mut self, positions: &[DVec3], radii: &[f64]) {
        let n = positions.len();
        self.builds += 1;
        self.reference.clear();
        self.reference.extend_from_slice(positions);
        self.pairs.clear();
        if n < 2 {
            return;
        }
        let rmax = radii.iter().copied().fold(0.0, f64::max);
        let cell = (2.0 * rmax + self.skin).max(f64::MIN_POSITIVE);
        let (mut lo, mut hi) = (positions[0], positions[0]);
        for x in positions {
            lo = lo.min(*x);
            hi = hi.max(*x);
        }
        // Cells per axis, capped so the grid never exceeds ~8 cells per body.
        let cap = (8 * n).max(27) as f64;
        let mut dims = [0usize; 3];
        let mut size = cell;
        loop {
            for a in 0..3 {
                dims[a] = (((hi[a] - lo[a]) / size).floor() as usize + 1).max(1);
            }
            if (dims[0] * dims[1] * dims[2]) as f64 <= cap {
                break;
            }
            size *= 1.26;
        }
        let index = |x: DVec3| -> [usize; 3] {
            std::array::from_fn(|a| (((x[a] - lo[a]) / size) as usize).min(dims[a] - 1))
        };
        let flat = |c: [usize; 3]| c[0] + dims[0] * (c[1] + dims[1] * c[2]);
        let cells = dims[0] * dims[1] * dims[2];
        // Counting sort into CSR: cell_start[c]..cell_start[c + 1] indexes cell_items.
        self.cell_of.clear();
        self.cell_of
            .extend(positions.iter().map(|x| flat(index(*x)) as u32));
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let skin = self.skin;
        let test = |i: u32, j: u32, pairs: &mut Vec<(u32, u32)>| {
            let (i, j) = if i < j { (i, j) } else { (j, i) };
            let reach = radii[i as usize] + radii[j as usize] + skin;
            if positions[i as usize].distance_squared(positions[j as usize]) < reach * reach {
                pairs.push((i, j));
            }
        };
        let mut pairs = std::mem::take(&mut self.pairs);
        for cz in 0..dims[2] {
            for cy in 0..dims[1] {
                for cx in 0..dims[0] {
                    let c = flat([cx, cy, cz]);
                    let own = &self.cell_items
                        [self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
                    for (k, &i) in own.iter().enumerate() {
                        for &j in &own[k + 1..] {
                            test(i, j, &mut pairs);
                        }
                    }
                    for off in HALF_SHELL {
                        let nb = [cx as i64 + off[0], cy as i64 + off[1], cz as i64 + off[2]];
                        if (0..3).any(|a| nb[a] < 0 || nb[a] >= dims[a] as i64) {
                            continue;
                        }
                        let d = flat([nb[0] as usize, nb[1] as usize, nb[2] as usize]);
                        let other = &self.cell_items
                            [self.cell_start[d] as usize..self.cell_start[d + 1] as usize];
                        for &i in own {
                            for &j in other {
                                test(i, j, &mut pairs);
                            }
                        }
                    }
                }
            }
        }
        pairs.sort_unstable();
        self.pairs = pairs;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cloud(seed: u64, n: usize, extent: [f64; 3], big: bool) -> (Vec<DVec3>, Vec<f64>) {
        // A small deterministic generator keeps the case independent of proptest's shrinking.
        let mut s = seed | 1;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let x: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(next() * extent[0], next() * extent[1], next() * extent[2]))
            .collect();
        let mut r: Vec<f64> = (0..n).map(|_| 1e-3 + 1.5e-3 * next()).collect();
        if big {
            r[0] = 20.0 * 2.5e-3;
        }
        (x, r)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn cell_list_equals_brute_force(
            seed in any::<u64>(),
            n in 2usize..400,
            ex in 0.005f64..0.05, ey in 0.005f64..0.05, ez in 0.002f64..0.08,
            big in any::<bool>(),
            skin in 0.0f64..1e-3,
            moves in 0usize..5,
        ) {
            let (mut x, r) = cloud(seed, n, [ex, ey, ez], big);
            let mut list = VerletList::new(skin);
            for m in 0..=moves {
                list.build(&x, &r);
                let brute = brute_force_pairs(&x, &r, skin);
                prop_assert_eq!(list.pairs(), brute.as_slice());
                // Random moves, each below skin/2, keep every true contact in the list.
                let mut s = seed.wrapping_add(m as u64 * 7919) | 1;
                for xi in x.iter_mut() {
                    s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                    let u = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    *xi += DVec3::new(u, -u * 0.7, u * 0.3) * skin * 0.5;
                }
                prop_assert!(!list.needs_rebuild(&x) || skin == 0.0);
                let exact = brute_force_pairs(&x, &r, 0.0);
                for p in &exact {
                    prop_assert!(list.pairs().binary_search(p).is_ok(), "missed {:?}", p);
                }
            }
        }
    }

    #[test]
    fn rebuild_trigger() {
        let x = vec![DVec3::ZERO, DVec3::X * 0.01];
        let mut list = VerletList::new(1e-3);
        assert!(list.needs_rebuild(&x));
        list.build(&x, &[1e-3, 1e-3]);
        assert!(!list.needs_rebuild(&x));
        let moved = vec![DVec3::X * 0.6e-3, DVec3::X * 0.01];
        assert!(list.needs_rebuild(&moved));
        assert!((list.max_displacement(&moved) - 0.6e-3).abs() < 1e-15);
    }
}
