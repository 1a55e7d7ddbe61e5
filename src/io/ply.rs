//! PLY (Stanford polygon format): ASCII, binary little and big endian. We
//! read the `vertex` element's `x y z` (float or double), an optional
//! intensity and `red green blue`; other elements are skipped.

use std::io::{Read, Write};
use std::sync::Arc;

use super::binary::{Body, Scalar};
use super::layout::Layout;
use super::text::{Lines, MAX_FIELDS, parse_u64, split_fields};
use super::{
    BATCH_POINTS, Batcher, FileError, Origin, PointReader, Progress, chunk_points, default_setup,
};
use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

const INTENSITY_NAMES: [&str; 4] = ["intensity", "scalar_intensity", "scalar_Intensity", "i"];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Binary { big_endian: bool },
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    /// `None` for a list property (variable size).
    properties: Vec<(String, Option<Scalar>)>,
}

/// Byte offsets and types of the vertex properties we use.
struct VertexLayout {
    record: usize,
    xyz: [(usize, Scalar); 3],
    intensity: Option<(usize, Scalar)>,
    rgb: Option<[(usize, Scalar); 3]>,
}

enum Source<R> {
    Ascii {
        lines: Lines<R>,
        layout: Layout,
    },
    Binary {
        body: Body<R>,
        layout: VertexLayout,
        big_endian: bool,
        buf: Vec<u8>,
    },
}

pub struct PlyReader<R> {
    source: Source<R>,
    remaining: u64,
    total: Option<u64>,
    batcher: Batcher,
    skipped: SkipCounts,
}

fn scalar(name: &str) -> Option<Scalar> {
    Some(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return None,
    })
}

/// Which vertex properties hold the coordinates, the intensity and the
/// colour (indices into the vertex element's properties).
struct Fields {
    xyz: [usize; 3],
    intensity: Option<usize>,
    rgb: Option<[usize; 3]>,
}

impl Fields {
    /// Of `vertex`; an error (at the vertex element's line, by `at`) if it
    /// lacks a coordinate or has one that is not floating point.
    fn of(vertex: &Element, at: impl Fn(String) -> FileError) -> Result<Fields, FileError> {
        let find = |names: &[&str]| {
            vertex
                .properties
                .iter()
                .position(|(n, _)| names.contains(&n.as_str()))
        };
        let mut xyz = [0usize; 3];
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let i = find(&[axis]).ok_or_else(|| at(format!("vertex has no property {axis}")))?;
            match vertex.properties[i].1 {
                Some(t) if t.is_float() => xyz[k] = i,
                Some(t) => {
                    return Err(at(format!(
                        "vertex property {axis} is {t:?}; x, y and z must be float or double"
                    )));
                }
                None => return Err(at(format!("vertex property {axis} is a list"))),
            }
        }
        let rgb = match (
            find(&["red", "r"]),
            find(&["green", "g"]),
            find(&["blue", "b"]),
        ) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        };
        Ok(Fields {
            xyz,
            intensity: find(&INTENSITY_NAMES),
            rgb,
        })
    }
}

impl<R: Read + Send> PlyReader<R> {
    pub fn new(read: R, origin: Origin, total: Option<u64>) -> Result<PlyReader<R>, FileError> {
        let mut lines = Lines::new(read, origin.clone());
        let (encoding, elements, vertex_line) = parse_header(&mut lines)?;
        let vi = elements
            .iter()
            .position(|e| e.name == "vertex")
            .ok_or_else(|| {
                origin.at_line(lines.line_number(), "PLY header has no vertex element")
            })?;
        let (before, vertex) = (&elements[..vi], &elements[vi]);
        let fields = Fields::of(vertex, |msg| origin.at_line(vertex_line, msg))?;
        let source = match encoding {
            Encoding::Ascii => ascii_source(lines, &origin, before, vertex, fields)?,
            Encoding::Binary { big_endian } => {
                binary_source(lines, &origin, before, vertex, fields, big_endian)?
            }
        };
        Ok(PlyReader {
            source,
            remaining: vertex.count,
            total,
            batcher: Batcher::new(default_setup(Pose::identity())),
            skipped: SkipCounts::default(),
        })
    }
}

/// The vertex lines of an ASCII body, past the lines of the elements
/// `before` them.
fn ascii_source<R: Read>(
    mut lines: Lines<R>,
    origin: &Origin,
    before: &[Element],
    vertex: &Element,
    fields: Fields,
) -> Result<Source<R>, FileError> {
    for e in before {
        for _ in 0..e.count {
            if lines.next_line()?.is_none() {
                return Err(origin.at_line(
                    lines.line_number() + 1,
                    format!("file ends inside element {}", e.name),
                ));
            }
        }
    }
    let layout = Layout {
        xyz: fields.xyz,
        intensity: fields.intensity,
        rgb: fields.rgb,
        fields: vertex.properties.len(),
    };
    Ok(Source::Ascii { lines, layout })
}

