//! The building as the plan knows it, for predicting what a setup would
//! see: the plan's walls as rectangles with their openings as holes, a
//! slab per story's floor and ceiling over the footprint, trees and cars
//! from the scan as partly opaque cylinders, and the footprint (the
//! walls' convex hull) as a prism whose sides no plan wall covers are
//! facades not yet seen.
//!
//! A ray's fate, in order along it: blocked outside (an obstacle, a
//! facade's solid part), or into the building through a known opening
//! (all of it goes on) or a facade (or stretch of one) the scan has not
//! seen (its outer face is new; a fraction [`UNSEEN_OPEN`] goes on, the
//! share of a facade that is typically window); inside, it ends on a
//! wall, a slab, or the footprint's far side. What it ends on is new
//! unless the scan already saw that face: the side of a plan wall it was
//! seen from, or a ceiling cell with ceiling points. Faces are told
//! apart story by story, as a plan of each story shows them.

use std::collections::HashSet;

use crate::building::openings::{Rect2, subtract};
use crate::fit::footprint::{area, ray_span};
use crate::fit::{FitInput, Plan};
use crate::raycast::{Bvh, Hit, Primitive, Ray, Shape};

/// The share of an unseen facade's rays taken to go on inside it.
pub const UNSEEN_OPEN: f64 = 0.25;
/// How much farther than the scan shows a side of the footprint that no
/// plan wall runs along may stand, metres, each taken as equally likely:
/// seen from one side, a building reaches at least as deep as its
/// ceilings, and often a room or two deeper (4 m: a typical office or
/// bedroom depth).
pub const UNSEEN_DEPTHS: [f64; 3] = [0.0, 4.0, 8.0];
/// Ceiling coverage cells, metres.
pub(super) const CELL: f64 = 0.5;
/// Surface ids of the BVH: walls are their plan index; then these.
const SLAB: u32 = 1 << 30;
const OBSTACLE: u32 = 1 << 31;

/// What a ray newly shows, its area and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Seen {
    /// A face not seen before (see [`Face`]) and the area the ray meets.
    Wall {
        face: Face,
        m2: f64,
    },
    Ceiling {
        m2: f64,
    },
}

/// A wall face on one story (the index into the plan's stories).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Face {
    /// The side of plan wall N it was not seen from.
    WallBack(usize, usize),
    /// The inner and the outer face of footprint side N (no plan wall).
    EdgeInner(usize, usize),
    EdgeOuter(usize, usize),
}

pub struct Model {
    bvh: Bvh,
    pub hull: Vec<[f64; 2]>,
    /// Which plan wall runs along each hull edge, if any.
    edge_wall: Vec<Option<usize>>,
    walls: Vec<crate::fit::plan::PlanWall>,
    /// `[floor, ceiling]` per story.
    stories: Vec<[f64; 2]>,
    ceiling_cells: Vec<HashSet<(i64, i64)>>,
}

/// The 50 cm cell holding a point, in plan.
pub(super) fn cell(x: f64, y: f64) -> (i64, i64) {
    ((x / CELL).floor() as i64, (y / CELL).floor() as i64)
}

impl Model {
    /// The model of `plan` on each footprint the scan allows: `hull`
    /// ([`footprint`]) with its sides that no plan wall runs along pushed
    /// out by each of [`UNSEEN_DEPTHS`] (one model when there are none),
    /// with the obstacles found around it.
    pub fn hypotheses(
        plan: &Plan,
        input: &FitInput,
        hull: Vec<[f64; 2]>,
        obstacles: &[[f64; 4]],
    ) -> Vec<Model> {
        if plan.stories.is_empty() {
            return Vec::new();
        }
        let stories: Vec<[f64; 2]> = plan
            .stories
            .iter()
            .map(|s| [s.floor_z, s.ceiling_z])
            .collect();
        let cells = ceiling_cells(input, &stories);
        let edge_wall = edge_walls(plan, &hull);
        let depths = if edge_wall.iter().all(Option::is_some) {
            &UNSEEN_DEPTHS[..1]
        } else {
            &UNSEEN_DEPTHS[..]
        };
        depths
            .iter()
            .map(|&by| {
                let hull = push_out(&hull, &edge_wall, by);
                let (edge_wall, stories, cells) =
                    (edge_wall.clone(), stories.clone(), cells.clone());
                Model::new(plan, hull, edge_wall, stories, cells, obstacles)
            })
            .collect()
    }

