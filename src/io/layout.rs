//! Which column of a delimited point record holds what, shared by the text
//! formats (PTX, PTS, XYZ/CSV, ASCII PLY and PCD).

use super::text::{MAX_FIELDS, parse_channel, parse_f64, split_fields};
use crate::cloud::Point;

#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub xyz: [usize; 3],
    pub intensity: Option<usize>,
    pub rgb: Option<[usize; 3]>,
    /// Fields a record must have.
    pub fields: usize,
}

impl Layout {
    /// The usual layouts of headerless files, told apart by field count:
    /// `x y z`, `x y z i`, `x y z r g b`, `x y z i r g b`.
    pub fn by_count(n: usize) -> Option<Layout> {
        let (intensity, rgb) = match n {
            3 => (None, None),
            4 => (Some(3), None),
            6 => (None, Some([3, 4, 5])),
            7.. => (Some(3), Some([4, 5, 6])),
            _ => return None,
        };
        Some(Layout {
            xyz: [0, 1, 2],
            intensity,
            rgb,
            fields: n.min(7),
        })
    }

    /// Splits and parses one record. Coordinates are in the file's frame;
    /// intensity is the file's raw value.
    pub fn parse(&self, line: &[u8]) -> Result<Point, String> {
        let mut f = [&b""[..]; MAX_FIELDS];
        let n = split_fields(line, &mut f);
        if n < self.fields {
            return Err(format!("expected {} fields, found {}", self.fields, n));
        }
        let field = |i: usize| -> &[u8] { f.get(i).copied().unwrap_or_default() };
        let mut p = Point::new(
            parse_f64(field(self.xyz[0]))?,
            parse_f64(field(self.xyz[1]))?,
            parse_f64(field(self.xyz[2]))?,
        );
        if let Some(i) = self.intensity {
            p.intensity = Some(parse_f64(field(i))? as f32);
        }
        if let Some([r, g, b]) = self.rgb {
            p.rgb = Some([
                parse_channel(field(r))?,
                parse_channel(field(g))?,
                parse_channel(field(b))?,
            ]);
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seven_fields_are_xyz_intensity_rgb() {
        let l = Layout::by_count(7).unwrap();
        let p = l.parse(b"1 2 3 0.5 10 20 30").unwrap();
        assert_eq!((p.x, p.y, p.z), (1.0, 2.0, 3.0));
        assert_eq!(p.intensity, Some(0.5));
        assert_eq!(p.rgb, Some([10, 20, 30]));
        assert!(Layout::by_count(5).is_none());
    }

    #[test]
    fn short_record_says_how_many_fields() {
        let l = Layout::by_count(4).unwrap();
        assert_eq!(l.parse(b"1 2 3").unwrap_err(), "expected 4 fields, found 3");
    }
}
