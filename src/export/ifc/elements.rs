//! The plan's elements in IFC: walls (one per physical wall and story:
//! two faces of one partition are one IfcWall), their openings with the
//! window or door in each, and rooms as spaces with their areas.

use super::Ifc;
use super::step::{Param, Ref, reals};
use crate::fit::{Opening, OpeningKind, Plan, PlanRoom, PlanWall, ThicknessSource};
use crate::rooms::bands::PARTITION;

/// Where a story's elements go.
pub struct Storey {
    pub index: usize,
    pub placement: Ref,
}

/// An opening as written: along the wall (x) and up from the storey's
/// floor, and the key its GlobalIds derive from.
struct Hole<'a> {
    key: String,
    opening: &'a Opening,
    u: [f64; 2],
    z: [f64; 2],
}

/// One physical wall on one story, in its own frame: x along the wall
/// from `origin`, y to the left of it.
pub struct PhysicalWall<'a> {
    /// The plan walls it is made of: a face, or a face and its other face.
    pub faces: Vec<&'a PlanWall>,
    origin: [f64; 2],
    dir: [f64; 2],
    /// Along x.
    span: [f64; 2],
    /// Across (y), face to back.
    body: [f64; 2],
    thickness: f64,
    measured: bool,
    /// Its openings on this story, with where they run along x.
    openings: Vec<(&'a Opening, [f64; 2])>,
}

impl PhysicalWall<'_> {
    fn along(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.origin[0]) * self.dir[0] + (p[1] - self.origin[1]) * self.dir[1]
    }

    fn ids(&self) -> String {
        let ids: Vec<String> = self.faces.iter().map(|w| w.id.to_string()).collect();
        ids.join("+")
    }
}

/// The walls of story `story`, a wall seen from both sides once.
pub fn physical_walls(plan: &Plan, story: usize) -> Vec<PhysicalWall<'_>> {
    let by_id = |id: u32| plan.walls.iter().find(|w| w.id == id);
    let other_face = |w: &PlanWall| {
        w.thickness
            .and_then(|t| t.other_face)
            .and_then(by_id)
            .filter(|o| o.thickness.and_then(|t| t.other_face) == Some(w.id))
            .filter(|o| o.stories.contains(&story))
    };
    plan.walls_of(story)
        .filter_map(|w| {
            let other = other_face(w);
            // A pair is written once, from its lower id.
            if other.is_some_and(|o| o.id < w.id) {
                return None;
            }
            physical(plan, story, w, other)
        })
        .collect()
}

fn physical<'a>(
    plan: &'a Plan,
    story: usize,
    face: &'a PlanWall,
    other: Option<&'a PlanWall>,
) -> Option<PhysicalWall<'a>> {
    let (dx, dy) = (face.end[0] - face.start[0], face.end[1] - face.start[1]);
    let length = dx.hypot(dy);
    if length < 1e-6 {
        return None;
    }
    let dir = [dx / length, dy / length];
    let (thickness, measured) = face.thickness.map_or((PARTITION, false), |t| {
        (t.value, t.source == ThicknessSource::Measured)
    });
    // The body lies behind the face, away from where it was seen.
    let left = [-dir[1], dir[0]];
    let behind = if face.normal[0] * left[0] + face.normal[1] * left[1] >= 0.0 {
        -thickness
    } else {
        thickness
    };
    let mut wall = PhysicalWall {
        faces: std::iter::once(face).chain(other).collect(),
        origin: face.start,
        dir,
        span: [0.0, length],
        body: [behind.min(0.0), behind.max(0.0)],
        thickness,
        measured,
        openings: Vec::new(),
    };
    // Along both faces, and on to the walls it meets, as the rooms took
    // it: walls joined at their corners.
    for w in &wall.faces.clone() {
        let reach = w.reach.iter().filter(|r| r.story == story);
        for p in [w.start, w.end]
            .into_iter()
            .chain(reach.flat_map(|r| [r.start, r.end]))
        {
            let u = wall.along(p);
            wall.span = [wall.span[0].min(u), wall.span[1].max(u)];
        }
    }
    for (k, w) in wall.faces.clone().into_iter().enumerate() {
        let known = wall.openings.len();
        for o in w.openings.iter().filter(|o| story_of(plan, w, o) == story) {
            let (a, b) = (wall.along(o.start), wall.along(o.end));
            let u = [a.min(b), a.max(b)];
            // The same hole seen from the other face is one opening.
            let again = k > 0
                && wall.openings[..known].iter().any(|(m, v)| {
                    v[1].min(u[1]) - v[0].max(u[0]) > 0.5 * (u[1] - u[0])
                        && m.z_max.min(o.z_max) > m.z_min.max(o.z_min)
                });
            if !again {
                wall.openings.push((o, u));
            }
        }
    }
    Some(wall)
}

