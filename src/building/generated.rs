//! Buildings drawn at random from a seed (`fenestra generate`, `bench
//! accuracy --generated N`): the fitting is judged on buildings that are
//! not in this repository, so it is measured on many it was never tuned
//! to. Each is an office or house block as exterior scans meet them: a
//! rectangular or L footprint turned by a non-integer angle, one to three
//! stories on a floor that may be raised, rooms along the facade with one
//! or two windows each (clear, blinds or opaque), partitions with or
//! without doors, sometimes a corridor wall behind them, desks and
//! cabinets behind the glass, trees, hedges and cars in front, and one
//! to three setups across the street.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::model::{
    Building, Bush, Car, Door, Furniture, Gap, Ground, InteriorWall, RegistrationError,
    ScannerSetup, Story, Tree, Window, WindowKind,
};

/// Interior wall thickness: a plastered stud or block partition.
const PARTITION: f64 = 0.12;

impl Building {
    /// The building drawn from `seed`; the same seed gives the same one.
    pub fn generated(seed: u64) -> Building {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let draw = Draw::new(&mut rng);
        let mut b = draw.building(&mut rng, seed);
        let turn = rng.random_range(0.0..90.0);
        b = b.rotated(turn);
        b.name = format!("generated {seed}, turned {turn:.2} degrees");
        to_millimetres(b)
    }
}

/// Every length and angle rounded to three decimals, so that the model
/// reads well as a file and the file gives the same building again.
fn to_millimetres(b: Building) -> Building {
    fn round(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Number(n) if n.is_f64() => {
                if let Some(r) = n
                    .as_f64()
                    .and_then(|x| serde_json::Number::from_f64((x * 1000.0).round() / 1000.0))
                {
                    *n = r;
                }
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(round),
            serde_json::Value::Object(o) => o.values_mut().for_each(round),
            _ => {}
        }
    }
    let Ok(mut v) = serde_json::to_value(&b) else {
        return b;
    };
    round(&mut v);
    serde_json::from_value(v).unwrap_or(b)
}

/// The block's sizes, drawn first: everything else fits inside them.
struct Draw {
    width: f64,
    depth: f64,
    /// The L's notch at the back right: from x `notch.0`, y `notch.1` on.
    notch: Option<(f64, f64)>,
    wall: f64,
    stories: Vec<Story>,
    /// Partition positions along the facade (x), ascending.
    partitions: Vec<f64>,
    /// A corridor wall parallel to the facade at this y.
    corridor: Option<f64>,
}

impl Draw {
    fn new(rng: &mut Pcg64Mcg) -> Draw {
        let width = rng.random_range(12.0..30.0);
        let depth = rng.random_range(8.0..16.0);
        let notch = rng.random_bool(0.3).then(|| {
            (
                width * rng.random_range(0.45..0.7),
                depth * rng.random_range(0.5..0.75),
            )
        });
        let wall = rng.random_range(0.2..0.45);
        let mut floor = if rng.random_bool(0.4) {
            rng.random_range(0.3..0.9)
        } else {
            0.0
        };
        let stories = (0..rng.random_range(1..=3))
            .map(|_| {
                let ceiling = floor + rng.random_range(2.6..3.6);
                let s = Story { floor, ceiling };
                floor = ceiling + rng.random_range(0.3..0.6);
                s
            })
            .collect();
        let mut partitions = Vec::new();
        let mut x = wall + rng.random_range(3.0..6.0);
        while x < width - wall - 3.0 {
            partitions.push(x);
            x += rng.random_range(3.0..6.5);
        }
        let corridor =
            (depth > 10.0 && rng.random_bool(0.5)).then(|| depth * rng.random_range(0.5..0.65));
        Draw {
            width,
            depth,
            notch,
            wall,
            stories,
            partitions,
            corridor,
        }
    }

    fn building(&self, rng: &mut Pcg64Mcg, seed: u64) -> Building {
        let (w, d) = (self.width, self.depth);
        let footprint = match self.notch {
            Some((nx, ny)) => vec![[0.0, 0.0], [w, 0.0], [w, ny], [nx, ny], [nx, d], [0.0, d]],
            None => vec![[0.0, 0.0], [w, 0.0], [w, d], [0.0, d]],
        };
        let mut b = Building {
            name: format!("generated {seed}"),
            footprint,
            exterior_thickness: self.wall,
            roof_thickness: 0.3,
            stories: self.stories.clone(),
            windows: Vec::new(),
            doors: Vec::new(),
            interior_walls: self.interior_walls(rng),
            furniture: self.furniture(rng),
            ground: Some(Ground {
                z: 0.0,
                margin: 30.0,
            }),
            trees: Vec::new(),
            bushes: Vec::new(),
            cars: Vec::new(),
            setups: Vec::new(),
            realism: None,
            variants: [("small".to_string(), 200_000)].into(),
        };
        self.facade_openings(rng, &mut b);
        self.side_windows(rng, &mut b);
        self.street(rng, &mut b);
        b
    }

