//! What fills a facade's openings is no wall. Seen through a window from
//! the street, an opaque pane, a blind or a shutter is a flat face, as
//! dense as a wall's and facing the same way as the facade, a few
//! centimetres to half a metre behind it: the fit takes it for a short
//! wall behind the facade (generated 94: two opaque panes and two
//! windows' blinds, joined, as three walls). It stays a wall through the
//! fit, so that the rooms do not count its returns as the room's (the
//! room behind a blind was not seen); the plan leaves it out.

use super::plan::{Plan, PlanWall, ThicknessSource};

/// Behind a facade's face by more than this, metres, a face is another
/// face, not the facade's own (its noise, a few centimetres).
const BEHIND: f64 = 0.03;
/// Behind it by at most this, metres: the thickest exterior wall (0.6 m,
/// as the rooms' bands take it) with a blind hung inside.
const DEPTH: f64 = 0.6;
/// An opening has a sill and a lintel: the facade runs at least this far
/// below and above what fills it, metres. A recessed stretch of the
/// facade itself (an entrance bay) runs down to the ground with it.
const FRAME: f64 = 0.25;
/// Faces within this angle of each other face the same way, radians (2°).
const SAME_WAY: f64 = 0.035;

/// `plan` without the walls that fill another's openings: the others
/// numbered again in their order (and the other faces their thickness
/// names), and a room's side along one of those inferred (no wall seen
/// there; the room's confidence without it).
pub fn leave_out(plan: &mut Plan) {
    let infill: Vec<bool> = plan
        .walls
        .iter()
        .map(|w| plan.walls.iter().any(|f| fills(w, f)))
        .collect();
    if !infill.contains(&true) {
        return;
    }
    let mut renumbered = Vec::with_capacity(infill.len());
    let mut next = 0;
    for &i in &infill {
        renumbered.push((!i).then(|| {
            next += 1;
            next - 1
        }));
    }
    let walls = std::mem::take(&mut plan.walls);
    for (w, _) in walls.iter().zip(&infill).filter(|(_, i)| **i) {
        tracing::debug!("wall {} fills a facade's openings: no wall", w.id);
    }
    plan.walls = walls
        .into_iter()
        .zip(&renumbered)
        .filter_map(|(w, id)| id.map(|id| PlanWall { id, ..w }))
        .collect();
    // A thickness measured to a face left out is no longer measured.
    for t in plan.walls.iter_mut().filter_map(|w| w.thickness.as_mut()) {
        if let Some(old) = t.other_face {
            t.other_face = renumbered.get(old as usize).copied().flatten();
            if t.other_face.is_none() {
                t.source = ThicknessSource::Assumed;
            }
        }
    }
    for room in &mut plan.rooms {
        let n = room.polygon.len();
        let side = |k: usize| {
            let (a, b) = (room.polygon[k], room.polygon[(k + 1) % n]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        };
        let perimeter: f64 = (0..n).map(side).sum();
        let mut unseen = 0.0;
        for (k, e) in room.edges.iter_mut().enumerate() {
            let Some(old) = e.wall else { continue };
            e.wall = renumbered.get(old as usize).copied().flatten();
            if e.wall.is_none() {
                unseen += if e.seen { side(k) } else { 0.0 };
                e.seen = false;
            }
        }
        if perimeter > 0.0 && unseen > 0.0 {
            let confidence = (room.confidence - unseen / perimeter).max(0.0);
            room.confidence = (confidence * 100.0).round() / 100.0;
        }
    }
}

/// Whether `w` lies in `f`'s openings: facing the same way, behind it by
/// [`BEHIND`] to [`DEPTH`] at both ends, within its span along it, and
/// with `f` running [`FRAME`] or more below and above it.
fn fills(w: &PlanWall, f: &PlanWall) -> bool {
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    if std::ptr::eq(w, f) || dot(w.normal, f.normal) < SAME_WAY.cos() {
        return false;
    }
    let from = |p: [f64; 2]| [p[0] - f.start[0], p[1] - f.start[1]];
    let span = from(f.end);
    let length = span[0].hypot(span[1]);
    if length <= 0.0 {
        return false;
    }
    let inside = [w.start, w.end].iter().all(|&p| {
        let behind = -dot(from(p), f.normal);
        let along = dot(from(p), span) / length;
        (BEHIND..=DEPTH).contains(&behind) && (0.0..=length).contains(&along)
    });
    inside && f.z_min <= w.z_min - FRAME && f.z_max >= w.z_max + FRAME
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::plan::{PlanRoom, RoomEdge, Thickness};

    /// A wall seen from the street (y < 0), `behind` the facade at y = 0,
    /// over x from `x[0]` to `x[1]`, `z` high.
    fn face(behind: f64, x: [f64; 2], z: [f64; 2]) -> PlanWall {
        PlanWall {
            start: [x[0], behind],
            end: [x[1], behind],
            z_min: z[0],
            z_max: z[1],
            normal: [0.0, -1.0],
            ..PlanWall::default()
        }
    }

    #[test]
    fn a_blind_or_a_pane_in_a_window_is_no_wall_a_recessed_bay_is() {
        let mut plan = Plan {
            walls: vec![
                // The facade, from the ground to the roof.
                face(0.0, [0.0, 20.0], [0.0, 7.0]),
                // An opaque pane in the middle of a 30 cm wall.
                face(0.13, [4.0, 5.2], [1.2, 3.3]),
                // Blinds inside two windows, joined across the pier.
                face(0.34, [8.0, 11.4], [4.5, 6.6]),
                // An entrance bay recessed 40 cm, from the ground.
                face(0.4, [14.0, 16.0], [0.0, 3.0]),
                // A wall 2 m behind the facade, seen through a window.
                face(2.0, [4.0, 6.0], [1.0, 3.0]),
            ],
            rooms: vec![PlanRoom {
                polygon: vec![[8.0, 0.34], [11.4, 0.34], [11.4, 5.0], [8.0, 5.0]],
                edges: [Some(2), None, Some(4), None]
                    .map(|wall| RoomEdge { wall, seen: true })
                    .to_vec(),
                confidence: 0.5,
                ..PlanRoom::default()
            }],
            ..Plan::default()
        };
        for (k, w) in plan.walls.iter_mut().enumerate() {
            w.id = k as u32;
        }
        // The facade's thickness measured to the wall behind it; the
        // bay's to the blinds.
        let to = |other: u32| Thickness {
            value: 0.3,
            source: ThicknessSource::Measured,
            other_face: Some(other),
        };
        plan.walls[0].thickness = Some(to(4));
        plan.walls[3].thickness = Some(to(2));
        leave_out(&mut plan);
        let faces: Vec<_> = plan
            .walls
            .iter()
            .map(|w| w.thickness.map(|t| (t.other_face, t.source)))
            .collect();
        assert_eq!(
            faces,
            [
                Some((Some(2), ThicknessSource::Measured)),
                Some((None, ThicknessSource::Assumed)),
                None
            ]
        );
        let kept: Vec<(u32, f64)> = plan.walls.iter().map(|w| (w.id, w.start[1])).collect();
        assert_eq!(kept, [(0, 0.0), (1, 0.4), (2, 2.0)]);
        // The room's side along the blinds is inferred; its back wall is
        // wall 2 now.
        let edges: Vec<(Option<u32>, bool)> = plan.rooms[0]
            .edges
            .iter()
            .map(|e| (e.wall, e.seen))
            .collect();
        assert_eq!(
            edges,
            [(None, false), (None, true), (Some(2), true), (None, true)]
        );
        assert_eq!(plan.rooms[0].confidence, 0.29);
    }
}
