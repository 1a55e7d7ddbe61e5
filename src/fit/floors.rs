//! Floors, told honestly. From a tripod in the street the floor is almost
//! never in view, and the lowest horizontal thing inside is a desk top or
//! a sill, so a floor is *seen* only when an upward-facing plane passes
//! every test below; otherwise it is *inferred* as the interval the
//! evidence allows. The priors and their sources are in protocol/plan.md.
//!
//! Evidence for story k with ceiling `c_k`:
//! - room height: `c_k - floor` in [`ROOM_HEIGHT`];
//! - the story below: `floor - c_(k-1)` in [`SLAB`];
//! - the ground in front of the facade, or the facade's foot when no
//!   ground was seen (lowest story): `floor - ground` in [`PLINTH`];
//! - the story above (lowest story): rooms as tall as the story above's,
//!   whose floor lies a [`SLAB`] over this ceiling;
//! - what was seen inside: nothing stands below the floor, so the floor is
//!   at most the lowest interior return of the story (wall feet, sills,
//!   furniture and floor patches alike);
//! - the sills seen in its walls (the least reliable, taken last and only
//!   for an inferred floor): the upper median sill stands [`MIN_SILL`] to
//!   [`MAX_SILL`] over the floor.

use super::plan::{FloorSource, PlanStory};

/// Floor to ceiling of a room, metres: codes ask for 2.3 to 2.5 m in
/// habitable rooms; offices, shops and older buildings reach 4 m.
pub const ROOM_HEIGHT: [f64; 2] = [2.3, 4.0];
/// A ceiling to the next floor: slab, screed and any suspended-ceiling void.
pub const SLAB: [f64; 2] = [0.2, 0.8];
/// The lowest floor above the ground in front of the facade.
pub const PLINTH: [f64; 2] = [-0.1, 1.0];
/// How much lower or taller a ground floor's rooms are than the story
/// above's, metres: stories repeat, but ground floors are often taller
/// (shops and entrance halls, 3.5 to 4 m under offices of 2.7 to 3 m) or
/// a little lower (a raised ground floor).
pub const STORY_REPEAT: [f64; 2] = [-0.3, 1.0];
/// Window sills stand this high over their floor, metres (French windows
/// aside, which are doors to a plan): guarding rules ask 0.6 m at least
/// (the US IRC R312.2.1, 24 in) and most codes 0.8 to 0.9 m (the UK's
/// Approved Document K, 800 mm; German state building codes, 0.8 m to
/// 0.9 m); a sill over 1.2 m blocks a seated person's view out (eye
/// height about 1.2 m), which habitable rooms are given: higher sills are
/// kitchens', baths' and stairs' windows, the few.
pub const MIN_SILL: f64 = 0.6;
pub const MAX_SILL: f64 = 1.2;
/// A seen floor is an upward plane of at least this area, m².
pub const MIN_FLOOR_AREA: f64 = 1.0;

/// An upward-facing horizontal plane inside the building.
#[derive(Debug, Clone, Copy)]
pub struct Level {
    pub z: f64,
    /// Plan area its points cover, m².
    pub area: f64,
}

/// What the scan says about the floors, per story (lowest first).
#[derive(Debug, Clone, Default)]
pub struct Evidence {
    /// Ceilings, lowest first.
    pub ceilings: Vec<f64>,
    /// Where each ceiling is, when it was inferred, not seen.
    pub ceiling_ranges: Vec<Option<[f64; 2]>>,
    /// Upward planes inside each story, lowest first.
    pub levels: Vec<Vec<Level>>,
    /// The lowest interior return of each story (robust), if any.
    pub lowest: Vec<Option<f64>>,
    /// The bottoms of the openings of each story whose wall was seen
    /// under them: sills, and the odd raised threshold.
    pub sills: Vec<Vec<f64>>,
    /// The ground in front of the building: its plane, or the facade's foot.
    pub ground: Option<f64>,
    /// The ground's plane, when seen.
    pub ground_plane: Option<f64>,
    /// Height tolerance of a plane: 3 sigma of the scan's noise.
    pub band: f64,
}

fn intersect(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0].max(b[0]), a[1].min(b[1])]
}

fn is_empty(r: [f64; 2]) -> bool {
    r[0] > r[1]
}

