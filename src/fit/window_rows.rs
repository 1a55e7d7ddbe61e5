//! Stories told by the facade's rows of windows. A story whose windows
//! are all covered (drawn blinds, opaque glass) shows the scan nothing
//! inside, neither its ceiling nor any return through its windows, so
//! nothing of it is found from the inside: the stories below and above
//! it come out as one, too tall for a room. Its windows still show on
//! the facade, as a row of openings of their own: a story that holds two
//! rows one above the other, with solid wall between them, and is taller
//! than any room, is two stories, the ceiling between the rows.

use super::floors::{ROOM_HEIGHT, SLAB};
use super::hidden_ceilings::insert_inferred;
use super::stories::Horizontal;
use super::walls::Wall;

/// Splits each story too tall for a room at the gap between two rows of
/// the openings of `walls` that are `facades`, giving the walls on it
/// the stories their height runs reach.
pub fn split_stories(walls: &mut [Wall], facades: &[bool], h: &mut Horizontal) {
    while let Some((k, range)) = next_split(walls, facades, h) {
        insert_inferred(h, k, range);
        move_up(walls, k, range);
    }
    while let Some(range) = next_above(walls, facades, h) {
        let k = h.stories.len();
        let below = h
            .stories
            .last()
            .map_or(f64::NEG_INFINITY, |s| s.ceiling_range()[1]);
        insert_inferred(h, k, range);
        for w in walls.iter_mut() {
            if w.runs
                .iter()
                .any(|r| r[1] > below + SLAB[0] && r[0] < range[0])
            {
                w.stories.push(k);
            }
        }
    }
}

/// The walls' stories once story `k` is split under a ceiling in `range`.
fn move_up(walls: &mut [Wall], k: usize, range: [f64; 2]) {
    for w in walls.iter_mut() {
        w.stories = w
            .stories
            .iter()
            .flat_map(|&s| match s.cmp(&k) {
                std::cmp::Ordering::Less => vec![s],
                std::cmp::Ordering::Greater => vec![s + 1],
                std::cmp::Ordering::Equal => on_either_side(w, k, range),
            })
            .collect();
        w.stories.dedup();
    }
}

/// A story over the highest, when a row of facade openings stands over
/// its ceiling (a slab's thickness up at least) with room for a story:
/// its ceiling hidden over that row's heads, a slab under the next row's
/// sills or the top of the facades.
fn next_above(walls: &[Wall], facades: &[bool], h: &Horizontal) -> Option<[f64; 2]> {
    let [lowest, top] = h.stories.last()?.ceiling_range();
    let roof = on_facade(walls, facades)
        .filter_map(|w| w.runs.last().map(|r| r[1]))
        .fold(f64::NEG_INFINITY, f64::max);
    let rows = rows(on_facade(walls, facades), |z| z[0] + 1e-6 >= top + SLAB[0]);
    let first = rows.first()?;
    let over = rows.get(1).map_or(roof, |next| next[0]);
    let range = [first[1], over - SLAB[0]];
    (range[1] >= range[0] && room_for_a_story(lowest, range[1])).then_some(range)
}

/// Whether a story fits between a ceiling as low as `below` and one as
/// high as `above`: a slab and the lowest room ([`SLAB`], [`ROOM_HEIGHT`]).
/// Openings in a parapet or a gable make no story.
fn room_for_a_story(below: f64, above: f64) -> bool {
    above - below >= SLAB[0] + ROOM_HEIGHT[0]
}

/// The stories (`k`, below the ceiling in `range`, and `k + 1`, above)
/// that wall `w` of story `k` reaches.
fn on_either_side(w: &Wall, k: usize, range: [f64; 2]) -> Vec<usize> {
    let below = w.runs.iter().any(|r| r[0] < range[0]);
    let above = w.runs.iter().any(|r| r[1] > range[1]);
    match (below, above) {
        (true, false) => vec![k],
        (false, true) => vec![k + 1],
        _ => vec![k, k + 1],
    }
}

/// The first story whose ceiling is too far above the one below for one
/// story (the tallest room and the thickest slab, [`ROOM_HEIGHT`] and
/// [`SLAB`]; under the lowest, from the foot of the facades), that holds
/// two rows of facade openings with room for a slab between them and a
/// story each side, and the range of the ceiling hidden there: over the
/// lower row's heads, a slab under the upper row's sills.
fn next_split(walls: &[Wall], facades: &[bool], h: &Horizontal) -> Option<(usize, [f64; 2])> {
    let foot = on_facade(walls, facades)
        .filter_map(|w| w.runs.first().map(|r| r[0]))
        .fold(f64::INFINITY, f64::min);
    h.stories.iter().enumerate().find_map(|(k, s)| {
        let bottom = k.checked_sub(1).map_or(foot, |b| h.stories[b].ceiling_z);
        if s.ceiling_z - bottom <= ROOM_HEIGHT[1] + SLAB[1] {
            return None;
        }
        let on_story = on_facade(walls, facades).filter(|w| w.stories.contains(&k));
        let rows = rows(on_story, |z| z[0] >= bottom && z[1] <= s.ceiling_z);
        rows.windows(2).find_map(|pair| {
            let range = [pair[0][1], pair[1][0] - SLAB[0]];
            (range[1] >= range[0]
                && room_for_a_story(bottom, range[1])
                && room_for_a_story(range[0], s.ceiling_z))
            .then_some((k, range))
        })
    })
}

/// The walls that are facades (seen from outside).
fn on_facade<'w>(walls: &'w [Wall], facades: &'w [bool]) -> impl Iterator<Item = &'w Wall> {
    walls
        .iter()
        .zip(facades)
        .filter(|&(_, &f)| f)
        .map(|(w, _)| w)
}

