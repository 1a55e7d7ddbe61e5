//! Leica Cyclone PTX: blocks of `columns`, `rows`, scanner position, three
//! scanner axes, a 4×4 matrix for row vectors (translation on the last
//! row), then `columns × rows` scanner-local points `x y z i [r g b]`,
//! column by column. Rows `0 0 0` are missing returns.

use std::io::{Read, Write};
use std::sync::Arc;

use nalgebra::Matrix4;
use rayon::prelude::*;

use super::layout::Layout;
use super::text::{LineBlock, Lines, MAX_FIELDS, parse_f64, parse_u64, split_fields};
use super::{Batcher, FileError, PointReader, Progress, local_points};
use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

pub struct PtxReader<R> {
    lines: Lines<R>,
    origin: super::Origin,
    total: Option<u64>,
    block: Option<Block>,
    setups: Vec<Arc<Setup>>,
    skipped: SkipCounts,
    /// The lines being parsed.
    text: LineBlock,
}

struct Block {
    batcher: Batcher,
    remaining: u64,
    layout: Option<Layout>,
    placement: Placement,
}

/// How a block's scanner-local points reach the project frame: the
/// file's 4×4 matrix as it stands (as PDAL applies it), which is the
/// setup's pose unless the matrix scales, shears or projects.
enum Placement {
    Rigid(Pose),
    /// For row vectors: `[x y z 1] · M`, divided by its last element.
    Matrix(Matrix4<f64>),
}

impl Placement {
    /// The block's placement and its setup's pose (the matrix's rigid
    /// part), with the scale when the matrix is not rigid.
    fn of(m: &Matrix4<f64>) -> Result<(Placement, Pose, Option<[f64; 3]>), String> {
        if let Ok(pose) = Pose::from_row_major_ptx(m) {
            let projective = (0..3).any(|r| m[(r, 3)] != 0.0) || m[(3, 3)] != 1.0;
            if !projective {
                return Ok((Placement::Rigid(pose), pose, None));
            }
        }
        let linear = m.fixed_view::<3, 3>(0, 0).transpose();
        let translation = nalgebra::Vector3::new(m[(3, 0)], m[(3, 1)], m[(3, 2)]);
        let (pose, scale) = Pose::nearest_rigid(&linear, translation)
            .ok_or("singular or not finite: no point can be placed by it")?;
        Ok((Placement::Matrix(*m), pose, Some(scale)))
    }

    /// A point in the project frame, or `None` where a projective matrix
    /// sends it to infinity.
    fn apply(&self, local: [f64; 3]) -> Option<[f64; 3]> {
        match self {
            Placement::Rigid(pose) => Some(pose.apply(local)),
            Placement::Matrix(m) => {
                let row = nalgebra::RowVector4::new(local[0], local[1], local[2], 1.0) * m;
                let w = row[3];
                let p = [row[0] / w, row[1] / w, row[2] / w];
                (w != 0.0 && p.iter().all(|v| v.is_finite())).then_some(p)
            }
        }
    }
}

impl<R: Read + Send> PtxReader<R> {
    pub fn new(read: R, origin: super::Origin, total: Option<u64>) -> PtxReader<R> {
        PtxReader {
            lines: Lines::new(read, origin.clone()),
            origin,
            total,
            block: None,
            setups: Vec::new(),
            skipped: SkipCounts::default(),
            text: LineBlock::default(),
        }
    }

