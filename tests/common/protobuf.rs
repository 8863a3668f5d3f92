//! A protobuf decoder driven by the schema a channel declares (the
//! `FileDescriptorSet` an MCAP channel or a live advertisement embeds), as a reader
//! such as Foxglove decodes a recording: no generated types. A message becomes the
//! JSON form Foxglove's published JSON schemas describe (every field of the
//! descriptor present, proto3 defaults for the absent scalars; `bytes` in base64;
//! enumerations as their numbers; `google.protobuf.Timestamp`/`Duration` as
//! `{sec, nsec}`), so the same checks apply to both encodings.

use std::collections::HashMap;

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, EnumDescriptorProto, FieldDescriptorProto, FileDescriptorSet};
use serde_json::{Map, Value};

/// The message types of a `FileDescriptorSet`, by full name (`.foxglove.Pose`).
pub struct Descriptors {
    messages: HashMap<String, DescriptorProto>,
    enums: HashMap<String, EnumDescriptorProto>,
}

impl Descriptors {
    pub fn parse(data: &[u8]) -> Result<Self, String> {
        let set = FileDescriptorSet::decode(data).map_err(|e| e.to_string())?;
        let mut out = Self {
            messages: HashMap::new(),
            enums: HashMap::new(),
        };
        fn add(prefix: &str, m: &DescriptorProto, out: &mut Descriptors) {
            let name = format!("{prefix}.{}", m.name());
            for n in &m.nested_type {
                add(&name, n, out);
            }
            for e in &m.enum_type {
                out.enums.insert(format!("{name}.{}", e.name()), e.clone());
            }
            out.messages.insert(name, m.clone());
        }
        for f in &set.file {
            let prefix = if f.package().is_empty() {
                String::new()
            } else {
                format!(".{}", f.package())
            };
            for m in &f.message_type {
                add(&prefix, m, &mut out);
            }
            for e in &f.enum_type {
                out.enums
                    .insert(format!("{prefix}.{}", e.name()), e.clone());
            }
        }
        Ok(out)
    }

    /// The message type of a schema named `foxglove.SceneUpdate`.
    pub fn get(&self, schema_name: &str) -> Option<&DescriptorProto> {
        self.messages.get(&format!(".{schema_name}"))
    }

    /// Decode one message of the schema `schema_name` into its JSON form.
    pub fn to_json(&self, schema_name: &str, data: &[u8]) -> Result<Value, String> {
        self.decode(&format!(".{schema_name}"), data)
    }

    fn decode(&self, type_name: &str, data: &[u8]) -> Result<Value, String> {
        let d = self
            .messages
            .get(type_name)
            .ok_or(format!("no message type {type_name} in the descriptor"))?;
        let mut fields: HashMap<i32, Vec<Value>> = HashMap::new();
        let mut r = Reader { data, at: 0 };
        while !r.done() {
            let key = r.varint()?;
            let (number, wire) = ((key >> 3) as i32, (key & 7) as u8);
            let f = d
                .field
                .iter()
                .find(|f| f.number() == number)
                .ok_or(format!("{type_name}: field {number} is not in the schema"))?;
            let values = fields.entry(number).or_default();
            let packed = wire == 2 && f.label() == Label::Repeated && is_scalar(f.r#type());
            if packed {
                let bytes = r.bytes()?;
                let mut inner = Reader { data: bytes, at: 0 };
                while !inner.done() {
                    values.push(self.scalar(f, &mut inner)?);
                }
            } else {
                let want = wire_type(f.r#type());
                if wire != want {
                    return Err(format!(
                        "{type_name}.{}: wire type {wire}, the schema's is {want}",
                        f.name()
                    ));
                }
                let v = match f.r#type() {
                    Type::Message => self.decode(f.type_name(), r.bytes()?)?,
                    Type::String => Value::String(
                        String::from_utf8(r.bytes()?.to_vec()).map_err(|e| e.to_string())?,
                    ),
                    Type::Bytes => Value::String(servocell::foxglove::base64_encode(r.bytes()?)),
                    _ => self.scalar(f, &mut r)?,
                };
                values.push(v);
            }
        }
        let time_like = matches!(
            type_name,
            ".google.protobuf.Timestamp" | ".google.protobuf.Duration"
        );
        let mut out = Map::new();
        for f in &d.field {
            let name = match (time_like, f.name()) {
                (true, "seconds") => "sec",
                (true, "nanos") => "nsec",
                (_, n) => n,
            };
            let got = fields.remove(&f.number());
            let v = match (f.label(), got) {
                (Label::Repeated, got) => Value::Array(got.unwrap_or_default()),
                (_, Some(mut vs)) => vs.pop().expect("at least one value"),
                (_, None) => match default_of(f) {
                    Some(v) => v,
                    None => continue,
                },
            };
            out.insert(name.to_owned(), v);
        }
        Ok(Value::Object(out))
    }

    /// Whether the message type of `schema_name` has the fields of the published
    /// JSON schema `published`, field by field and recursively: the same names, arrays
    /// for repeated fields, objects for messages, strings, base64 strings for `bytes`,
    /// numbers, integers, and enumerations with the same numbers.
    pub fn conforms(&self, schema_name: &str, published: &Value) -> Result<(), String> {
        self.conforms_type(&format!(".{schema_name}"), published, schema_name)
    }

    fn conforms_type(&self, type_name: &str, schema: &Value, at: &str) -> Result<(), String> {
        let d = self
            .messages
            .get(type_name)
            .ok_or(format!("{at}: no message type {type_name}"))?;
        let props = schema["properties"]
            .as_object()
            .ok_or(format!("{at}: the published schema is not an object"))?;
        let time_like = matches!(
            type_name,
            ".google.protobuf.Timestamp" | ".google.protobuf.Duration"
        );
        let name = |f: &FieldDescriptorProto| -> String {
            match (time_like, f.name()) {
                (true, "seconds") => "sec".into(),
                (true, "nanos") => "nsec".into(),
                (_, n) => n.into(),
            }
        };
        let mut names: Vec<String> = d.field.iter().map(name).collect();
        let mut published: Vec<String> = props.keys().cloned().collect();
        names.sort();
        published.sort();
        if names != published {
            return Err(format!(
                "{at}: fields {names:?}, the published schema's {published:?}"
            ));
        }
        for f in &d.field {
            let n = name(f);
            let at = format!("{at}.{n}");
            let mut p = &props[&n];
            if f.label() == Label::Repeated {
                if p["type"] != "array" {
                    return Err(format!("{at}: repeated, published as {}", p["type"]));
                }
                p = &p["items"];
            }
            match f.r#type() {
                Type::Message => self.conforms_type(f.type_name(), p, &at)?,
                Type::Enum => {
                    let e = self
                        .enums
                        .get(f.type_name())
                        .ok_or(format!("{at}: no enum {}", f.type_name()))?;
                    let mut mine: Vec<i64> =
                        e.value.iter().map(|v| i64::from(v.number())).collect();
                    let mut theirs: Vec<i64> = p["oneOf"]
                        .as_array()
                        .ok_or(format!("{at}: an enum, published without oneOf"))?
                        .iter()
                        .filter_map(|o| o["const"].as_i64())
                        .collect();
                    mine.sort();
                    theirs.sort();
                    if mine != theirs {
                        return Err(format!("{at}: values {mine:?}, published {theirs:?}"));
                    }
                }
                t => {
                    let want = match t {
                        Type::String | Type::Bytes => "string",
                        Type::Bool => "boolean",
                        Type::Double | Type::Float => "number",
                        _ => "integer",
                    };
                    if p["type"] != want {
                        return Err(format!("{at}: {t:?}, published as {}", p["type"]));
                    }
                    if t == Type::Bytes && p["contentEncoding"] != "base64" {
                        return Err(format!("{at}: bytes, published without base64"));
                    }
                }
            }
        }
        Ok(())
    }