/// The vertex records of a binary body, past the records of the elements
/// `before` them (which must be of fixed size, as the vertex's must).
fn binary_source<R: Read>(
    lines: Lines<R>,
    origin: &Origin,
    before: &[Element],
    vertex: &Element,
    fields: Fields,
    big_endian: bool,
) -> Result<Source<R>, FileError> {
    let mut body = Body::after(lines, origin);
    for e in before {
        skip_element(&mut body, origin, e)?;
    }
    let record = fixed_size(vertex)
        .ok_or_else(|| origin.unsupported("vertex element has list properties"))?;
    let offsets: Vec<usize> = vertex
        .properties
        .iter()
        .scan(0, |off, (_, t)| {
            let here = *off;
            *off += t.map_or(0, Scalar::size);
            Some(here)
        })
        .collect();
    let typed = |i: usize| (offsets[i], vertex.properties[i].1.unwrap_or(Scalar::U8));
    let layout = VertexLayout {
        record,
        xyz: fields.xyz.map(typed),
        intensity: fields.intensity.map(typed),
        rgb: fields.rgb.map(|c| c.map(typed)),
    };
    Ok(Source::Binary {
        body,
        layout,
        big_endian,
        buf: Vec::new(),
    })
}

/// Reads past the records of element `e` in a binary body.
fn skip_element<R: Read>(
    body: &mut Body<R>,
    origin: &Origin,
    e: &Element,
) -> Result<(), FileError> {
    let size = fixed_size(e).ok_or_else(|| {
        origin.unsupported(format!(
            "element {} before vertex has list properties; \
             only fixed-size elements can precede vertex in binary PLY",
            e.name
        ))
    })?;
    let bytes = e
        .count
        .checked_mul(size as u64)
        .ok_or_else(|| origin.at_byte(body.offset(), "element size overflows"))?;
    let mut skip = vec![0u8; 1 << 16];
    let mut left = bytes;
    while left > 0 {
        let n = left.min(skip.len() as u64) as usize;
        body.read_exact(&mut skip[..n], &format!("element {}", e.name))?;
        left -= n as u64;
    }
    Ok(())
}

fn fixed_size(e: &Element) -> Option<usize> {
    e.properties.iter().map(|(_, t)| t.map(Scalar::size)).sum()
}