    /// The model of `plan` on `hull`, whose sides run along the plan
    /// walls `edge_wall`.
    fn new(
        plan: &Plan,
        hull: Vec<[f64; 2]>,
        edge_wall: Vec<Option<usize>>,
        stories: Vec<[f64; 2]>,
        ceiling_cells: Vec<HashSet<(i64, i64)>>,
        obstacles: &[[f64; 4]],
    ) -> Model {
        let mut prims = Vec::new();
        for (i, w) in plan.walls.iter().enumerate() {
            wall_rects(w, i as u32, &mut prims);
        }
        for s in &stories {
            for z in s {
                prims.push(Primitive {
                    shape: Shape::Polygon {
                        z: *z,
                        vertices: hull.clone(),
                    },
                    opacity: 1.0,
                    surface: SLAB,
                });
            }
        }
        for &[x, y, r, top] in obstacles {
            prims.push(Primitive {
                shape: Shape::Cylinder {
                    center: [x, y],
                    radius: r,
                    z: [stories[0][0] - 5.0, top],
                },
                opacity: 0.6,
                surface: OBSTACLE,
            });
        }
        Model {
            bvh: Bvh::build(prims),
            hull,
            edge_wall,
            walls: plan.walls.clone(),
            stories,
            ceiling_cells,
        }
    }

    /// Ceiling area with ceiling points, over every story.
    pub fn ceiling_seen_m2(&self) -> f64 {
        let cells: usize = self.ceiling_cells.iter().map(|c| c.len()).sum();
        cells as f64 * CELL * CELL
    }

    /// The footprint's area times the stories.
    pub fn interior_m2(&self) -> f64 {
        area(&self.hull) * self.stories.len() as f64
    }

    /// The story at height `z`: from its floor to the next one's.
    fn story_at(&self, z: f64) -> usize {
        self.stories[1..].iter().take_while(|s| z >= s[0]).count()
    }

    /// Where a ray from outside, from `o` along `d` (horizontal part),
    /// enters and leaves the footprint, and the sides it crosses there.
    fn through(&self, o: [f64; 3], d: [f64; 3]) -> Option<(f64, usize, f64, usize)> {
        let (t0, e0, t1, e1) = ray_span(&self.hull, [o[0], o[1]], [d[0], d[1]])?;
        Some((t0, e0?, t1, e1))
    }

    /// What one ray of solid angle `omega` from outside shows, weighted,
    /// with the footprint side it entered by.
    pub fn cast(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        omega: f64,
        id: u64,
        out: &mut Vec<(Seen, f64, usize)>,
    ) {
        let Some((t_in, e_in, t_out, e_out)) = self.through(o, d) else {
            return;
        };
        let (lo, hi) = (self.stories[0][0], self.stories[self.stories.len() - 1][1]);
        if !(lo..=hi).contains(&(o[2] + t_in * d[2])) {
            return;
        }
        let ray = Ray {
            origin: o,
            dir: d,
            id,
        };
        let hit = self.bvh.closest(&ray, 1e-6, t_out + 0.05);
        let view = View {
            model: self,
            o,
            d,
            omega,
        };
        let mut push = |seen, weight| out.push((seen, weight, e_in));
        match hit {
            Some(h) if h.t < t_in - 0.3 => return,
            Some(h) if h.t <= t_in + 0.3 && self.bvh.primitive(&h).surface < SLAB => {
                if let Some(seen) = view.facade_from_outside(&h) {
                    push(seen, 1.0);
                }
                return;
            }
            _ => {}
        }
        let (entered, weight) = view.entering(t_in, e_in);
        if let Some(seen) = entered {
            push(seen, 1.0);
        }
        let seen = match hit {
            Some(h) if h.t < t_out => view.inside(&h),
            _ => view.leaving(t_out, e_out),
        };
        if let Some(seen) = seen {
            push(seen, weight);
        }
    }

    /// A ray along `d` meets wall `w`'s side that was not seen: the plan's
    /// normal points to the side seen from.
    fn facing(&self, w: usize, d: [f64; 3]) -> bool {
        let n = self.walls[w].normal;
        n[0] * d[0] + n[1] * d[1] > 0.0
    }
}