impl Evidence {
    /// Where story `k`'s ceiling is: `[c, c]` when it was seen.
    fn ceiling(&self, k: usize) -> [f64; 2] {
        self.ceiling_ranges
            .get(k)
            .copied()
            .flatten()
            .unwrap_or([self.ceilings[k]; 2])
    }
}

/// Priors on story `k`'s floor, most reliable first.
fn priors(ev: &Evidence, k: usize) -> Vec<[f64; 2]> {
    let c = ev.ceiling(k);
    let mut out = vec![[c[0] - ROOM_HEIGHT[1], c[1] - ROOM_HEIGHT[0]]];
    if k > 0 {
        let below = ev.ceiling(k - 1);
        out.push([below[0] + SLAB[0], below[1] + SLAB[1]]);
    } else {
        if let Some(g) = ev.ground {
            out.push([g + PLINTH[0], g + PLINTH[1]]);
        }
        if k + 1 < ev.ceilings.len() {
            // The room above is (above - c) less a slab tall, and this one
            // as tall within `STORY_REPEAT`.
            let above = ev.ceiling(k + 1);
            out.push([
                2.0 * c[0] - above[1] + SLAB[0] - STORY_REPEAT[1],
                2.0 * c[1] - above[0] + SLAB[1] - STORY_REPEAT[0],
            ]);
        }
    }
    out
}

/// Where the sills of story `k` put its floor: the upper median sill (a
/// raised threshold among them is lower than any sill) stands
/// [`MIN_SILL`] to [`MAX_SILL`] over it.
fn sill_prior(ev: &Evidence, k: usize) -> Option<[f64; 2]> {
    let mut sills = ev.sills.get(k)?.clone();
    sills.sort_by(f64::total_cmp);
    let m = *sills.get(sills.len() / 2)?;
    Some([m - MAX_SILL, m - MIN_SILL])
}

/// `r` narrowed by each prior that agrees with it and with the priors
/// before it; a prior that contradicts them is left out.
fn narrowed(r: [f64; 2], priors: impl IntoIterator<Item = [f64; 2]>) -> [f64; 2] {
    priors.into_iter().fold(r, |r, p| {
        let next = intersect(r, p);
        if is_empty(next) { r } else { next }
    })
}

/// What cannot be otherwise: above the ceiling below, below what was seen
/// inside and a minimum room height under the ceiling.
fn hard(ev: &Evidence, k: usize) -> [f64; 2] {
    let lo = if k > 0 {
        ev.ceiling(k - 1)[0] + ev.band
    } else {
        f64::NEG_INFINITY
    };
    let mut hi = ev.ceiling(k)[1] - ROOM_HEIGHT[0].min(2.0);
    if let Some(z) = ev.lowest[k] {
        hi = hi.min(z + ev.band);
    }
    [lo, hi]
}

/// The floor of every story, and each inferred ceiling under the floor
/// above it.
pub fn assign(ev: &Evidence) -> Vec<PlanStory> {
    let mut stories: Vec<PlanStory> = (0..ev.ceilings.len()).map(|k| story(ev, k)).collect();
    ceilings_under_floors(&mut stories);
    stories
}

/// An inferred ceiling lies a slab ([`SLAB`], its thinnest) or more
/// under the floor above: the floor's range, told by that story's sills
/// and returns, bounds the ceiling's, which the empty band between two
/// stories' returns leaves wide (a ceiling no beam reached, under the
/// floor of a story whose windows showed only its upper part). Its
/// middle is then `ceiling_z` again.
fn ceilings_under_floors(stories: &mut [PlanStory]) {
    for k in 1..stories.len() {
        let floor_above = stories[k].floor_range[1];
        let below = &mut stories[k - 1];
        if let Some([lo, hi]) = below.ceiling_range {
            let hi = hi.min(floor_above - SLAB[0]).max(lo);
            below.ceiling_range = Some([lo, hi]);
            below.ceiling_z = (lo + hi) / 2.0;
        }
    }
}

