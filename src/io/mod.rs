//! Point-cloud files in and out: one module per format, all read as a
//! stream of [`Batch`]es through [`PointReader`], all written from a
//! [`Scan`]. Which format a path is comes from its extension unless the
//! caller names one.

mod binary;
mod e57;
pub mod error;
mod las;
mod layout;
mod pcd;
mod ply;
mod pts;
pub mod ptx;
pub mod text;
mod xyz;

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::Path;
use std::sync::Arc;

pub use error::{FileError, Location, Origin};

use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

pub use pcd::PcdReader;
pub use ptx::PtxReader;

/// Points per batch: large enough to amortise per-batch work, small
/// enough that a consumer sees the first points within milliseconds.
pub const BATCH_POINTS: usize = 65_536;

/// Binary readers read at most this many bytes per chunk, however wide a
/// file's records are.
pub const CHUNK_BYTES: usize = 16 << 20;

/// Records per chunk for records of `record` bytes.
fn chunk_points(record: usize, remaining: u64) -> usize {
    let by_bytes = (CHUNK_BYTES / record.max(1)).max(1);
    remaining.min(BATCH_POINTS.min(by_bytes) as u64) as usize
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// Leica Cyclone PTX: one block per setup, with its pose.
    Ptx,
    /// Leica PTS: count line, then `x y z intensity [r g b]`.
    Pts,
    /// Whitespace separated `x y z [intensity]`.
    Xyz,
    /// Comma separated with a header line.
    Csv,
    /// PLY, binary little endian when writing.
    Ply,
    /// PLY, ASCII when writing.
    PlyAscii,
    /// PCL's PCD, binary when writing.
    Pcd,
    /// PCD, ASCII when writing.
    PcdAscii,
    /// PCD, binary_compressed (LZF) when writing.
    PcdCompressed,
    /// ASPRS LAS 1.2 to 1.4.
    Las,
    /// LAS compressed with LASzip.
    Laz,
    /// ASTM E57, one data3D per setup with its pose.
    E57,
}

impl Format {
    pub const ALL: [Format; 12] = [
        Format::Ptx,
        Format::Pts,
        Format::Xyz,
        Format::Csv,
        Format::Ply,
        Format::PlyAscii,
        Format::Pcd,
        Format::PcdAscii,
        Format::PcdCompressed,
        Format::Las,
        Format::Laz,
        Format::E57,
    ];

    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "ptx" => Format::Ptx,
            "pts" => Format::Pts,
            "xyz" | "txt" | "asc" => Format::Xyz,
            "csv" => Format::Csv,
            "ply" => Format::Ply,
            "pcd" => Format::Pcd,
            "las" => Format::Las,
            "laz" => Format::Laz,
            "e57" => Format::E57,
            _ => return None,
        })
    }

    pub fn name(&self) -> &'static str {
        match self {
            Format::Ptx => "ptx",
            Format::Pts => "pts",
            Format::Xyz => "xyz",
            Format::Csv => "csv",
            Format::Ply => "ply",
            Format::PlyAscii => "ply-ascii",
            Format::Pcd => "pcd",
            Format::PcdAscii => "pcd-ascii",
            Format::PcdCompressed => "pcd-compressed",
            Format::Las => "las",
            Format::Laz => "laz",
            Format::E57 => "e57",
        }
    }

    /// Whether files of this format keep setups and their poses.
    pub fn carries_setups(&self) -> bool {
        matches!(self, Format::Ptx | Format::E57)
    }

    /// Whether text output rounds coordinates (to micrometres).
    pub fn is_text(&self) -> bool {
        matches!(
            self,
            Format::Ptx
                | Format::Pts
                | Format::Xyz
                | Format::Csv
                | Format::PlyAscii
                | Format::PcdAscii
        )
    }
}

/// How far a reader has got, in bytes of the file (estimated from points
/// for formats read through a library).
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    pub done: u64,
    pub total: Option<u64>,
}

/// A stream of point batches from one file. Errors name the file and the
/// line or byte where they happened; points already returned stay valid.
pub trait PointReader {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError>;
    fn skipped(&self) -> SkipCounts;
    fn progress(&self) -> Progress;
    /// Setups known so far (all of them once the stream has ended).
    fn setups(&self) -> Vec<Arc<Setup>>;
}

impl Iterator for dyn PointReader + '_ {
    type Item = Result<Batch, FileError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_batch().transpose()
    }
}

/// Resolves `format` (or the path's extension) and checks it can be read.
pub fn resolve_format(path: &Path, format: Option<Format>) -> Result<Format, FileError> {
    format.or_else(|| Format::from_path(path)).ok_or_else(|| {
        Origin::new(path.display().to_string()).unsupported(
            "unknown extension; name the format with --format \
             (ptx, pts, xyz, csv, ply, pcd, las, laz, e57)",
        )
    })
}

/// Opens a file for streaming.
pub fn open(path: &Path, format: Option<Format>) -> Result<Box<dyn PointReader>, FileError> {
    let format = resolve_format(path, format)?;
    let origin = Origin::new(path.display().to_string());
    let file = File::open(path).map_err(|e| origin.io(e))?;
    let total = file.metadata().ok().map(|m| m.len());
    Ok(match format {
        Format::Las | Format::Laz => Box::new(las::LasReader::new(file, origin)?),
        Format::E57 => Box::new(e57::E57Reader::spawn(file, origin, total)?),
        _ => from_reader(format, file, origin, total)?,
    })
}

