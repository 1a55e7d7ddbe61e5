//! PCL's PCD (v0.7, v0.6): a text header (`FIELDS SIZE TYPE COUNT WIDTH
//! HEIGHT VIEWPOINT POINTS DATA`), then ascii lines, binary records, or
//! binary_compressed: two u32 sizes and one LZF block holding the fields
//! one after another (structure of arrays). VIEWPOINT is the sensor's
//! pose; points are stored in the project frame and are not moved by it.

use std::io::{Read, Write};
use std::sync::Arc;

use super::binary::{Body, Scalar};
use super::text::{Lines, MAX_FIELDS, parse_f64, parse_u64, split_fields};
use super::{Batcher, FileError, Origin, PointReader, Progress, chunk_points};
use crate::cloud::{Batch, Point, Pose, Scan, Setup, SkipCounts};

/// LZF never expands more than this (a 3-byte back-reference of 264
/// bytes), so a larger claimed size is corruption, not data.
const LZF_MAX_RATIO: u64 = 90;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    Binary,
    Compressed,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    scalar: Scalar,
    count: usize,
}

impl Field {
    fn bytes(&self) -> usize {
        self.scalar.size() * self.count
    }
}

#[derive(Debug, Clone, Copy)]
enum Channel {
    Xyz(usize),
    Intensity,
    Rgb,
}

struct Header {
    fields: Vec<Field>,
    points: u64,
    viewpoint: Pose,
    encoding: Encoding,
}

enum Source<R> {
    Ascii(Lines<R>),
    Binary {
        body: Body<R>,
        buf: Vec<u8>,
    },
    /// The decompressed block, and the absolute offset of the compressed one.
    Compressed {
        data: Vec<u8>,
        offset: u64,
    },
}

pub struct PcdReader<R> {
    source: Source<R>,
    fields: Vec<Field>,
    /// Which field feeds which channel, by field index.
    channels: Vec<(usize, Channel)>,
    record: usize,
    points: u64,
    next: u64,
    total: Option<u64>,
    batcher: Batcher,
    skipped: SkipCounts,
}

fn scalar(ty: &str, size: u64) -> Option<Scalar> {
    Some(match (ty, size) {
        ("F", 4) => Scalar::F32,
        ("F", 8) => Scalar::F64,
        ("I", 1) => Scalar::I8,
        ("I", 2) => Scalar::I16,
        ("I", 4) => Scalar::I32,
        ("I", 8) => Scalar::I64,
        ("U", 1) => Scalar::U8,
        ("U", 2) => Scalar::U16,
        ("U", 4) => Scalar::U32,
        ("U", 8) => Scalar::U64,
        _ => return None,
    })
}

fn parse_header<R: Read>(lines: &mut Lines<R>) -> Result<Header, FileError> {
    let origin = lines.origin().clone();
    let mut keys = HeaderKeys::default();
    loop {
        let Some((n, line)) = lines.next_line()? else {
            return Err(origin.at_line(lines.line_number() + 1, "file ends before the DATA line"));
        };
        if line.first() == Some(&b'#') || line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let mut f = [&b""[..]; MAX_FIELDS];
        let count = split_fields(line, &mut f);
        if count == 0 {
            // Only separators: as good as blank.
            continue;
        }
        if count > MAX_FIELDS && !line.starts_with(b"VIEWPOINT") {
            return Err(origin.unsupported(format!(
                "line {n}: more than {MAX_FIELDS} PCD fields are not supported"
            )));
        }
        let key = String::from_utf8_lossy(f[0]).into_owned();
        let values: Vec<String> = f[1..count.min(MAX_FIELDS)]
            .iter()
            .map(|v| String::from_utf8_lossy(v).into_owned())
            .collect();
        let at = |m: String| origin.at_line(n, m);
        if key == "DATA" {
            let encoding = match values.first().map(String::as_str) {
                Some("ascii") => Encoding::Ascii,
                Some("binary") => Encoding::Binary,
                Some("binary_compressed") => Encoding::Compressed,
                other => return Err(at(format!("unknown DATA encoding {other:?}"))),
            };
            return keys.header(encoding).map_err(at);
        }
        keys.take(&key, values).map_err(at)?;
    }
}

/// The header's keywords before its DATA line, as given.
#[derive(Default)]
struct HeaderKeys {
    names: Vec<String>,
    sizes: Vec<u64>,
    types: Vec<String>,
    counts: Option<Vec<u64>>,
    width: Option<u64>,
    height: Option<u64>,
    points: Option<u64>,
    viewpoint: Option<Pose>,
}