/// Returns the encoding, the elements, and the line of the vertex element.
fn parse_header<R: Read>(lines: &mut Lines<R>) -> Result<(Encoding, Vec<Element>, u64), FileError> {
    let origin = lines.origin().clone();
    match lines.next_line()? {
        Some((_, b"ply")) => {}
        _ => return Err(origin.at_line(1, "not a PLY file: first line must be \"ply\"")),
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut vertex_line = 0;
    loop {
        let Some((n, line)) = lines.next_line()? else {
            return Err(origin.at_line(lines.line_number() + 1, "file ends before end_header"));
        };
        let mut f = [&b""[..]; MAX_FIELDS];
        let count = split_fields(line, &mut f).min(MAX_FIELDS);
        let words: Vec<String> = f[..count]
            .iter()
            .map(|w| String::from_utf8_lossy(w).into_owned())
            .collect();
        match words.first().map(String::as_str) {
            Some("end_header") => break,
            Some("comment" | "obj_info") | None => {}
            Some("format") => {
                encoding = Some(match words.get(1).map(String::as_str) {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Binary { big_endian: false },
                    Some("binary_big_endian") => Encoding::Binary { big_endian: true },
                    other => return Err(origin.at_line(n, format!("unknown PLY format {other:?}"))),
                })
            }
            Some("element") => {
                let (Some(name), Some(c)) = (words.get(1), words.get(2)) else {
                    return Err(origin.at_line(n, "element needs a name and a count"));
                };
                let count = parse_u64(c.as_bytes()).map_err(|m| origin.at_line(n, m))?;
                if name == "vertex" {
                    vertex_line = n;
                }
                elements.push(Element {
                    name: name.clone(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(e) = elements.last_mut() else {
                    return Err(origin.at_line(n, "property before any element"));
                };
                let (ty, name) = match words.as_slice() {
                    [_, list, _, _, name] if list == "list" => (None, name),
                    [_, ty, name] => {
                        let t = scalar(ty).ok_or_else(|| {
                            origin.at_line(n, format!("unknown PLY property type {ty:?}"))
                        })?;
                        (Some(t), name)
                    }
                    _ => return Err(origin.at_line(n, "malformed property line")),
                };
                e.properties.push((name.clone(), ty));
            }
            Some(other) => {
                return Err(origin.at_line(n, format!("unknown PLY header keyword {other:?}")));
            }
        }
    }
    let encoding = encoding
        .ok_or_else(|| origin.at_line(lines.line_number(), "PLY header has no format line"))?;
    Ok((encoding, elements, vertex_line))
}

impl<R: Read + Send> PointReader for PlyReader<R> {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        // Loop: a chunk may hold only non-finite points.
        while self.remaining > 0 {
            self.read_chunk()?;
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
        let done = match &self.source {
            Source::Ascii { lines, .. } => lines.bytes_consumed(),
            Source::Binary { body, .. } => body.offset(),
        };
        Progress {
            done,
            total: self.total,
        }
    }

    fn setups(&self) -> Vec<Arc<Setup>> {
        vec![self.batcher.setup.clone()]
    }
}

impl<R: Read + Send> PlyReader<R> {
    fn read_chunk(&mut self) -> Result<(), FileError> {
        let n = match &self.source {
            Source::Binary { layout, .. } => chunk_points(layout.record, self.remaining),
            Source::Ascii { .. } => self.remaining.min(BATCH_POINTS as u64) as usize,
        };
        match &mut self.source {
            Source::Ascii { lines, layout } => {
                let origin = lines.origin().clone();
                for _ in 0..n {
                    let Some((line_no, line)) = lines.next_line()? else {
                        return Err(origin.at_line(
                            lines.line_number() + 1,
                            format!("file ends with {} vertices still to come", self.remaining),
                        ));
                    };
                    let p = layout.parse(line).map_err(|m| origin.at_line(line_no, m))?;
                    self.remaining -= 1;
                    self.batcher.push(p, &mut self.skipped);
                }
            }
            Source::Binary {
                body,
                layout,
                big_endian,
                buf,
            } => {
                buf.resize(n * layout.record, 0);
                let what = format!("{} vertices of {} bytes", self.remaining, layout.record);
                body.read_exact(buf, &what)?;
                let be = *big_endian;
                for rec in buf.chunks_exact(layout.record) {
                    let get = |(off, t): (usize, Scalar)| t.decode(&rec[off..], be);
                    let [x, y, z] = layout.xyz.map(get);
                    let p = Point {
                        x,
                        y,
                        z,
                        intensity: layout.intensity.map(|i| get(i) as f32),
                        rgb: layout
                            .rgb
                            .map(|c| c.map(|ch| get(ch).clamp(0.0, 255.0) as u8)),
                    };
                    self.batcher.push(p, &mut self.skipped);
                }
                self.remaining -= n as u64;
            }
        }
        Ok(())
    }
}

/// Doubles for coordinates (f32 loses millimetres at survey magnitudes),
/// float intensity, uchar colour.
pub fn write<W: Write>(w: &mut W, scan: &Scan, ascii: bool) -> std::io::Result<()> {
    let with_intensity = scan.has_intensity();
    let with_rgb = scan.has_rgb();
    let format = if ascii {
        "ascii"
    } else {
        "binary_little_endian"
    };
    writeln!(w, "ply\nformat {format} 1.0\ncomment written by fenestra")?;
    writeln!(w, "element vertex {}", scan.point_count())?;
    writeln!(w, "property double x\nproperty double y\nproperty double z")?;
    if with_intensity {
        writeln!(w, "property float intensity")?;
    }
    if with_rgb {
        writeln!(
            w,
            "property uchar red\nproperty uchar green\nproperty uchar blue"
        )?;
    }
    writeln!(w, "end_header")?;
    for p in scan.points() {
        let i = p.intensity.unwrap_or(0.0);
        let rgb = p.rgb.unwrap_or([0, 0, 0]);
        if ascii {
            write!(w, "{:.6} {:.6} {:.6}", p.x, p.y, p.z)?;
            if with_intensity {
                write!(w, " {i}")?;
            }
            if with_rgb {
                write!(w, " {} {} {}", rgb[0], rgb[1], rgb[2])?;
            }
            w.write_all(b"\n")?;
        } else {
            for v in p.xyz() {
                w.write_all(&v.to_le_bytes())?;
            }
            if with_intensity {
                w.write_all(&i.to_le_bytes())?;
            }
            if with_rgb {
                w.write_all(&rgb)?;
            }
        }
    }
    Ok(())
}