/// Story `k`'s floor: seen, or inferred from the evidence and priors.
fn story(ev: &Evidence, k: usize) -> PlanStory {
    let c = ev.ceilings[k];
    let ceiling_range = ev.ceiling_ranges.get(k).copied().flatten();
    let ceiling_source = match ceiling_range {
        Some(_) => FloorSource::Inferred,
        None => FloorSource::Seen,
    };
    let allowed = narrowed(hard(ev, k), priors(ev, k));
    // Seen: the lowest upward plane that the priors allow and below
    // which nothing was seen (a desk top has the floor, or wall feet,
    // under it; a sill has the wall under it).
    let widened = [allowed[0] - ev.band, allowed[1] + ev.band];
    let seen = ev.levels[k]
        .iter()
        .find(|l| l.area >= MIN_FLOOR_AREA && l.z >= widened[0] && l.z <= widened[1]);
    if let Some(l) = seen {
        return PlanStory {
            index: k,
            ceiling_z: c,
            ceiling_source,
            ceiling_range,
            floor_z: l.z,
            floor_source: FloorSource::Seen,
            floor_range: [l.z - ev.band, l.z + ev.band],
        };
    }
    let mut range = narrowed(allowed, sill_prior(ev, k));
    // Without a lower bound, the tallest room the priors allow.
    if !range[0].is_finite() {
        let c = ev.ceiling(k);
        range[0] = range[1].min(c[1] - ROOM_HEIGHT[0]) - (ROOM_HEIGHT[1] - ROOM_HEIGHT[0]);
    }
    if is_empty(range) {
        range = [range[1], range[1]];
    }
    PlanStory {
        index: k,
        ceiling_z: c,
        ceiling_source,
        ceiling_range,
        floor_z: (range[0] + range[1]) / 2.0,
        floor_source: FloorSource::Inferred,
        floor_range: range,
    }
}

impl Evidence {
    /// Ceilings and nothing else seen.
    fn of_ceilings(ceilings: &[f64], band: f64) -> Evidence {
        Evidence {
            ceilings: ceilings.to_vec(),
            ceiling_ranges: vec![None; ceilings.len()],
            levels: vec![Vec::new(); ceilings.len()],
            lowest: vec![None; ceilings.len()],
            sills: vec![Vec::new(); ceilings.len()],
            ground: None,
            ground_plane: None,
            band,
        }
    }
}

