//! The walls of one story as the solid bands that divide it into rooms:
//! each plan wall's face with its body behind it (as thick as the face
//! seen behind it says, else a stated default), stretched along its line
//! to the walls it meets wherever the scan's beams do not forbid it.

use crate::fit::buckets::sort_by_position;
use crate::fit::footprint::{contains, ray_span};
use crate::fit::{PlanWall, Thickness, ThicknessSource};

use super::free_space::Beams;

/// A partition's thickness where only one face was seen: 150 mm, a
/// common stud or block partition (100 to 150 mm; DIN 4103, blockwork).
pub const PARTITION: f64 = 0.15;
/// An exterior wall's where only its outer face was seen: 300 mm, a
/// common masonry or insulated frame wall (250 to 400 mm).
pub const EXTERIOR: f64 = 0.30;
/// Two antiparallel faces this close, one behind the other, are the two
/// faces of one wall.
const MAX_THICKNESS: f64 = 0.6;
/// A wall end this close to the wall it meets is taken to reach it,
/// whatever the beams say: corners are where mixed pixels are.
const CORNER: f64 = 0.5;
/// Lines closer to parallel than this (sine of the angle) never meet.
const MIN_SINE: f64 = 0.34;
/// An end goes across at most this many lines of walls not seen there.
const MAX_LINES_CROSSED: usize = 8;
/// Beams crossing an extension within this of its ends do not count.
const END_MARGIN: f64 = 0.2;
/// Beams through an extension spread over no more than this are a door
/// (rooms are closed across doors).
const DOOR: f64 = 1.2;
/// How far past a face's end beams are sought that pass on along its
/// line, metres: more than a door and its margins.
const OPEN_END: f64 = 2.0;
/// A wall on another's line within this is the same wall, metres.
const SAME_LINE: f64 = 0.1;
/// Crossings narrower than this in plan pass one vertical edge, metres:
/// a mixed pixel's lateral spread is a beam's footprint, millimetres to
/// centimetres at field ranges.
const EDGE: f64 = 0.1;
/// Crossings this far apart belong to different openings, metres: half
/// the narrowest door.
const APART: f64 = 0.4;

/// One wall's band.
#[derive(Debug, Clone)]
pub struct Band {
    /// Index into the plan's walls; None for a wall inferred at the open
    /// end of another ([`at_open_ends`]).
    pub wall: Option<usize>,
    pub origin: [f64; 2],
    /// Unit, along the wall from its start.
    pub dir: [f64; 2],
    /// Unit, towards the side the wall was seen from.
    pub normal: [f64; 2],
    /// The wall as fitted, `[0, length]`, and the stretches seen.
    pub length: f64,
    pub seen: Vec<[f64; 2]>,
    /// Along the line, after stretching to the walls it meets.
    pub span: [f64; 2],
    /// From the face back to the other face.
    pub thickness: f64,
    /// The plan wall seen as the other face, which measured `thickness`.
    pub other_face: Option<usize>,
    /// `thickness` was measured from the wall's openings' reveals.
    pub revealed: bool,
    /// The face was seen from outside the building.
    pub outer: bool,
    /// At each end of `span`, beams passed on beyond it: the wall ends
    /// there on this story.
    pub free: [bool; 2],
}

impl Band {
    /// Plan wall `i`'s band, as assumed before it meets other walls.
    pub(super) fn of(i: usize, w: &PlanWall) -> Option<Band> {
        let (dir, length) = w.along()?;
        Some(Band {
            wall: Some(i),
            origin: w.start,
            dir,
            normal: w.normal,
            length,
            seen: seen_stretches(w, length),
            span: [0.0, length],
            thickness: PARTITION,
            other_face: None,
            revealed: false,
            outer: false,
            free: [false; 2],
        })
    }

    pub fn at(&self, u: f64) -> [f64; 2] {
        [
            self.origin[0] + u * self.dir[0],
            self.origin[1] + u * self.dir[1],
        ]
    }

    /// Along and off the face line (positive on the seen side).
    pub fn local(&self, p: [f64; 2]) -> (f64, f64) {
        let d = [p[0] - self.origin[0], p[1] - self.origin[1]];
        (
            d[0] * self.dir[0] + d[1] * self.dir[1],
            d[0] * self.normal[0] + d[1] * self.normal[1],
        )
    }