/// The story of `wall`'s that holds the opening's middle height.
fn story_of(plan: &Plan, wall: &PlanWall, o: &Opening) -> usize {
    let mid = (o.z_min + o.z_max) / 2.0;
    let off = |s: usize| {
        plan.stories
            .iter()
            .find(|st| st.index == s)
            .map_or(f64::INFINITY, |st| {
                (st.floor_z - mid).max(mid - st.ceiling_z).max(0.0)
            })
    };
    wall.stories
        .iter()
        .copied()
        .min_by(|a, b| off(*a).total_cmp(&off(*b)))
        .unwrap_or(0)
}

impl Ifc<'_> {
    fn story_height(&self, story: usize) -> (f64, f64) {
        self.plan
            .stories
            .iter()
            .find(|s| s.index == story)
            .map_or((0.0, 3.0), |s| (s.floor_z, s.ceiling_z - s.floor_z))
    }

    /// The wall, extruded from floor to ceiling, with its openings voided
    /// and filled. Returns what the storey contains: the wall, windows
    /// and doors.
    pub(super) fn wall(&mut self, at: &Storey, w: &PhysicalWall) -> Vec<Ref> {
        let (floor, height) = self.story_height(at.index);
        let key = format!("wall/{}/{}", w.ids(), at.index);
        let placement = self.placement(
            Some(at.placement),
            [w.origin[0], w.origin[1], 0.0],
            Some(w.dir),
        );
        let shape = self.wall_shape(w, height);
        let source = if w.measured { "measured" } else { "assumed" };
        let guid = self.guid(&key);
        let wall = self.data.add(
            "IFCWALL",
            vec![
                guid,
                Param::Null,
                format!("Wall {}", w.ids()).into(),
                format!("thickness {:.3} m, {source}", w.thickness).into(),
                Param::Null,
                placement.into(),
                shape.into(),
                w.ids().into(),
                Param::Enum("NOTDEFINED"),
            ],
        );
        let typed = |kind: &'static str, value: Param| Param::Typed(kind, Box::new(value));
        let values = vec![
            (
                "Thickness",
                typed("IFCPOSITIVELENGTHMEASURE", w.thickness.into()),
            ),
            ("ThicknessSource", typed("IFCLABEL", source.into())),
            ("PlanWalls", typed("IFCLABEL", w.ids().into())),
        ];
        self.properties(&key, wall, "Fenestra_Wall", values);
        let mut contained = vec![wall];
        for (k, (o, u)) in w.openings.iter().enumerate() {
            let hole = Hole {
                key: format!("{key}/opening/{k}"),
                opening: o,
                u: *u,
                z: [o.z_min - floor, o.z_max - floor].map(|z| z.clamp(0.0, height)),
            };
            contained.push(self.opening(&hole, wall, placement, w));
        }
        contained
    }

    /// The wall's axis along the middle of its body, and the body.
    fn wall_shape(&mut self, w: &PhysicalWall, height: f64) -> Ref {
        let middle = (w.body[0] + w.body[1]) / 2.0;
        let ends: Vec<Ref> = w
            .span
            .map(|u| self.data.add("IFCCARTESIANPOINT", vec![reals([u, middle])]))
            .to_vec();
        let line = self.data.add("IFCPOLYLINE", vec![ends.into()]);
        let axis = self.data.add(
            "IFCSHAPEREPRESENTATION",
            vec![
                self.axis.into(),
                "Axis".into(),
                "Curve2D".into(),
                vec![line].into(),
            ],
        );
        let profile = self.rectangle(w.span, w.body);
        let body = self.extruded(profile, height);
        self.shape(vec![axis, body])
    }

    /// An opening through the wall's whole thickness, and the window or
    /// door that fills it, which it returns.
    fn opening(&mut self, hole: &Hole, wall: Ref, wall_at: Ref, w: &PhysicalWall) -> Ref {
        let (u, z) = (hole.u, hole.z);
        let placement = self.placement(Some(wall_at), [0.0, 0.0, z[0]], None);
        // A little past both faces, so the void cuts clean through.
        let across = [w.body[0] - 0.05, w.body[1] + 0.05];
        let profile = self.rectangle(u, across);
        let body = self.extruded(profile, z[1] - z[0]);
        let shape = self.shape(vec![body]);
        let bottom = if hole.opening.bottom_seen {
            "bottom seen"
        } else {
            "bottom not seen: it may reach lower"
        };
        let guid = self.guid(&hole.key);
        let opening = self.data.add(
            "IFCOPENINGELEMENT",
            vec![
                guid,
                Param::Null,
                "Opening".into(),
                bottom.into(),
                Param::Null,
                placement.into(),
                shape.into(),
                Param::Null,
                Param::Enum("OPENING"),
            ],
        );
        let voids = format!("{}/voids", hole.key);
        self.relation("IFCRELVOIDSELEMENT", &voids, wall.into(), opening.into());
        let filling = self.filling(hole, placement, w);
        let fills = format!("{}/fills", hole.key);
        self.relation("IFCRELFILLSELEMENT", &fills, opening.into(), filling.into());
        filling
    }

    /// The window or door in an opening placed at `at`: a 5 cm panel in
    /// the middle of the wall.
    fn filling(&mut self, hole: &Hole, at: Ref, w: &PhysicalWall) -> Ref {
        let (u, z) = (hole.u, hole.z);
        let middle = (w.body[0] + w.body[1]) / 2.0;
        let panel = self.rectangle(u, [middle - 0.025, middle + 0.025]);
        let body = self.extruded(panel, z[1] - z[0]);
        let shape = self.shape(vec![body]);
        let panel_at = self.placement(Some(at), [0.0; 3], None);
        let (entity, name, kind) = match hole.opening.kind {
            OpeningKind::Window => ("IFCWINDOW", "Window", "WINDOW"),
            OpeningKind::Door => ("IFCDOOR", "Door", "DOOR"),
        };
        let guid = self.guid(&format!("{}/filling", hole.key));
        self.data.add(
            entity,
            vec![
                guid,
                Param::Null,
                name.into(),
                Param::Null,
                Param::Null,
                panel_at.into(),
                shape.into(),
                Param::Null,
                (z[1] - z[0]).into(),
                (u[1] - u[0]).max(super::MIN_LENGTH).into(),
                Param::Enum(kind),
                Param::Null,
                Param::Null,
            ],
        )
    }

    /// The room as a space from floor to ceiling, with its net floor area.
    pub(super) fn space(&mut self, at: &Storey, r: &PlanRoom) -> Ref {
        let (_, height) = self.story_height(at.index);
        let key = format!("space/{}/{}", at.index, r.id);
        let mut ring: Vec<Ref> = r
            .polygon
            .iter()
            .map(|p| self.data.add("IFCCARTESIANPOINT", vec![reals(*p)]))
            .collect();
        ring.extend(ring.first().copied());
        let outline = self.data.add("IFCPOLYLINE", vec![ring.into()]);
        let profile = self.data.add(
            "IFCARBITRARYCLOSEDPROFILEDEF",
            vec![Param::Enum("AREA"), Param::Null, outline.into()],
        );
        let body = self.extruded(profile, height);
        let shape = self.shape(vec![body]);
        let placement = self.placement(Some(at.placement), [0.0; 3], None);
        let seen = r.edges.iter().filter(|e| e.seen).count();
        let guid = self.guid(&key);
        let space = self.data.add(
            "IFCSPACE",
            vec![
                guid,
                Param::Null,
                format!("Room {}", r.id).into(),
                format!(
                    "{} of {} sides seen, confidence {:.2}",
                    seen,
                    r.edges.len(),
                    r.confidence
                )
                .into(),
                Param::Null,
                placement.into(),
                shape.into(),
                Param::Null,
                Param::Enum("ELEMENT"),
                Param::Enum("SPACE"),
                Param::Null,
            ],
        );
        let area = self.data.add(
            "IFCQUANTITYAREA",
            vec![
                "NetFloorArea".into(),
                Param::Null,
                Param::Null,
                r.area.into(),
                Param::Null,
            ],
        );
        let guid = self.guid(&format!("{key}/quantities"));
        let quantities = self.data.add(
            "IFCELEMENTQUANTITY",
            vec![
                guid,
                Param::Null,
                "Qto_SpaceBaseQuantities".into(),
                Param::Null,
                Param::Null,
                vec![area].into(),
            ],
        );
        self.defines(&format!("{key}/quantities"), space, quantities);
        self.properties(
            &key,
            space,
            "Fenestra_Room",
            vec![
                (
                    "Confidence",
                    Param::Typed("IFCNORMALISEDRATIOMEASURE", Box::new(r.confidence.into())),
                ),
                (
                    "Returns",
                    Param::Typed("IFCCOUNTMEASURE", Box::new(Param::Int(r.points as i64))),
                ),
            ],
        );
        space
    }
}
