//! What the beams say about walls: a beam that ends behind a wall passed
//! through it, so it marks an opening there and its point as interior.
//! Openings are the connected open cells of a wall's (u, z) grid; the
//! points explained are wall inliers, reveals of openings, and points on
//! ceilings and floors. `beams.rs` finds where beams crossed walls,
//! `patches.rs` makes a wall's crossings patches, `past_ends.rs` finds
//! openings past a wall's fitted end.

mod beams;
mod past_ends;
mod patches;

use beams::REVEAL_DEPTH;
pub(super) use beams::enclosed;
pub use beams::{Beams, Crossing, beams};
pub use past_ends::attach as attach_past_ends;

use rayon::prelude::*;

use super::face::FaceGrid;
use super::floors::MIN_SILL;
use super::plan::{Opening, OpeningKind};
use super::stories::Horizontal;
use super::walls::Wall;
use super::{FitInput, Params};
use patches::{Patch, patches};

/// Cell of a wall's (u, z) opening grid.
const GRID: f64 = 0.1;
/// Openings smaller than this (either way) are noise.
const MIN_OPENING: f64 = 0.3;
/// A patch of crossings where the wall's face was seen over less than
/// this share of its cells is a hole in it, however near behind the
/// face its beams ended.
const HOLE: f64 = 0.2;
/// A patch narrower than an opening is one seen through at a slant (a
/// door in a partition seen through a window by a scanner column or
/// two) when its crossings run at least this high, metres, where the
/// face was not seen, away from the wall's ends: no wall has such a
/// slit but its openings. Shorter ones are beams between furniture.
const SLIT: f64 = 1.0;
/// Whether a crossing's return lies within twice the band behind the
/// wall: the face's own noise tail, not a beam through an opening.
fn tail(c: &Crossing, band: f64) -> bool {
    f64::from(c.depth) <= 2.0 * band
}

/// Openings of each wall from the beams that crossed it: connected
/// cells of its (u, z) grid, bounded by the extreme crossings they hold
/// (sills and heads to the beam spacing, not the cell). Their kinds come
/// later, from the floors ([`classify`]), which their sills inform.
/// `crossings`: each wall's ([`Beams::by_wall`]); `facades`: which walls
/// are facades ([`facades`]).
pub fn attach(
    input: &FitInput,
    walls: &mut [Wall],
    beams: &Beams,
    crossings: &[Vec<&Crossing>],
    facades: &[bool],
) {
    walls
        .par_iter_mut()
        .zip(crossings)
        .zip(facades)
        .for_each(|((w, crossings), &facade)| {
            // A facade's openings from the beams that went through: its
            // own tail, seen from a second setup (registration error
            // between setups, 3 to 4 cm), ran a door 1 m wide on to 2.2 m
            // and its head 50 cm up (generated 37 with realism). On other
            // walls a shallow patch may be a door seen at a grazing angle
            // (`is_opening`'s hole), so all their crossings count.
            let through: Vec<&Crossing>;
            let considered = if facade {
                through = crossings
                    .iter()
                    .copied()
                    .filter(|c| !tail(c, beams.band))
                    .collect();
                &through
            } else {
                crossings
            };
            let patches = patches(w, w.u, considered);
            let seen = (!patches.is_empty()).then(|| FaceGrid::of(input, w, GRID));
            w.openings = patches
                .into_iter()
                .filter_map(|mut p| {
                    is_opening(&mut p, w, seen.as_ref(), facade, beams.band).then_some(p)
                })
                // Between stripes no beam came, and of a slit its width
                // was not seen: nothing of its sill or head is known seen.
                .map(|p| {
                    opening(
                        p.extent,
                        w,
                        seen.as_ref().filter(|_| !p.stripes() && !p.narrow()),
                    )
                })
                .collect();
            sharpen(input, w, crossings, beams.band);
        });
}

/// Which walls are facades, seen from outside (most of their points are
/// not interior): an opening's hidden bottom there is a car or a hedge in
/// front, not the view through a window.
pub fn facades(walls: &[Wall], beams: &Beams) -> Vec<bool> {
    walls
        .iter()
        .map(|w| {
            let outside = w
                .inliers
                .iter()
                .filter(|&&i| !beams.interior[i as usize])
                .count();
            2 * outside > w.inliers.len()
        })
        .collect()
}