    /// The band's four corners: the face, then the back.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let back = |p: [f64; 2]| {
            [
                p[0] - self.thickness * self.normal[0],
                p[1] - self.thickness * self.normal[1],
            ]
        };
        let (a, b) = (self.at(self.span[0]), self.at(self.span[1]));
        [a, b, back(b), back(a)]
    }

    /// Where this band's line meets `other`'s: along each, or None when
    /// they are near parallel.
    fn meets(&self, other: &Band) -> Option<(f64, f64)> {
        let cross = self.dir[0] * other.dir[1] - self.dir[1] * other.dir[0];
        if cross.abs() < MIN_SINE {
            return None;
        }
        let d = [
            other.origin[0] - self.origin[0],
            other.origin[1] - self.origin[1],
        ];
        let u = (d[0] * other.dir[1] - d[1] * other.dir[0]) / cross;
        let v = (d[0] * self.dir[1] - d[1] * self.dir[0]) / cross;
        Some((u, v))
    }
}

/// The stretches of a wall that beams reached: `[0, length]` less its
/// unseen stretches.
fn seen_stretches(w: &PlanWall, length: f64) -> Vec<[f64; 2]> {
    let mut unseen = w.unseen.clone();
    unseen.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut out = Vec::new();
    let mut from = 0.0;
    for [a, b] in unseen {
        if a > from {
            out.push([from, a.min(length)]);
        }
        from = from.max(b);
    }
    if from < length {
        out.push([from, length]);
    }
    out
}

/// The bands of the walls spanning story `story`, seen from `setups`,
/// stretched to meet within the convex `region` where the story's
/// `beams` allow. `revealed`: each wall's thickness as its openings'
/// reveals measured it ([`super::reveals`]), if they did.
pub fn of_story(
    walls: &[PlanWall],
    revealed: &[Option<f64>],
    story: usize,
    setups: &[[f64; 3]],
    beams: &Beams,
    region: &[[f64; 2]],
) -> Vec<Band> {
    let mut bands: Vec<Band> = walls
        .iter()
        .enumerate()
        .filter(|(_, w)| w.stories.contains(&story))
        .filter_map(|(i, w)| Band::of(i, w))
        .collect();
    // A wall of another story most often stands here too (partitions
    // stack, through every story): taken, as not seen here, where no beam
    // of this story passed through it.
    let elsewhere = |w: &PlanWall| !w.stories.contains(&story);
    bands.extend(
        walls
            .iter()
            .enumerate()
            .filter(|(_, w)| elsewhere(w) && allowed(beams, w.start, w.end))
            .filter_map(|(i, w)| Band::of(i, w))
            .map(|b| Band {
                seen: Vec::new(),
                ..b
            }),
    );
    // Only a setup outside the footprint sees faces from outside.
    let outside: Vec<[f64; 3]> = setups
        .iter()
        .filter(|s| !contains(region, [s[0], s[1]]))
        .copied()
        .collect();
    mark_outer(&mut bands, &outside);
    for b in &mut bands {
        if let Some(t) = b.wall.and_then(|i| revealed[i]) {
            b.thickness = t;
            b.revealed = true;
        }
    }
    pair_faces(&mut bands);
    stretch(&mut bands, beams, region, |_| true);
    let fitted = bands.len();
    let inferred = at_open_ends(&bands, beams);
    bands.extend(inferred);
    stretch(&mut bands, beams, region, |i| i >= fitted);
    bands
}

/// A face is outer when a setup on its seen side sees its middle past
/// every other wall of the story.
fn mark_outer(bands: &mut [Band], setups: &[[f64; 3]]) {
    let outer: Vec<bool> = bands
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let mid = b.at(b.length / 2.0);
            setups.iter().any(|s| {
                let s = [s[0], s[1]];
                b.local(s).1 > 0.0
                    && bands
                        .iter()
                        .enumerate()
                        .all(|(j, o)| j == i || !crosses(s, mid, o.at(0.0), o.at(o.length)))
            })
        })
        .collect();
    for (b, o) in bands.iter_mut().zip(outer) {
        b.outer = o;
        if o {
            b.thickness = EXTERIOR;
        }
    }
}

