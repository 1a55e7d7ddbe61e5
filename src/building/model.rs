//! The building file (TOML, specified in protocol/building.md): stories,
//! footprint, openings, interior walls, clutter and scanner setups, as
//! deserialised and validated.

use serde::{Deserialize, Serialize};

fn default_exterior_thickness() -> f64 {
    0.3
}
fn default_roof_thickness() -> f64 {
    0.3
}
fn default_interior_thickness() -> f64 {
    0.12
}
fn default_door_head() -> f64 {
    2.1
}
fn default_noise() -> f64 {
    0.003
}
fn default_outliers() -> f64 {
    0.0005
}
fn default_max_range() -> f64 {
    120.0
}
fn default_min_range() -> f64 {
    0.5
}
fn default_step() -> f64 {
    0.1
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    pub name: String,
    /// Outer faces of the exterior walls, counter-clockwise, metres.
    pub footprint: Vec<[f64; 2]>,
    #[serde(default = "default_exterior_thickness")]
    pub exterior_thickness: f64,
    #[serde(default = "default_roof_thickness")]
    pub roof_thickness: f64,
    /// Lowest first.
    pub stories: Vec<Story>,
    #[serde(default)]
    pub windows: Vec<Window>,
    #[serde(default)]
    pub doors: Vec<Door>,
    #[serde(default)]
    pub interior_walls: Vec<InteriorWall>,
    #[serde(default)]
    pub furniture: Vec<Furniture>,
    pub ground: Option<Ground>,
    #[serde(default)]
    pub trees: Vec<Tree>,
    #[serde(default)]
    pub bushes: Vec<Bush>,
    #[serde(default)]
    pub cars: Vec<Car>,
    pub setups: Vec<ScannerSetup>,
    /// Scanner realism (protocol/building.md); none: a clean scan.
    pub realism: Option<super::Realism>,
    /// Target point counts of the named variants (`--variant small`).
    #[serde(default)]
    pub variants: std::collections::BTreeMap<String, usize>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Story {
    pub floor: f64,
    pub ceiling: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WindowKind {
    /// Clear glass: the beam passes.
    Glass,
    /// Glass with blinds drawn just inside.
    Blinds,
    /// An opaque pane (frosted, mirrored, boarded).
    Opaque,
}

/// Repeats an opening along its wall: `count` copies `spacing` apart.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Repeat {
    pub count: usize,
    pub spacing: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Footprint edge: from vertex `wall` to vertex `wall + 1`.
    pub wall: usize,
    /// Stories the window is on (each gets a copy).
    pub stories: Vec<usize>,
    /// Along the outer face from the edge's first vertex.
    pub from: f64,
    pub to: f64,
    /// Above the story's floor.
    pub sill: f64,
    pub head: f64,
    pub kind: WindowKind,
    pub repeat: Option<Repeat>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Door {
    pub wall: usize,
    pub story: usize,
    pub from: f64,
    pub to: f64,
    #[serde(default = "default_door_head")]
    pub head: f64,
    /// A glass door transmits like a window; otherwise the opening is open.
    #[serde(default)]
    pub glass: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gap {
    /// Along the wall from `start`.
    pub from: f64,
    pub to: f64,
    #[serde(default = "default_door_head")]
    pub head: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InteriorWall {
    pub stories: Vec<usize>,
    /// Centre line.
    pub start: [f64; 2],
    pub end: [f64; 2],
    #[serde(default = "default_interior_thickness")]
    pub thickness: f64,
    #[serde(default)]
    pub doors: Vec<Gap>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Furniture {
    pub story: usize,
    pub center: [f64; 2],
    /// Width (along the heading), depth, height.
    pub size: [f64; 3],
    #[serde(default)]
    pub heading: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Ground {
    #[serde(default)]
    pub z: f64,
    /// How far the ground reaches beyond the footprint's bounding box.
    #[serde(default = "default_ground_margin")]
    pub margin: f64,
}

fn default_ground_margin() -> f64 {
    40.0
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tree {
    pub position: [f64; 2],
    #[serde(default = "default_trunk_radius")]
    pub trunk_radius: f64,
    #[serde(default = "default_trunk_height")]
    pub trunk_height: f64,
    #[serde(default = "default_crown_radius")]
    pub crown_radius: f64,
}

fn default_trunk_radius() -> f64 {
    0.2
}
fn default_trunk_height() -> f64 {
    2.5
}
fn default_crown_radius() -> f64 {
    2.5
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Bush {
    pub position: [f64; 2],
    #[serde(default = "default_bush_radius")]
    pub radius: f64,
}

fn default_bush_radius() -> f64 {
    0.8
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Car {
    pub position: [f64; 2],
    #[serde(default)]
    pub heading: f64,
}

/// Registration error of one setup: its recorded pose is off by this much.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegistrationError {
    /// Metres, each horizontal axis and height.
    #[serde(default)]
    pub translation: f64,
    /// Degrees about z.
    #[serde(default)]
    pub heading: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScannerSetup {
    /// Optical centre, project frame.
    pub position: [f64; 3],
    /// Direction of the scanner's x axis, degrees counter-clockwise from +x.
    pub heading: f64,
    /// Azimuth window relative to the heading, degrees.
    pub h_fov: [f64; 2],
    /// Elevation window, degrees above the horizon.
    pub v_fov: [f64; 2],
    #[serde(default = "default_step")]
    pub h_step: f64,
    #[serde(default = "default_step")]
    pub v_step: f64,
    /// Range noise sigma, metres.
    #[serde(default = "default_noise")]
    pub noise: f64,
    /// Fraction of returns at a random range.
    #[serde(default = "default_outliers")]
    pub outliers: f64,
    #[serde(default = "default_max_range")]
    pub max_range: f64,
    #[serde(default = "default_min_range")]
    pub min_range: f64,
    #[serde(default)]
    pub registration_error: RegistrationError,
}

/// A building file that parses but describes something impossible.
#[derive(Debug, thiserror::Error)]
pub enum BuildingError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {field}: {message}")]
    Invalid {
        path: String,
        field: String,
        message: String,
    },
}

impl Building {
    pub fn load(path: &std::path::Path) -> Result<Building, BuildingError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| BuildingError::Io {
            path: name.clone(),
            source,
        })?;
        Building::parse(&text, &name)
    }

    /// Parses and validates; `name` is what errors are reported under.
    pub fn parse(text: &str, name: &str) -> Result<Building, BuildingError> {
        let building: Building = toml::from_str(text).map_err(|e| BuildingError::Parse {
            path: name.to_string(),
            message: e.to_string(),
        })?;
        building
            .validate()
            .map_err(|(field, message)| BuildingError::Invalid {
                path: name.to_string(),
                field,
                message,
            })?;
        Ok(building)
    }

    /// Length of footprint edge `i`.
    pub fn edge_length(&self, i: usize) -> f64 {
        let n = self.footprint.len();
        let (a, b) = (self.footprint[i % n], self.footprint[(i + 1) % n]);
        (b[0] - a[0]).hypot(b[1] - a[1])
    }

    /// Top of the roof slab.
    pub fn roof_top(&self) -> f64 {
        self.stories.last().map_or(0.0, |s| s.ceiling) + self.roof_thickness
    }

    fn validate(&self) -> Result<(), (String, String)> {
        if let Some(r) = &self.realism {
            r.validate()?;
        }
        self.validate_footprint()?;
        self.validate_stories()?;
        self.validate_openings()?;
        self.validate_interior()?;
        self.validate_setups()
    }

    /// At least a triangle, counterclockwise, each edge longer than two
    /// wall thicknesses, and a plausible thickness.
    fn validate_footprint(&self) -> Result<(), (String, String)> {
        let n = self.footprint.len();
        if n < 3 {
            return fail("footprint", format!("needs at least 3 vertices, has {n}"));
        }
        let area2: f64 = (0..n)
            .map(|i| {
                let (a, b) = (self.footprint[i], self.footprint[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        if area2 <= 0.0 {
            return fail("footprint", "vertices must run counter-clockwise");
        }
        for i in 0..n {
            if self.edge_length(i) <= 2.0 * self.exterior_thickness {
                return fail(
                    format!("footprint[{i}]"),
                    "edge shorter than twice the wall thickness",
                );
            }
        }
        if !(0.01..=2.0).contains(&self.exterior_thickness) {
            return fail("exterior_thickness", "must be 0.01 to 2 m");
        }
        Ok(())
    }

    /// Stories, each above the one below.
    fn validate_stories(&self) -> Result<(), (String, String)> {
        if self.stories.is_empty() {
            return fail("stories", "at least one story");
        }
        for (k, s) in self.stories.iter().enumerate() {
            if s.ceiling <= s.floor {
                return fail(format!("stories[{k}]"), "ceiling must be above floor");
            }
            if let Some(next) = self.stories.get(k + 1)
                && next.floor <= s.ceiling
            {
                return fail(
                    format!("stories[{}]", k + 1),
                    "floor must be above the ceiling below (the slab)",
                );
            }
        }
        Ok(())
    }

    /// Windows and doors in walls and stories that exist.
    fn validate_openings(&self) -> Result<(), (String, String)> {
        let stories = self.stories.len();
        for (i, w) in self.windows.iter().enumerate() {
            let f = format!("windows[{i}]");
            self.check_opening(&f, w.wall, w.from, w.to, w.sill, w.head, w.repeat)?;
            for &s in &w.stories {
                if s >= stories {
                    return fail(f, format!("story {s} does not exist"));
                }
                if w.head >= self.stories[s].ceiling - self.stories[s].floor {
                    return fail(f, "head must be below the ceiling");
                }
            }
        }
        for (i, d) in self.doors.iter().enumerate() {
            let f = format!("doors[{i}]");
            self.check_opening(&f, d.wall, d.from, d.to, 0.0, d.head, None)?;
            if d.story >= stories {
                return fail(f, format!("story {} does not exist", d.story));
            }
        }
        Ok(())
    }

    /// Interior walls with their doors, and furniture.
    fn validate_interior(&self) -> Result<(), (String, String)> {
        let stories = self.stories.len();
        for (i, w) in self.interior_walls.iter().enumerate() {
            let f = format!("interior_walls[{i}]");
            let len = (w.end[0] - w.start[0]).hypot(w.end[1] - w.start[1]);
            if len < 0.1 || w.thickness <= 0.0 {
                return fail(f, "needs a length of at least 0.1 m and a thickness");
            }
            if let Some(s) = w.stories.iter().find(|s| **s >= stories) {
                return fail(f, format!("story {s} does not exist"));
            }
            for (j, g) in w.doors.iter().enumerate() {
                if !(0.0 <= g.from && g.from < g.to && g.to <= len) || g.head <= 0.0 {
                    return fail(
                        format!("{f}.doors[{j}]"),
                        format!("gap must lie within the wall's {len:.3} m"),
                    );
                }
            }
        }
        for (i, f) in self.furniture.iter().enumerate() {
            if f.story >= stories || f.size.iter().any(|s| *s <= 0.0) {
                return fail(
                    format!("furniture[{i}]"),
                    "needs an existing story and a positive size",
                );
            }
        }
        Ok(())
    }

    /// Scanner setups with sane steps, fields of view and noise.
    fn validate_setups(&self) -> Result<(), (String, String)> {
        if self.setups.is_empty() {
            return fail("setups", "at least one scanner setup");
        }
        for (i, s) in self.setups.iter().enumerate() {
            let f = format!("setups[{i}]");
            if !(s.h_step > 0.0005 && s.v_step > 0.0005) {
                return fail(f, "angular steps must exceed 0.0005 degrees");
            }
            if !(s.h_fov[0] < s.h_fov[1] && s.h_fov[1] - s.h_fov[0] <= 360.0) {
                return fail(f, "h_fov must be [min, max] spanning at most 360 degrees");
            }
            if !(-90.0 <= s.v_fov[0] && s.v_fov[0] < s.v_fov[1] && s.v_fov[1] <= 90.0) {
                return fail(f, "v_fov must be [min, max] within -90..90 degrees");
            }
            if !(s.noise >= 0.0
                && (0.0..0.5).contains(&s.outliers)
                && s.max_range > s.min_range
                && s.min_range >= 0.0)
            {
                return fail(
                    f,
                    "noise >= 0, outliers in 0..0.5, max_range > min_range >= 0",
                );
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn check_opening(
        &self,
        field: &str,
        wall: usize,
        from: f64,
        to: f64,
        sill: f64,
        head: f64,
        repeat: Option<Repeat>,
    ) -> Result<(), (String, String)> {
        let n = self.footprint.len();
        if wall >= n {
            return Err((
                field.into(),
                format!("wall {wall} does not exist (footprint has {n} edges)"),
            ));
        }
        let len = self.edge_length(wall);
        let last_to = to + repeat.map_or(0.0, |r| r.spacing * r.count.saturating_sub(1) as f64);
        let t = self.exterior_thickness;
        if !(from >= t && from < to && last_to <= len - t) {
            return Err((
                field.into(),
                format!(
                    "must lie within {t:.3}..{:.3} m along wall {wall} (from {from}, last to {last_to})",
                    len - t
                ),
            ));
        }
        if let Some(r) = repeat
            && r.count > 1
            && r.spacing <= to - from
        {
            return Err((
                field.into(),
                "repeat spacing must exceed the opening's width".into(),
            ));
        }
        if !(sill >= 0.0 && head > sill) {
            return Err((field.into(), "needs 0 <= sill < head".into()));
        }
        Ok(())
    }
}

/// A model error: the field at fault, and what is wrong with it.
fn fail(field: impl Into<String>, msg: impl Into<String>) -> Result<(), (String, String)> {
    Err((field.into(), msg.into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HALLWAY: &str = include_str!("../../fixtures/buildings/b_hallway.toml");

    /// The field a model fails on once `from` is replaced by `to`.
    fn invalid_field(from: &str, to: &str) -> String {
        assert!(HALLWAY.contains(from), "{from:?}");
        match Building::parse(&HALLWAY.replacen(from, to, 1), "b.toml") {
            Err(BuildingError::Invalid { field, .. }) => field,
            other => panic!("{from:?} to {to:?}: {other:?}"),
        }
    }

    #[test]
    fn a_model_names_the_field_it_fails_on() {
        assert!(Building::parse(HALLWAY, "b.toml").is_ok());
        let clockwise = "footprint = [[0.0, 0.0], [0.0, 12.0], [30.0, 12.0], [30.0, 0.0]]";
        let footprint = "footprint = [[0.0, 0.0], [30.0, 0.0], [30.0, 12.0], [0.0, 12.0]]";
        assert_eq!(invalid_field(footprint, clockwise), "footprint");
        assert_eq!(
            invalid_field("ceiling = 3.0", "ceiling = -1.0"),
            "stories[0]"
        );
        assert_eq!(invalid_field("story = 0", "story = 4"), "doors[0]");
        assert_eq!(
            invalid_field("stories = [0]", "stories = [2]"),
            "windows[0]"
        );
        let past_its_end = "{ from = 24.0, to = 31.0 }";
        assert_eq!(
            invalid_field("{ from = 24.0, to = 25.0 }", past_its_end),
            "interior_walls[0].doors[2]"
        );
        assert_eq!(invalid_field("h_step = 0.1", "h_step = 0.0"), "setups[0]");
    }
}