/// Each opening's kind: a window when its bottom is clearly above the
/// highest floor its story may have, else a door. Behind the facade, an
/// opening whose bottom is where the view ended (a door seen through a
/// window) may reach the floor, so it is a door unless the wall was seen
/// under it.
/// `facades` as [`attach`] took them.
pub fn classify(walls: &mut [Wall], facades: &[bool], h: &Horizontal) {
    for (w, &facade) in walls.iter_mut().zip(facades) {
        for o in &mut w.openings {
            o.kind = kind(o.z_min, o.z_max, [o.bottom_seen, o.head_seen], facade, h);
        }
    }
}

/// Whether patch `p` of wall `w` is an opening: its beams ended past the
/// wall's noise, or (on a wall seen through windows) it is a door-high
/// hole in the face; at least [`MIN_OPENING`] each way, or a slit
/// ([`SLIT`]); and not stripes at the wall's end (beams grazing past its
/// corner).
fn is_opening(p: &mut Patch, w: &Wall, seen: Option<&FaceGrid>, facade: bool, band: f64) -> bool {
    let e = p.extent;
    let unseen_face =
        || seen.is_some_and(|s| s.share_of_cells_seen([e[0], e[1]], [e[2], e[3]]) < HOLE);
    // Beams at a grazing angle through a door end on its far jamb, a few
    // centimetres behind the face.
    let hole = || !facade && e[3] - e[2] >= MIN_DOOR_HEIGHT - 2.0 * GRID && unseen_face();
    let from_ends = (e[0] - w.u[0]).min(w.u[1] - e[1]);
    // Beams that graze past a partition's end cross no face over them; a
    // door by its end (a slit's height or more, no taller than a door's
    // head) has its lintel seen. A facade's end may be seen past the
    // building's corner in mixed pixels, over and under.
    let door_high = (SLIT..=MAX_DOOR_HEAD).contains(&(e[3] - e[2]));
    let lintel = || {
        !facade
            && door_high
            && seen.is_some_and(|s| s.share_seen([e[0], e[1]], just_over(&e)) >= 0.5)
    };
    let at_end = from_ends <= GRID && !lintel();
    let slit = || e[3] - e[2] >= SLIT && from_ends >= MIN_OPENING && unseen_face();
    (past_the_noise(&mut p.depths, band) || hole())
        && (!p.narrow() || slit())
        && e[3] - e[2] >= MIN_OPENING
        && !(p.stripes() && at_end)
}

/// The opening over extent `e` (`[u_min, u_max, z_min, z_max]`) on wall
/// `w`, with what `seen` shows of its sill and head (None: nothing of
/// them can have been seen); a window until [`classify`] says.
fn opening(e: [f64; 4], w: &Wall, seen: Option<&FaceGrid>) -> Opening {
    let (ua, ub) = (e[0].max(w.u[0]), e[1].min(w.u[1]));
    // The wall was seen just under it (within 25 cm) over most of its
    // width: a sill or threshold, not the edge of the view.
    let seen_over = |z: [f64; 2]| seen.is_some_and(|s| s.share_seen([ua, ub], z) >= 0.5);
    let bottom_seen = seen_over([e[2] - 0.25, e[2] - 0.01]);
    // And just over it: `z_max` is its head.
    let head_seen = seen_over(just_over(&e));
    Opening {
        kind: OpeningKind::Window,
        bottom_seen,
        head_seen,
        u_start: ua - w.u[0],
        u_end: ub - w.u[0],
        start: w.line.at(ua),
        end: w.line.at(ub),
        z_min: e[2],
        z_max: e[3],
    }
}

/// The heights just over an opening of extent `e`, where its head or
/// lintel shows (within 25 cm).
fn just_over(e: &[f64; 4]) -> [f64; 2] {
    [e[3] + 0.01, e[3] + 0.25]
}

