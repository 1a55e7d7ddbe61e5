//! A plan as IFC4 for BIM tools: the project, site and building, a storey
//! per story at its floor, walls extruded from floor to ceiling with
//! their thickness, openings with the window or door filling each, and a
//! space per room with its area as a quantity. The project frame is the
//! scan's (metres, no georeference). Measured and inferred stay apart:
//! each wall says in a property set whether its thickness was measured or
//! assumed, each storey whether its floor was seen.

mod elements;
mod step;

use step::{Data, Header, Param, Ref, reals};

use crate::fit::{FloorSource, Plan};

/// IFC's lengths of solids and their profiles are positive: none is
/// written shorter than this, metres (a door seen through by one scanner
/// column has no width crossed, protocol/plan.md).
const MIN_LENGTH: f64 = 1e-3;

/// The file for `plan`, named `name` in its header.
pub fn render(plan: &Plan, name: &str) -> String {
    let mut ifc = Ifc::new(plan);
    let site = ifc.spatial_root();
    let storeys: Vec<(usize, Ref, Ref)> = plan
        .stories
        .iter()
        .map(|s| {
            let (storey, placement) = ifc.storey(site.placement, s);
            (s.index, storey, placement)
        })
        .collect();
    ifc.aggregate(
        "building",
        site.building,
        storeys.iter().map(|s| s.1).collect(),
    );
    for (story, storey, placement) in storeys {
        let at = elements::Storey {
            index: story,
            placement,
        };
        let mut contained = Vec::new();
        for wall in elements::physical_walls(plan, story) {
            contained.extend(ifc.wall(&at, &wall));
        }
        ifc.contain(story, storey, contained);
        let spaces = plan.rooms_of(story).map(|r| ifc.space(&at, r)).collect();
        ifc.aggregate(&format!("storey/{story}"), storey, spaces);
    }
    let time_stamp = chrono::Utc::now().format("%Y-%m-%dT%H:%M:%S").to_string();
    let system = format!("fenestra {}", env!("CARGO_PKG_VERSION"));
    ifc.data.finish(&Header {
        description: "ViewDefinition [ReferenceView]",
        name,
        time_stamp: &time_stamp,
        originating_system: &system,
        schema: "IFC4",
    })
}

/// The 3D model's representation context and its body and axis views.
struct Contexts {
    model: Ref,
    body: Ref,
    axis: Ref,
}

impl Contexts {
    fn add(data: &mut Data, identity: Ref) -> Contexts {
        let model = data.add(
            "IFCGEOMETRICREPRESENTATIONCONTEXT",
            vec![
                Param::Null,
                "Model".into(),
                Param::Int(3),
                1e-5.into(),
                identity.into(),
                Param::Null,
            ],
        );
        let mut sub = |id: &str, view: &'static str| {
            data.add(
                "IFCGEOMETRICREPRESENTATIONSUBCONTEXT",
                vec![
                    id.into(),
                    "Model".into(),
                    Param::Derived,
                    Param::Derived,
                    Param::Derived,
                    Param::Derived,
                    model.into(),
                    Param::Null,
                    Param::Enum(view),
                    Param::Null,
                ],
            )
        };
        let body = sub("Body", "MODEL_VIEW");
        let axis = sub("Axis", "GRAPH_VIEW");
        Contexts { model, body, axis }
    }
}

/// The SI units of the file: metres, square and cubic metres, radians.
fn add_units(data: &mut Data) -> Ref {
    let units: Vec<Ref> = [
        ("LENGTHUNIT", "METRE"),
        ("AREAUNIT", "SQUARE_METRE"),
        ("VOLUMEUNIT", "CUBIC_METRE"),
        ("PLANEANGLEUNIT", "RADIAN"),
    ]
    .into_iter()
    .map(|(kind, name)| {
        data.add(
            "IFCSIUNIT",
            vec![
                Param::Derived,
                Param::Enum(kind),
                Param::Null,
                Param::Enum(name),
            ],
        )
    })
    .collect();
    data.add("IFCUNITASSIGNMENT", vec![units.into()])
}