    fn scalar(&self, f: &FieldDescriptorProto, r: &mut Reader) -> Result<Value, String> {
        Ok(match f.r#type() {
            Type::Double => Value::from(f64::from_le_bytes(r.fixed::<8>()?)),
            Type::Float => Value::from(f64::from(f32::from_le_bytes(r.fixed::<4>()?))),
            Type::Fixed32 => Value::from(u32::from_le_bytes(r.fixed::<4>()?)),
            Type::Sfixed32 => Value::from(i32::from_le_bytes(r.fixed::<4>()?)),
            Type::Fixed64 => Value::from(u64::from_le_bytes(r.fixed::<8>()?)),
            Type::Sfixed64 => Value::from(i64::from_le_bytes(r.fixed::<8>()?)),
            Type::Bool => Value::from(r.varint()? != 0),
            Type::Uint32 | Type::Uint64 => Value::from(r.varint()?),
            Type::Int32 | Type::Int64 | Type::Enum => Value::from(r.varint()? as i64),
            Type::Sint32 | Type::Sint64 => {
                let n = r.varint()?;
                Value::from((n >> 1) as i64 ^ -((n & 1) as i64))
            }
            other => return Err(format!("{}: {other:?} is not a scalar", f.name())),
        })
    }
}

fn is_scalar(t: Type) -> bool {
    !matches!(t, Type::Message | Type::String | Type::Bytes | Type::Group)
}

fn wire_type(t: Type) -> u8 {
    match t {
        Type::Double | Type::Fixed64 | Type::Sfixed64 => 1,
        Type::Float | Type::Fixed32 | Type::Sfixed32 => 5,
        Type::Message | Type::String | Type::Bytes => 2,
        _ => 0,
    }
}

/// proto3's value of an absent singular field; `None` for a message (absent).
fn default_of(f: &FieldDescriptorProto) -> Option<Value> {
    Some(match f.r#type() {
        Type::Message | Type::Group => return None,
        Type::String | Type::Bytes => Value::from(""),
        Type::Bool => Value::from(false),
        Type::Double | Type::Float => Value::from(0.0),
        _ => Value::from(0),
    })
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn done(&self) -> bool {
        self.at >= self.data.len()
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self.data.get(self.at).ok_or("a varint runs past the end")?;
            self.at += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("a varint longer than 10 bytes".into())
    }

    fn fixed<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let b = self
            .data
            .get(self.at..self.at + N)
            .ok_or("a fixed-size value runs past the end")?;
        self.at += N;
        Ok(b.try_into().expect("N bytes"))
    }

    fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = usize::try_from(self.varint()?).map_err(|e| e.to_string())?;
        let b = self
            .data
            .get(self.at..self.at + n)
            .ok_or("a length-delimited field runs past the end")?;
        self.at += n;
        Ok(b)
    }
}

/// An MCAP message as JSON, whichever its encoding (`json` or `protobuf`, with the
/// channel's schema).
pub fn message_json(schema: &mcap::Schema, encoding: &str, data: &[u8]) -> Value {
    match (encoding, schema.encoding.as_str()) {
        ("json", "jsonschema") => serde_json::from_slice(data).expect("message is JSON"),
        ("protobuf", "protobuf") => Descriptors::parse(&schema.data)
            .and_then(|d| d.to_json(&schema.name, data))
            .unwrap_or_else(|e| panic!("{}: {e}", schema.name)),
        other => panic!("{}: encodings {other:?}", schema.name),
    }
}