/// Seen sills and heads to half the beam spacing: a sill lies between
/// the lowest crossing (`z_min`) and the highest return of the wall just
/// under it, a head between the highest crossing and the lowest return
/// just over it (within 25 cm, away from the jambs); each goes midway,
/// or to the reveal's edge where beams ended on it.
///
/// A beam rising through a window passes its outer face lower than its
/// inner one, so the lintel's depth hides the top of the opening from
/// the highest crossing (by the depth times the beam's slope: 15 cm for
/// a 30 cm wall seen at 27°). But the beams that end on the head's
/// soffit end at the head's height, and those that end on the jambs
/// below it: the highest return in the reveal, above every crossing, is
/// the head; the lowest, below them, the sill. A seen sill is the lowest
/// clear crossing's: returns just past the band are the face's.
fn sharpen(input: &FitInput, w: &mut Wall, crossings: &[&Crossing], band: f64) {
    if w.openings.is_empty() {
        return;
    }
    let at = OpeningsAlong::of(w);
    // One crossing of the face's tail under a sill ran the opening 13 cm
    // on down (generated 12 with realism).
    let tail = |c: &Crossing| tail(c, band);
    sills_from_clear_crossings(w, &at, crossings, tail);
    let (under, over) = face_around(input, w, &at, crossings, tail);
    let (top, bottom) = reveal_edges(w, &at, crossings, tail);
    for (k, o) in w.openings.iter_mut().enumerate() {
        if o.bottom_seen && under[k].is_finite() {
            o.bottom_seen = o.z_min.min(bottom[k]) - under[k] <= BRACKET;
            o.z_min = ((o.z_min + under[k]) / 2.0).min(bottom[k]).max(under[k]);
        }
        if o.head_seen && over[k].is_finite() {
            o.head_seen = over[k] - o.z_max.max(top[k]) <= BRACKET;
            o.z_max = ((o.z_max + over[k]) / 2.0).max(top[k]).min(over[k]);
        }
    }
}

/// Within 25 cm of a sill or head, returns tell where it is.
const NEAR: f64 = 0.25;
/// A sill or head is seen where the beams and the face bracket it this
/// closely, metres: put midway, it is then within 5 cm. A wider bracket
/// (a partition's door seen at a slant, 16 cm between its last crossing
/// and the face over it) leaves it where it is put, but not seen.
const BRACKET: f64 = 0.1;

/// A wall's openings by position along it.
struct OpeningsAlong {
    /// Openings over each bin of [`OpeningsAlong::BIN`].
    bins: Vec<Vec<usize>>,
    /// Each opening's span from the wall's start, away from its jambs.
    spans: Vec<[f64; 2]>,
}

impl OpeningsAlong {
    /// Openings are looked up in bins this long along the wall, metres.
    const BIN: f64 = 0.5;

    fn of(w: &Wall) -> OpeningsAlong {
        let n = ((w.length() / Self::BIN).ceil() as usize).max(1);
        let mut bins = vec![Vec::new(); n];
        for (k, o) in w.openings.iter().enumerate() {
            for b in &mut bins[Self::bin(o.u_start, n)..=Self::bin(o.u_end, n)] {
                b.push(k);
            }
        }
        let spans = w
            .openings
            .iter()
            .map(|o| [o.u_start + GRID / 2.0, o.u_end - GRID / 2.0])
            .collect();
        OpeningsAlong { bins, spans }
    }

    /// The bin of `u` of `n`.
    fn bin(u: f64, n: usize) -> usize {
        ((u / Self::BIN).max(0.0) as usize).min(n - 1)
    }

    /// The openings at `u` from the wall's start, away from their jambs.
    fn at(&self, u: f64) -> impl Iterator<Item = usize> + '_ {
        self.bins[Self::bin(u, self.bins.len())]
            .iter()
            .copied()
            .filter(move |&k| (self.spans[k][0]..=self.spans[k][1]).contains(&u))
    }
}

/// Each seen sill raised to its opening's lowest clear crossing.
fn sills_from_clear_crossings(
    w: &mut Wall,
    at: &OpeningsAlong,
    crossings: &[&Crossing],
    tail: impl Fn(&Crossing) -> bool,
) {
    let mut lowest = vec![f64::INFINITY; w.openings.len()];
    for c in crossings.iter().filter(|c| !tail(c)) {
        for k in at.at(c.u - w.u[0]) {
            let o = &w.openings[k];
            if (o.z_min..=o.z_max).contains(&c.z) {
                lowest[k] = lowest[k].min(c.z);
            }
        }
    }
    for (o, lowest) in w.openings.iter_mut().zip(lowest) {
        if o.bottom_seen && lowest < o.z_max {
            o.z_min = o.z_min.max(lowest);
        }
    }
}

