//! A wall face minus its openings, cut into rectangles.

/// An axis-aligned rectangle in a face's (u, z) coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect2 {
    pub u: [f64; 2],
    pub z: [f64; 2],
}

/// `face` minus the union of `holes`, as disjoint rectangles: columns
/// between consecutive hole edges, each split around the holes it crosses.
pub fn subtract(face: Rect2, holes: &[Rect2]) -> Vec<Rect2> {
    let holes: Vec<Rect2> = holes
        .iter()
        .filter_map(|h| {
            let u = [h.u[0].max(face.u[0]), h.u[1].min(face.u[1])];
            let z = [h.z[0].max(face.z[0]), h.z[1].min(face.z[1])];
            (u[0] < u[1] && z[0] < z[1]).then_some(Rect2 { u, z })
        })
        .collect();
    let mut cuts: Vec<f64> = vec![face.u[0], face.u[1]];
    cuts.extend(holes.iter().flat_map(|h| h.u));
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut out = Vec::new();
    for w in cuts.windows(2) {
        let (u0, u1) = (w[0], w[1]);
        if u1 - u0 < 1e-9 {
            continue;
        }
        let mid = (u0 + u1) / 2.0;
        let mut blocked: Vec<[f64; 2]> = holes
            .iter()
            .filter(|h| h.u[0] <= mid && mid <= h.u[1])
            .map(|h| h.z)
            .collect();
        blocked.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut z = face.z[0];
        for b in blocked {
            if b[0] > z {
                out.push(Rect2 {
                    u: [u0, u1],
                    z: [z, b[0]],
                });
            }
            z = z.max(b[1]);
        }
        if z < face.z[1] {
            out.push(Rect2 {
                u: [u0, u1],
                z: [z, face.z[1]],
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(r: &[Rect2]) -> f64 {
        r.iter()
            .map(|r| (r.u[1] - r.u[0]) * (r.z[1] - r.z[0]))
            .sum()
    }

    #[test]
    fn a_wall_with_two_windows_keeps_the_rest() {
        let face = Rect2 {
            u: [0.0, 10.0],
            z: [0.0, 3.0],
        };
        let holes = [
            Rect2 {
                u: [1.0, 2.0],
                z: [1.0, 2.0],
            },
            Rect2 {
                u: [5.0, 7.0],
                z: [0.0, 2.5],
            },
        ];
        let parts = subtract(face, &holes);
        assert!((area(&parts) - (30.0 - 1.0 - 5.0)).abs() < 1e-12);
        for p in &parts {
            for h in &holes {
                let overlap_u = p.u[1].min(h.u[1]) - p.u[0].max(h.u[0]);
                let overlap_z = p.z[1].min(h.z[1]) - p.z[0].max(h.z[0]);
                assert!(
                    overlap_u <= 1e-12 || overlap_z <= 1e-12,
                    "{p:?} overlaps {h:?}"
                );
            }
        }
    }
}