impl HeaderKeys {
    /// One keyword line; the error says what was wrong with it.
    fn take(&mut self, key: &str, values: Vec<String>) -> Result<(), String> {
        let ints = |values: &[String]| -> Result<Vec<u64>, String> {
            values
                .iter()
                .map(|v| parse_u64(v.as_bytes()).map_err(|m| format!("{key}: {m}")))
                .collect()
        };
        let one = |values: &[String]| -> Result<u64, String> {
            match ints(values)?.as_slice() {
                [v] => Ok(*v),
                _ => Err(format!("{key} takes one whole number")),
            }
        };
        match key {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => self.names = values,
            "SIZE" => self.sizes = ints(&values)?,
            "TYPE" => self.types = values,
            "COUNT" => self.counts = Some(ints(&values)?),
            "WIDTH" => self.width = Some(one(&values)?),
            "HEIGHT" => self.height = Some(one(&values)?),
            "POINTS" => self.points = Some(one(&values)?),
            "VIEWPOINT" => self.viewpoint = Some(viewpoint(&values)?),
            _ => return Err(format!("unknown PCD header keyword {key:?}")),
        }
        Ok(())
    }

    /// The header, at its DATA line.
    fn header(self, encoding: Encoding) -> Result<Header, String> {
        let names = &self.names;
        let counts = self.counts.unwrap_or_else(|| vec![1; names.len()]);
        let (sizes, types) = (&self.sizes, &self.types);
        if sizes.len() != names.len() || types.len() != names.len() || counts.len() != names.len() {
            return Err(format!(
                "FIELDS has {} entries but SIZE {}, TYPE {}, COUNT {}",
                names.len(),
                sizes.len(),
                types.len(),
                counts.len()
            ));
        }
        let mut fields = Vec::new();
        for i in 0..names.len() {
            let scalar = scalar(&types[i], sizes[i]).ok_or_else(|| {
                format!(
                    "field {}: no PCD type {} of size {}",
                    names[i], types[i], sizes[i]
                )
            })?;
            if counts[i] == 0 || counts[i] > 1 << 16 {
                return Err(format!(
                    "field {}: COUNT {} out of range",
                    names[i], counts[i]
                ));
            }
            fields.push(Field {
                name: names[i].clone(),
                scalar,
                count: counts[i] as usize,
            });
        }
        let grid = match (self.width, self.height) {
            (Some(w), Some(h)) => w.checked_mul(h),
            (Some(w), None) => Some(w),
            _ => None,
        };
        let points = match (self.points, grid) {
            (Some(p), Some(g)) if p != g => {
                return Err(format!("POINTS {p} differs from WIDTH × HEIGHT = {g}"));
            }
            (Some(p), _) | (None, Some(p)) => p,
            (None, None) => return Err("header gives neither POINTS nor WIDTH".into()),
        };
        Ok(Header {
            fields,
            points,
            viewpoint: self.viewpoint.unwrap_or_else(Pose::identity),
            encoding,
        })
    }
}

/// VIEWPOINT's `tx ty tz qw qx qy qz`.
fn viewpoint(values: &[String]) -> Result<Pose, String> {
    let v: Vec<f64> = values
        .iter()
        .map(|v| parse_f64(v.as_bytes()))
        .collect::<Result<_, _>>()
        .map_err(|m| format!("VIEWPOINT: {m}"))?;
    match v.as_slice() {
        [tx, ty, tz, qw, qx, qy, qz] => {
            Ok(Pose::from_quaternion(*qw, *qx, *qy, *qz, [*tx, *ty, *tz]))
        }
        _ => Err("VIEWPOINT takes 7 numbers: tx ty tz qw qx qy qz".into()),
    }
}

/// The fields that hold the coordinates, the intensity and the colour,
/// by index; an error (at `line`) if a coordinate is missing.
fn channels_of(
    fields: &[Field],
    origin: &Origin,
    line: u64,
) -> Result<Vec<(usize, Channel)>, FileError> {
    let mut channels = Vec::new();
    for (i, f) in fields.iter().enumerate() {
        let ch = match f.name.as_str() {
            "x" => Channel::Xyz(0),
            "y" => Channel::Xyz(1),
            "z" => Channel::Xyz(2),
            "intensity" => Channel::Intensity,
            "rgb" | "rgba" if f.scalar.size() == 4 => Channel::Rgb,
            _ => continue,
        };
        channels.push((i, ch));
    }
    for axis in 0..3 {
        if !channels
            .iter()
            .any(|(_, c)| matches!(c, Channel::Xyz(a) if *a == axis))
        {
            return Err(origin.at_line(line, format!("PCD has no field {}", ["x", "y", "z"][axis])));
        }
    }
    Ok(channels)
}