/// Per opening, the face's highest return just under it and lowest just
/// over it. The tail counts under a sill only: over a head, the returns
/// just behind the face are the soffit's outer edge.
fn face_around(
    input: &FitInput,
    w: &Wall,
    at: &OpeningsAlong,
    crossings: &[&Crossing],
    tail: impl Fn(&Crossing) -> bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut under = vec![f64::NEG_INFINITY; w.openings.len()];
    let mut over = vec![f64::INFINITY; w.openings.len()];
    let face = w.inliers.iter().map(|&i| {
        let p = input.points[i as usize];
        (w.line.u([p[0], p[1]]), p[2], false)
    });
    let tails = crossings
        .iter()
        .filter(|c| tail(c))
        .map(|c| (c.u, c.z, true));
    for (u, z, in_tail) in face.chain(tails) {
        for k in at.at(u - w.u[0]) {
            let o = &w.openings[k];
            if (o.z_min - NEAR..o.z_min).contains(&z) {
                under[k] = under[k].max(z);
            } else if !in_tail && z > o.z_max && z <= o.z_max + NEAR {
                over[k] = over[k].min(z);
            }
        }
    }
    (under, over)
}

/// Per opening, the highest return on its reveal over every crossing
/// (the soffit) and the lowest under them (the sill's top), within
/// [`NEAR`].
fn reveal_edges(
    w: &Wall,
    at: &OpeningsAlong,
    crossings: &[&Crossing],
    tail: impl Fn(&Crossing) -> bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut top = vec![f64::NEG_INFINITY; w.openings.len()];
    let mut bottom = vec![f64::INFINITY; w.openings.len()];
    for c in crossings
        .iter()
        .filter(|c| f64::from(c.depth) <= REVEAL_DEPTH)
    {
        let z = f64::from(c.end_z);
        for k in at.at(c.u - w.u[0]) {
            let o = &w.openings[k];
            if z > o.z_max && z <= o.z_max + NEAR {
                top[k] = top[k].max(z);
            } else if z < o.z_min && z >= o.z_min - NEAR && !tail(c) {
                bottom[k] = bottom[k].min(z);
            }
        }
    }
    (top, bottom)
}

/// Whether the beams through a patch of a wall, whose returns lie
/// `depths` behind it, passed through an opening: the median lies past
/// twice `band`. The wall's own returns spread behind it by noise and
/// registration error, and on a large face seen densely that tail
/// clusters into patches just past `band`; the beams through an opening
/// end well behind (on a pane set back in its reveal, blinds, the room).
fn past_the_noise(depths: &mut [f32], band: f64) -> bool {
    if depths.is_empty() {
        return false;
    }
    let mid = depths.len() / 2;
    let (_, median, _) = depths.select_nth_unstable_by(mid, f32::total_cmp);
    f64::from(*median) > 2.0 * band
}

/// One opening per hole: a window seen on a wall's outer face and again on
/// its inner face is kept once, where its bottom was seen (else on the
/// wall with more points).
pub fn one_per_hole(walls: &mut [Wall]) {
    /// Deeper than any wall: faces farther apart are different walls.
    const MAX_THICKNESS: f64 = 0.8;
    let mut drop: Vec<Vec<bool>> = walls
        .iter()
        .map(|w| vec![false; w.openings.len()])
        .collect();
    for i in 0..walls.len() {
        for j in i + 1..walls.len() {
            let (a, b) = (&walls[i], &walls[j]);
            let dot = a.line.n[0] * b.line.n[0] + a.line.n[1] * b.line.n[1];
            let mid = b.line.at((b.u[0] + b.u[1]) / 2.0);
            if dot.abs() < 5f64.to_radians().cos() || a.line.dist(mid).abs() > MAX_THICKNESS {
                continue;
            }
            for (p, oa) in a.openings.iter().enumerate() {
                for (q, ob) in b.openings.iter().enumerate() {
                    if !same_hole(a, oa, ob) {
                        continue;
                    }
                    let keep_a =
                        (oa.bottom_seen, a.inliers.len()) >= (ob.bottom_seen, b.inliers.len());
                    if keep_a {
                        drop[j][q] = true;
                    } else {
                        drop[i][p] = true;
                    }
                }
            }
        }
    }
    for (w, d) in walls.iter_mut().zip(drop) {
        let mut k = 0;
        w.openings.retain(|_| {
            k += 1;
            !d[k - 1]
        });
    }
}