/// Floors for a plan that has only ceilings (the paper's method): the
/// priors alone.
pub fn inferred_from_ceilings(ceilings: &[f64]) -> Vec<PlanStory> {
    assign(&Evidence::of_ceilings(ceilings, 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evidence(ceilings: &[f64]) -> Evidence {
        Evidence::of_ceilings(ceilings, 0.03)
    }

    #[test]
    fn an_upper_floor_is_inferred_from_the_ceiling_below_within_the_slab_range() {
        let mut ev = evidence(&[3.0, 6.6]);
        ev.lowest[1] = Some(4.5);
        let s = &assign(&ev)[1];
        assert_eq!(s.floor_source, FloorSource::Inferred);
        assert_eq!(s.floor_range, [3.2, 3.8]);
        assert!((s.floor_z - 3.5).abs() < 1e-9);
    }

    #[test]
    fn an_inferred_ceiling_lies_a_slab_under_the_floor_above() {
        // Generated 107: the ground story's ceiling (2.82 m) no beam
        // reached; the empty band between the stories' returns leaves it
        // 2.75 to 4.01 m. The floor above (3.25 m) is told by its sills.
        let mut ev = evidence(&[3.38, 6.54]);
        ev.ceiling_ranges[0] = Some([2.75, 4.01]);
        ev.sills[1] = vec![4.15, 4.16, 4.15];
        let stories = assign(&ev);
        let (below, above) = (&stories[0], &stories[1]);
        assert!(above.floor_range[0] <= 3.25 && 3.25 <= above.floor_range[1]);
        let [lo, hi] = below.ceiling_range.expect("still inferred");
        assert_eq!(lo, 2.75);
        assert!((hi - (above.floor_range[1] - SLAB[0])).abs() < 1e-9, "{hi}");
        assert!(lo <= 2.82 && 2.82 <= hi);
        assert!((below.ceiling_z - (lo + hi) / 2.0).abs() < 1e-9);
        assert!(below.ceiling_z < above.floor_z);
    }

    #[test]
    fn a_ground_story_taller_than_the_one_above_keeps_its_floor_in_range() {
        // A raised ground floor at 0.52 m, 3.48 m to its ceiling, under
        // stories 2.78 and 3.17 m tall.
        let mut ev = evidence(&[3.993, 7.193, 10.743]);
        ev.ground = Some(0.0);
        let s = &assign(&ev)[0];
        assert_eq!(s.floor_source, FloorSource::Inferred);
        let [lo, hi] = s.floor_range;
        assert!(lo <= 0.517 && 0.517 <= hi, "{:?}", s.floor_range);
        // Not lower than a room 1 m taller than the one above allows.
        assert!(lo >= 3.993 - (7.193 - 3.993 - SLAB[0]) - 1.0 - 1e-9);
    }

    #[test]
    fn a_desk_top_with_a_wall_foot_below_it_is_not_the_floor() {
        let mut ev = evidence(&[3.3]);
        ev.ground = Some(0.0);
        ev.levels[0] = vec![Level { z: 1.05, area: 3.0 }];
        ev.lowest[0] = Some(0.45);
        let s = &assign(&ev)[0];
        assert_eq!(s.floor_source, FloorSource::Inferred);
        assert!(s.floor_range[1] <= 0.48 + 1e-9, "{:?}", s.floor_range);
        assert!(s.floor_range[0] >= -0.1 - 1e-9);
    }

    #[test]
    fn the_lowest_plane_the_priors_allow_is_a_seen_floor() {
        let mut ev = evidence(&[3.3]);
        ev.ground = Some(0.0);
        ev.levels[0] = vec![Level { z: 0.3, area: 4.0 }, Level { z: 1.05, area: 3.0 }];
        ev.lowest[0] = Some(0.29);
        let s = &assign(&ev)[0];
        assert_eq!(s.floor_source, FloorSource::Seen);
        assert!((s.floor_z - 0.3).abs() < 1e-9);
    }

    #[test]
    fn the_sills_seen_put_an_inferred_floor_under_them() {
        // A raised ground floor at 0.7 m under a 4 m ceiling, seen from the
        // street: only the ground (0) and the facade's sills at 1.6 m.
        let mut ev = evidence(&[4.0]);
        ev.ground = Some(0.0);
        let without = assign(&ev)[0].floor_range;
        assert!(without[1] - without[0] > 0.9, "{without:?}");
        ev.sills[0] = vec![1.6, 1.61, 1.59, 1.6];
        let s = &assign(&ev)[0];
        assert_eq!(s.floor_source, FloorSource::Inferred);
        assert!((s.floor_range[0] - (1.6 - MAX_SILL)).abs() < 1e-9);
        assert!((s.floor_range[1] - (1.6 - MIN_SILL)).abs() < 1e-9);
        assert!(s.floor_range[0] <= 0.7 && 0.7 <= s.floor_range[1]);
    }

    #[test]
    fn a_raised_threshold_among_the_sills_does_not_lower_the_floor() {
        // The entrance door's threshold is the floor (0.7 m); the two
        // windows' sills stand 0.9 m over it.
        let mut ev = evidence(&[4.0]);
        ev.ground = Some(0.0);
        ev.sills[0] = vec![0.7, 1.6, 1.6];
        let r = assign(&ev)[0].floor_range;
        assert!(r[0] <= 0.7 && 0.7 <= r[1], "{r:?}");
    }

    #[test]
    fn sills_do_not_hide_a_seen_floor() {
        // Sills at 0.4 m, low for a window: the floor plane at 0 is seen
        // all the same (sills are only a prior).
        let mut ev = evidence(&[3.0]);
        ev.ground = Some(0.0);
        ev.levels[0] = vec![Level { z: 0.0, area: 5.0 }];
        ev.lowest[0] = Some(0.0);
        ev.sills[0] = vec![0.4, 0.4];
        let s = &assign(&ev)[0];
        assert_eq!(s.floor_source, FloorSource::Seen);
    }

    #[test]
    fn without_any_evidence_the_room_height_prior_bounds_the_floor() {
        let s = &inferred_from_ceilings(&[3.0])[0];
        assert_eq!(s.floor_source, FloorSource::Inferred);
        assert!((s.floor_range[0] - (3.0 - ROOM_HEIGHT[1])).abs() < 1e-9);
        assert!((s.floor_range[1] - (3.0 - ROOM_HEIGHT[0])).abs() < 1e-9);
    }
}
