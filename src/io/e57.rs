//! ASTM E57 through the `e57` crate: one setup per data3D, its pose applied
//! on reading and kept as the setup's pose; Cartesian and spherical scans;
//! invalid records skipped and counted. The crate needs `&mut` access to
//! the file for the whole read, so a thread reads and sends batches over a
//! bounded channel: memory stays at a few batches whatever the file size.

use std::fs::File;
use std::io::{BufReader, Read, Seek, Write};
use std::sync::Arc;

use crossbeam_channel::{Receiver, bounded};

use super::{Batcher, FileError, Origin, PointReader, Progress};
use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

enum Message {
    Batch {
        batch: Batch,
        skipped: SkipCounts,
        records: u64,
    },
    Setup(Arc<Setup>),
    Done(SkipCounts),
    Failed(FileError),
}

pub struct E57Reader {
    rx: Receiver<Message>,
    setups: Vec<Arc<Setup>>,
    skipped: SkipCounts,
    records_done: u64,
    records_total: u64,
    file_size: Option<u64>,
    finished: bool,
}

fn crate_error(origin: &Origin, e: e57::Error) -> FileError {
    // The crate names the page of a bad checksum; find its byte offset.
    if e.to_string().contains("checksum")
        && let Some(offset) = first_bad_page(&origin.0)
    {
        return origin.at_byte(offset, format!("E57 page checksum mismatch: {e}"));
    }
    match e {
        e57::Error::Read {
            source: Some(src),
            desc,
        } => match src.downcast::<std::io::Error>() {
            Ok(io) if io.kind() != std::io::ErrorKind::InvalidData => origin.io(*io),
            Ok(io) => origin.at(super::Location::Whole, format!("{desc}: {io}")),
            Err(other) => origin.at(super::Location::Whole, format!("{desc}: {other}")),
        },
        other => origin.at(super::Location::Whole, other.to_string()),
    }
}

/// E57 files are pages (1024 bytes by default, size in the header) each
/// ending in a big-endian CRC-32C of the rest. Returns the offset of the
/// first page whose checksum fails.
fn first_bad_page(path: &str) -> Option<u64> {
    let mut file = BufReader::new(File::open(path).ok()?);
    let mut header = [0u8; 48];
    file.read_exact(&mut header).ok()?;
    let page_size = u64::from_le_bytes(header[40..48].try_into().ok()?);
    if !(8..=1 << 20).contains(&page_size) {
        return Some(40);
    }
    file.seek(std::io::SeekFrom::Start(0)).ok()?;
    let mut page = vec![0u8; page_size as usize];
    let mut offset = 0;
    while file.read_exact(&mut page).is_ok() {
        let (data, crc) = page.split_at(page.len() - 4);
        if crc32c::crc32c(data).to_be_bytes() != crc {
            return Some(offset);
        }
        offset += page_size;
    }
    None
}

impl E57Reader {
    pub fn spawn(
        file: File,
        origin: Origin,
        file_size: Option<u64>,
    ) -> Result<E57Reader, FileError> {
        // Unbuffered: the crate seeks before every page, which would make a
        // BufReader discard and refill its whole buffer each time.
        let reader = e57::E57Reader::new(file).map_err(|e| crate_error(&origin, e))?;
        let clouds = reader.pointclouds();
        let records_total = clouds.iter().map(|c| c.records).sum();
        let (tx, rx) = bounded(4);
        std::thread::Builder::new()
            .name("e57-reader".into())
            .spawn(move || {
                let last = match read_all(reader, clouds, &tx) {
                    Ok(skipped) => Message::Done(skipped),
                    Err(e) => Message::Failed(crate_error(&origin, e)),
                };
                // The receiver may be gone (consumer stopped early): fine.
                let _ = tx.send(last);
            })
            .map_err(|e| FileError::Io {
                path: String::new(),
                source: e,
            })?;
        Ok(E57Reader {
            rx,
            setups: Vec::new(),
            skipped: SkipCounts::default(),
            records_done: 0,
            records_total,
            file_size,
            finished: false,
        })
    }
}

fn pose_of(pc: &e57::PointCloud) -> Pose {
    match &pc.transform {
        Some(t) => {
            let q = &t.rotation;
            let v = &t.translation;
            Pose::from_quaternion(q.w, q.x, q.y, q.z, [v.x, v.y, v.z])
        }
        None => Pose::identity(),
    }
}

fn read_all<R: Read + Seek>(
    mut reader: e57::E57Reader<R>,
    clouds: Vec<e57::PointCloud>,
    tx: &crossbeam_channel::Sender<Message>,
) -> Result<SkipCounts, e57::Error> {
    let mut skipped = SkipCounts::default();
    for (index, pc) in clouds.iter().enumerate() {
        let setup = Arc::new(Setup {
            id: index as u32,
            name: pc.name.clone().or_else(|| pc.guid.clone()),
            pose: pose_of(pc),
            scale: None,
        });
        if tx.send(Message::Setup(setup.clone())).is_err() {
            return Ok(skipped);
        }
        let mut batcher = Batcher::new(setup);
        let mut records = 0;
        let mut points = reader.pointcloud_simple(pc)?;
        points.spherical_to_cartesian(true);
        points.apply_pose(true);
        points.intensity_to_color(false);
        for p in points.by_ref() {
            let p = p?;
            records += 1;
            match p.cartesian {
                e57::CartesianCoordinate::Valid { x, y, z } => {
                    let point = Point {
                        x,
                        y,
                        z,
                        intensity: p.intensity,
                        rgb: p.color.map(|c| {
                            [c.red, c.green, c.blue]
                                .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
                        }),
                    };
                    batcher.push(point, &mut skipped);
                }
                e57::CartesianCoordinate::Direction { .. } => skipped.missing += 1,
                e57::CartesianCoordinate::Invalid => skipped.invalid += 1,
            }
            if batcher.is_full() && !send(tx, &mut batcher, skipped, &mut records) {
                return Ok(skipped);
            }
        }
        if !send(tx, &mut batcher, skipped, &mut records) {
            return Ok(skipped);
        }
    }
    Ok(skipped)
}