/// One ray of [`Model::cast`]: from `o` along `d`, of solid angle `omega`.
struct View<'m> {
    model: &'m Model,
    o: [f64; 3],
    d: [f64; 3],
    omega: f64,
}

impl View<'_> {
    /// The area the ray covers `t` along it, on a surface at `cos` to it.
    fn area(&self, t: f64, cos: f64) -> f64 {
        t * t * self.omega / cos.abs().max(0.2)
    }

    /// The story of the point `t` along the ray.
    fn story(&self, t: f64) -> usize {
        self.model.story_at(self.o[2] + t * self.d[2])
    }

    /// The facade the ray hit from outside: seen already, unless its back.
    fn facade_from_outside(&self, h: &Hit) -> Option<Seen> {
        let w = self.model.bvh.primitive(h).surface as usize;
        self.model.facing(w, self.d).then(|| Seen::Wall {
            face: Face::WallBack(w, self.story(h.t)),
            m2: self.area(h.t, h.cos_incidence),
        })
    }

    /// The ray entering the footprint at side `e_in`, `t_in` along it:
    /// what it shows there, and the weight of what it shows beyond (a
    /// side no beam reached is new, and only partly open).
    fn entering(&self, t_in: f64, e_in: usize) -> (Option<Seen>, f64) {
        let m = self.model;
        let entry = [
            self.o[0] + t_in * self.d[0],
            self.o[1] + t_in * self.d[1],
            self.o[2] + t_in * self.d[2],
        ];
        let outer = match m.edge_wall[e_in] {
            // Through one of the facade's known openings: all goes on.
            Some(w) if covers(&m.walls[w], entry) => return (None, 1.0),
            // A stretch of a known facade that no beam reached.
            Some(w) => m
                .facing(w, self.d)
                .then_some(Face::WallBack(w, self.story(t_in))),
            None => Some(Face::EdgeOuter(e_in, self.story(t_in))),
        };
        let seen = outer.map(|face| Seen::Wall {
            face,
            m2: self.area(t_in, horizontal_cos(&m.hull, e_in, self.d)),
        });
        (seen, UNSEEN_OPEN)
    }

    /// The ray leaving the footprint at side `e_out`, `t_out` along it,
    /// without a hit inside: that side's inner face, or the back of its
    /// wall where that was not seen.
    fn leaving(&self, t_out: f64, e_out: usize) -> Option<Seen> {
        let m = self.model;
        let face = match m.edge_wall[e_out] {
            Some(w) if !m.facing(w, self.d) => return None,
            Some(w) => Face::WallBack(w, self.story(t_out)),
            None => Face::EdgeInner(e_out, self.story(t_out)),
        };
        Some(Seen::Wall {
            face,
            m2: self.area(t_out, horizontal_cos(&m.hull, e_out, self.d)),
        })
    }

    /// What the ray hit inside: a ceiling not seen yet, or a wall's side
    /// not seen; nothing of an obstacle.
    fn inside(&self, end: &Hit) -> Option<Seen> {
        let m = self.model;
        let m2 = self.area(end.t, end.cos_incidence);
        match m.bvh.primitive(end).surface {
            OBSTACLE => None,
            SLAB => {
                let p = [0, 1, 2].map(|k| self.o[k] + end.t * self.d[k]);
                let story = m.stories.iter().position(|s| (p[2] - s[1]).abs() < 1e-6)?;
                (self.d[2] > 0.0 && !m.ceiling_cells[story].contains(&cell(p[0], p[1])))
                    .then_some(Seen::Ceiling { m2 })
            }
            w => {
                let w = w as usize;
                m.facing(w, self.d).then(|| Seen::Wall {
                    face: Face::WallBack(w, self.story(end.t)),
                    m2,
                })
            }
        }
    }
}

/// The cells of each story's ceiling (`[floor, ceiling]`) with points.
fn ceiling_cells(input: &FitInput, stories: &[[f64; 2]]) -> Vec<HashSet<(i64, i64)>> {
    let mut cells = vec![HashSet::new(); stories.len()];
    for p in &input.points {
        for (k, s) in stories.iter().enumerate() {
            if (p[2] - s[1]).abs() < 0.1 {
                cells[k].insert(cell(p[0], p[1]));
            }
        }
    }
    cells
}

