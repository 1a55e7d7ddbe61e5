//! What the fake scanner replays: a simulation (setup by setup, in sweep
//! order, missing returns kept as no-return measurements) or a recorded
//! scan, turned into the polar measurements an instrument would report.

use super::fake::FakeSetup;
use super::frame::FramePoint;
use super::polar::Station;
use crate::cloud::Scan;
use crate::simulate::SetupSweep;

/// The station of a setup whose pose is `translation` (levelled instrument,
/// circle oriented to north, instrument height folded into H0).
fn station_at(t: [f64; 3]) -> Station {
    Station {
        e0: t[0],
        n0: t[1],
        h0: t[2],
        hi: 0.0,
        orientation: 0.0,
    }
}

pub fn from_simulation(sweeps: &[SetupSweep]) -> Vec<FakeSetup> {
    sweeps
        .iter()
        .map(|s| {
            let pose = &s.setup.recorded_pose;
            let t = pose.translation;
            let station = station_at([t.x, t.y, t.z]);
            let points = s
                .cells
                .iter()
                .enumerate()
                .map(|(k, cell)| match cell {
                    Some(r) => {
                        let (hz, v, d) = station.measure(pose.apply(r.local));
                        FramePoint {
                            hz,
                            v,
                            distance: Some(d),
                            intensity: r.intensity,
                        }
                    }
                    None => {
                        // The direction the beam went, for a no-return record.
                        let (col, row) = (k / s.setup.rows, k % s.setup.rows);
                        let dir =
                            pose.rotation * nalgebra::Vector3::from(s.setup.direction(col, row));
                        let (hz, v, _) = station.measure([t.x + dir.x, t.y + dir.y, t.z + dir.z]);
                        FramePoint {
                            hz,
                            v,
                            distance: None,
                            intensity: 0.0,
                        }
                    }
                })
                .collect();
            FakeSetup {
                id: s.setup.index as u16,
                station,
                points,
            }
        })
        .collect()
}

pub fn from_scan(scan: &Scan) -> Vec<FakeSetup> {
    scan.setups
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let t = s.setup.pose.translation;
            let station = station_at([t.x, t.y, t.z]);
            let points = s
                .points
                .iter()
                .map(|p| {
                    let (hz, v, d) = station.measure(p.xyz());
                    FramePoint {
                        hz,
                        v,
                        distance: Some(d),
                        intensity: p.intensity.unwrap_or(0.5),
                    }
                })
                .collect();
            FakeSetup {
                id: i as u16,
                station,
                points,
            }
        })
        .collect()
}