/// The rows of the openings of `walls` whose heights `keep` takes: their
/// height spans merged where they overlap, lowest first, each `[lowest
/// sill, highest head]`.
fn rows<'w>(
    walls: impl Iterator<Item = &'w Wall>,
    keep: impl Fn(&[f64; 2]) -> bool,
) -> Vec<[f64; 2]> {
    let mut spans: Vec<[f64; 2]> = walls
        .flat_map(|w| &w.openings)
        .map(|o| [o.z_min, o.z_max])
        .filter(|z| keep(z))
        .collect();
    spans.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut rows: Vec<[f64; 2]> = Vec::new();
    for z in spans {
        match rows.last_mut() {
            Some(row) if z[0] <= row[1] => row[1] = row[1].max(z[1]),
            _ => rows.push(z),
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::line::Line;
    use crate::fit::plan::{FloorSource, Opening, PlanStory};

    fn story(index: usize, ceiling_z: f64) -> PlanStory {
        PlanStory::seen_ceiling(index, ceiling_z)
    }

    /// Only the ground story's ceiling seen, at 3 m.
    fn ground_story_only() -> Horizontal {
        Horizontal {
            stories: vec![story(0, 3.0)],
            ..Horizontal::default()
        }
    }

    /// A facade 9.8 m tall on `stories`, with a row of windows (sills
    /// 0.87 m over each floor at 0, 3.36 and 6.6 m).
    fn facade(stories: Vec<usize>) -> Wall {
        let mut w = Wall::bare(
            Line {
                n: [0.0, -1.0],
                d: 0.0,
            },
            [0.0, 12.0],
            vec![[0.0, 9.8]],
        );
        w.stories = stories;
        for floor in [0.0, 3.36, 6.6] {
            for u in [1.6, 6.2, 9.9] {
                w.openings.push(Opening::window_along_x(
                    [u, u + 1.0],
                    [floor + 0.87, floor + 2.4],
                ));
            }
        }
        w
    }

    /// A partition seen through the ground story's windows only.
    fn partition() -> Wall {
        let mut w = Wall::bare(
            Line {
                n: [1.0, 0.0],
                d: 5.0,
            },
            [0.3, 7.7],
            vec![[0.9, 3.0]],
        );
        w.stories = vec![0];
        w
    }

    #[test]
    fn a_story_too_tall_for_a_room_with_two_rows_of_windows_is_two_stories() {
        // The middle story's windows all had blinds drawn: its ceiling and
        // rooms were never seen, and the ceilings at 3.0 and 9.46 made
        // one story of 6.3 m.
        let mut h = Horizontal {
            stories: vec![story(0, 3.0), story(1, 9.46)],
            ..Horizontal::default()
        };
        let mut walls = vec![facade(vec![0, 1]), partition()];
        split_stories(&mut walls, &[true, false], &mut h);
        assert_eq!(h.stories.len(), 3);
        let hidden = &h.stories[1];
        assert_eq!(hidden.ceiling_source, FloorSource::Inferred);
        // Over the middle row's heads, a slab under the top row's sills.
        let range = hidden.ceiling_range();
        assert!(
            (range[0] - 5.76).abs() < 1e-9 && (range[1] - 7.27).abs() < 1e-9,
            "{range:?}"
        );
        assert_eq!(h.stories[2].ceiling_z, 9.46);
        assert_eq!(walls[0].stories, vec![0, 1, 2]);
        assert_eq!(walls[1].stories, vec![0]);
    }

    #[test]
    fn rows_of_windows_over_the_highest_ceiling_seen_are_stories() {
        let mut h = ground_story_only();
        let mut walls = vec![facade(vec![0]), partition()];
        split_stories(&mut walls, &[true, false], &mut h);
        let ranges: Vec<[f64; 2]> = h.stories.iter().map(|s| s.ceiling_range()).collect();
        assert_eq!(ranges.len(), 3, "{ranges:?}");
        // The top one under the top of the facade, a slab down.
        assert!((ranges[2][0] - 9.0).abs() < 1e-9 && (ranges[2][1] - 9.6).abs() < 1e-9);
        assert_eq!(walls[0].stories, vec![0, 1, 2]);
        assert_eq!(walls[1].stories, vec![0]);
    }

    #[test]
    fn stories_of_a_rooms_height_are_not_split() {
        let mut h = Horizontal {
            stories: vec![story(0, 3.0), story(1, 6.1), story(2, 9.46)],
            ..Horizontal::default()
        };
        let mut walls = vec![facade(vec![0, 1, 2])];
        split_stories(&mut walls, &[true], &mut h);
        assert_eq!(h.stories.len(), 3);
    }

    #[test]
    fn openings_in_a_parapet_make_no_story() {
        // A one-story building whose facade runs on 1.2 m over its
        // ceiling, with vents in the parapet.
        let mut h = ground_story_only();
        let mut w = facade(vec![0]);
        w.runs = vec![[0.0, 4.2]];
        w.openings.retain(|o| o.z_max < 3.0);
        w.openings
            .push(Opening::window_along_x([2.0, 2.6], [3.5, 3.9]));
        split_stories(&mut [w], &[true], &mut h);
        assert_eq!(h.stories.len(), 1);
    }

    #[test]
    fn openings_in_walls_seen_from_inside_tell_no_story() {
        let mut h = ground_story_only();
        let mut walls = vec![facade(vec![0])];
        split_stories(&mut walls, &[false], &mut h);
        assert_eq!(h.stories.len(), 1);
    }
}
