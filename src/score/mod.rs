//! Scores a plan against a simulator's ground truth (metric in
//! protocol/score.md): stories, wall recall and precision, offsets and
//! angles of matched walls, coverage of visible wall length, raster IoU.

pub mod fixture;
pub mod rooms;
pub mod thickness;

use serde::Serialize;

use crate::building::{FaceKind, OpeningClass, TruthFace, TruthOpening};
use crate::fit::{FloorSource, Opening, OpeningKind, Plan, PlanWall};
use crate::simulate::{Truth, TruthOpeningSeen, TruthWall};

/// Truth walls with fewer returns are not counted against recall.
pub const MIN_RETURNS: u64 = 200;
pub const MAX_ANGLE_DEG: f64 = 3.0;
pub const MAX_OFFSET: f64 = 0.15;
pub const MIN_OVERLAP: f64 = 0.5;
pub const PIXEL: f64 = 0.05;
/// Truth openings with fewer beams through them are not counted.
pub const MIN_BEAMS: u64 = 20;

#[derive(Debug, Clone, Serialize)]
pub struct StoryScore {
    /// Truth story index.
    pub story: usize,
    /// The plan's story matched to it, if any.
    pub plan_story: Option<usize>,
    pub ceiling_error: Option<f64>,
    pub truth_walls: usize,
    pub detected_walls: usize,
    pub recall: f64,
    pub precision: f64,
    pub median_offset_cm: Option<f64>,
    pub p90_offset_cm: Option<f64>,
    pub median_angle_deg: Option<f64>,
    pub p90_angle_deg: Option<f64>,
    pub coverage: f64,
    pub iou: f64,
    /// Detected walls per recalled face: 1 when every physical wall face
    /// comes out as one wall.
    pub fragmentation: Option<f64>,
    /// Counted faces no plan wall matches: `[x0, y0, x1, y1]` and returns.
    pub missed: Vec<([f64; 4], u64)>,
    /// Plan walls that match no face of the truth, by id.
    pub extra: Vec<u32>,
}

/// A story's floor against the truth.
#[derive(Debug, Clone, Serialize)]
pub struct FloorScore {
    pub story: usize,
    pub truth_z: f64,
    pub plan_z: Option<f64>,
    pub source: Option<FloorSource>,
    pub range: Option<[f64; 2]>,
    /// Plan minus truth, metres.
    pub error: Option<f64>,
    /// The truth lies in the plan's range.
    pub in_range: bool,
}