/// Two antiparallel faces, one close behind the other and overlapping,
/// are one wall: its thickness is measured (the nearest such face).
fn pair_faces(bands: &mut [Band]) {
    let measured: Vec<Option<(f64, usize)>> = bands
        .iter()
        .enumerate()
        .map(|(i, a)| {
            bands
                .iter()
                .enumerate()
                .filter(|(j, b)| {
                    *j != i && a.normal[0] * b.normal[0] + a.normal[1] * b.normal[1] < -0.99
                })
                .filter_map(|(_, b)| {
                    let (u0, off0) = a.local(b.origin);
                    let (u1, off1) = a.local(b.at(b.length));
                    let behind = -(off0 + off1) / 2.0;
                    let overlap = u0.max(u1).min(a.length) - u0.min(u1).max(0.0);
                    ((0.02..=MAX_THICKNESS).contains(&behind)
                        && overlap > 0.3 * a.length.min(b.length))
                    .then_some((behind, b.wall?))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0))
        })
        .collect();
    for (b, m) in bands.iter_mut().zip(measured) {
        if let Some((t, other)) = m {
            b.thickness = t;
            b.other_face = Some(other);
        }
    }
}

/// Each band's ends move out along its line, one wall line at a time,
/// while no beams passed there (a wall would have stopped them). An end
/// stops for good on a wall whose band covers the meeting point (a
/// corner, or a T); across a line where the other wall was not seen it
/// may go on to the next. `region` bounds it all.
/// Only the bands that `open` picks move.
fn stretch(bands: &mut [Band], beams: &Beams, region: &[[f64; 2]], open: impl Fn(usize) -> bool) {
    let mut open: Vec<[bool; 2]> = (0..bands.len()).map(|i| [open(i); 2]).collect();
    for _ in 0..MAX_LINES_CROSSED {
        let steps: Vec<[Option<(f64, bool)>; 2]> = (0..bands.len())
            .map(|i| {
                [0, 1].map(|end| {
                    open[i][end]
                        .then(|| next_stop(bands, i, end, beams, region))
                        .flatten()
                })
            })
            .collect();
        let mut moved = false;
        for (i, step) in steps.into_iter().enumerate() {
            for (end, stop) in step.into_iter().enumerate() {
                let Some((to, last)) = stop else {
                    open[i][end] = false;
                    continue;
                };
                let b = &bands[i];
                let from = b.span[end];
                if (to - from).abs() <= CORNER || allowed(beams, b.at(from), b.at(to)) {
                    bands[i].span[end] = to;
                    open[i][end] = !last;
                    moved = true;
                } else {
                    open[i][end] = false;
                    bands[i].free[end] = true;
                }
            }
        }
        if !moved {
            break;
        }
    }
}

