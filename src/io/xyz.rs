//! Plain XYZ / TXT / CSV: one point per line, `x y z [intensity]` (or the
//! columns an optional header line names), separated by whitespace or
//! commas. Project-frame coordinates; intensity kept as written.

use std::io::{Read, Write};
use std::sync::Arc;

use super::layout::Layout;
use super::text::{Lines, MAX_FIELDS, parse_f64, split_fields};
use super::{Batcher, FileError, PointReader, Progress, default_setup};
use crate::cloud::{Batch, Pose, Scan, Setup, SkipCounts};

pub struct XyzReader<R> {
    lines: Lines<R>,
    origin: super::Origin,
    total: Option<u64>,
    batcher: Batcher,
    layout: Option<Layout>,
    skipped: SkipCounts,
}

impl<R: Read + Send> XyzReader<R> {
    pub fn new(read: R, origin: super::Origin, total: Option<u64>) -> XyzReader<R> {
        XyzReader {
            lines: Lines::new(read, origin.clone()),
            origin,
            total,
            batcher: Batcher::new(default_setup(Pose::identity())),
            layout: None,
            skipped: SkipCounts::default(),
        }
    }
}

/// A header names the columns; `//X,Y,Z,Intensity` (CloudCompare) and
/// `# x y z` are both accepted. `None` when the names lack x, y or z.
fn layout_from_header(fields: &[&[u8]]) -> Option<Layout> {
    let names: Vec<String> = fields
        .iter()
        .map(|f| {
            String::from_utf8_lossy(f)
                .trim_start_matches(['/', '#'])
                .to_ascii_lowercase()
        })
        .collect();
    let find = |alts: &[&str]| names.iter().position(|n| alts.contains(&n.as_str()));
    let xyz = [find(&["x"])?, find(&["y"])?, find(&["z"])?];
    let intensity = find(&["intensity", "i", "scalar_intensity"]);
    let rgb = match (
        find(&["r", "red"]),
        find(&["g", "green"]),
        find(&["b", "blue"]),
    ) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    let fields = xyz
        .iter()
        .chain(intensity.iter())
        .chain(rgb.iter().flatten())
        .max()
        .map_or(3, |m| m + 1);
    Some(Layout {
        xyz,
        intensity,
        rgb,
        fields,
    })
}

impl<R: Read + Send> PointReader for XyzReader<R> {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        while !self.batcher.is_full() {
            let Some((line_no, line)) = self.lines.next_nonblank()? else {
                break;
            };
            let origin = &self.origin;
            let layout = match &self.layout {
                Some(l) => l,
                None => {
                    let mut f = [&b""[..]; MAX_FIELDS];
                    let n = split_fields(line, &mut f).min(MAX_FIELDS);
                    let numeric = f[..n].iter().all(|x| parse_f64(x).is_ok());
                    if !numeric && line_no == 1 {
                        let layout = layout_from_header(&f[..n]).ok_or_else(|| {
                            origin.at_line(1, "header line names no x, y and z columns")
                        })?;
                        self.layout = Some(layout);
                        continue;
                    }
                    // A fifth column after intensity is some other scalar.
                    let usable = if n == 5 { 4 } else { n };
                    let layout = Layout::by_count(usable).ok_or_else(|| {
                        origin.at_line(
                            line_no,
                            format!("expected x y z [intensity] [r g b], found {n} fields"),
                        )
                    })?;
                    self.layout.insert(layout)
                }
            };
            let p = layout.parse(line).map_err(|m| origin.at_line(line_no, m))?;
            self.batcher.push(p, &mut self.skipped);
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

pub fn write<W: Write>(w: &mut W, scan: &Scan, sep: u8, header: bool) -> std::io::Result<()> {
    let sep = sep as char;
    let with_intensity = scan.has_intensity();
    let with_rgb = scan.has_rgb();
    if header {
        write!(w, "x{sep}y{sep}z")?;
        if with_intensity {
            write!(w, "{sep}intensity")?;
        }
        if with_rgb {
            write!(w, "{sep}r{sep}g{sep}b")?;
        }
        w.write_all(b"\n")?;
    }
    for p in scan.points() {
        write!(w, "{:.6}{sep}{:.6}{sep}{:.6}", p.x, p.y, p.z)?;
        if with_intensity {
            write!(w, "{sep}{}", p.intensity.unwrap_or(0.0))?;
        }
        if with_rgb {
            let [r, g, b] = p.rgb.unwrap_or([0, 0, 0]);
            write!(w, "{sep}{r}{sep}{g}{sep}{b}")?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}