/// Two openings overlap by half the smaller along `a`'s line and in height.
fn same_hole(a: &Wall, oa: &Opening, ob: &Opening) -> bool {
    let span = |o: &Opening| {
        let (s, e) = (a.line.u(o.start), a.line.u(o.end));
        [s.min(e), s.max(e)]
    };
    let (x, y) = (span(oa), span(ob));
    let along = x[1].min(y[1]) - x[0].max(y[0]);
    let up = oa.z_max.min(ob.z_max) - oa.z_min.max(ob.z_min);
    along >= 0.5 * (x[1] - x[0]).min(y[1] - y[0])
        && up >= 0.5 * (oa.z_max - oa.z_min).min(ob.z_max - ob.z_min)
}

/// A door's threshold stands at most this high over the floor.
const THRESHOLD: f64 = 0.15;
/// A door's head stands at most this high over its floor, metres: door
/// leaves are 2.0 to 2.1 m (DIN 18101, 2.01 and 2.135 m; the US 80 in),
/// tall ones 2.4 m, and an entrance with a transom light rarely more.
const MAX_DOOR_HEAD: f64 = 2.6;
/// Doors are at least this tall, metres: building codes ask about 2 m
/// (the US IRC R311.2, 6 ft 8 in; the UK's Approved Document M), less
/// the 10 cm of the openings' grid.
const MIN_DOOR_HEIGHT: f64 = 1.9;

/// What an opening from `z_min` to `z_max` is, with its bottom and head
/// `seen` (the wall just under and over it), in a facade or a wall seen
/// through others.
fn kind(z_min: f64, z_max: f64, seen: [bool; 2], facade: bool, h: &Horizontal) -> OpeningKind {
    let floor = highest_floor(z_min, z_max, h);
    match (seen, facade) {
        // Too low to walk through: a window, wherever the floor is.
        ([true, true], _) if z_max - z_min < MIN_DOOR_HEIGHT => OpeningKind::Window,
        // Its head higher over any floor it may have than a door's.
        ([_, true], _) if floor.is_some_and(|f| z_max > f + MAX_DOOR_HEAD) => OpeningKind::Window,
        ([true, _], _) => kind_of(z_min, floor, THRESHOLD),
        // Hidden by a car or a hedge: what was seen of it reaches below
        // any sill, or it is a window.
        ([false, _], true) => kind_of(z_min, floor, MIN_SILL),
        ([false, _], false) => OpeningKind::Door,
    }
}

/// The highest floor the evidence allows the story of an opening from
/// `z_min` to `z_max`, if there are stories.
fn highest_floor(z_min: f64, z_max: f64, h: &Horizontal) -> Option<f64> {
    let mid = (z_min + z_max) / 2.0;
    let story = h
        .stories
        .iter()
        .find(|s| mid <= s.ceiling_z + 0.1)
        .or(h.stories.last());
    story.map(|s| s.floor_range[1])
}

/// A window's bottom stands clear of its story's floor: above the highest
/// floor the evidence allows (`floor`), by more than `clear`.
fn kind_of(z_min: f64, floor: Option<f64>, clear: f64) -> OpeningKind {
    match floor {
        Some(f) if z_min > f + clear => OpeningKind::Window,
        Some(_) => OpeningKind::Door,
        None => OpeningKind::Window,
    }
}

