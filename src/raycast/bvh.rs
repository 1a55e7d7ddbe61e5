//! A bounding volume hierarchy over primitives: binned surface-area
//! heuristic build, flat node array, front-to-back closest-hit traversal
//! that prunes boxes beyond the best hit so far.

use super::{Hit, Primitive, Ray, hash_unit};

const LEAF_SIZE: usize = 4;
const BINS: usize = 12;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: first primitive index; inner: index of the right child (the
    /// left child follows the node).
    index: u32,
    /// Primitives in a leaf; 0 for an inner node.
    count: u32,
}

pub struct Bvh {
    nodes: Vec<Node>,
    primitives: Vec<Primitive>,
    /// Original index of each (reordered) primitive.
    order: Vec<u32>,
    /// Where each original primitive sits in `primitives`.
    slot: Vec<u32>,
}

/// An axis-aligned box as (min corner, max corner).
type Aabb = ([f64; 3], [f64; 3]);

fn union(a: Aabb, b: Aabb) -> Aabb {
    let mut out = a;
    for i in 0..3 {
        out.0[i] = out.0[i].min(b.0[i]);
        out.1[i] = out.1[i].max(b.1[i]);
    }
    out
}

const EMPTY: Aabb = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);

fn area(b: Aabb) -> f64 {
    let d = [b.1[0] - b.0[0], b.1[1] - b.0[1], b.1[2] - b.0[2]];
    if d.iter().any(|x| *x < 0.0) {
        return 0.0;
    }
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

impl Bvh {
    pub fn build(primitives: Vec<Primitive>) -> Bvh {
        let bounds: Vec<_> = primitives.iter().map(|p| p.shape.bounds()).collect();
        let mut order: Vec<u32> = (0..primitives.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * primitives.len() / LEAF_SIZE + 1);
        if !primitives.is_empty() {
            build_node(&bounds, &mut order, 0, primitives.len(), &mut nodes);
        }
        let mut slots: Vec<Option<Primitive>> = primitives.into_iter().map(Some).collect();
        let primitives = order
            .iter()
            .filter_map(|&i| slots[i as usize].take())
            .collect();
        let mut slot = vec![0u32; order.len()];
        for (k, &i) in order.iter().enumerate() {
            slot[i as usize] = k as u32;
        }
        Bvh {
            nodes,
            primitives,
            order,
            slot,
        }
    }

    pub fn len(&self) -> usize {
        self.primitives.len()
    }

    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }

    /// The primitive a hit names.
    pub fn primitive(&self, hit: &Hit) -> &Primitive {
        &self.primitives[self.slot[hit.primitive as usize] as usize]
    }

    /// The closest hit in `(t_min, t_max)`; `hit.primitive` indexes the
    /// primitives as given to `build`.
    pub fn closest(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = ray.dir.map(|d| 1.0 / d);
        let mut best: Option<Hit> = None;
        let mut limit = t_max;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if node.count > 0 {
                let start = node.index as usize;
                for k in start..start + node.count as usize {
                    let p = &self.primitives[k];
                    if let Some((t, cos)) = p.shape.intersect(ray, t_min, limit)
                        && (p.opacity >= 1.0
                            || hash_unit(ray.id, u64::from(self.order[k])) < p.opacity)
                    {
                        limit = t;
                        best = Some(Hit {
                            t,
                            primitive: k as u32,
                            cos_incidence: cos,
                        });
                    }
                }
                continue;
            }
            let left = stack[top] + 1;
            let right = node.index;
            let tl = slab(&self.nodes[left as usize], ray.origin, inv, t_min, limit);
            let tr = slab(&self.nodes[right as usize], ray.origin, inv, t_min, limit);
            // Push the farther child first so the nearer is visited next.
            match (tl, tr) {
                (Some(a), Some(b)) => {
                    let (near, far) = if a <= b { (left, right) } else { (right, left) };
                    if top + 2 <= stack.len() {
                        stack[top] = far;
                        stack[top + 1] = near;
                        top += 2;
                    }
                }
                (Some(_), None) => {
                    stack[top] = left;
                    top += 1;
                }
                (None, Some(_)) => {
                    stack[top] = right;
                    top += 1;
                }
                (None, None) => {}
            }
        }
        best.map(|h| Hit {
            primitive: self.order[h.primitive as usize],
            ..h
        })
    }
}

/// Entry distance of the ray into the node's box, if it enters before `t_max`.
#[inline]
fn slab(node: &Node, o: [f64; 3], inv: [f64; 3], t_min: f64, t_max: f64) -> Option<f64> {
    let mut t0 = t_min;
    let mut t1 = t_max;
    for i in 0..3 {
        let a = (node.lo[i] - o[i]) * inv[i];
        let b = (node.hi[i] - o[i]) * inv[i];
        let (near, far) = if a <= b { (a, b) } else { (b, a) };
        // NaN (0 · ∞ on a box face) leaves the bound as it was.
        if near > t0 {
            t0 = near;
        }
        if far < t1 {
            t1 = far;
        }
    }
    (t0 <= t1).then_some(t0)
}

