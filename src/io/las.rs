//! ASPRS LAS 1.2 to 1.4 and LAZ, through the `las` crate. Points are in the
//! project frame; LAS has no setups. Intensity (u16) maps to 0..1.

use std::fs::File;
use std::io::{BufReader, Seek, Write};
use std::sync::Arc;

use super::{
    BATCH_POINTS, Batcher, FileError, Format, Origin, PointReader, Progress, default_setup,
};
use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

pub struct LasReader {
    reader: las::Reader,
    origin: Origin,
    data: las::PointData,
    read: u64,
    count: u64,
    record_len: u64,
    data_offset: u64,
    batcher: Batcher,
    skipped: SkipCounts,
}

impl LasReader {
    pub fn new(file: File, origin: Origin) -> Result<LasReader, FileError> {
        let reader = las::Reader::new(BufReader::with_capacity(1 << 20, file))
            .map_err(|e| origin.at_byte(0, format!("LAS header: {e}")))?;
        let header = reader.header();
        let count = header.number_of_points();
        let record_len = u64::from(header.point_format().len());
        let data_offset = header
            .clone()
            .into_raw()
            .map(|raw| u64::from(raw.offset_to_point_data))
            .unwrap_or(0);
        let data = las::PointDataBuilder::new().for_header(header).build();
        Ok(LasReader {
            reader,
            origin,
            data,
            read: 0,
            count,
            record_len,
            data_offset,
            batcher: Batcher::new(default_setup(Pose::identity())),
            skipped: SkipCounts::default(),
        })
    }
}

impl PointReader for LasReader {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        while self.read < self.count {
            let at = self.data_offset + self.read * self.record_len;
            let n = self
                .reader
                .fill_points(BATCH_POINTS as u64, &mut self.data)
                .map_err(|e| {
                    self.origin.at_byte(
                        at,
                        format!(
                            "reading points {}.. of {} the header announces: {e}",
                            self.read, self.count
                        ),
                    )
                })?;
            if n == 0 {
                return Err(self.origin.at_byte(
                    at,
                    format!("file ends after {} of {} points", self.read, self.count),
                ));
            }
            for (k, point) in self.data.points().enumerate() {
                let point = point.map_err(|e| {
                    self.origin.at_byte(
                        at + k as u64 * self.record_len,
                        format!("point {}: {e}", self.read + k as u64),
                    )
                })?;
                let p = Point {
                    x: point.x,
                    y: point.y,
                    z: point.z,
                    intensity: Some(f32::from(point.intensity) / f32::from(u16::MAX)),
                    rgb: point.color.map(|c| {
                        [
                            (c.red >> 8) as u8,
                            (c.green >> 8) as u8,
                            (c.blue >> 8) as u8,
                        ]
                    }),
                };
                self.batcher.push(p, &mut self.skipped);
            }
            self.read += n;
            if let Some(batch) = self.batcher.take() {
                return Ok(Some(batch));
            }
        }
        Ok(None)
    }

    fn skipped(&self) -> SkipCounts {
        self.skipped
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.data_offset + self.read * self.record_len,
            total: Some(self.data_offset + self.count * self.record_len),
        }
    }

    fn setups(&self) -> Vec<Arc<Setup>> {
        vec![self.batcher.setup.clone()]
    }
}

/// Coordinate scale: the finest power of ten from 1 µm up for which the
/// scan's extent fits LAS's 32-bit integers around the offset.
fn transform(min: f64, max: f64) -> las::Transform {
    let offset = ((min + max) / 2.0).round();
    let half = (max - offset).abs().max((min - offset).abs());
    let mut scale = 1e-6;
    while half / scale > 2.0e9 {
        scale *= 10.0;
    }
    las::Transform { scale, offset }
}

pub fn write<W: Write + Seek + Send + Sync + 'static>(
    w: W,
    scan: &Scan,
    format: Format,
    origin: &Origin,
) -> Result<(), FileError> {
    let with_rgb = scan.has_rgb();
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(if with_rgb { 2 } else { 0 })
        .map_err(|e| origin.unsupported(e.to_string()))?;
    builder.point_format.is_compressed = format == Format::Laz;
    builder.generating_software = "fenestra".into();
    if let Some(b) = scan.bounding_box() {
        builder.transforms = las::Vector {
            x: transform(b.min[0], b.max[0]),
            y: transform(b.min[1], b.max[1]),
            z: transform(b.min[2], b.max[2]),
        };
    }
    let header = builder
        .into_header()
        .map_err(|e| origin.unsupported(format!("LAS header: {e}")))?;
    let fail = |e: las::Error| match e {
        las::Error::Io(io) => origin.io(io),
        other => origin.unsupported(other.to_string()),
    };
    let mut writer = las::Writer::new(w, header).map_err(fail)?;
    for p in scan.points() {
        let color = p.rgb.map(|[r, g, b]| las::Color {
            red: u16::from(r) << 8 | u16::from(r),
            green: u16::from(g) << 8 | u16::from(g),
            blue: u16::from(b) << 8 | u16::from(b),
        });
        let point = las::Point {
            x: p.x,
            y: p.y,
            z: p.z,
            intensity: (p.intensity.unwrap_or(0.0).clamp(0.0, 1.0) * f32::from(u16::MAX)).round()
                as u16,
            color: if with_rgb {
                Some(color.unwrap_or_default())
            } else {
                None
            },
            ..Default::default()
        };
        writer.write_point(point).map_err(fail)?;
    }
    writer.close().map_err(fail)
}
