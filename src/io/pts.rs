//! Leica PTS: blocks of a count line followed by that many records
//! `x y z intensity [r g b]` in the project frame. Intensity is Leica's
//! -2048..2047 range, mapped to 0..1. A file without count lines is read
//! as a single block.

use std::io::{Read, Write};
use std::sync::Arc;

use super::layout::Layout;
use super::text::{Lines, MAX_FIELDS, parse_u64, split_fields};
use super::{Batcher, FileError, PointReader, Progress, default_setup};
use crate::cloud::{Batch, Pose, Scan, Setup, SkipCounts};

const INTENSITY_MIN: f32 = -2048.0;
const INTENSITY_SPAN: f32 = 4095.0;

pub struct PtsReader<R> {
    lines: Lines<R>,
    origin: super::Origin,
    total: Option<u64>,
    batcher: Batcher,
    layout: Option<Layout>,
    /// Records left in the current block; `None` when the block has no
    /// count line (runs to the end of file).
    remaining: Option<u64>,
    skipped: SkipCounts,
}

impl<R: Read + Send> PtsReader<R> {
    pub fn new(read: R, origin: super::Origin, total: Option<u64>) -> PtsReader<R> {
        PtsReader {
            lines: Lines::new(read, origin.clone()),
            origin,
            total,
            batcher: Batcher::new(default_setup(Pose::identity())),
            layout: None,
            remaining: None,
            skipped: SkipCounts::default(),
        }
    }

    fn record(&mut self, line_no: u64, line: &[u8], n: usize) -> Result<(), FileError> {
        let origin = &self.origin;
        let layout = match &self.layout {
            Some(l) => l,
            None => self.layout.insert(Layout::by_count(n).ok_or_else(|| {
                origin.at_line(
                    line_no,
                    format!("PTS record: expected 3, 4 or 7 fields, found {n}"),
                )
            })?),
        };
        let mut p = layout
            .parse(line)
            .map_err(|m| origin.at_line(line_no, format!("PTS record: {m}")))?;
        p.intensity = p
            .intensity
            .map(|i| ((i - INTENSITY_MIN) / INTENSITY_SPAN).clamp(0.0, 1.0));
        self.batcher.push(p, &mut self.skipped);
        Ok(())
    }
}

impl<R: Read + Send> PointReader for PtsReader<R> {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        while !self.batcher.is_full() {
            let line = if self.remaining.is_some_and(|r| r > 0) {
                self.lines.next_line()?
            } else {
                self.lines.next_nonblank()?
            };
            let Some((line_no, line)) = line else {
                if let Some(r @ 1..) = self.remaining {
                    return Err(self.origin.at_line(
                        self.lines.line_number() + 1,
                        format!("file ends with {r} points of the PTS block still to come"),
                    ));
                }
                break;
            };
            let mut f = [&b""[..]; MAX_FIELDS];
            let n = split_fields(line, &mut f);
            match self.remaining {
                Some(r) if r > 0 => {
                    self.remaining = Some(r - 1);
                    let line = line.to_vec();
                    self.record(line_no, &line, n)?;
                }
                // A count line opens a block; records without one make a
                // headerless file.
                _ if n == 1 => {
                    let count = parse_u64(f[0]).map_err(|m| {
                        self.origin.at_line(line_no, format!("PTS count line: {m}"))
                    })?;
                    self.remaining = Some(count);
                }
                Some(_) => {
                    return Err(self.origin.at_line(
                        line_no,
                        format!("PTS: more records than the count line announced ({n} fields)"),
                    ));
                }
                None => {
                    let line = line.to_vec();
                    self.record(line_no, &line, n)?;
                }
            }
        }
        Ok(self.batcher.take())
    }

    fn skipped(&self) -> SkipCounts {
        self.skipped
    }

    fn progress(&self) -> Progress {
        Progress {
            done: self.lines.bytes_consumed(),
            total: self.total,
        }
    }

    fn setups(&self) -> Vec<Arc<Setup>> {
        vec![self.batcher.setup.clone()]
    }
}

pub fn write<W: Write>(w: &mut W, scan: &Scan) -> std::io::Result<()> {
    let with_intensity = scan.has_intensity();
    let with_rgb = scan.has_rgb();
    writeln!(w, "{}", scan.point_count())?;
    for p in scan.points() {
        write!(w, "{:.6} {:.6} {:.6}", p.x, p.y, p.z)?;
        if with_intensity || with_rgb {
            let i = p.intensity.unwrap_or(0.5).clamp(0.0, 1.0);
            write!(
                w,
                " {}",
                (i * INTENSITY_SPAN + INTENSITY_MIN).round() as i32
            )?;
        }
        if with_rgb {
            let [r, g, b] = p.rgb.unwrap_or([0, 0, 0]);
            write!(w, " {r} {g} {b}")?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}