fn build_node(
    bounds: &[Aabb],
    order: &mut [u32],
    start: usize,
    end: usize,
    nodes: &mut Vec<Node>,
) -> u32 {
    let me = nodes.len() as u32;
    let node_bounds = order[start..end]
        .iter()
        .fold(EMPTY, |acc, &i| union(acc, bounds[i as usize]));
    nodes.push(Node {
        lo: node_bounds.0,
        hi: node_bounds.1,
        index: start as u32,
        count: (end - start) as u32,
    });
    if end - start <= LEAF_SIZE {
        return me;
    }
    let mid = match best_split(bounds, &order[start..end]) {
        Some((axis, at)) => start + partition(bounds, &mut order[start..end], axis, at),
        None => start + (end - start) / 2,
    };
    let mid = if mid == start || mid == end {
        start + (end - start) / 2
    } else {
        mid
    };
    nodes[me as usize].count = 0;
    build_node(bounds, order, start, mid, nodes);
    let right = build_node(bounds, order, mid, end, nodes);
    nodes[me as usize].index = right;
    me
}

/// The middle of box `i`.
fn centroid(bounds: &[Aabb], i: u32) -> [f64; 3] {
    let b = bounds[i as usize];
    [
        (b.0[0] + b.1[0]) / 2.0,
        (b.0[1] + b.1[1]) / 2.0,
        (b.0[2] + b.1[2]) / 2.0,
    ]
}

/// Where to split the boxes `items`: the axis and the centroid position
/// of the least surface area heuristic's cost, over [`BINS`] bins per
/// axis; None when their centroids coincide.
fn best_split(bounds: &[Aabb], items: &[u32]) -> Option<(usize, f64)> {
    let cb = items.iter().fold(EMPTY, |acc, &i| {
        let c = centroid(bounds, i);
        union(acc, (c, c))
    });
    let mut best: Option<(f64, usize, f64)> = None;
    for axis in 0..3 {
        let (lo, hi) = (cb.0[axis], cb.1[axis]);
        if hi - lo < 1e-12 {
            continue;
        }
        let mut bins = [(EMPTY, 0usize); BINS];
        let bin_of = |c: f64| (((c - lo) / (hi - lo) * BINS as f64) as usize).min(BINS - 1);
        for &i in items {
            let b = &mut bins[bin_of(centroid(bounds, i)[axis])];
            b.0 = union(b.0, bounds[i as usize]);
            b.1 += 1;
        }
        for split in 1..BINS {
            let (l, r) = bins.split_at(split);
            let fold = |s: &[(Aabb, usize)]| {
                s.iter()
                    .fold((EMPTY, 0), |(b, n), (bb, nn)| (union(b, *bb), n + nn))
            };
            let (lb, ln) = fold(l);
            let (rb, rn) = fold(r);
            if ln == 0 || rn == 0 {
                continue;
            }
            let cost = area(lb) * ln as f64 + area(rb) * rn as f64;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, lo + (hi - lo) * split as f64 / BINS as f64));
            }
        }
    }
    best.map(|(_, axis, at)| (axis, at))
}

/// Puts the boxes of `items` whose centroid lies under `at` on `axis`
/// first; how many they are.
fn partition(bounds: &[Aabb], items: &mut [u32], axis: usize, at: f64) -> usize {
    let mut i = 0;
    for j in 0..items.len() {
        if centroid(bounds, items[j])[axis] < at {
            items.swap(i, j);
            i += 1;
        }
    }
    i
}

#[cfg(test)]
mod tests {
    use super::super::Shape;
    use super::*;

    /// Brute force agrees with the hierarchy on random rays through a
    /// field of spheres and walls.
    #[test]
    fn closest_hit_matches_brute_force() {
        let mut prims = Vec::new();
        for i in 0..200u32 {
            let f = f64::from(i);
            let shape = if i % 2 == 0 {
                Shape::Sphere {
                    center: [(f * 0.37) % 20.0, (f * 0.73) % 20.0, (f * 0.11) % 5.0],
                    radius: 0.3 + (f % 3.0) * 0.2,
                }
            } else {
                Shape::Rect {
                    origin: [(f * 0.51) % 20.0, (f * 0.29) % 20.0, 0.0],
                    u: [0.6, 0.8, 0.0],
                    v: [0.0, 0.0, 1.0],
                    size: [2.0, 3.0],
                }
            };
            prims.push(Primitive {
                shape,
                opacity: if i % 7 == 0 { 0.5 } else { 1.0 },
                surface: i,
            });
        }
        let bvh = Bvh::build(prims.clone());
        for k in 0..2000u64 {
            let a = k as f64 * 0.0123;
            let e = (k as f64 * 0.0071).sin() * 0.4;
            let ray = Ray {
                origin: [10.0, 10.0, 2.0],
                dir: [a.cos() * e.cos(), a.sin() * e.cos(), e.sin()],
                id: k,
            };
            let brute = prims
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    let (t, _) = p.shape.intersect(&ray, 0.0, 1e9)?;
                    (p.opacity >= 1.0 || hash_unit(k, i as u64) < p.opacity)
                        .then_some((t, i as u32))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let hit = bvh.closest(&ray, 0.0, 1e9);
            assert_eq!(hit.map(|h| (h.t, h.primitive)), brute, "ray {k}");
            if let Some(h) = hit {
                assert_eq!(bvh.primitive(&h), &prims[h.primitive as usize]);
            }
        }
    }
}