    /// Reads a block header, or returns `None` at a clean end of file.
    fn read_header(&mut self) -> Result<Option<Block>, FileError> {
        let index = self.setups.len();
        let Some((_, first)) = self.lines.next_nonblank()? else {
            return Ok(None);
        };
        let first = first.to_vec();
        let origin = self.origin.clone();
        let at = |lines: &Lines<R>, msg: String| {
            origin.at_line(
                lines.line_number(),
                format!("PTX block {index} header: {msg}"),
            )
        };
        let columns = header_count(&first).map_err(|m| at(&self.lines, format!("columns: {m}")))?;
        let line = self.header_line()?;
        let rows = header_count(&line).map_err(|m| at(&self.lines, format!("rows: {m}")))?;
        let count = columns
            .checked_mul(rows)
            .ok_or_else(|| at(&self.lines, format!("{columns} × {rows} points overflows")))?;
        for what in [
            "scanner position",
            "scanner x axis",
            "scanner y axis",
            "scanner z axis",
        ] {
            let line = self.header_line()?;
            numbers::<3>(&line).map_err(|m| at(&self.lines, format!("{what}: {m}")))?;
        }
        let mut m = Matrix4::zeros();
        for r in 0..4 {
            let line = self.header_line()?;
            let row = numbers::<4>(&line)
                .map_err(|msg| at(&self.lines, format!("matrix row {}: {msg}", r + 1)))?;
            for (c, v) in row.iter().enumerate() {
                m[(r, c)] = *v;
            }
        }
        let (placement, pose, scale) =
            Placement::of(&m).map_err(|e| at(&self.lines, format!("matrix: {e}")))?;
        if let Some([sx, sy, sz]) = scale {
            tracing::warn!(
                "{}: PTX block {index}: the matrix is not rigid (scale {sx:.6} {sy:.6} {sz:.6}): \
                 points placed by it as it stands, the setup's pose is its rotation and translation",
                self.origin.0
            );
        }
        let setup = Arc::new(Setup {
            scale,
            ..Setup::new(index as u32, pose)
        });
        self.setups.push(setup.clone());
        Ok(Some(Block {
            batcher: Batcher::new(setup),
            remaining: count,
            layout: None,
            placement,
        }))
    }

    fn header_line(&mut self) -> Result<Vec<u8>, FileError> {
        match self.lines.next_line()? {
            Some((_, l)) => Ok(l.to_vec()),
            None => Err(self.origin.at_line(
                self.lines.line_number() + 1,
                "file ends inside a PTX block header",
            )),
        }
    }
}

fn header_count(line: &[u8]) -> Result<u64, String> {
    let mut f = [&b""[..]; MAX_FIELDS];
    match split_fields(line, &mut f) {
        1 => parse_u64(f[0]),
        n => Err(format!("expected one whole number, found {n} fields")),
    }
}

fn numbers<const N: usize>(line: &[u8]) -> Result<[f64; N], String> {
    let mut f = [&b""[..]; MAX_FIELDS];
    let n = split_fields(line, &mut f);
    if n != N {
        return Err(format!("expected {N} numbers, found {n} fields"));
    }
    let mut out = [0.0; N];
    for (o, field) in out.iter_mut().zip(f) {
        *o = parse_f64(field)?;
    }
    Ok(out)
}