/// Which plan wall runs along each side of `hull`, if any.
fn edge_walls(plan: &Plan, hull: &[[f64; 2]]) -> Vec<Option<usize>> {
    (0..hull.len())
        .map(|e| {
            let (a, b) = (hull[e], hull[(e + 1) % hull.len()]);
            plan.walls.iter().position(|w| along(w, a, b))
        })
        .collect()
}

/// The rectangle `hull` with each side that no plan wall runs along
/// moved out by `by` metres (its ends along the neighbouring sides).
fn push_out(hull: &[[f64; 2]], edge_wall: &[Option<usize>], by: f64) -> Vec<[f64; 2]> {
    let n = hull.len();
    let mut out = hull.to_vec();
    for e in (0..n).filter(|e| edge_wall[*e].is_none()) {
        let (a, b) = (hull[e], hull[(e + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
        let outward = [(b[1] - a[1]) / len * by, -(b[0] - a[0]) / len * by];
        for v in [e, (e + 1) % n] {
            out[v] = [out[v][0] + outward[0], out[v][1] + outward[1]];
        }
    }
    out
}

fn horizontal_cos(hull: &[[f64; 2]], e: usize, d: [f64; 3]) -> f64 {
    let (a, b) = (hull[e], hull[(e + 1) % hull.len()]);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
    let n = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
    n[0] * d[0] + n[1] * d[1]
}

/// Whether wall `w` runs along the hull edge `a`-`b` (within 0.5 m, over
/// a third of the edge at least).
fn along(w: &crate::fit::plan::PlanWall, a: [f64; 2], b: [f64; 2]) -> bool {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    if len < 1e-6 {
        return false;
    }
    let (ux, uy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
    let off = |p: [f64; 2]| ((p[0] - a[0]) * -uy + (p[1] - a[1]) * ux).abs();
    let u = |p: [f64; 2]| (p[0] - a[0]) * ux + (p[1] - a[1]) * uy;
    let (s, e) = (u(w.start).clamp(0.0, len), u(w.end).clamp(0.0, len));
    off(w.start) < 0.5 && off(w.end) < 0.5 && (e - s).abs() > len / 3.0
}

/// Whether `p`, on wall `w`'s line, falls within its rectangle.
fn covers(w: &crate::fit::plan::PlanWall, p: [f64; 3]) -> bool {
    let (dx, dy) = (w.end[0] - w.start[0], w.end[1] - w.start[1]);
    let len = dx.hypot(dy).max(1e-9);
    let u = ((p[0] - w.start[0]) * dx + (p[1] - w.start[1]) * dy) / len;
    (-0.3..=len + 0.3).contains(&u) && (w.z_min - 0.3..=w.z_max + 0.3).contains(&p[2])
}

/// Wall `w` minus its openings, as rectangles.
fn wall_rects(w: &crate::fit::plan::PlanWall, surface: u32, out: &mut Vec<Primitive>) {
    let (dx, dy) = (w.end[0] - w.start[0], w.end[1] - w.start[1]);
    let len = dx.hypot(dy);
    if len < 1e-6 || w.z_max <= w.z_min {
        return;
    }
    let u = [dx / len, dy / len, 0.0];
    let holes: Vec<Rect2> = w
        .openings
        .iter()
        .map(|o| Rect2 {
            u: [o.u_start, o.u_end],
            z: [o.z_min, o.z_max],
        })
        .collect();
    let face = Rect2 {
        u: [0.0, len],
        z: [w.z_min, w.z_max],
    };
    for r in subtract(face, &holes) {
        out.push(Primitive {
            shape: Shape::Rect {
                origin: [
                    w.start[0] + u[0] * r.u[0],
                    w.start[1] + u[1] * r.u[0],
                    r.z[0],
                ],
                u,
                v: [0.0, 0.0, 1.0],
                size: [r.u[1] - r.u[0], r.z[1] - r.z[0]],
            },
            opacity: 1.0,
            surface,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::footprint::footprint;
    use crate::fit::plan::{Opening, PlanCeiling, PlanWall};

    /// A facade y = 0 seen from the south with a window at x 4..6, z 1..2,
    /// and a ceiling seen 8 m deep behind it.
    fn facade() -> (Plan, FitInput) {
        let wall = PlanWall {
            openings: vec![Opening::window_along_x([4.0, 6.0], [1.0, 2.0])],
            ..PlanWall::plain(0, [0.0, 0.0], [10.0, 0.0], [0.0, -1.0])
        };
        let ceiling = PlanCeiling {
            story: 0,
            z: 3.0,
            inliers: 2,
            bbox: [4.0, 0.0, 6.0, 8.0],
        };
        let plan = crate::suggest::one_story_plan(vec![wall], vec![ceiling]);
        let input = FitInput {
            points: vec![[4.0, 0.5, 3.0], [6.0, 8.0, 3.0]],
            setup_of: vec![0, 0],
            setups: vec![[5.0, -5.0, 1.5]],
        };
        (plan, input)
    }

    /// [`facade`]'s models, on each footprint it allows.
    fn facade_models() -> Vec<Model> {
        let (plan, input) = facade();
        let hull = footprint(&plan, &input).unwrap();
        Model::hypotheses(&plan, &input, hull, &[])
    }

    fn cast(model: &Model, o: [f64; 3], d: [f64; 3]) -> Vec<(Seen, f64, usize)> {
        let mut out = Vec::new();
        model.cast(o, d, 1e-4, 1, &mut out);
        out
    }

    #[test]
    fn a_ray_through_the_window_shows_the_unseen_far_side() {
        let model = facade_models().remove(0);
        let seen = cast(&model, [5.0, -5.0, 1.5], [0.0, 1.0, 0.0]);
        assert!(
            matches!(seen[..], [(Seen::Wall { face: Face::EdgeInner(_, 0), m2 }, w, _)] if m2 > 0.0 && w == 1.0),
            "{seen:?}"
        );
        // Beside the window the facade, seen already, stops it.
        assert!(cast(&model, [2.0, -5.0, 1.5], [0.0, 1.0, 0.0]).is_empty());
    }

    #[test]
    fn the_sides_no_wall_runs_along_may_stand_deeper_than_seen() {
        let models = facade_models();
        assert_eq!(models.len(), UNSEEN_DEPTHS.len());
        for (m, by) in models.iter().zip(UNSEEN_DEPTHS) {
            // The facade (y = 0) stays; the other three sides move out.
            let (lo, hi) = m
                .hull
                .iter()
                .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), v| {
                    (
                        [lo[0].min(v[0]), lo[1].min(v[1])],
                        [hi[0].max(v[0]), hi[1].max(v[1])],
                    )
                });
            let close =
                |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
            assert!(
                close(lo, [-by, 0.0]) && close(hi, [10.0 + by, 8.0 + by]),
                "{by}: {:?}",
                m.hull
            );
        }
    }

    #[test]
    fn past_the_end_of_a_facade_seen_from_outside_a_quarter_goes_on_and_nothing_is_new_there() {
        let deeper = facade_models().remove(1);
        let seen = cast(&deeper, [12.0, -5.0, 1.5], [0.0, 1.0, 0.0]);
        assert!(
            matches!(seen[..], [(Seen::Wall { face: Face::EdgeInner(_, 0), .. }, w, _)] if w == UNSEEN_OPEN),
            "{seen:?}"
        );
    }

    #[test]
    fn faces_are_told_apart_by_story() {
        let (mut plan, input) = facade();
        let mut upper = plan.stories[0].clone();
        (upper.index, upper.floor_z, upper.ceiling_z) = (1, 3.5, 6.5);
        plan.stories.push(upper);
        let hull = footprint(&plan, &input).unwrap();
        let model = Model::hypotheses(&plan, &input, hull, &[]).remove(0);
        let story = |z: f64| model.story_at(z);
        assert_eq!(
            [story(-1.0), story(1.0), story(3.2), story(3.5), story(9.0)],
            [0, 0, 0, 1, 1]
        );
    }

    #[test]
    fn from_behind_the_unseen_facade_is_new_and_a_quarter_goes_on_to_the_wall_s_back() {
        let model = facade_models().remove(0);
        let seen = cast(&model, [2.0, 20.0, 1.5], [0.0, -1.0, 0.0]);
        assert!(
            matches!(
                seen[..],
                [
                    (
                        Seen::Wall {
                            face: Face::EdgeOuter(_, 0),
                            ..
                        },
                        1.0,
                        _
                    ),
                    (
                        Seen::Wall {
                            face: Face::WallBack(0, 0),
                            ..
                        },
                        UNSEEN_OPEN,
                        _
                    )
                ]
            ),
            "{seen:?}"
        );
    }
}