/// The site's and building's instances.
struct SpatialRoot {
    building: Ref,
    placement: Ref,
}

/// The file as it is written, with the instances every element shares.
struct Ifc<'a> {
    plan: &'a Plan,
    data: Data,
    /// Mixed into every GlobalId, so two buildings' files differ while one
    /// plan's elements keep theirs as the scan goes on.
    seed: u128,
    up: Ref,
    identity: Ref,
    body: Ref,
    axis: Ref,
    project: Ref,
}

impl<'a> Ifc<'a> {
    fn new(plan: &'a Plan) -> Ifc<'a> {
        let mut data = Data::default();
        let seed = plan.setups.iter().fold(guid_hash(b"fenestra", 0), |h, s| {
            guid_hash(format!("{:.2?}", s.position).as_bytes(), h)
        });
        let origin = data.add("IFCCARTESIANPOINT", vec![reals([0.0, 0.0, 0.0])]);
        let up = data.add("IFCDIRECTION", vec![reals([0.0, 0.0, 1.0])]);
        let identity = data.add(
            "IFCAXIS2PLACEMENT3D",
            vec![origin.into(), Param::Null, Param::Null],
        );
        let contexts = Contexts::add(&mut data, identity);
        let units = add_units(&mut data);
        let mut ifc = Ifc {
            plan,
            data,
            seed,
            up,
            identity,
            body: contexts.body,
            axis: contexts.axis,
            project: identity,
        };
        ifc.project = ifc.add_project(contexts.model, units);
        ifc
    }

    /// The IfcProject, in the model's context and units.
    fn add_project(&mut self, context: Ref, units: Ref) -> Ref {
        let guid = self.guid("project");
        let description = format!(
            "Floor plan from an exterior laser scan ({} method); project frame of the scan, metres, no georeference",
            self.plan.method
        );
        self.data.add(
            "IFCPROJECT",
            vec![
                guid,
                Param::Null,
                "Fenestra plan".into(),
                description.into(),
                Param::Null,
                Param::Null,
                Param::Null,
                vec![context].into(),
                units.into(),
            ],
        )
    }

    /// An IfcGloballyUniqueId for the element named `key`.
    fn guid(&self, key: &str) -> Param {
        Param::Str(compress_guid(guid_hash(key.as_bytes(), self.seed)))
    }

    /// A placement `at` (with x along `x`, if given) relative to `to`.
    fn placement(&mut self, to: Option<Ref>, at: [f64; 3], x: Option<[f64; 2]>) -> Ref {
        let local = if at == [0.0; 3] && x.is_none() {
            self.identity
        } else {
            let point = self.data.add("IFCCARTESIANPOINT", vec![reals(at)]);
            let (axis, x) = match x {
                Some([dx, dy]) => {
                    let x = self.data.add("IFCDIRECTION", vec![reals([dx, dy, 0.0])]);
                    (self.up.into(), x.into())
                }
                None => (Param::Null, Param::Null),
            };
            self.data
                .add("IFCAXIS2PLACEMENT3D", vec![point.into(), axis, x])
        };
        self.data.add(
            "IFCLOCALPLACEMENT",
            vec![to.map_or(Param::Null, Param::Ref), local.into()],
        )
    }

    /// The site and the building in it, aggregated under the project.
    fn spatial_root(&mut self) -> SpatialRoot {
        let site_at = self.placement(None, [0.0; 3], None);
        let site = self.spatial(
            "IFCSITE",
            "site",
            "Site",
            Param::Null,
            site_at,
            vec![Param::Null; 5],
        );
        let placement = self.placement(Some(site_at), [0.0; 3], None);
        let building = self.spatial(
            "IFCBUILDING",
            "building",
            "Building",
            Param::Null,
            placement,
            vec![Param::Null; 3],
        );
        self.aggregate("project", self.project, vec![site]);
        self.aggregate("site", site, vec![building]);
        SpatialRoot {
            building,
            placement,
        }
    }

    /// A spatial element (site, building, storey): its attributes up to
    /// its CompositionType, then the entity's own, `tail`.
    fn spatial(
        &mut self,
        entity: &str,
        key: &str,
        name: &str,
        description: Param,
        placement: Ref,
        tail: Vec<Param>,
    ) -> Ref {
        let guid = self.guid(key);
        let mut params = vec![guid, Param::Null, name.into(), description, Param::Null];
        params.extend([
            placement.into(),
            Param::Null,
            Param::Null,
            Param::Enum("ELEMENT"),
        ]);
        params.extend(tail);
        self.data.add(entity, params)
    }

    /// Story `s`'s storey at its floor, which says how the floor is known.
    fn storey(&mut self, building: Ref, s: &crate::fit::PlanStory) -> (Ref, Ref) {
        let placement = self.placement(Some(building), [0.0, 0.0, s.floor_z], None);
        let floor = match s.floor_source {
            FloorSource::Seen => format!("floor {:.3} m, seen", s.floor_z),
            FloorSource::Inferred => format!(
                "floor {:.3} m, inferred: between {:.3} and {:.3} m",
                s.floor_z, s.floor_range[0], s.floor_range[1]
            ),
        };
        let description = format!("{floor}; ceiling {:.3} m", s.ceiling_z);
        let key = format!("storey/{}", s.index);
        let name = format!("Story {}", s.index);
        let storey = self.spatial(
            "IFCBUILDINGSTOREY",
            &key,
            &name,
            description.into(),
            placement,
            vec![s.floor_z.into()],
        );
        (storey, placement)
    }

    /// A relationship `entity` (GlobalId, no owner, name or description)
    /// from `relating` to `related`, in the order the entity wants them.
    fn relation(&mut self, entity: &str, key: &str, first: Param, second: Param) {
        let guid = self.guid(key);
        self.data.add(
            entity,
            vec![guid, Param::Null, Param::Null, Param::Null, first, second],
        );
    }

    /// `parts` make up `whole` (IfcRelAggregates).
    fn aggregate(&mut self, key: &str, whole: Ref, parts: Vec<Ref>) {
        if !parts.is_empty() {
            let key = format!("aggregates/{key}");
            self.relation("IFCRELAGGREGATES", &key, whole.into(), parts.into());
        }
    }

    /// `elements` stand in storey `storey` of story `story`.
    fn contain(&mut self, story: usize, storey: Ref, elements: Vec<Ref>) {
        if !elements.is_empty() {
            let key = format!("contains/{story}");
            let entity = "IFCRELCONTAINEDINSPATIALSTRUCTURE";
            self.relation(entity, &key, elements.into(), storey.into());
        }
    }

    /// A body: `profile` extruded up by `height` from its placement.
    fn extruded(&mut self, profile: Ref, height: f64) -> Ref {
        let context = self.body;
        let kind = "Body";
        let solid = self.data.add(
            "IFCEXTRUDEDAREASOLID",
            vec![
                profile.into(),
                self.identity.into(),
                self.up.into(),
                height.max(MIN_LENGTH).into(),
            ],
        );
        self.data.add(
            "IFCSHAPEREPRESENTATION",
            vec![
                context.into(),
                kind.into(),
                "SweptSolid".into(),
                vec![solid].into(),
            ],
        )
    }

    /// A rectangle `[u0, u1]` along x by `[v0, v1]` across, as a profile.
    fn rectangle(&mut self, u: [f64; 2], v: [f64; 2]) -> Ref {
        let centre = self.data.add(
            "IFCCARTESIANPOINT",
            vec![reals([(u[0] + u[1]) / 2.0, (v[0] + v[1]) / 2.0])],
        );
        let at = self
            .data
            .add("IFCAXIS2PLACEMENT2D", vec![centre.into(), Param::Null]);
        self.data.add(
            "IFCRECTANGLEPROFILEDEF",
            vec![
                Param::Enum("AREA"),
                Param::Null,
                at.into(),
                (u[1] - u[0]).abs().max(MIN_LENGTH).into(),
                (v[1] - v[0]).abs().max(MIN_LENGTH).into(),
            ],
        )
    }

    /// The product shape of `representations`.
    fn shape(&mut self, representations: Vec<Ref>) -> Ref {
        self.data.add(
            "IFCPRODUCTDEFINITIONSHAPE",
            vec![Param::Null, Param::Null, representations.into()],
        )
    }

    /// A property set of named single values for `of`.
    fn properties(&mut self, key: &str, of: Ref, name: &str, values: Vec<(&str, Param)>) {
        let props: Vec<Ref> = values
            .into_iter()
            .map(|(n, v)| {
                self.data.add(
                    "IFCPROPERTYSINGLEVALUE",
                    vec![n.into(), Param::Null, v, Param::Null],
                )
            })
            .collect();
        let guid = self.guid(&format!("pset/{key}"));
        let set = self.data.add(
            "IFCPROPERTYSET",
            vec![guid, Param::Null, name.into(), Param::Null, props.into()],
        );
        self.defines(key, of, set);
    }

    /// `definition` (a property set or quantities) describes `of`.
    fn defines(&mut self, key: &str, of: Ref, definition: Ref) {
        let key = format!("defines/{key}");
        let entity = "IFCRELDEFINESBYPROPERTIES";
        self.relation(entity, &key, vec![of].into(), definition.into());
    }
}

/// FNV-1a, 128 bits, of `bytes` after `seed`, its bits mixed through
/// (FNV's last bytes reach the high bits only slowly): stable across
/// builds and platforms, as GlobalIds must be.
fn guid_hash(bytes: &[u8], seed: u128) -> u128 {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013B;
    let start = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d ^ seed;
    let h = bytes
        .iter()
        .fold(start, |h, b| (h ^ u128::from(*b)).wrapping_mul(PRIME));
    // SplitMix64's finaliser on each half, the low one fed into the high.
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let lo = mix(h as u64);
    let hi = mix((h >> 64) as u64 ^ lo);
    (u128::from(hi) << 64) | u128::from(lo)
}

/// IFC's 22-character form of a 128-bit id: 2 bits, then 21 times 6, in
/// IFC's own base-64 alphabet.
fn compress_guid(id: u128) -> String {
    const ALPHABET: &[u8; 64] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";
    (0..22)
        .map(|k| {
            let shift = 6 * (21 - k);
            let digit = (id >> shift) & if k == 0 { 0x3 } else { 0x3f };
            ALPHABET[digit as usize] as char
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globally_unique_ids_are_22_characters_of_ifc_base64() {
        assert_eq!(compress_guid(0), "0000000000000000000000");
        assert_eq!(compress_guid(u128::MAX), "3$$$$$$$$$$$$$$$$$$$$$");
        // 0x...0041 = 1 * 64 + 1.
        assert_eq!(compress_guid(65), "0000000000000000000011");
        assert_ne!(guid_hash(b"wall/1", 0), guid_hash(b"wall/2", 0));
        assert_ne!(guid_hash(b"wall/1", 0), guid_hash(b"wall/1", 1));
    }

    /// Every `#n` the file refers to is an instance written before it,
    /// and every GlobalId is its own.
    fn well_formed(file: &str) {
        let mut defined = std::collections::HashSet::new();
        let mut guids = std::collections::HashSet::new();
        for line in file.lines().filter(|l| l.starts_with('#')) {
            let (id, body) = line.split_once('=').unwrap();
            for r in body.split('#').skip(1) {
                let n: String = r.chars().take_while(char::is_ascii_digit).collect();
                assert!(
                    defined.contains(&format!("#{n}")),
                    "{line}: #{n} not yet written"
                );
            }
            // A rooted entity's first parameter: `IFCWALL('22 characters',`.
            let first = body.split_once("('").map(|(_, rest)| rest);
            if let Some(guid) = first
                .and_then(|r| r.get(..22))
                .filter(|_| first.is_some_and(|r| r.get(22..24) == Some("',")))
            {
                assert!(guids.insert(guid.to_string()), "{guid} twice");
            }
            defined.insert(id.to_string());
        }
    }

    #[test]
    fn a_plan_with_nothing_yet_is_a_project_site_and_building() {
        let mut plan = crate::suggest::one_story_plan(Vec::new(), Vec::new());
        plan.stories.clear();
        let file = render(&plan, "empty.ifc");
        well_formed(&file);
        for entity in ["=IFCPROJECT(", "=IFCSITE(", "=IFCBUILDING("] {
            assert_eq!(file.matches(entity).count(), 1, "{entity}");
        }
        assert!(!file.contains("IFCBUILDINGSTOREY"));
    }

    #[test]
    fn a_story_with_a_wall_an_opening_and_a_room_is_a_storey_holding_them() {
        use crate::fit::{Opening, PlanRoom, PlanWall, RoomEdge};
        let wall = PlanWall {
            openings: vec![Opening::window_along_x([1.0, 2.0], [0.9, 2.1])],
            ..PlanWall::plain(7, [0.0, 0.0], [5.0, 0.0], [0.0, -1.0])
        };
        let mut plan = crate::suggest::one_story_plan(vec![wall], Vec::new());
        plan.rooms.push(PlanRoom {
            id: 0,
            story: 0,
            polygon: vec![[0.0, 0.3], [5.0, 0.3], [5.0, 4.0], [0.0, 4.0]],
            area: 18.5,
            edges: vec![
                RoomEdge {
                    wall: Some(7),
                    seen: false
                };
                4
            ],
            confidence: 0.0,
            points: 500,
        });
        let file = render(&plan, "one.ifc");
        well_formed(&file);
        for (entity, n) in [
            ("=IFCBUILDINGSTOREY(", 1),
            ("=IFCWALL(", 1),
            ("=IFCOPENINGELEMENT(", 1),
            ("=IFCWINDOW(", 1),
            ("=IFCRELVOIDSELEMENT(", 1),
            ("=IFCRELFILLSELEMENT(", 1),
            ("=IFCSPACE(", 1),
        ] {
            assert_eq!(file.matches(entity).count(), n, "{entity}");
        }
        // No thickness in the plan: the partition default, said to be assumed.
        assert!(file.contains("'thickness 0.150 m, assumed'"));
        assert!(file.contains("IFCQUANTITYAREA('NetFloorArea',$,$,18.5,$)"));
    }

    #[test]
    fn a_door_seen_through_by_one_scanner_column_is_written_with_a_positive_width() {
        use crate::fit::{OpeningKind, PlanWall};
        let mut slit = crate::fit::Opening::window_along_x([1.5, 1.5], [0.0, 2.0]);
        slit.kind = OpeningKind::Door;
        let wall = PlanWall {
            openings: vec![slit],
            ..PlanWall::plain(0, [0.0, 0.0], [5.0, 0.0], [0.0, -1.0])
        };
        let plan = crate::suggest::one_story_plan(vec![wall], Vec::new());
        let file = render(&plan, "slit.ifc");
        well_formed(&file);
        let door = file.lines().find(|l| l.contains("=IFCDOOR(")).unwrap();
        // OverallHeight, then OverallWidth: an IfcPositiveLengthMeasure.
        assert!(door.contains(",2.0,0.001,"), "{door}");
    }
}