/// Along band `i`, beyond its `end` (0: start, 1: end), the next wall
/// line it meets (through that wall's body, so the corner is closed) and
/// whether that wall is there (its band covers the point, or the two
/// meet at a reflex corner, [`reflex_corner`]), else where it leaves
/// `region` (a last stop too).
fn next_stop(
    bands: &[Band],
    i: usize,
    end: usize,
    beams: &Beams,
    region: &[[f64; 2]],
) -> Option<(f64, bool)> {
    let b = &bands[i];
    let from = b.span[end];
    let sign = if end == 0 { -1.0 } else { 1.0 };
    let edge = leaves(b, from, sign, region)?;
    let line = bands
        .iter()
        .enumerate()
        .filter(|(j, _)| *j != i)
        .filter_map(|(_, o)| {
            let (u, v) = b.meets(o)?;
            let beyond = (u - from) * sign;
            if beyond <= 1e-6 {
                return None;
            }
            let reach = CORNER + o.thickness;
            if (o.span[0] - reach..=o.span[1] + reach).contains(&v) {
                return Some((beyond + o.thickness, true));
            }
            if reflex_corner(b, sign, o, v, beams) {
                return Some((beyond, true));
            }
            Some((beyond + o.thickness, false))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    match line {
        Some((d, there)) if d < edge => Some((from + sign * d, there)),
        _ => (edge > 1e-6).then_some((from + sign * edge, true)),
    }
}

/// Whether band `b`, running on in direction `sign`, meets band `o` at
/// `v` along `o` (past one of its ends) at a reflex corner: each wall
/// lies behind the other's face, the corner of a wall's solid seen from
/// inside an L-shaped room, and the beams let `o` run there too. Either
/// wall running on past that corner would cut through the room both
/// faces were seen from, so both stop there.
fn reflex_corner(b: &Band, sign: f64, o: &Band, v: f64, beams: &Beams) -> bool {
    let dot = |p: [f64; 2], q: [f64; 2]| p[0] * q[0] + p[1] * q[1];
    let (o_end, o_body) = if v > o.span[1] {
        (o.span[1], [-o.dir[0], -o.dir[1]])
    } else {
        (o.span[0], o.dir)
    };
    let b_body = [-sign * b.dir[0], -sign * b.dir[1]];
    dot(b.normal, o_body) < 0.0
        && dot(o.normal, b_body) < 0.0
        && allowed(beams, o.at(o_end), o.at(v))
}

/// How far band `b` may run from `from` in direction `sign` before it
/// leaves the convex `region`.
fn leaves(b: &Band, from: f64, sign: f64, region: &[[f64; 2]]) -> Option<f64> {
    let d = [sign * b.dir[0], sign * b.dir[1]];
    ray_span(region, b.at(from), d).map(|(_, _, t1, _)| t1)
}

/// A face seen up to its end, where beams then pass on along its line
/// over more than a door's width, ends on a wall the scan did not see:
/// walls end on walls (the corners of rectilinear plans, the Manhattan
/// prior of floor-plan reconstruction). That wall is inferred
/// perpendicular to the face, its body past the end, as thick as a
/// partition; [`stretch`] then runs it as far as the beams allow, so a
/// face that ends free in a room (beams pass round its end) gets none.
fn at_open_ends(bands: &[Band], beams: &Beams) -> Vec<Band> {
    let mut out = Vec::new();
    for b in bands.iter().filter(|b| !b.outer && b.wall.is_some()) {
        let (Some(first), Some(last)) = (b.seen.first(), b.seen.last()) else {
            continue;
        };
        for (end, sign) in [(0usize, -1.0), (1, 1.0)] {
            let u = if end == 0 { 0.0 } else { b.length };
            let seen_to_end = if end == 0 {
                first[0] <= 0.0
            } else {
                last[1] >= b.length
            };
            // Stretched: it met a wall, or runs on across free space.
            if !seen_to_end || (b.span[end] - u).abs() > 1e-9 {
                continue;
            }
            let from = b.at(u);
            let on = b.at(u + sign * OPEN_END);
            let open = |at: &[f64]| match (at.first(), at.last()) {
                (Some(lo), Some(hi)) => {
                    at.len() >= 3 && *lo <= CORNER + END_MARGIN && hi - lo > DOOR
                }
                _ => false,
            };
            if open(&crossed_until(beams, from, on, open)) {
                // Facing back along the ended face, which it meets.
                let normal = [-sign * b.dir[0], -sign * b.dir[1]];
                out.push(Band {
                    wall: None,
                    origin: from,
                    dir: [-normal[1], normal[0]],
                    normal,
                    length: 0.0,
                    seen: Vec::new(),
                    span: [0.0, 0.0],
                    thickness: PARTITION,
                    other_face: None,
                    revealed: false,
                    outer: false,
                    free: [false; 2],
                });
            }
        }
    }
    out
}

/// A wall on several stories ends where one story's beams showed its end
/// (partitions stack): on the others, whose beams did not reach there,
/// it does not run on past that end. `stories`: each story's bands.
pub fn stack_ends(stories: &mut [Vec<Band>]) {
    let mut ends: rustc_hash::FxHashMap<usize, [Option<f64>; 2]> = Default::default();
    for b in stories.iter().flatten() {
        let Some(w) = b.wall else { continue };
        let e = ends.entry(w).or_default();
        if b.free[0] {
            e[0] = Some(e[0].map_or(b.span[0], |u| u.max(b.span[0])));
        }
        if b.free[1] {
            e[1] = Some(e[1].map_or(b.span[1], |u| u.min(b.span[1])));
        }
    }
    for b in stories.iter_mut().flatten() {
        let Some(e) = b.wall.and_then(|w| ends.get(&w)) else {
            continue;
        };
        if let Some(u) = e[0].filter(|_| !b.free[0]) {
            b.span[0] = b.span[0].max(u);
        }
        if let Some(u) = e[1].filter(|_| !b.free[1]) {
            b.span[1] = b.span[1].min(u);
        }
    }
}

/// Of the walls inferred on the story above or below (`inferred`), those
/// that stand here too: the beams of this story (`beams`) allow them
/// along their span, and this story (`own`) has none on their line.
pub fn stacked<'b>(
    inferred: impl Iterator<Item = &'b Band>,
    own: &[Band],
    beams: &Beams,
) -> Vec<Band> {
    let mut out: Vec<Band> = Vec::new();
    for b in inferred {
        let on_line = |o: &Band| {
            o.normal[0] * b.normal[0] + o.normal[1] * b.normal[1] > 0.99
                && o.local(b.at(b.span[0])).1.abs() < SAME_LINE
                && o.local(b.at(b.span[1])).1.abs() < SAME_LINE
        };
        if !own.iter().chain(&out).any(on_line) && allowed(beams, b.at(b.span[0]), b.at(b.span[1]))
        {
            out.push(b.clone());
        }
    }
    out
}

/// Whether a wall may run from `a` to `z`: no beams crossed it, but at
/// its ends or through one door's width.
pub fn allowed(beams: &Beams, a: [f64; 2], z: [f64; 2]) -> bool {
    let blocked = |at: &[f64]| match (at.first(), at.last()) {
        (Some(lo), Some(hi)) => at.len() >= 3 && hi - lo > DOOR,
        _ => false,
    };
    !blocked(&crossed_until(beams, a, z, blocked))
}

/// Whether no beam crossed `a`-`z` (but at its ends, or at lone edges).
pub fn uncrossed(beams: &Beams, a: [f64; 2], z: [f64; 2]) -> bool {
    crossed_until(beams, a, z, |at| !at.is_empty()).is_empty()
}

/// Where beams cross `a`-`z`, from `a` (metres, sorted): not within
/// [`END_MARGIN`] of its ends, nor at lone edges; or some of them, once
/// they are `decided` (which must stay true as crossings are added: the
/// crossings kept only grow with more, as lone edges gain neighbours).
fn crossed_until(
    beams: &Beams,
    a: [f64; 2],
    z: [f64; 2],
    decided: impl Fn(&[f64]) -> bool,
) -> Vec<f64> {
    let len = (z[0] - a[0]).hypot(z[1] - a[1]);
    let kept = |raw: &[f64]| {
        let mut at: Vec<f64> = raw
            .iter()
            .map(|t| t * len)
            .filter(|u| (END_MARGIN..=len - END_MARGIN).contains(u))
            .collect();
        // Millions, on a segment through open street.
        sort_by_position(&mut at, |u| *u, f64::total_cmp);
        without_lone_edges(at)
    };
    kept(&beams.crossings_until(a, z, |raw| decided(&kept(raw))))
}

/// Crossings (sorted) less the lone edges: groups of crossings with no
/// other within [`APART`], all within [`EDGE`] of one another. Those are
/// mixed pixels at a vertical edge (a door's jamb, a wall's end), which
/// put returns past the edge along the beam, at every height the edge
/// spans, in one place in plan. Free space is crossed over a width, by
/// one scanner column after another.
fn without_lone_edges(at: Vec<f64>) -> Vec<f64> {
    let mut kept = Vec::with_capacity(at.len());
    let mut group: Vec<f64> = Vec::new();
    let mut close = |group: &mut Vec<f64>| {
        if let (Some(first), Some(last)) = (group.first(), group.last())
            && last - first >= EDGE
        {
            kept.append(group);
        }
        group.clear();
    };
    for u in at {
        if group.last().is_some_and(|last| u - last > APART) {
            close(&mut group);
        }
        group.push(u);
    }
    close(&mut group);
    kept
}

/// Whether segments `p`-`q` and `a`-`b` cross.
pub fn crosses(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let side = |o: [f64; 2], s: [f64; 2], t: [f64; 2]| {
        (s[0] - o[0]) * (t[1] - o[1]) - (s[1] - o[1]) * (t[0] - o[0])
    };
    side(p, q, a) * side(p, q, b) < 0.0 && side(a, b, p) * side(a, b, q) < 0.0
}

impl Band {
    /// The thickness this band takes, in the plan's terms.
    pub fn thickness(&self, walls: &[PlanWall]) -> Thickness {
        Thickness {
            value: self.thickness,
            source: if self.other_face.is_some() || self.revealed {
                ThicknessSource::Measured
            } else {
                ThicknessSource::Assumed
            },
            other_face: self.other_face.map(|j| walls[j].id),
        }
    }
}

/// Of a wall's thicknesses in the stories it spans, the one to keep: a
/// measured one before an assumed one, then the thinner (a measured pair
/// nearer is the wall's own other face), an exterior default before a
/// partition's.
pub fn preferred(a: Thickness, b: Thickness) -> Thickness {
    let assumed = |t: &Thickness| t.source == ThicknessSource::Assumed;
    match (assumed(&a), assumed(&b)) {
        (false, true) => a,
        (true, false) => b,
        (false, false) if b.value < a.value => b,
        (true, true) if b.value > a.value => b,
        _ => a,
    }
}