    /// The rooms along the facade: (x from, x to) between partitions.
    fn rooms(&self) -> Vec<(f64, f64)> {
        let mut edges = vec![self.wall];
        edges.extend(&self.partitions);
        edges.push(self.width - self.wall);
        edges.windows(2).map(|p| (p[0], p[1])).collect()
    }

    /// How far back a partition at `x` runs: to the corridor, or the back
    /// wall (the notch's where it stands in it).
    fn partition_end(&self, x: f64) -> f64 {
        let back = match self.notch {
            Some((nx, ny)) if x > nx => ny,
            _ => self.depth,
        };
        let back = back - self.wall;
        self.corridor.map_or(back, |c| c.min(back))
    }

    fn interior_walls(&self, rng: &mut Pcg64Mcg) -> Vec<InteriorWall> {
        let all: Vec<usize> = (0..self.stories.len()).collect();
        let mut walls: Vec<InteriorWall> = self
            .partitions
            .iter()
            .map(|&x| {
                let len = self.partition_end(x) - self.wall;
                let doors = if rng.random_bool(0.4) && len > 2.5 {
                    let from = len - rng.random_range(1.2..2.0);
                    vec![gap(from, from + 0.9)]
                } else {
                    Vec::new()
                };
                InteriorWall {
                    stories: all.clone(),
                    start: [x, self.wall],
                    end: [x, self.partition_end(x)],
                    thickness: PARTITION,
                    doors,
                }
            })
            .collect();
        if let Some(y) = self.corridor {
            let end = match self.notch {
                Some((nx, _)) => nx - self.wall,
                None => self.width - self.wall,
            };
            let start = self.wall;
            // A door into each room off the corridor that it passes.
            let doors = self
                .rooms()
                .into_iter()
                .filter(|&(a, b)| b <= end && b - a > 1.6)
                .map(|(a, b)| {
                    let from = rng.random_range(a + 0.3..b - 1.2) - start;
                    gap(from, from + 0.9)
                })
                .collect();
            walls.push(InteriorWall {
                stories: all,
                start: [start, y],
                end: [end, y],
                thickness: PARTITION,
                doors,
            });
        }
        walls
    }

    /// One or two windows per room and story, and sometimes a door into
    /// a ground floor room.
    fn facade_openings(&self, rng: &mut Pcg64Mcg, b: &mut Building) {
        let kinds = |rng: &mut Pcg64Mcg| match rng.random_range(0..20) {
            0..=2 => WindowKind::Blinds,
            3 | 4 => WindowKind::Opaque,
            _ => WindowKind::Glass,
        };
        let sill = rng.random_range(0.6..1.1);
        // Lintels sit a beam's depth under the ceiling.
        let lintel: f64 = rng.random_range(0.25..0.7);
        for (k, (x0, x1)) in self.rooms().into_iter().enumerate() {
            let span = x1 - x0 - 0.8;
            if span < 1.0 {
                continue;
            }
            let count = if span > 3.6 { 2 } else { 1 };
            let width = rng.random_range(0.8..(span / count as f64 - 0.4).clamp(0.9, 2.0));
            let spacing = span / count as f64;
            for (s, story) in self.stories.iter().enumerate() {
                if k == 0 && s == 0 && rng.random_bool(0.4) {
                    b.doors.push(Door {
                        wall: 0,
                        story: 0,
                        from: x0 + 0.4,
                        to: x0 + 1.4,
                        head: 2.1_f64.min(story.ceiling - story.floor - 0.2),
                        glass: rng.random_bool(0.5),
                    });
                    continue;
                }
                let from = x0 + 0.4 + (spacing - width) / 2.0;
                b.windows.push(Window {
                    wall: 0,
                    stories: vec![s],
                    from,
                    to: from + width,
                    sill,
                    head: story.ceiling - story.floor - lintel,
                    kind: kinds(rng),
                    repeat: (count > 1).then_some(super::model::Repeat { count, spacing }),
                });
            }
        }
    }

