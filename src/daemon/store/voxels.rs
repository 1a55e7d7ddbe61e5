//! Which voxels hold a stored point: a set of voxel keys at about 2 bytes
//! per voxel. Voxels are grouped in cubes of `SIDE`³; a cube keeps the
//! offsets of its occupied voxels as a sorted list of `u16`, or as a bit
//! per voxel once that is smaller. A scanned surface fills a few hundred
//! voxels of each cube it crosses, so the cubes are few and their map
//! small, and a scan's consecutive points mostly fall in the cube before.

use rustc_hash::FxHashMap;

/// Voxels along a cube's edge: `SIDE`³ offsets fit a `u16`.
const SIDE: i32 = 25;
const VOXELS: usize = (SIDE * SIDE * SIDE) as usize;
const WORDS: usize = VOXELS.div_ceil(64);
/// A list longer than this takes more memory than the bits.
const MAX_LISTED: usize = WORDS * 4;

enum Cube {
    Listed(Vec<u16>),
    Bits(Box<[u64; WORDS]>),
}

impl Cube {
    /// Adds `at`; false when it was there.
    fn insert(&mut self, at: u16) -> bool {
        match self {
            Cube::Listed(list) => match list.binary_search(&at) {
                Ok(_) => false,
                Err(k) => {
                    list.insert(k, at);
                    if list.len() > MAX_LISTED {
                        let mut bits = Box::new([0u64; WORDS]);
                        for &v in list.iter() {
                            bits[usize::from(v) / 64] |= 1 << (v % 64);
                        }
                        *self = Cube::Bits(bits);
                    }
                    true
                }
            },
            Cube::Bits(bits) => {
                let (word, bit) = (usize::from(at) / 64, 1u64 << (at % 64));
                let new = bits[word] & bit == 0;
                bits[word] |= bit;
                new
            }
        }
    }

    fn bytes(&self) -> usize {
        match self {
            Cube::Listed(list) => list.capacity() * 2,
            Cube::Bits(_) => WORDS * 8,
        }
    }
}

#[derive(Default)]
pub struct Voxels {
    cubes: FxHashMap<[i32; 3], Cube>,
}

impl Voxels {
    /// Adds the voxel `key`; false when it was there.
    pub fn insert(&mut self, key: [i32; 3]) -> bool {
        let cube = key.map(|k| k.div_euclid(SIDE));
        let [x, y, z] = key.map(|k| k.rem_euclid(SIDE));
        let at = ((x * SIDE + y) * SIDE + z) as u16;
        self.cubes
            .entry(cube)
            .or_insert_with(|| Cube::Listed(Vec::new()))
            .insert(at)
    }

    /// Memory held, roughly.
    pub fn bytes(&self) -> usize {
        let entry = std::mem::size_of::<([i32; 3], Cube)>() + 1;
        self.cubes.capacity() * entry + self.cubes.values().map(Cube::bytes).sum::<usize>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_voxel_is_new_once_across_cubes_and_signs() {
        let mut v = Voxels::default();
        for key in [
            [0, 0, 0],
            [24, 24, 24],
            [25, 0, 0],
            [-1, 0, 0],
            [-25, -26, 7],
        ] {
            assert!(v.insert(key), "{key:?} is new");
            assert!(!v.insert(key), "{key:?} was there");
        }
    }

    #[test]
    fn a_full_cube_turns_to_bits_and_keeps_every_voxel() {
        let mut v = Voxels::default();
        let keys: Vec<[i32; 3]> = (0..SIDE)
            .flat_map(|x| (0..SIDE).flat_map(move |y| (0..4).map(move |z| [x, y, z * 6])))
            .collect();
        assert!(keys.len() > MAX_LISTED);
        for &k in &keys {
            assert!(v.insert(k));
        }
        assert!(matches!(v.cubes[&[0, 0, 0]], Cube::Bits(_)));
        assert!(keys.iter().all(|&k| !v.insert(k)));
        assert!(v.insert([0, 0, 1]));
        assert!(v.bytes() < keys.len() * 3);
    }
}
