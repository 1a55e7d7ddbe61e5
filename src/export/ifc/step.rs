//! The part of the STEP physical file format (ISO 10303-21) that writing
//! IFC needs: numbered entity instances whose parameters are references,
//! numbers, strings, enumerations, lists and typed values, and the file
//! around them. It formats text only; no I/O.

use std::fmt::Write;

/// An instance already written: `#n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ref(u32);

/// One parameter of an entity instance.
#[derive(Debug, Clone, PartialEq)]
pub enum Param {
    /// `$`: an optional parameter left out.
    Null,
    /// `*`: a parameter a subtype derives.
    Derived,
    Int(i64),
    Real(f64),
    Str(String),
    /// `.NAME.`
    Enum(&'static str),
    Ref(Ref),
    List(Vec<Param>),
    /// `IFCLABEL('x')`: a value of a defined type, where a select needs it.
    Typed(&'static str, Box<Param>),
}

impl From<Ref> for Param {
    fn from(r: Ref) -> Param {
        Param::Ref(r)
    }
}

impl From<f64> for Param {
    fn from(x: f64) -> Param {
        Param::Real(x)
    }
}

impl From<&str> for Param {
    fn from(s: &str) -> Param {
        Param::Str(s.to_string())
    }
}

impl From<String> for Param {
    fn from(s: String) -> Param {
        Param::Str(s)
    }
}

impl<T: Into<Param>> From<Vec<T>> for Param {
    fn from(items: Vec<T>) -> Param {
        Param::List(items.into_iter().map(Into::into).collect())
    }
}

/// A list of reals: a point or a direction.
pub fn reals<const N: usize>(xs: [f64; N]) -> Param {
    Param::List(xs.into_iter().map(Param::Real).collect())
}

/// A real as STEP wants it: always a decimal point, an exponent as `E`.
/// STEP has no NaN or infinity; they are written as 0.
fn real(out: &mut String, x: f64) {
    let x = if x.is_finite() { x } else { 0.0 };
    // Clean away -0 and the last bit of noise: a nanometre is plenty.
    let x = if x.abs() < 1e-12 { 0.0 } else { x };
    // Debug prints `1.0`, `2.5`, `1e-5`, `3e20`: only an exponent's
    // mantissa may lack the point.
    let text = format!("{x:?}").to_ascii_uppercase();
    match text.split_once('E') {
        Some((mantissa, exp)) if !mantissa.contains('.') => {
            let _ = write!(out, "{mantissa}.0E{exp}");
        }
        _ => out.push_str(&text),
    }
}

/// A string: quotes and backslashes doubled, anything outside printable
/// ASCII as `\X2\` UTF-16 code units `\X0\`.
fn string(out: &mut String, s: &str) {
    out.push('\'');
    for c in s.chars() {
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            _ => {
                out.push_str("\\X2\\");
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    let _ = write!(out, "{u:04X}");
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
}

fn param(out: &mut String, p: &Param) {
    match p {
        Param::Null => out.push('$'),
        Param::Derived => out.push('*'),
        Param::Int(n) => {
            let _ = write!(out, "{n}");
        }
        Param::Real(x) => real(out, *x),
        Param::Str(s) => string(out, s),
        Param::Enum(e) => {
            let _ = write!(out, ".{e}.");
        }
        Param::Ref(Ref(n)) => {
            let _ = write!(out, "#{n}");
        }
        Param::List(items) => {
            out.push('(');
            params(out, items);
            out.push(')');
        }
        Param::Typed(name, value) => {
            out.push_str(name);
            out.push('(');
            param(out, value);
            out.push(')');
        }
    }
}

fn params(out: &mut String, items: &[Param]) {
    for (k, p) in items.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        param(out, p);
    }
}

/// What the header says about the file.
pub struct Header<'a> {
    pub description: &'a str,
    pub name: &'a str,
    /// ISO 8601.
    pub time_stamp: &'a str,
    pub originating_system: &'a str,
    pub schema: &'a str,
}

/// The DATA section as it grows, instance by instance.
#[derive(Default)]
pub struct Data {
    text: String,
    count: u32,
}

impl Data {
    /// Writes `#n=ENTITY(params);` and returns `#n`.
    pub fn add(&mut self, entity: &str, items: Vec<Param>) -> Ref {
        self.count += 1;
        let _ = write!(self.text, "#{}={entity}(", self.count);
        params(&mut self.text, &items);
        self.text.push_str(");\n");
        Ref(self.count)
    }

    /// The whole file.
    pub fn finish(self, header: &Header) -> String {
        let mut out = String::from("ISO-10303-21;\nHEADER;\n");
        let head = |out: &mut String, entity: &str, items: Vec<Param>| {
            out.push_str(entity);
            out.push('(');
            params(out, &items);
            out.push_str(");\n");
        };
        head(
            &mut out,
            "FILE_DESCRIPTION",
            vec![vec![header.description].into(), "2;1".into()],
        );
        head(
            &mut out,
            "FILE_NAME",
            vec![
                header.name.into(),
                header.time_stamp.into(),
                vec![""].into(),
                vec![""].into(),
                header.originating_system.into(),
                header.originating_system.into(),
                "".into(),
            ],
        );
        head(&mut out, "FILE_SCHEMA", vec![vec![header.schema].into()]);
        out.push_str("ENDSEC;\nDATA;\n");
        out.push_str(&self.text);
        out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(p: Param) -> String {
        let mut s = String::new();
        param(&mut s, &p);
        s
    }

    #[test]
    fn reals_always_have_a_decimal_point() {
        assert_eq!(one(Param::Real(1.0)), "1.0");
        assert_eq!(one(Param::Real(3.0e20)), "3.0E20");
        assert_eq!(one(Param::Real(1e-5)), "1.0E-5");
        assert_eq!(one(Param::Real(-0.0)), "0.0");
        assert_eq!(one(Param::Real(f64::NAN)), "0.0");
        assert_eq!(one(Param::Real(2.5)), "2.5");
    }

    #[test]
    fn strings_escape_quotes_backslashes_and_what_is_not_ascii() {
        assert_eq!(one("it's".into()), "'it''s'");
        assert_eq!(one("a\\b".into()), "'a\\\\b'");
        assert_eq!(one("12 m²".into()), "'12 m\\X2\\00B2\\X0\\'");
        assert_eq!(one("🏠".into()), "'\\X2\\D83CDFE0\\X0\\'");
    }

    #[test]
    fn instances_are_numbered_in_order_and_referenced_by_number() {
        let mut data = Data::default();
        let a = data.add("IFCCARTESIANPOINT", vec![reals([0.0, 1.5, 0.0])]);
        let b = data.add(
            "IFCAXIS2PLACEMENT3D",
            vec![a.into(), Param::Null, Param::Derived],
        );
        data.add(
            "IFCX",
            vec![
                vec![b, a].into(),
                Param::Enum("AREA"),
                Param::Typed("IFCLABEL", Box::new("x".into())),
                Param::Int(3),
            ],
        );
        let file = data.finish(&Header {
            description: "ViewDefinition [ReferenceView]",
            name: "plan.ifc",
            time_stamp: "2026-12-16T00:00:00",
            originating_system: "fenestra",
            schema: "IFC4",
        });
        assert!(file.starts_with(
            "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [ReferenceView]'),'2;1');\n"
        ));
        assert!(file.contains("FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n"));
        assert!(file.contains(
            "#1=IFCCARTESIANPOINT((0.0,1.5,0.0));\n#2=IFCAXIS2PLACEMENT3D(#1,$,*);\n#3=IFCX((#2,#1),.AREA.,IFCLABEL('x'),3);\n"
        ));
        assert!(file.ends_with("ENDSEC;\nEND-ISO-10303-21;\n"));
    }
}
