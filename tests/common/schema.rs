//! The wire layout of a serde message struct, read back through serde itself, and a parser for
//! ROS 2 `.msg` files, so `tests/ros_msgs.rs` can compare the two field for field.
//!
//! [`layout`] runs a value through a recording `serde::Serializer`: the field order and the
//! primitive each field serialises as are exactly what the CDR encoder would write, so this checks
//! the real wire format, not a hand-kept list.
use serde::ser::{self, Serialize};
use std::collections::BTreeMap;

/// Fields of one message: `(name, type)` in order; types are ROS names (`float32`, `string`,
/// `Header`, `Pose[]`, `float64[36]`), nested messages by bare name.
pub type Fields = Vec<(String, String)>;

/// Layout of `value` and of every message nested in it, keyed by message name.
pub fn layout<T: Serialize>(value: &T) -> anyhow::Result<(String, BTreeMap<String, Fields>)> {
    let mut rec = Recorder::default();
    let top = value
        .serialize(&mut rec)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((top, rec.structs))
}

/// Parses a `.msg` file's text: fields in order, constants (`TYPE NAME=VALUE`) and comments
/// dropped, package prefixes stripped, bounds (`string<=10`, `T[<=5]`) normalised away.
pub fn parse_msg(text: &str) -> anyhow::Result<Fields> {
    let mut out = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            anyhow::bail!("line {}: expected `TYPE NAME`, got {raw:?}", n + 1);
        };
        if name.contains('=') || parts.clone().next().is_some_and(|p| p.starts_with('=')) {
            continue; // a constant
        }
        out.push((name.to_string(), normalise_type(ty)));
    }
    Ok(out)
}

fn normalise_type(ty: &str) -> String {
    let (base, array) = match ty.find('[') {
        Some(i) => (&ty[..i], &ty[i..]),
        None => (ty, ""),
    };
    let base = base.rsplit('/').next().unwrap_or(base);
    let base = base.split("<=").next().unwrap_or(base);
    let base = match base {
        "byte" => "uint8",
        "char" => "uint8",
        "wstring" => "string",
        b => b,
    };
    let array = if array.starts_with("[<=") {
        "[]"
    } else {
        array
    };
    format!("{base}{array}")
}

#[derive(Default)]
struct Recorder {
    structs: BTreeMap<String, Fields>,
}

#[derive(Debug)]
struct Error(String);
impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for Error {}
impl ser::Error for Error {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        Error(msg.to_string())
    }
}

fn unsupported(what: &str) -> Result<String, Error> {
    Err(Error(format!("{what} has no ROS message equivalent")))
}

struct Seq<'a> {
    rec: &'a mut Recorder,
    first: Option<String>,
    len: usize,
    fixed: bool,
}

struct Struct<'a> {
    rec: &'a mut Recorder,
    name: &'static str,
    fields: Fields,
}

impl<'a> ser::Serializer for &'a mut Recorder {
    type Ok = String;
    type Error = Error;
    type SerializeSeq = Seq<'a>;
    type SerializeTuple = Seq<'a>;
    type SerializeTupleStruct = Seq<'a>;
    type SerializeTupleVariant = ser::Impossible<String, Error>;
    type SerializeMap = ser::Impossible<String, Error>;
    type SerializeStruct = Struct<'a>;
    type SerializeStructVariant = ser::Impossible<String, Error>;