/// Windows and doors against the truth.
#[derive(Debug, Clone, Default, Serialize)]
pub struct OpeningScore {
    /// Truth openings a beam could pass, with at least `MIN_BEAMS` beams.
    pub truth: usize,
    pub recalled: usize,
    /// Plan openings in walls that match a facade or its inner face.
    pub facade_detected: usize,
    pub facade_precise: usize,
    pub recall: f64,
    pub facade_precision: f64,
    /// Matched truth windows, and those the plan calls `window`.
    pub windows_matched: usize,
    pub windows_as_window: usize,
    pub doors_matched: usize,
    pub doors_as_door: usize,
    /// Of matched windows: |sill| and |head| errors, cm.
    pub median_sill_cm: Option<f64>,
    pub max_sill_cm: Option<f64>,
    pub median_head_cm: Option<f64>,
    pub max_head_cm: Option<f64>,
    /// The same maxima over the sills (heads) the plan says it saw
    /// (`bottom_seen`, `head_seen`); the others are where the view ended.
    pub max_seen_sill_cm: Option<f64>,
    pub max_seen_head_cm: Option<f64>,
    /// The counted truth openings no plan opening matches, with the
    /// beams through them.
    pub missed: Vec<(TruthOpening, u64)>,
    /// The plan openings counted in `facade_detected` that match no
    /// truth opening, with the plan wall each is in.
    pub facade_extra: Vec<(u32, Opening)>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Score {
    pub truth_stories: usize,
    pub plan_stories: usize,
    pub stories: Vec<StoryScore>,
    pub overall: StoryScore,
    pub explained: f64,
    pub floors: Vec<FloorScore>,
    pub openings: OpeningScore,
    pub rooms: rooms::RoomScore,
    pub thickness: thickness::ThicknessScore,
}

fn len(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Distance of `p` to the infinite line of the truth face, and the
/// position of `p` along it.
fn project(t: &TruthFace, p: [f64; 2]) -> (f64, f64) {
    let l = len(t.start, t.end);
    let d = [(t.end[0] - t.start[0]) / l, (t.end[1] - t.start[1]) / l];
    let r = [p[0] - t.start[0], p[1] - t.start[1]];
    ((r[0] * d[1] - r[1] * d[0]).abs(), r[0] * d[0] + r[1] * d[1])
}

/// Offset (m), angle error (deg) and overlap along the face (m).
type Match = (f64, f64, [f64; 2]);

/// How the detected wall matches the truth face, if it does.
fn matches(t: &TruthFace, w: &PlanWall) -> Option<Match> {
    let at = (t.end[1] - t.start[1]).atan2(t.end[0] - t.start[0]);
    let aw = (w.end[1] - w.start[1]).atan2(w.end[0] - w.start[0]);
    let mut diff = (at - aw).rem_euclid(std::f64::consts::PI);
    diff = diff.min(std::f64::consts::PI - diff);
    let angle = diff.to_degrees();
    let (d0, u0) = project(t, w.start);
    let (d1, u1) = project(t, w.end);
    let offset = (d0 + d1) / 2.0;
    let lt = len(t.start, t.end);
    let (a, b) = (u0.min(u1), u0.max(u1));
    let overlap = [a.max(0.0), b.min(lt)];
    let shorter = lt.min(b - a);
    (angle < MAX_ANGLE_DEG
        && offset < MAX_OFFSET
        && overlap[1] - overlap[0] >= MIN_OVERLAP * shorter)
        .then_some((offset, angle, overlap))
}

fn percentile(values: &mut [f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    Some(values[k])
}

/// Pixels within one pixel of any segment.
fn raster(segments: &[([f64; 2], [f64; 2])]) -> std::collections::HashSet<(i64, i64)> {
    let mut out = std::collections::HashSet::new();
    for (a, b) in segments {
        let steps = (len(*a, *b) / (PIXEL / 2.0)).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            out.insert(((x / PIXEL).floor() as i64, (y / PIXEL).floor() as i64));
        }
    }
    out
}

/// The faces of a story the plan's walls recall, and how.
#[derive(Default)]
struct Recalled {
    faces: usize,
    /// Plan walls seen from a recalled face's side, over its length.
    pieces: usize,
    offsets_cm: Vec<f64>,
    angles_deg: Vec<f64>,
    /// Faces no wall recalls: their ends, and their returns.
    missed: Vec<([f64; 4], u64)>,
}

impl Recalled {
    fn of(counted: &[&&TruthWall], walls: &[&PlanWall]) -> Recalled {
        let mut r = Recalled::default();
        for t in counted {
            let matched: Vec<(&&PlanWall, Match)> = walls
                .iter()
                .filter_map(|w| matches(&t.face, w).map(|m| (w, m)))
                .collect();
            let best = matched
                .iter()
                .map(|m| m.1)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((o, a, _)) = best else {
                let (a, b) = (t.face.start, t.face.end);
                r.missed.push(([a[0], a[1], b[0], b[1]], t.returns));
                continue;
            };
            r.faces += 1;
            // Pieces of this face: walls seen from its side (the other face
            // of a thin wall is within the offset too, and is another face).
            let facing = |w: &PlanWall| {
                w.normal[0] * t.face.normal[0] + w.normal[1] * t.face.normal[1] > 0.0
            };
            r.pieces += matched.iter().filter(|m| facing(m.0)).count().max(1);
            r.offsets_cm.push(o * 100.0);
            r.angles_deg.push(a);
        }
        r
    }
}

/// `part` over `whole`, and 1 of nothing.
fn share(part: f64, whole: f64) -> f64 {
    if whole > 0.0 { part / whole } else { 1.0 }
}

/// The union of the walls' overlaps with each seen face, over the seen
/// faces' length.
fn coverage(truth: &[&TruthWall], walls: &[&PlanWall]) -> f64 {
    let (mut covered, mut visible) = (0.0, 0.0);
    for t in truth.iter().filter(|t| t.seen) {
        let mut spans: Vec<[f64; 2]> = walls
            .iter()
            .filter_map(|w| matches(&t.face, w).map(|m| m.2))
            .collect();
        spans.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut end = f64::NEG_INFINITY;
        for s in spans {
            let start = s[0].max(end);
            if s[1] > start {
                covered += s[1] - start;
            }
            end = end.max(s[1]);
        }
        visible += len(t.face.start, t.face.end);
    }
    share(covered, visible)
}

/// The intersection over union of the faces' and the walls' rasters.
fn raster_iou(counted: &[&&TruthWall], walls: &[&PlanWall]) -> f64 {
    let a = raster(
        &counted
            .iter()
            .map(|t| (t.face.start, t.face.end))
            .collect::<Vec<_>>(),
    );
    let b = raster(&walls.iter().map(|w| (w.start, w.end)).collect::<Vec<_>>());
    let union = a.union(&b).count();
    share(a.intersection(&b).count() as f64, union as f64)
}

fn score_walls(
    story: usize,
    plan_story: Option<usize>,
    ceiling_error: Option<f64>,
    truth: &[&TruthWall],
    walls: &[&PlanWall],
) -> StoryScore {
    let counted: Vec<&&TruthWall> = truth.iter().filter(|t| t.returns >= MIN_RETURNS).collect();
    let mut r = Recalled::of(&counted, walls);
    let extra: Vec<u32> = walls
        .iter()
        .filter(|w| !truth.iter().any(|t| matches(&t.face, w).is_some()))
        .map(|w| w.id)
        .collect();
    let precise = walls.len() - extra.len();
    StoryScore {
        story,
        plan_story,
        ceiling_error,
        truth_walls: counted.len(),
        detected_walls: walls.len(),
        recall: share(r.faces as f64, counted.len() as f64),
        precision: share(precise as f64, walls.len() as f64),
        median_offset_cm: percentile(&mut r.offsets_cm.clone(), 0.5),
        p90_offset_cm: percentile(&mut r.offsets_cm, 0.9),
        median_angle_deg: percentile(&mut r.angles_deg.clone(), 0.5),
        p90_angle_deg: percentile(&mut r.angles_deg, 0.9),
        coverage: coverage(truth, walls),
        iou: raster_iou(&counted, walls),
        fragmentation: (r.faces > 0).then(|| r.pieces as f64 / r.faces as f64),
        missed: r.missed,
        extra,
    }
}

pub fn score(plan: &Plan, truth: &Truth) -> Score {
    let (stories, all_truth, all_walls) = story_scores(plan, truth);
    let overall = pooled(&stories, &all_truth, &all_walls);
    let plan_story = |k| {
        stories
            .iter()
            .find(|s| s.story == k)
            .and_then(|s| s.plan_story)
    };
    Score {
        thickness: thickness::score(plan, truth, plan_story),
        truth_stories: truth.stories.len(),
        plan_stories: plan.stories.len(),
        rooms: rooms::score(plan, truth, plan_story),
        floors: floor_scores(plan, truth, &stories),
        stories,
        overall,
        explained: plan.points.explained as f64 / plan.points.total.max(1) as f64,
        openings: score_openings(plan, truth),
    }
}

/// Each truth story's walls scored against the plan story with the
/// nearest ceiling (within a metre), and every face and wall so scored.
fn story_scores<'a>(
    plan: &'a Plan,
    truth: &'a Truth,
) -> (Vec<StoryScore>, Vec<&'a TruthWall>, Vec<&'a PlanWall>) {
    let mut stories = Vec::new();
    let mut all_truth: Vec<&TruthWall> = Vec::new();
    let mut all_walls: Vec<&PlanWall> = Vec::new();
    for ts in &truth.stories {
        let matched = plan
            .stories
            .iter()
            .map(|s| (s.index, s.ceiling_z - ts.ceiling_z))
            .filter(|(_, e)| e.abs() < 1.0)
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let truth_walls: Vec<&TruthWall> = truth
            .walls
            .iter()
            .filter(|w| w.face.story == ts.index)
            .collect();
        let walls: Vec<&PlanWall> = match matched {
            Some((k, _)) => plan.walls_of(k).collect(),
            None => Vec::new(),
        };
        all_truth.extend(&truth_walls);
        all_walls.extend(&walls);
        stories.push(score_walls(
            ts.index,
            matched.map(|m| m.0),
            matched.map(|m| m.1),
            &truth_walls,
            &walls,
        ));
    }
    (stories, all_truth, all_walls)
}

/// The walls' score over every story: matched as one (a wall spanning
/// two stories counts in both), but recall, precision and pieces pooled
/// from the stories', where a face is recalled by a wall of its own story
/// only and a wall over three stories is one wall, not three pieces.
fn pooled(stories: &[StoryScore], all_truth: &[&TruthWall], all_walls: &[&PlanWall]) -> StoryScore {
    let mut overall = score_walls(usize::MAX, None, None, all_truth, all_walls);
    let (pieces, recalled) = stories.iter().fold((0.0, 0.0), |(p, r), s| {
        let rec = s.recall * s.truth_walls as f64;
        (p + s.fragmentation.unwrap_or(0.0) * rec, r + rec)
    });
    overall.fragmentation = (recalled > 0.0).then(|| pieces / recalled);
    let (counted, detected) = stories.iter().fold((0.0, 0.0), |(c, d), s| {
        (c + s.truth_walls as f64, d + s.detected_walls as f64)
    });
    let precise: f64 = stories
        .iter()
        .map(|s| s.precision * s.detected_walls as f64)
        .sum();
    overall.recall = share(recalled, counted);
    overall.precision = share(precise, detected);
    overall.truth_walls = counted as usize;
    overall.detected_walls = detected as usize;
    overall.ceiling_error = stories
        .iter()
        .filter_map(|s| s.ceiling_error.map(f64::abs))
        .reduce(f64::max);
    overall
}

/// Each truth story's floor against its plan story's.
fn floor_scores(plan: &Plan, truth: &Truth, stories: &[StoryScore]) -> Vec<FloorScore> {
    truth
        .stories
        .iter()
        .zip(stories)
        .map(|(ts, ss)| {
            let ps = ss
                .plan_story
                .and_then(|k| plan.stories.iter().find(|s| s.index == k));
            FloorScore {
                story: ts.index,
                truth_z: ts.floor_z,
                plan_z: ps.map(|s| s.floor_z),
                source: ps.map(|s| s.floor_source),
                range: ps.map(|s| s.floor_range),
                error: ps.map(|s| s.floor_z - ts.floor_z),
                in_range: ps.is_some_and(|s| {
                    ts.floor_z >= s.floor_range[0] - 1e-9 && ts.floor_z <= s.floor_range[1] + 1e-9
                }),
            }
        })
        .collect()
}

/// Plan openings narrower than this, metres, have no direction to test.
const MIN_DIRECTED: f64 = 0.01;

/// A plan opening is a truth opening when it lies in the truth's wall
/// (within its thickness and 20 cm, at most 5° off) and the two overlap by
/// half the shorter along the wall and in height.
fn opening_matches(t: &TruthOpening, o: &Opening) -> bool {
    let dir = [t.end[0] - t.start[0], t.end[1] - t.start[1]];
    let lt = dir[0].hypot(dir[1]);
    let d = [dir[0] / lt, dir[1] / lt];
    let along = |p: [f64; 2]| (p[0] - t.start[0]) * d[0] + (p[1] - t.start[1]) * d[1];
    let depth = |p: [f64; 2]| (p[0] - t.start[0]) * t.inward[0] + (p[1] - t.start[1]) * t.inward[1];
    let od = [o.end[0] - o.start[0], o.end[1] - o.start[1]];
    let lo = od[0].hypot(od[1]);
    // An opening seen through by one scanner column has no width, and so
    // no direction of its own: its depth and place along the wall tell.
    if lo >= MIN_DIRECTED && (od[0] * d[0] + od[1] * d[1]).abs() / lo < 5f64.to_radians().cos() {
        return false;
    }
    let mid = [(o.start[0] + o.end[0]) / 2.0, (o.start[1] + o.end[1]) / 2.0];
    if !(-0.2..=t.thickness + 0.2).contains(&depth(mid)) {
        return false;
    }
    let (a, b) = (
        along(o.start).min(along(o.end)),
        along(o.start).max(along(o.end)),
    );
    let u_overlap = b.min(lt) - a.max(0.0);
    let z_overlap = o.z_max.min(t.z_max) - o.z_min.max(t.z_min);
    u_overlap >= 0.5 * lt.min(b - a)
        && z_overlap >= 0.5 * (t.z_max - t.z_min).min(o.z_max - o.z_min)
}

fn score_openings(plan: &Plan, truth: &Truth) -> OpeningScore {
    let counted: Vec<&TruthOpeningSeen> = truth
        .openings
        .iter()
        .filter(|o| o.opening.transmits && o.beams >= MIN_BEAMS)
        .collect();
    let mut s = OpeningScore {
        truth: counted.len(),
        ..OpeningScore::default()
    };
    let mut e = recall_openings(plan, &counted, &mut s);
    facade_openings(plan, truth, &mut s);
    s.recall = share(s.recalled as f64, s.truth as f64);
    s.facade_precision = share(s.facade_precise as f64, s.facade_detected as f64);
    s.median_sill_cm = percentile(&mut e.sills.clone(), 0.5);
    s.max_sill_cm = percentile(&mut e.sills, 1.0);
    s.median_head_cm = percentile(&mut e.heads.clone(), 0.5);
    s.max_head_cm = percentile(&mut e.heads, 1.0);
    s.max_seen_sill_cm = percentile(&mut e.seen_sills, 1.0);
    s.max_seen_head_cm = percentile(&mut e.seen_heads, 1.0);
    s
}

/// How far off the matched openings' sills and heads are, cm: all of
/// them, and those the plan says it saw.
#[derive(Default)]
struct HeightErrors {
    sills: Vec<f64>,
    heads: Vec<f64>,
    seen_sills: Vec<f64>,
    seen_heads: Vec<f64>,
}

/// Each counted truth opening matched or missed, and its kind told; the
/// height errors of the matched.
fn recall_openings(
    plan: &Plan,
    counted: &[&TruthOpeningSeen],
    s: &mut OpeningScore,
) -> HeightErrors {
    let all: Vec<&Opening> = plan.walls.iter().flat_map(|w| &w.openings).collect();
    let mut e = HeightErrors::default();
    for seen in counted {
        let t = &seen.opening;
        let Some(o) = all.iter().find(|o| opening_matches(t, o)) else {
            s.missed.push((t.clone(), seen.beams));
            continue;
        };
        s.recalled += 1;
        match t.kind {
            OpeningClass::Window => {
                s.windows_matched += 1;
                s.windows_as_window += usize::from(o.kind == OpeningKind::Window);
                let sill = (o.z_min - t.z_min).abs() * 100.0;
                e.sills.push(sill);
                if o.bottom_seen {
                    e.seen_sills.push(sill);
                }
            }
            OpeningClass::Door => {
                s.doors_matched += 1;
                s.doors_as_door += usize::from(o.kind == OpeningKind::Door);
            }
        }
        let head = (o.z_max - t.z_max).abs() * 100.0;
        e.heads.push(head);
        if o.head_seen {
            e.seen_heads.push(head);
        }
    }
    e
}

/// The openings of the plan walls on facades (or their inner faces):
/// each a truth opening, or an extra.
fn facade_openings(plan: &Plan, truth: &Truth, s: &mut OpeningScore) {
    let facade_faces: Vec<&TruthFace> = truth
        .walls
        .iter()
        .filter(|w| matches!(w.face.kind, FaceKind::Facade | FaceKind::ExteriorInner))
        .map(|w| &w.face)
        .collect();
    for w in plan
        .walls
        .iter()
        .filter(|w| facade_faces.iter().any(|f| matches(f, w).is_some()))
    {
        s.facade_detected += w.openings.len();
        for o in &w.openings {
            if truth
                .openings
                .iter()
                .any(|t| opening_matches(&t.opening, o))
            {
                s.facade_precise += 1;
            } else {
                s.facade_extra.push((w.id, o.clone()));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::plan::OpeningKind;

    #[test]
    fn an_opening_seen_through_by_one_column_matches_the_window_it_lies_in() {
        // A window along y = 0 from x 1 to 2, its wall 0.3 m thick.
        let t = TruthOpening {
            story: 0,
            kind: OpeningClass::Window,
            exterior: true,
            start: [1.0, 0.0],
            end: [2.0, 0.0],
            z_min: 0.9,
            z_max: 2.2,
            thickness: 0.3,
            inward: [0.0, 1.0],
            transmits: true,
        };
        let column = |x: f64, y: f64| Opening {
            kind: OpeningKind::Window,
            bottom_seen: false,
            head_seen: false,
            u_start: 0.0,
            u_end: 0.0,
            start: [x, y],
            end: [x, y + 1e-15],
            z_min: 1.0,
            z_max: 2.1,
        };
        // On the wall's inner face, within the window: no direction to
        // test, so its place decides.
        assert!(opening_matches(&t, &column(1.9, 0.3)));
        assert!(!opening_matches(&t, &column(2.2, 0.3)));
        assert!(!opening_matches(&t, &column(1.9, 0.8)));
    }
}