/// A `binary_compressed` body: its sizes checked against the header's
/// `points` of `record` bytes each, its one LZF block unpacked.
fn compressed_source<R: Read>(
    lines: Lines<R>,
    origin: &Origin,
    points: u64,
    record: usize,
) -> Result<Source<R>, FileError> {
    let mut body = Body::after(lines, origin);
    let consumed = body.offset();
    let mut sizes = [0u8; 8];
    body.read_exact(&mut sizes, "the binary_compressed sizes")?;
    let compressed = u64::from(le_u32(&sizes[..4]));
    let uncompressed = u64::from(le_u32(&sizes[4..]));
    let expected = points.saturating_mul(record as u64);
    if uncompressed != expected {
        return Err(origin.at_byte(
            consumed + 4,
            format!(
                "uncompressed size {uncompressed} differs from {points} points × {record} bytes = {expected}"
            ),
        ));
    }
    if uncompressed > compressed.saturating_mul(LZF_MAX_RATIO) + 64 {
        return Err(origin.at_byte(
            consumed,
            format!("compressed size {compressed} cannot hold {uncompressed} bytes"),
        ));
    }
    let offset = body.offset();
    let packed = body.read_vec(compressed, "the LZF block")?;
    let data = if uncompressed == 0 {
        Vec::new()
    } else {
        lzf::decompress(&packed, uncompressed as usize).map_err(|e| {
            origin.at_byte(
                offset,
                format!("corrupt LZF block of {compressed} bytes: {e}"),
            )
        })?
    };
    if data.len() as u64 != uncompressed {
        return Err(origin.at_byte(
            offset,
            format!(
                "LZF block holds {} bytes, header says {uncompressed}",
                data.len()
            ),
        ));
    }
    Ok(Source::Compressed { data, offset })
}

impl<R: Read + Send> PcdReader<R> {
    pub fn new(read: R, origin: Origin, total: Option<u64>) -> Result<PcdReader<R>, FileError> {
        let mut lines = Lines::new(read, origin.clone());
        let header = parse_header(&mut lines)?;
        let channels = channels_of(&header.fields, &origin, lines.line_number())?;
        let record: usize = header.fields.iter().map(Field::bytes).sum();
        let source = match header.encoding {
            Encoding::Ascii => Source::Ascii(lines),
            Encoding::Binary => Source::Binary {
                body: Body::after(lines, &origin),
                buf: Vec::new(),
            },
            Encoding::Compressed => compressed_source(lines, &origin, header.points, record)?,
        };
        Ok(PcdReader {
            source,
            fields: header.fields,
            channels,
            record,
            points: header.points,
            next: 0,
            total,
            batcher: Batcher::new(Arc::new(Setup::new(0, header.viewpoint))),
            skipped: SkipCounts::default(),
        })
    }

    fn read_chunk(&mut self) -> Result<(), FileError> {
        let PcdReader {
            source,
            fields,
            channels,
            record,
            points,
            next,
            batcher,
            skipped,
            ..
        } = self;
        let n = chunk_points(*record, *points - *next);
        let left = *points - *next;
        match source {
            Source::Ascii(lines) => {
                let starts = running_offsets(fields, |f| f.count);
                let width: usize = fields.iter().map(|f| f.count).sum();
                let mut values = [0.0f64; MAX_FIELDS];
                let origin = lines.origin().clone();
                for _ in 0..n {
                    let Some((line_no, line)) = lines.next_nonblank()? else {
                        return Err(origin.at_line(
                            lines.line_number() + 1,
                            format!("file ends with {left} of {points} points still to come"),
                        ));
                    };
                    let mut f = [&b""[..]; MAX_FIELDS];
                    let count = split_fields(line, &mut f);
                    if count != width || width > MAX_FIELDS {
                        return Err(origin
                            .at_line(line_no, format!("expected {width} values, found {count}")));
                    }
                    for (v, field) in values.iter_mut().zip(&f[..count]) {
                        *v = parse_f64(field).map_err(|m| origin.at_line(line_no, m))?;
                    }
                    let p = make_point(
                        channels,
                        |i| values[starts[i]],
                        |i| {
                            // PCL writes packed colour as the float with those bits.
                            let v = values[starts[i]];
                            if fields[i].scalar == Scalar::F32 {
                                (v as f32).to_bits()
                            } else {
                                v as u32
                            }
                        },
                    );
                    batcher.push(p, skipped);
                }
            }
            Source::Binary { body, buf } => {
                buf.resize(n * *record, 0);
                body.read_exact(buf, &format!("{left} points of {record} bytes"))?;
                let offsets = running_offsets(fields, Field::bytes);
                for rec in buf.chunks_exact(*record) {
                    let at = |i: usize| &rec[offsets[i]..];
                    let p = make_point(
                        channels,
                        |i| fields[i].scalar.decode(at(i), false),
                        |i| le_u32(at(i)),
                    );
                    batcher.push(p, skipped);
                }
            }
            Source::Compressed { data, .. } => {
                // Field i of point k is at points × (bytes of fields before i) + k × size.
                let total = *points as usize;
                let starts = running_offsets(fields, |f| f.bytes() * total);
                for k in *next as usize..*next as usize + n {
                    let at = |i: usize| &data[starts[i] + k * fields[i].bytes()..];
                    let p = make_point(
                        channels,
                        |i| fields[i].scalar.decode(at(i), false),
                        |i| le_u32(at(i)),
                    );
                    batcher.push(p, skipped);
                }
            }
        }
        *next += n as u64;
        Ok(())
    }
}

