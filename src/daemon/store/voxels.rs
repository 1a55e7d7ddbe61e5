//! Which voxels hold a stored point: a set of voxel keys at about 3 bytes
//! per voxel. Voxels are grouped in cubes of `SIDE`³; a cube keeps the
//! offsets of its occupied voxels in a small open-addressing table of
//! `u16`, or as a bit per voxel once that is smaller. A scanned surface
//! fills a few hundred voxels of each cube it crosses, so the cubes are
//! few and their map small, and a scan's consecutive points mostly fall in
//! the cube before (which is remembered, so they skip the map). Every
//! insert costs a probe or two, not a search and a shift of a sorted list.

use rustc_hash::FxHashMap;

/// Voxels along a cube's edge: `SIDE`³ offsets fit a `u16`.
const SIDE: i32 = 25;
const VOXELS: usize = (SIDE * SIDE * SIDE) as usize;
const WORDS: usize = VOXELS.div_ceil(64);
/// No voxel offset: `SIDE`³ < `u16::MAX`.
const EMPTY: u16 = u16::MAX;
/// A table's first size; it doubles when 7/8 full.
const FIRST_SLOTS: usize = 16;
/// A table of more slots takes more memory than the bits.
const MAX_SLOTS: usize = 512;

enum Cube {
    /// Linear probing; `EMPTY` marks a free slot; a power-of-two length.
    Table {
        slots: Box<[u16]>,
        len: usize,
    },
    Bits(Box<[u64; WORDS]>),
}

/// The slot where `at`'s probe starts in a table of `mask + 1` slots.
fn home(at: u16, mask: usize) -> usize {
    (usize::from(at).wrapping_mul(0x9e37_79b9)) >> 7 & mask
}

/// Adds `at` to the table; false when it was there.
fn put(slots: &mut [u16], at: u16) -> bool {
    let mask = slots.len() - 1;
    let mut k = home(at, mask);
    loop {
        match slots[k] {
            EMPTY => {
                slots[k] = at;
                return true;
            }
            v if v == at => return false,
            _ => k = (k + 1) & mask,
        }
    }
}

impl Cube {
    fn new() -> Cube {
        Cube::Table {
            slots: vec![EMPTY; FIRST_SLOTS].into_boxed_slice(),
            len: 0,
        }
    }

    /// Adds `at`; false when it was there.
    fn insert(&mut self, at: u16) -> bool {
        match self {
            Cube::Table { slots, len } => {
                if !put(slots, at) {
                    return false;
                }
                *len += 1;
                if *len * 8 > slots.len() * 7 {
                    *self = Cube::grown(slots, *len);
                }
                true
            }
            Cube::Bits(bits) => {
                let (word, bit) = (usize::from(at) / 64, 1u64 << (at % 64));
                let new = bits[word] & bit == 0;
                bits[word] |= bit;
                new
            }
        }
    }

    /// A full table's `len` voxels in one twice its size, or in bits.
    fn grown(slots: &[u16], len: usize) -> Cube {
        let held = slots.iter().copied().filter(|&v| v != EMPTY);
        if slots.len() * 2 > MAX_SLOTS {
            let mut bits = Box::new([0u64; WORDS]);
            for v in held {
                bits[usize::from(v) / 64] |= 1 << (v % 64);
            }
            return Cube::Bits(bits);
        }
        let mut bigger = vec![EMPTY; slots.len() * 2].into_boxed_slice();
        for v in held {
            put(&mut bigger, v);
        }
        Cube::Table { slots: bigger, len }
    }

    fn bytes(&self) -> usize {
        match self {
            Cube::Table { slots, .. } => slots.len() * 2,
            Cube::Bits(_) => WORDS * 8,
        }
    }
}

#[derive(Default)]
pub struct Voxels {
    index: FxHashMap<[i32; 3], u32>,
    cubes: Vec<Cube>,
    /// The cube of the last insert: `(cube key, index)`.
    last: Option<([i32; 3], usize)>,
}

impl Voxels {
    /// Adds the voxel `key`; false when it was there.
    pub fn insert(&mut self, key: [i32; 3]) -> bool {
        let cube = key.map(|k| k.div_euclid(SIDE));
        let [x, y, z] = key.map(|k| k.rem_euclid(SIDE));
        let at = ((x * SIDE + y) * SIDE + z) as u16;
        let i = match self.last {
            Some((c, i)) if c == cube => i,
            _ => {
                let next = self.cubes.len() as u32;
                let i = *self.index.entry(cube).or_insert(next) as usize;
                if i == self.cubes.len() {
                    self.cubes.push(Cube::new());
                }
                self.last = Some((cube, i));
                i
            }
        };
        self.cubes[i].insert(at)
    }

    /// Memory held, roughly.
    pub fn bytes(&self) -> usize {
        let entry = std::mem::size_of::<([i32; 3], u32)>() + 1;
        self.index.capacity() * entry
            + self.cubes.capacity() * std::mem::size_of::<Cube>()
            + self.cubes.iter().map(Cube::bytes).sum::<usize>()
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
        assert!(keys.len() > MAX_SLOTS);
        for &k in &keys {
            assert!(v.insert(k));
        }
        assert!(matches!(
            v.cubes[v.index[&[0, 0, 0]] as usize],
            Cube::Bits(_)
        ));
        assert!(keys.iter().all(|&k| !v.insert(k)));
        assert!(v.insert([0, 0, 1]));
        assert!(v.bytes() < keys.len() * 3);
    }

    #[test]
    fn tables_keep_every_voxel_as_they_grow() {
        let mut v = Voxels::default();
        let mut model = std::collections::HashSet::new();
        let mut state = 12345u64;
        for _ in 0..20_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Mostly within a few cubes, some repeated, some far away.
            let r = (state >> 33) as i32;
            let key = [r % 60 - 30, (r / 60) % 40, (r / 2400) % 7 - 3];
            assert_eq!(v.insert(key), model.insert(key), "{key:?}");
        }
        assert!(model.iter().all(|&k| !v.insert(k)));
    }
}
