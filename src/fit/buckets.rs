//! Counting sorts, for the millions of points a fit orders: by a
//! bucket index ([`by_bucket`]), and by a position along a line or up a
//! wall ([`sort_by_position`]) in about linear time where a comparison
//! sort of every point would take `n log n`.

use std::cmp::Ordering;

use rayon::prelude::*;

use super::order_stats::span;

/// A stable counting sort: the `value` of each of `items` by its bucket
/// (below `buckets`), and where each bucket begins (`buckets + 1`
/// offsets).
pub fn by_bucket<'t, T: 't, V: Copy + Default>(
    items: impl Iterator<Item = &'t T> + Clone,
    buckets: usize,
    bucket: impl Fn(&T) -> usize,
    value: impl Fn(&T) -> V,
) -> (Vec<usize>, Vec<V>) {
    let mut starts = vec![0usize; buckets + 1];
    for t in items.clone() {
        starts[bucket(t) + 1] += 1;
    }
    for b in 1..starts.len() {
        starts[b] += starts[b - 1];
    }
    let mut next = starts.clone();
    let mut out = vec![V::default(); starts[buckets]];
    for t in items {
        let b = bucket(t);
        out[next[b]] = value(t);
        next[b] += 1;
    }
    (starts, out)
}

/// [`by_bucket`] of a slice on every core, the same result: each core
/// counts a chunk of the items, then places the items of its own run of
/// buckets (one stretch of the output) reading all of them in order. No
/// copy beside the output, where a sort of per-core chunks merged after
/// would hold a second.
pub fn by_bucket_par<T: Sync, V: Copy + Default + Send>(
    items: &[T],
    buckets: usize,
    bucket: impl Fn(&T) -> usize + Sync,
    value: impl Fn(&T) -> V + Sync,
) -> (Vec<usize>, Vec<V>) {
    let parts = rayon::current_num_threads();
    if parts < 2 || items.len() < PARALLEL_FROM {
        return by_bucket(items.iter(), buckets, bucket, value);
    }
    let chunk = items.len().div_ceil(parts);
    let counts: Vec<Vec<usize>> = items
        .par_chunks(chunk)
        .map(|c| {
            let mut n = vec![0usize; buckets];
            c.iter().for_each(|t| n[bucket(t)] += 1);
            n
        })
        .collect();
    let mut starts = vec![0usize; buckets + 1];
    for b in 0..buckets {
        starts[b + 1] = starts[b] + counts.iter().map(|n| n[b]).sum::<usize>();
    }
    drop(counts);
    // Runs of buckets holding about as many items each.
    let total = items.len();
    let mut cuts: Vec<usize> = (0..parts)
        .map(|k| {
            starts
                .partition_point(|&s| s < k * total / parts)
                .min(buckets)
        })
        .collect();
    cuts.push(buckets);
    cuts.dedup();
    let mut out = vec![V::default(); total];
    let mut runs = Vec::with_capacity(cuts.len());
    let mut rest = out.as_mut_slice();
    for w in cuts.windows(2) {
        let (head, tail) = rest.split_at_mut(starts[w[1]] - starts[w[0]]);
        runs.push((w[0]..w[1], head));
        rest = tail;
    }
    runs.into_par_iter().for_each(|(run, slots)| {
        let mut next: Vec<usize> = starts[run.clone()]
            .iter()
            .map(|s| s - starts[run.start])
            .collect();
        for t in items {
            let b = bucket(t);
            if run.contains(&b) {
                let k = &mut next[b - run.start];
                slots[*k] = value(t);
                *k += 1;
            }
        }
    });
    (starts, out)
}

/// Fewer items are sorted on one core: placing them costs less than
/// handing them out.
const PARALLEL_FROM: usize = 1 << 16;

/// `items` in the order of `cmp`, where `position` never falls as `cmp`
/// rises (a point's place along a wall, with ties broken by index): a
/// counting sort into buckets of position, each bucket then sorted by
/// `cmp` — the order of one sort of the whole.
pub fn sort_by_position<T: Copy + Default>(
    items: &mut [T],
    position: impl Fn(&T) -> f64,
    cmp: impl Fn(&T, &T) -> Ordering,
) {
    const PER_BUCKET: usize = 4;
    let (lo, hi) = span(items.iter().map(&position));
    let buckets = (items.len() / PER_BUCKET).max(1);
    let scale = buckets as f64 / (hi - lo);
    if items.len() < 2 * PER_BUCKET || !scale.is_finite() {
        items.sort_unstable_by(cmp);
        return;
    }
    let bucket = |t: &T| (((position(t) - lo) * scale) as usize).min(buckets - 1);
    let (starts, sorted) = by_bucket(items.iter(), buckets, bucket, |t| *t);
    items.copy_from_slice(&sorted);
    for b in 0..buckets {
        items[starts[b]..starts[b + 1]].sort_unstable_by(&cmp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sort_on_every_core_is_the_sort_on_one() {
        // Skewed buckets (most items in a few), empty ones, and stable
        // order within each: the value carries the input index.
        for n in [0usize, 10, PARALLEL_FROM + 7, 300_000] {
            let items: Vec<u64> = (0..n as u64).map(|i| (i * 2_654_435_761) % 1000).collect();
            let bucket = |v: &u64| {
                if *v < 900 {
                    (*v % 7) as usize
                } else {
                    *v as usize - 850
                }
            };
            let index = |v: &u64| v as *const u64 as usize;
            let one = by_bucket(items.iter(), 150, bucket, index);
            let every = by_bucket_par(&items, 150, bucket, index);
            assert_eq!(one, every, "n = {n}");
        }
    }

    #[test]
    fn a_sort_by_position_is_the_sort_of_the_whole() {
        // Positions with ties, a negative zero and a wide spread.
        let mut items: Vec<(f64, u32)> = (0..5000u32)
            .map(|i| {
                let u = ((i * 7919) % 1013) as f64 * 0.01 - 3.0;
                (if i % 977 == 0 { -0.0 } else { u }, i)
            })
            .chain([(1e3, 5000), (-1e3, 5001)])
            .collect();
        let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let mut expected = items.clone();
        expected.sort_unstable_by(cmp);
        sort_by_position(&mut items, |t| t.0, cmp);
        assert_eq!(items, expected);
    }

    #[test]
    fn a_few_or_equal_positions_sort_too() {
        let cmp = |a: &(f64, u32), b: &(f64, u32)| a.1.cmp(&b.1).reverse();
        let mut same: Vec<(f64, u32)> = (0..100).map(|i| (2.5, i)).collect();
        sort_by_position(&mut same, |t| t.0, cmp);
        assert!(same.windows(2).all(|w| w[0].1 > w[1].1));
        let mut none: Vec<(f64, u32)> = Vec::new();
        sort_by_position(&mut none, |t| t.0, cmp);
        assert!(none.is_empty());
    }
}
