//! Rooms against the truth (protocol/score.md, "Rooms"): a plan room
//! matches a truth room of the same story at IoU 0.5 or more (one to
//! one, best first). Recall counts the truth rooms the scan saw (at least
//! `MIN_RETURNS` returns inside); precision counts every plan room.

use geo::{Area, BooleanOps};
use serde::Serialize;

use crate::fit::Plan;
use crate::rooms::MIN_RETURNS;
use crate::rooms::shape::polygon;
use crate::simulate::Truth;

pub const MIN_IOU: f64 = 0.5;

#[derive(Debug, Clone, Default, Serialize)]
pub struct RoomScore {
    /// Truth rooms the scan saw.
    pub truth_seen: usize,
    pub detected: usize,
    pub matched: usize,
    /// Of the rooms seen.
    pub recall: f64,
    pub precision: f64,
    /// Of matched rooms: |plan − truth| / truth area.
    pub median_area_error: Option<f64>,
    pub median_iou: Option<f64>,
}

fn iou(a: &geo::Polygon, b: &geo::Polygon) -> f64 {
    let inter = a.intersection(b).unsigned_area();
    let union = a.unsigned_area() + b.unsigned_area() - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// `plan_story(k)`: the plan story matched to truth story `k`, if any.
pub fn score(plan: &Plan, truth: &Truth, plan_story: impl Fn(usize) -> Option<usize>) -> RoomScore {
    let truth_polys: Vec<geo::Polygon> = truth
        .rooms
        .iter()
        .map(|r| polygon(&r.room.polygon))
        .collect();
    let plan_polys: Vec<geo::Polygon> = plan.rooms.iter().map(|r| polygon(&r.polygon)).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (t, tr) in truth.rooms.iter().enumerate() {
        let Some(k) = plan_story(tr.room.story) else {
            continue;
        };
        for (p, _) in plan.rooms.iter().enumerate().filter(|(_, r)| r.story == k) {
            let v = iou(&truth_polys[t], &plan_polys[p]);
            if v >= MIN_IOU {
                pairs.push((v, t, p));
            }
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut t_used, mut p_used) = (
        vec![false; truth.rooms.len()],
        vec![false; plan.rooms.len()],
    );
    let (mut errors, mut ious) = (Vec::new(), Vec::new());
    let mut matched_seen = 0;
    for (v, t, p) in pairs {
        if t_used[t] || p_used[p] {
            continue;
        }
        (t_used[t], p_used[p]) = (true, true);
        let area = truth.rooms[t].room.area;
        errors.push((plan.rooms[p].area - area).abs() / area);
        ious.push(v);
        if truth.rooms[t].returns >= MIN_RETURNS {
            matched_seen += 1;
        }
    }
    let seen = truth
        .rooms
        .iter()
        .filter(|r| r.returns >= MIN_RETURNS)
        .count();
    let matched = p_used.iter().filter(|u| **u).count();
    RoomScore {
        truth_seen: seen,
        detected: plan.rooms.len(),
        matched,
        recall: if seen == 0 {
            1.0
        } else {
            matched_seen as f64 / seen as f64
        },
        precision: if plan.rooms.is_empty() {
            1.0
        } else {
            matched as f64 / plan.rooms.len() as f64
        },
        median_area_error: super::percentile(&mut errors, 0.5),
        median_iou: super::percentile(&mut ious, 0.5),
    }
}