/// Opens a stream-only format (everything but LAS and E57, which seek)
/// over any reader: used by `open` and by the fuzz targets.
pub fn from_reader<R: Read + Send + 'static>(
    format: Format,
    read: R,
    origin: Origin,
    total: Option<u64>,
) -> Result<Box<dyn PointReader>, FileError> {
    Ok(match format {
        Format::Ptx => Box::new(ptx::PtxReader::new(read, origin, total)),
        Format::Pts => Box::new(pts::PtsReader::new(read, origin, total)),
        Format::Xyz | Format::Csv => Box::new(xyz::XyzReader::new(read, origin, total)),
        Format::Ply | Format::PlyAscii => Box::new(ply::PlyReader::new(read, origin, total)?),
        Format::Pcd | Format::PcdAscii | Format::PcdCompressed => {
            Box::new(pcd::PcdReader::new(read, origin, total)?)
        }
        Format::Las | Format::Laz | Format::E57 => {
            return Err(origin.unsupported(format!(
                "{} needs a seekable file, not a stream",
                format.name()
            )));
        }
    })
}

/// A whole file in memory, with what its reader skipped.
pub fn read_scan(path: &Path, format: Option<Format>) -> Result<(Scan, SkipCounts), FileError> {
    let mut reader = open(path, format)?;
    collect(reader.as_mut())
}

pub fn collect(reader: &mut dyn PointReader) -> Result<(Scan, SkipCounts), FileError> {
    let mut scan = Scan::default();
    while let Some(batch) = reader.next_batch()? {
        scan.push(batch);
    }
    // Setups that turned out empty (all returns missing) still exist.
    for setup in reader.setups() {
        if !scan.setups.iter().any(|s| s.setup.id == setup.id) {
            scan.push(Batch {
                setup,
                points: Vec::new(),
            });
        }
    }
    scan.setups.sort_by_key(|s| s.setup.id);
    Ok((scan, reader.skipped()))
}

/// Writes `scan` to `path`. Formats without setups get project-frame
/// points; PTX and E57 keep one block or data3D per setup with its pose.
pub fn write_scan(path: &Path, format: Option<Format>, scan: &Scan) -> Result<(), FileError> {
    let format = resolve_format(path, format)?;
    let origin = Origin::new(path.display().to_string());
    // E57's writer reads back pages it has written, so read access too.
    let file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(path)
        .map_err(|e| origin.io(e))?;
    match format {
        Format::Las | Format::Laz => las::write(BufWriter::new(file), scan, format, &origin),
        Format::E57 => e57::write(file, scan, &origin),
        _ => {
            let mut w = BufWriter::with_capacity(1 << 20, file);
            write_stream(&mut w, format, scan).map_err(|e| origin.io(e))?;
            w.flush().map_err(|e| origin.io(e))
        }
    }
}

/// Writes the stream-only formats to any writer.
pub fn write_stream<W: Write>(w: &mut W, format: Format, scan: &Scan) -> std::io::Result<()> {
    match format {
        Format::Ptx => ptx::write(w, scan),
        Format::Pts => pts::write(w, scan),
        Format::Xyz => xyz::write(w, scan, b' ', false),
        Format::Csv => xyz::write(w, scan, b',', true),
        Format::Ply => ply::write(w, scan, false),
        Format::PlyAscii => ply::write(w, scan, true),
        Format::Pcd => pcd::write(w, scan, pcd::Encoding::Binary),
        Format::PcdAscii => pcd::write(w, scan, pcd::Encoding::Ascii),
        Format::PcdCompressed => pcd::write(w, scan, pcd::Encoding::Compressed),
        Format::Las | Format::Laz | Format::E57 => Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "LAS, LAZ and E57 are written to files",
        )),
    }
}

/// Collects points into batches for one setup at a time, dropping
/// non-finite ones (counted).
struct Batcher {
    setup: Arc<Setup>,
    points: Vec<Point>,
}

impl Batcher {
    fn new(setup: Arc<Setup>) -> Batcher {
        Batcher {
            setup,
            points: Vec::with_capacity(BATCH_POINTS),
        }
    }

    fn push(&mut self, p: Point, skipped: &mut SkipCounts) {
        if p.is_finite() {
            self.points.push(p);
        } else {
            skipped.non_finite += 1;
        }
    }

    fn is_full(&self) -> bool {
        self.points.len() >= BATCH_POINTS
    }

    /// Points the batch still takes.
    fn room(&self) -> usize {
        BATCH_POINTS.saturating_sub(self.points.len())
    }

    fn take(&mut self) -> Option<Batch> {
        if self.points.is_empty() {
            return None;
        }
        Some(Batch {
            setup: self.setup.clone(),
            points: std::mem::replace(&mut self.points, Vec::with_capacity(BATCH_POINTS)),
        })
    }
}

/// The single setup of formats that carry none.
fn default_setup(pose: Pose) -> Arc<Setup> {
    Arc::new(Setup::new(0, pose))
}

/// Points with their setup's pose undone, for formats that store
/// scanner-local coordinates.
fn local_points(s: &crate::cloud::SetupPoints) -> impl Iterator<Item = ([f64; 3], &Point)> {
    s.points
        .iter()
        .map(move |p| (s.setup.pose.apply_inverse(p.xyz()), p))
}