/// Points assigned to a wall, to an opening's reveals, or to a ceiling or
/// floor plane.
pub fn explained(input: &FitInput, params: &Params, walls: &[Wall], h: &Horizontal) -> u64 {
    let band = 3.0 * params.noise;
    let mut hit = vec![false; input.points.len()];
    for w in walls {
        for &i in &w.inliers {
            hit[i as usize] = true;
        }
    }
    let explained = input.points.par_iter().zip(&hit).filter(|&(p, &hit)| {
        if hit || h.planes.iter().any(|z| (p[2] - z).abs() <= band) {
            return true;
        }
        // Reveals lie behind the face, away from the observers the normal
        // points to, within the opening's span.
        walls.iter().any(|w| {
            let depth = -w.line.dist([p[0], p[1]]);
            if !(-band..=REVEAL_DEPTH).contains(&depth) {
                return false;
            }
            let u = w.line.u([p[0], p[1]]) - w.u[0];
            w.openings.iter().any(|o| {
                u >= o.u_start - 0.05
                    && u <= o.u_end + 0.05
                    && p[2] >= o.z_min - 0.05
                    && p[2] <= o.z_max + 0.05
            })
        })
    });
    explained.count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn under_a_floor_known_only_roughly_an_opening_too_low_or_too_tall_for_a_door_is_a_window() {
        use crate::fit::plan::{FloorSource, PlanStory};
        // The floor lies somewhere from 3.4 to 4.5 m; the opening's bottom,
        // 4.4 m, could be a threshold, but 1.8 m is no door's height.
        let h = Horizontal {
            stories: vec![PlanStory {
                index: 0,
                ceiling_z: 6.9,
                ceiling_source: FloorSource::Seen,
                ceiling_range: None,
                floor_z: 3.95,
                floor_source: FloorSource::Inferred,
                floor_range: [3.4, 4.5],
            }],
            ..Horizontal::default()
        };
        assert_eq!(kind(4.4, 6.2, [true, true], true, &h), OpeningKind::Window);
        // Its head not seen, it may be taller: the floor decides.
        assert_eq!(kind(4.4, 6.2, [true, false], true, &h), OpeningKind::Door);
        assert_eq!(kind(4.4, 6.5, [true, true], true, &h), OpeningKind::Door);
        assert_eq!(kind(4.8, 6.2, [true, true], true, &h), OpeningKind::Window);
        // Seen through a window, its bottom where the view ended: a door,
        // unless its head stands higher over any floor than a door's.
        assert_eq!(kind(5.0, 6.9, [false, true], false, &h), OpeningKind::Door);
        assert_eq!(
            kind(5.0, 7.2, [false, true], false, &h),
            OpeningKind::Window
        );
    }

    /// A face along y = 0 from x = 0 to 4 m seen in rows 8 cm apart
    /// (z = 0.02 + 0.08 k), but where a window over x = 1 to 2 m and
    /// `hole` leaves it open; the wall with the opening given, its sill
    /// and head seen, as the crossings put them (`z`).
    fn window_in_a_face(hole: [f64; 2], z: [f64; 2], head_seen: bool) -> (FitInput, Wall) {
        let mut input = FitInput::default();
        input.setups.push([2.0, -10.0, 1.5]);
        for i in 0..40 {
            for k in 0..40 {
                let (u, h) = (0.1 * i as f64, 0.02 + 0.08 * k as f64);
                if !((1.0..=2.0).contains(&u) && (hole[0]..=hole[1]).contains(&h)) {
                    input.points.push([u, 0.0, h]);
                }
            }
        }
        input.setup_of = vec![0; input.points.len()];
        let mut w = Wall::between([0.0, 0.0], [4.0, 0.0]);
        w.inliers = (0..input.points.len() as u32).collect();
        let (a, b) = (w.line.u([1.0, 0.0]), w.line.u([2.0, 0.0]));
        w.openings = vec![Opening {
            kind: OpeningKind::Window,
            bottom_seen: true,
            head_seen,
            u_start: a.min(b) - w.u[0],
            u_end: a.max(b) - w.u[0],
            start: [1.0, 0.0],
            end: [2.0, 0.0],
            z_min: z[0],
            z_max: z[1],
        }];
        (input, w)
    }

    /// A beam through `w` at `x`, crossing it at `z`, its return `depth`
    /// behind it at height `end_z`.
    fn beam(w: &Wall, x: f64, z: f64, end_z: f64, depth: f32) -> Crossing {
        Crossing {
            wall: 0,
            u: w.line.u([x, 0.0]),
            z,
            depth,
            end_z: end_z as f32,
        }
    }

    #[test]
    fn a_seen_sill_and_head_lie_midway_between_the_last_crossing_and_the_wall() {
        // Beams through a window from 0.86 to 2.18 m (its true sill 0.84,
        // head 2.22).
        let (input, mut w) = window_in_a_face([0.84, 2.22], [0.86, 2.18], true);
        sharpen(&input, &mut w, &[], 0.03);
        let o = &w.openings[0];
        // Midway between 0.86 and the row at 0.82; 2.18 and the row at 2.26.
        assert!((o.z_min - 0.84).abs() < 1e-9, "{}", o.z_min);
        assert!((o.z_max - 2.22).abs() < 1e-9, "{}", o.z_max);
    }

    #[test]
    fn a_head_the_beams_and_the_face_bracket_loosely_is_not_seen() {
        // The highest crossing at 2.18 m, the face over it from 2.42 m:
        // 24 cm apart, so midway may be 12 cm off. The sill's bracket is
        // 4 cm.
        let (input, mut w) = window_in_a_face([0.84, 2.34], [0.86, 2.18], true);
        sharpen(&input, &mut w, &[], 0.03);
        let o = &w.openings[0];
        assert!(o.bottom_seen && !o.head_seen, "{o:?}");
    }

    #[test]
    fn a_return_just_past_the_band_under_a_sill_is_the_face_not_the_window() {
        // A window from 1.0 to 2.2 m, its beams ending 3 m behind; a face
        // return 3.5 cm behind (the band is 3 cm: a bow, a lean, noise)
        // 10 cm under the sill made the opening's lowest crossing.
        let (input, mut w) = window_in_a_face([1.0, 2.2], [0.90, 2.18], false);
        let mut crossings = vec![beam(&w, 1.5, 0.90, 0.90, 0.035)];
        crossings.extend((0..20).map(|k| {
            let z = 1.02 + 0.06 * k as f64;
            beam(&w, 1.2 + 0.03 * k as f64, z, z, 3.0)
        }));
        sharpen(&input, &mut w, &crossings.iter().collect::<Vec<_>>(), 0.03);
        // Midway between the row at 0.98 and the lowest clear crossing.
        let o = &w.openings[0];
        assert!((o.z_min - 1.0).abs() < 1e-6, "sill {}", o.z_min);
    }

    #[test]
    fn a_head_hidden_by_its_lintel_is_where_beams_ended_on_the_soffit() {
        // A window from 0.95 to 2.40 m (rows at 0.90 m under it and 2.42 m
        // over it), the beams rising: the highest one through it crossed
        // the face at 2.20 m, the lintel's depth hiding the rest, the
        // lowest at 1.10 m. Beams ended on the soffit at 2.40 m, 0.1 to
        // 0.3 m in, and on the sill's top at 0.95 m: the head and the
        // sill, where the rows would put them midway (2.31 and 1.00 m).
        let (input, mut w) = window_in_a_face([0.95, 2.4], [1.10, 2.20], true);
        let crossings = [
            beam(&w, 1.3, 2.15, 2.40, 0.3),
            beam(&w, 1.6, 2.18, 2.40, 0.1),
            // A jamb, below the head; the room beyond, over it.
            beam(&w, 1.9, 2.12, 2.25, 0.2),
            beam(&w, 1.5, 2.19, 2.80, 4.0),
            beam(&w, 1.4, 1.12, 0.95, 0.2),
        ];
        sharpen(&input, &mut w, &crossings.iter().collect::<Vec<_>>(), 0.03);
        let o = &w.openings[0];
        assert!((o.z_max - 2.40).abs() < 1e-6, "head {}", o.z_max);
        assert!((o.z_min - 0.95).abs() < 1e-6, "sill {}", o.z_min);
    }

    #[test]
    fn a_patch_of_returns_just_behind_a_wall_is_its_noise_not_an_opening() {
        let mut walls = [Wall::between([0.0, 0.0], [10.0, 0.0])];
        let u0 = walls[0].u[0];
        // Two 1 x 1 m patches of beams past the wall: at u 2 to 3 their
        // returns lie 3.5 cm behind it (just past the 3 cm band: the tail
        // of the face's own noise); at u 6 to 7, 3 m behind (the room).
        let patch = |from: f64, depth: f32| {
            (0..100).map(move |k| Crossing {
                wall: 0,
                u: u0 + from + 0.05 + 0.1 * (k % 10) as f64,
                z: 1.05 + 0.1 * (k / 10) as f64,
                depth,
                end_z: 1.05 + 0.1 * (k / 10) as f32,
            })
        };
        let beams = Beams {
            interior: Vec::new(),
            in_reveal: Vec::new(),
            crossings: patch(2.0, 0.035).chain(patch(6.0, 3.0)).collect(),
            band: 0.03,
        };
        let input = FitInput {
            points: Vec::new(),
            setup_of: Vec::new(),
            setups: Vec::new(),
        };
        let facades = facades(&walls, &beams);
        attach(&input, &mut walls, &beams, &beams.by_wall(1), &facades);
        let found: Vec<[f64; 2]> = walls[0]
            .openings
            .iter()
            .map(|o| [o.u_start, o.u_end])
            .collect();
        assert!(
            matches!(found.as_slice(), [[a, b]] if (a - 6.05).abs() < 1e-6 && (b - 6.95).abs() < 1e-6),
            "{found:?}"
        );
    }

    /// The openings of a 6 m partition along y = 0, seen every 10 cm from
    /// z 0 to 3 m but over `door` (u, 2.1 m high; over it too unless
    /// `lintel`), crossed by scanner columns at `columns` from `z[0]` to
    /// `z[1]`, their beams ending 2 m on.
    fn openings_of_columns(
        door: [f64; 2],
        columns: &[f64],
        z: [f64; 2],
        lintel: bool,
    ) -> Vec<Opening> {
        let mut input = FitInput::default();
        input.setups.push([2.0, -10.0, 1.5]);
        for i in 0..=60 {
            for k in 0..=30 {
                let (u, h) = (0.1 * i as f64, 0.1 * k as f64);
                if !((door[0]..=door[1]).contains(&u) && (h <= 2.1 || !lintel)) {
                    input.points.push([u, 0.0, h]);
                }
            }
        }
        input.setup_of = vec![0; input.points.len()];
        let mut walls = [Wall::between([0.0, 0.0], [6.0, 0.0])];
        walls[0].inliers = (0..input.points.len() as u32).collect();
        let n = ((z[1] - z[0]) / 0.08).round() as usize;
        let crossing = |column: f64, k: usize| Crossing {
            wall: 0,
            u: walls[0].line.u([column, 0.0]),
            z: z[0] + 0.08 * k as f64,
            depth: 2.0,
            end_z: (z[0] + 0.08 * k as f64) as f32,
        };
        let beams = Beams {
            interior: vec![true; input.points.len()],
            in_reveal: Vec::new(),
            crossings: columns
                .iter()
                .flat_map(|&c| (0..=n).map(move |k| (c, k)))
                .map(|(c, k)| crossing(c, k))
                .collect(),
            band: 0.03,
        };
        attach(&input, &mut walls, &beams, &beams.by_wall(1), &[false]);
        walls[0].openings.clone()
    }

    fn openings_of_one_column(door: [f64; 2], column: f64, z: [f64; 2]) -> Vec<Opening> {
        openings_of_columns(door, &[column], z, true)
    }

    #[test]
    fn stripes_at_a_partitions_end_are_a_door_where_its_lintel_was_seen() {
        // Three columns 30 cm apart through a door at the wall's end.
        let columns = [0.05, 0.35, 0.65];
        let found = openings_of_columns([0.0, 0.9], &columns, [0.2, 2.0], true);
        assert!(
            matches!(found.as_slice(), [o] if (o.u_end - o.u_start - 0.6).abs() < 1e-6),
            "{found:?}"
        );
        // Nothing seen over them: beams grazing past the wall's end.
        assert!(openings_of_columns([0.0, 0.9], &columns, [0.2, 2.0], false).is_empty());
    }

    #[test]
    fn a_door_seen_through_by_one_scanner_column_is_an_opening_with_nothing_of_it_seen() {
        let found = openings_of_one_column([3.0, 3.9], 3.45, [0.2, 2.0]);
        assert!(
            matches!(found.as_slice(), [o] if (o.start[0] - 3.45).abs() < 1e-6
                && o.u_end == o.u_start
                && !o.bottom_seen && !o.head_seen),
            "{found:?}"
        );
    }

    #[test]
    fn a_slit_is_no_opening_when_short_where_the_face_was_seen_or_at_the_walls_end() {
        // Half a metre: beams between furniture.
        assert!(openings_of_one_column([3.0, 3.9], 3.45, [1.0, 1.5]).is_empty());
        // Through the face where it was seen: not a hole in it.
        assert!(openings_of_one_column([3.0, 3.9], 1.55, [0.2, 2.0]).is_empty());
        // Within 30 cm of its end: beams past its corner.
        assert!(openings_of_one_column([0.0, 0.9], 0.15, [0.2, 2.0]).is_empty());
    }
}