    /// Half the time, a window in the near half of each side wall.
    fn side_windows(&self, rng: &mut Pcg64Mcg, b: &mut Building) {
        let n = b.footprint.len();
        for wall in [1, n - 1] {
            if !rng.random_bool(0.5) {
                continue;
            }
            let len = b.edge_length(wall);
            // Edge 1 runs from the facade back; the last edge runs back to it.
            let near = if wall == 1 {
                self.wall + 0.8
            } else {
                len / 2.0 + 0.5
            };
            let width = rng
                .random_range(0.8_f64..1.5)
                .min(len / 2.0 - 1.3 - self.wall);
            if width < 0.6 {
                continue;
            }
            for (s, story) in self.stories.iter().enumerate() {
                b.windows.push(Window {
                    wall,
                    stories: vec![s],
                    from: near,
                    to: near + width,
                    sill: 0.9,
                    head: 2.2_f64.min(story.ceiling - story.floor - 0.2),
                    kind: WindowKind::Glass,
                    repeat: None,
                });
            }
        }
    }

    /// Desks under the windows and now and then a tall cabinet.
    fn furniture(&self, rng: &mut Pcg64Mcg) -> Vec<Furniture> {
        let mut out = Vec::new();
        for s in 0..self.stories.len() {
            for (x0, x1) in self.rooms() {
                if rng.random_bool(0.5) {
                    out.push(Furniture {
                        story: s,
                        center: [(x0 + x1) / 2.0, self.wall + rng.random_range(0.8..2.0)],
                        size: [1.6, 0.8, 0.75],
                        heading: rng.random_range(-10.0..10.0),
                    });
                }
                if rng.random_bool(0.2) {
                    out.push(Furniture {
                        story: s,
                        center: [x0 + 0.6, self.wall + rng.random_range(2.0..4.0)],
                        size: [1.0, 0.5, 1.9],
                        heading: 90.0,
                    });
                }
            }
        }
        out
    }

    /// Trees, hedges and parked cars in front, and the setups across the
    /// street, facing the footprint's centre.
    fn street(&self, rng: &mut Pcg64Mcg, b: &mut Building) {
        let w = self.width;
        for _ in 0..rng.random_range(0..=2) {
            b.trees.push(Tree {
                position: [rng.random_range(0.0..w), -rng.random_range(2.5..6.0)],
                trunk_radius: rng.random_range(0.15..0.35),
                trunk_height: rng.random_range(2.0..3.5),
                crown_radius: rng.random_range(1.5..3.0),
            });
        }
        for _ in 0..rng.random_range(0..=3) {
            b.bushes.push(Bush {
                position: [rng.random_range(0.0..w), -rng.random_range(0.8..2.0)],
                radius: rng.random_range(0.5..1.0),
            });
        }
        let street = rng.random_range(6.0..14.0);
        for _ in 0..rng.random_range(0..=2) {
            b.cars.push(Car {
                // Parked at the kerb on the building's side.
                position: [rng.random_range(0.0..w), -rng.random_range(2.5..4.0)],
                heading: 0.0,
            });
        }
        let count = rng.random_range(1..=3);
        let centre = [w / 2.0, self.depth / 2.0];
        for k in 0..count {
            let x = w * (k as f64 + 0.5) / count as f64 + rng.random_range(-2.0..2.0);
            let y = -street - rng.random_range(0.0..2.0);
            let z = rng.random_range(1.4..1.8);
            b.setups.push(ScannerSetup {
                position: [x, y, z],
                heading: (centre[1] - y).atan2(centre[0] - x).to_degrees(),
                h_fov: [-70.0, 70.0],
                v_fov: [-20.0, 60.0],
                h_step: 0.1,
                v_step: 0.1,
                noise: 0.003,
                outliers: 0.0005,
                max_range: 120.0,
                min_range: 0.5,
                registration_error: RegistrationError::default(),
            });
        }
    }
}

fn gap(from: f64, to: f64) -> Gap {
    Gap {
        from,
        to,
        head: 2.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_seed_gives_a_valid_building() {
        for seed in 0..200 {
            let b = Building::generated(seed);
            let text = toml::to_string(&b).expect("serialises");
            if let Err(e) = Building::parse(&text, "generated") {
                panic!("seed {seed}: {e}\n{text}");
            }
        }
    }

    #[test]
    fn the_file_gives_the_same_building() {
        let b = Building::generated(3);
        let text = toml::to_string(&b).unwrap();
        let again = Building::parse(&text, "generated").unwrap();
        assert_eq!(text, toml::to_string(&again).unwrap());
    }

    #[test]
    fn the_same_seed_gives_the_same_building() {
        let a = toml::to_string(&Building::generated(7)).unwrap();
        assert_eq!(a, toml::to_string(&Building::generated(7)).unwrap());
        assert_ne!(a, toml::to_string(&Building::generated(8)).unwrap());
    }
}