    fn serialize_bool(self, _: bool) -> Result<String, Error> {
        Ok("bool".into())
    }
    fn serialize_i8(self, _: i8) -> Result<String, Error> {
        Ok("int8".into())
    }
    fn serialize_i16(self, _: i16) -> Result<String, Error> {
        Ok("int16".into())
    }
    fn serialize_i32(self, _: i32) -> Result<String, Error> {
        Ok("int32".into())
    }
    fn serialize_i64(self, _: i64) -> Result<String, Error> {
        Ok("int64".into())
    }
    fn serialize_u8(self, _: u8) -> Result<String, Error> {
        Ok("uint8".into())
    }
    fn serialize_u16(self, _: u16) -> Result<String, Error> {
        Ok("uint16".into())
    }
    fn serialize_u32(self, _: u32) -> Result<String, Error> {
        Ok("uint32".into())
    }
    fn serialize_u64(self, _: u64) -> Result<String, Error> {
        Ok("uint64".into())
    }
    fn serialize_f32(self, _: f32) -> Result<String, Error> {
        Ok("float32".into())
    }
    fn serialize_f64(self, _: f64) -> Result<String, Error> {
        Ok("float64".into())
    }
    fn serialize_char(self, _: char) -> Result<String, Error> {
        unsupported("char")
    }
    fn serialize_str(self, _: &str) -> Result<String, Error> {
        Ok("string".into())
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<String, Error> {
        Ok("uint8[]".into())
    }
    fn serialize_none(self) -> Result<String, Error> {
        unsupported("Option")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<String, Error> {
        unsupported("Option")
    }
    fn serialize_unit(self) -> Result<String, Error> {
        unsupported("()")
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<String, Error> {
        unsupported(name)
    }
    fn serialize_unit_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<String, Error> {
        unsupported(name)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<String, Error> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, Error> {
        unsupported(name)
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Seq<'a>, Error> {
        Ok(Seq {
            rec: self,
            first: None,
            len: len.unwrap_or(0),
            fixed: false,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Seq<'a>, Error> {
        Ok(Seq {
            rec: self,
            first: None,
            len,
            fixed: true,
        })
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Seq<'a>, Error> {
        Ok(Seq {
            rec: self,
            first: None,
            len,
            fixed: true,
        })
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Error> {
        Err(Error(format!(
            "{name}: enums have no ROS message equivalent"
        )))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Error> {
        Err(Error("maps have no ROS message equivalent".into()))
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<Struct<'a>, Error> {
        Ok(Struct {
            rec: self,
            name,
            fields: Vec::new(),
        })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Error> {
        Err(Error(format!(
            "{name}: enums have no ROS message equivalent"
        )))
    }
}

impl Seq<'_> {
    fn element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        let t = v.serialize(&mut *self.rec)?;
        match &self.first {
            None => self.first = Some(t),
            Some(f) if *f != t => return Err(Error(format!("mixed sequence: {f} and {t}"))),
            _ => {}
        }
        Ok(())
    }
    fn finish(self) -> String {
        let el = self.first.unwrap_or_else(|| "?".into());
        if self.fixed {
            format!("{el}[{}]", self.len)
        } else {
            format!("{el}[]")
        }
    }
}

impl ser::SerializeSeq for Seq<'_> {
    type Ok = String;
    type Error = Error;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        self.element(v)
    }
    fn end(self) -> Result<String, Error> {
        Ok(self.finish())
    }
}
impl ser::SerializeTuple for Seq<'_> {
    type Ok = String;
    type Error = Error;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        self.element(v)
    }
    fn end(self) -> Result<String, Error> {
        Ok(self.finish())
    }
}
impl ser::SerializeTupleStruct for Seq<'_> {
    type Ok = String;
    type Error = Error;
    fn serialize_field<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Error> {
        self.element(v)
    }
    fn end(self) -> Result<String, Error> {
        Ok(self.finish())
    }
}
impl ser::SerializeStruct for Struct<'_> {
    type Ok = String;
    type Error = Error;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        let t = v.serialize(&mut *self.rec)?;
        self.fields.push((key.to_string(), t));
        Ok(())
    }
    fn end(self) -> Result<String, Error> {
        self.rec.structs.insert(self.name.to_string(), self.fields);
        Ok(self.name.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use reindiffuse::ros::msgs::{JointTrajectory, RosMsg};

    #[test]
    fn layout_follows_serde_order_and_types() {
        let (top, structs) = layout(&JointTrajectory::sample()).unwrap();
        assert_eq!(top, "JointTrajectory");
        let f = &structs["JointTrajectory"];
        assert_eq!(f[0], ("header".into(), "Header".into()));
        assert_eq!(f[1], ("joint_names".into(), "string[]".into()));
        assert_eq!(f[2], ("points".into(), "JointTrajectoryPoint[]".into()));
        assert_eq!(structs["Header"][0], ("stamp".into(), "Time".into()));
    }

    #[test]
    fn parses_msg_text() {
        let f = parse_msg(
            "# c\nuint8 OK=0\nuint8 WARN = 1\nstd_msgs/Header header # h\nfloat64[36] cov\nstring<=5 s\nint32[<=3] b\n",
        )
        .unwrap();
        let want: Fields = [
            ("header", "Header"),
            ("cov", "float64[36]"),
            ("s", "string"),
            ("b", "int32[]"),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        assert_eq!(f, want);
    }
}