/// Sends what the batcher holds; false when the consumer has gone.
fn send(
    tx: &crossbeam_channel::Sender<Message>,
    batcher: &mut Batcher,
    skipped: SkipCounts,
    records: &mut u64,
) -> bool {
    let Some(batch) = batcher.take() else {
        return true;
    };
    let msg = Message::Batch {
        batch,
        skipped,
        records: std::mem::take(records),
    };
    tx.send(msg).is_ok()
}

impl PointReader for E57Reader {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        while !self.finished {
            let Ok(msg) = self.rx.recv() else {
                self.finished = true;
                break;
            };
            match msg {
                Message::Setup(s) => self.setups.push(s),
                Message::Batch {
                    batch,
                    skipped,
                    records,
                } => {
                    self.skipped = skipped;
                    self.records_done += records;
                    return Ok(Some(batch));
                }
                Message::Done(skipped) => {
                    self.skipped = skipped;
                    self.finished = true;
                }
                Message::Failed(e) => {
                    self.finished = true;
                    return Err(e);
                }
            }
        }
        Ok(None)
    }

    fn skipped(&self) -> SkipCounts {
        self.skipped
    }

    fn progress(&self) -> Progress {
        let total = self.file_size.unwrap_or(self.records_total);
        Progress {
            done: total * self.records_done / self.records_total.max(1),
            total: Some(total),
        }
    }

    fn setups(&self) -> Vec<Arc<Setup>> {
        self.setups.clone()
    }
}

/// Deterministic GUIDs, so writing the same scan twice gives the same file.
fn guid(kind: u64, index: u64, scan: &Scan) -> String {
    // FNV-1a over what identifies the data.
    let mut h: u64 = 0xcbf29ce484222325;
    for v in [kind, index, scan.point_count() as u64] {
        for b in v.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    let hi = h;
    let lo = h.rotate_left(29) ^ 0x9e3779b97f4a7c15;
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        hi >> 32,
        (hi >> 16) & 0xffff,
        hi & 0xffff,
        lo >> 48,
        lo & 0xffff_ffff_ffff
    )
}

/// One data3D per setup, points in scanner-local coordinates with the
/// setup's pose as the data3D's transform.
pub fn write<W: Read + Write + Seek>(
    file: W,
    scan: &Scan,
    origin: &Origin,
) -> Result<(), FileError> {
    let fail = |e: e57::Error| match e {
        e57::Error::Write {
            source: Some(src),
            desc,
        } => match src.downcast::<std::io::Error>() {
            Ok(io) => origin.io(*io),
            Err(other) => origin.unsupported(format!("{desc}: {other}")),
        },
        other => origin.unsupported(other.to_string()),
    };
    let mut writer = e57::E57Writer::new(file, &guid(0, 0, scan)).map_err(fail)?;
    for (index, s) in scan.setups.iter().enumerate() {
        let with_intensity = s.points.iter().any(|p| p.intensity.is_some());
        let with_rgb = s.points.iter().any(|p| p.rgb.is_some());
        let mut prototype = vec![
            e57::Record::CARTESIAN_X_F64,
            e57::Record::CARTESIAN_Y_F64,
            e57::Record::CARTESIAN_Z_F64,
        ];
        if with_intensity {
            prototype.push(e57::Record::INTENSITY_UNIT_F32);
        }
        if with_rgb {
            prototype.extend([
                e57::Record::COLOR_RED_U8,
                e57::Record::COLOR_GREEN_U8,
                e57::Record::COLOR_BLUE_U8,
            ]);
        }
        let mut pc = writer
            .add_pointcloud(&guid(1, index as u64, scan), prototype)
            .map_err(fail)?;
        pc.set_name(
            s.setup
                .name
                .clone()
                .or_else(|| Some(format!("setup {}", s.setup.id))),
        );
        let [w, x, y, z] = s.setup.pose.quaternion();
        let t = s.setup.pose.translation;
        pc.set_transform(Some(e57::Transform {
            rotation: e57::Quaternion { w, x, y, z },
            translation: e57::Translation {
                x: t.x,
                y: t.y,
                z: t.z,
            },
        }));
        for ([lx, ly, lz], p) in super::local_points(s) {
            let mut values = vec![
                e57::RecordValue::Double(lx),
                e57::RecordValue::Double(ly),
                e57::RecordValue::Double(lz),
            ];
            if with_intensity {
                values.push(e57::RecordValue::Single(
                    p.intensity.unwrap_or(0.0).clamp(0.0, 1.0),
                ));
            }
            if with_rgb {
                let rgb = p.rgb.unwrap_or([0, 0, 0]);
                values.extend(rgb.map(|c| e57::RecordValue::Integer(i64::from(c))));
            }
            pc.add_point(values).map_err(fail)?;
        }
        pc.finalize().map_err(fail)?;
    }
    writer.finalize().map_err(fail)
}