fn running_offsets(fields: &[Field], size: impl Fn(&Field) -> usize) -> Vec<usize> {
    fields
        .iter()
        .scan(0, |s, f| {
            let here = *s;
            *s += size(f);
            Some(here)
        })
        .collect()
}

fn le_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

fn make_point(
    channels: &[(usize, Channel)],
    get: impl Fn(usize) -> f64,
    rgb_bits: impl Fn(usize) -> u32,
) -> Point {
    let mut p = Point::new(0.0, 0.0, 0.0);
    for &(i, ch) in channels {
        match ch {
            Channel::Xyz(0) => p.x = get(i),
            Channel::Xyz(1) => p.y = get(i),
            Channel::Xyz(_) => p.z = get(i),
            Channel::Intensity => p.intensity = Some(get(i) as f32),
            Channel::Rgb => {
                let v = rgb_bits(i);
                p.rgb = Some([(v >> 16) as u8, (v >> 8) as u8, v as u8]);
            }
        }
    }
    p
}

impl<R: Read + Send> PointReader for PcdReader<R> {
    fn next_batch(&mut self) -> Result<Option<Batch>, FileError> {
        while self.next < self.points {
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
            Source::Ascii(lines) => lines.bytes_consumed(),
            Source::Binary { body, .. } => body.offset(),
            Source::Compressed { offset, .. } => {
                offset
                    + self.total.unwrap_or(0).saturating_sub(*offset) * self.next
                        / self.points.max(1)
            }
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

/// Doubles for coordinates, float intensity, PCL's packed float `rgb`.
/// VIEWPOINT carries the pose of a single-setup scan.
pub fn write<W: Write>(w: &mut W, scan: &Scan, encoding: Encoding) -> std::io::Result<()> {
    let fields = Written {
        intensity: scan.has_intensity(),
        rgb: scan.has_rgb(),
    };
    write_header(w, scan, &fields)?;
    match encoding {
        Encoding::Ascii => write_ascii(w, scan, &fields),
        Encoding::Binary => {
            writeln!(w, "DATA binary")?;
            let mut data = Vec::new();
            for p in scan.points() {
                for f in 0..fields.count() {
                    fields.record(p, f, &mut data);
                }
            }
            w.write_all(&data)
        }
        Encoding::Compressed => {
            writeln!(w, "DATA binary_compressed")?;
            // Field by field: each column of values compresses on its own.
            let mut data = Vec::new();
            for f in 0..fields.count() {
                for p in scan.points() {
                    fields.record(p, f, &mut data);
                }
            }
            let packed = compress(&data);
            w.write_all(&(packed.len() as u32).to_le_bytes())?;
            w.write_all(&(data.len() as u32).to_le_bytes())?;
            w.write_all(&packed)
        }
    }
}

/// A written field's name, SIZE and TYPE.
type Column = (&'static str, &'static str, &'static str);

/// The fields a written file has beyond x, y, z.
struct Written {
    intensity: bool,
    rgb: bool,
}

impl Written {
    /// FIELDS, SIZE and TYPE of each.
    fn columns(&self) -> Vec<Column> {
        let mut columns = vec![("x", "8", "F"), ("y", "8", "F"), ("z", "8", "F")];
        if self.intensity {
            columns.push(("intensity", "4", "F"));
        }
        if self.rgb {
            columns.push(("rgb", "4", "F"));
        }
        columns
    }

    fn count(&self) -> usize {
        3 + usize::from(self.intensity) + usize::from(self.rgb)
    }

    /// Field `field` of `p`, little-endian, onto `out`.
    fn record(&self, p: &Point, field: usize, out: &mut Vec<u8>) {
        match field {
            0..=2 => out.extend_from_slice(&p.xyz()[field].to_le_bytes()),
            3 if self.intensity => out.extend_from_slice(&p.intensity.unwrap_or(0.0).to_le_bytes()),
            _ => out.extend_from_slice(&packed_rgb(p).to_le_bytes()),
        }
    }
}

/// PCL's `rgb`: 0x00RRGGBB in a float's bits.
fn packed_rgb(p: &Point) -> u32 {
    let [r, g, b] = p.rgb.unwrap_or([0, 0, 0]);
    (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
}

/// Everything before DATA.
fn write_header<W: Write>(w: &mut W, scan: &Scan, fields: &Written) -> std::io::Result<()> {
    let n = scan.point_count();
    let columns = fields.columns();
    let joined =
        |pick: fn(&Column) -> &'static str| columns.iter().map(pick).collect::<Vec<_>>().join(" ");
    let pose = match scan.setups.as_slice() {
        [only] => only.setup.pose,
        _ => Pose::identity(),
    };
    let [qw, qx, qy, qz] = pose.quaternion();
    let t = pose.translation;
    writeln!(
        w,
        "# .PCD v0.7 - Point Cloud Data file format, written by fenestra"
    )?;
    writeln!(
        w,
        "VERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}",
        joined(|c| c.0),
        joined(|c| c.1),
        joined(|c| c.2),
        vec!["1"; columns.len()].join(" ")
    )?;
    writeln!(
        w,
        "WIDTH {n}\nHEIGHT 1\nVIEWPOINT {} {} {} {} {} {} {}\nPOINTS {n}",
        t.x, t.y, t.z, qw, qx, qy, qz
    )
}

/// DATA ascii and a line per point.
fn write_ascii<W: Write>(w: &mut W, scan: &Scan, fields: &Written) -> std::io::Result<()> {
    writeln!(w, "DATA ascii")?;
    for p in scan.points() {
        write!(w, "{:.6} {:.6} {:.6}", p.x, p.y, p.z)?;
        if fields.intensity {
            write!(w, " {}", p.intensity.unwrap_or(0.0))?;
        }
        if fields.rgb {
            // Shortest representation round-trips the float's bits.
            write!(w, " {:e}", f32::from_bits(packed_rgb(p)))?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// LZF, falling back to literal runs (valid LZF) when the data does not
/// compress, which the `lzf` crate reports as an error.
fn compress(data: &[u8]) -> Vec<u8> {
    if data.is_empty() {
        return Vec::new();
    }
    lzf::compress(data).unwrap_or_else(|_| {
        let mut out = Vec::with_capacity(data.len() + data.len() / 32 + 1);
        for run in data.chunks(32) {
            out.push((run.len() - 1) as u8);
            out.extend_from_slice(run);
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header_error(text: &str) -> String {
        let mut lines = Lines::new(text.as_bytes(), Origin::new("h.pcd"));
        match parse_header(&mut lines) {
            Ok(_) => panic!("{text:?} parsed"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_bad_header_line_is_named_by_its_number_and_what_it_held() {
        let start = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
        let e = header_error(&format!("{start}COLOUR 3\n"));
        assert!(e.contains("line 6") && e.contains("\"COLOUR\""), "{e}");
        let e = header_error(&format!("{start}WIDTH 3 4\n"));
        assert!(
            e.contains("line 6") && e.contains("WIDTH takes one whole number"),
            "{e}"
        );
        let e = header_error(&format!("{start}VIEWPOINT 0 0 0 1 0 0\n"));
        assert!(e.contains("line 6") && e.contains("7 numbers"), "{e}");
        let e = header_error(&format!("{start}WIDTH 3\nDATA zip\n"));
        assert!(e.contains("line 7") && e.contains("\"zip\""), "{e}");
        let e = header_error(&format!("{start}COUNT 1 1\nWIDTH 3\nDATA ascii\n"));
        assert!(e.contains("line 8") && e.contains("COUNT 2"), "{e}");
    }
}