impl<R: Read + Send> PointReader for PtxReader<R> {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        loop {
            if self.block.is_none() {
                match self.read_header()? {
                    Some(b) => self.block = Some(b),
                    None => return Ok(None),
                }
            }
            let Some(block) = self.block.as_mut() else {
                continue;
            };
            while block.remaining > 0 && !block.batcher.is_full() {
                let want = block.remaining.min(block.batcher.room() as u64) as usize;
                self.lines.next_lines(want, &mut self.text)?;
                if self.text.is_empty() {
                    return Err(self.origin.at_line(
                        self.lines.line_number() + 1,
                        format!(
                            "file ends with {} points of PTX block {} still to come",
                            block.remaining, block.batcher.setup.id
                        ),
                    ));
                }
                block.remaining -= self.text.len() as u64;
                let text = &self.text;
                let layout = match &block.layout {
                    Some(l) => l,
                    None => {
                        let mut f = [&b""[..]; MAX_FIELDS];
                        let n = split_fields(text.line(0), &mut f);
                        block.layout.insert(Layout::by_count(n).ok_or_else(|| {
                            self.origin.at_line(
                                text.first_line,
                                format!("PTX point: expected 3, 4 or 7 fields, found {n}"),
                            )
                        })?)
                    }
                };
                let placement = &block.placement;
                // Parsing is most of reading: lines go to every core, and
                // come back in file order.
                let points: Vec<Result<Option<Point>, String>> = (0..text.len())
                    .into_par_iter()
                    .with_min_len(4096)
                    .map(|k| {
                        let mut p = layout.parse(text.line(k))?;
                        if p.x == 0.0 && p.y == 0.0 && p.z == 0.0 {
                            return Ok(None);
                        }
                        match placement.apply(p.xyz()) {
                            Some(xyz) => [p.x, p.y, p.z] = xyz,
                            // Counted as non-finite by the batcher.
                            None => [p.x, p.y, p.z] = [f64::NAN; 3],
                        }
                        Ok(Some(p))
                    })
                    .collect();
                for (k, p) in points.into_iter().enumerate() {
                    let p = p.map_err(|m| {
                        self.origin
                            .at_line(text.first_line + k as u64, format!("PTX point: {m}"))
                    })?;
                    match p {
                        Some(p) => block.batcher.push(p, &mut self.skipped),
                        None => self.skipped.missing += 1,
                    }
                }
            }
            let done = block.remaining == 0;
            let batch = block.batcher.take();
            if done {
                self.block = None;
            }
            if batch.is_some() {
                return Ok(batch);
            }
        }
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
        self.setups.clone()
    }
}

/// A block header: grid size, scanner position and axes, and the matrix.
pub fn write_header<W: Write>(
    w: &mut W,
    pose: &Pose,
    columns: usize,
    rows: usize,
) -> std::io::Result<()> {
    let t = pose.translation;
    writeln!(w, "{columns}\n{rows}")?;
    writeln!(w, "{:.6} {:.6} {:.6}", t.x, t.y, t.z)?;
    for c in 0..3 {
        let a = pose.rotation.column(c);
        writeln!(w, "{:.9} {:.9} {:.9}", a[0], a[1], a[2])?;
    }
    let m = pose.to_row_major_ptx();
    for r in 0..4 {
        let p = if r < 3 { 9 } else { 6 };
        writeln!(
            w,
            "{:.p$} {:.p$} {:.p$} {:.p$}",
            m[(r, 0)],
            m[(r, 1)],
            m[(r, 2)],
            m[(r, 3)]
        )?;
    }
    Ok(())
}

/// A scanner's full grid, column by column: `None` cells are missing
/// returns, written as zero rows the way Cyclone writes them.
pub fn write_grid<W: Write>(
    w: &mut W,
    pose: &Pose,
    columns: usize,
    rows: usize,
    cells: impl Iterator<Item = Option<([f64; 3], f32)>>,
) -> std::io::Result<()> {
    write_header(w, pose, columns, rows)?;
    for cell in cells {
        match cell {
            Some(([x, y, z], i)) => writeln!(w, "{x:.6} {y:.6} {z:.6} {i:.6}")?,
            None => w.write_all(b"0 0 0 0.500000\n")?,
        }
    }
    Ok(())
}

/// One block per setup (one row of all its points); points go back to
/// scanner-local coordinates.
pub fn write<W: Write>(w: &mut W, scan: &Scan) -> std::io::Result<()> {
    for s in &scan.setups {
        write_header(w, &s.setup.pose, s.points.len(), 1)?;
        let with_intensity = s.points.iter().any(|p| p.intensity.is_some());
        let with_rgb = s.points.iter().any(|p| p.rgb.is_some());
        for ([x, y, z], p) in local_points(s) {
            write!(w, "{x:.6} {y:.6} {z:.6}")?;
            if with_intensity || with_rgb {
                write!(w, " {:.6}", p.intensity.unwrap_or(0.5))?;
            }
            if with_rgb {
                let [r, g, b] = p.rgb.unwrap_or([0, 0, 0]);
                write!(w, " {r} {g} {b}")?;
            }
            w.write_all(b"\n")?;
        }
    }
    Ok(())
}
