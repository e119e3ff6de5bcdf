//! A decoder driven only by `ros2msg` schema text: reads any CDR payload whose schema a bag
//! carries, without compiled types. Used to prove that the Rust structs, the `.msg` files and
//! the schemas in bags agree, and by tools that inspect bags of unknown types.

use std::collections::HashMap;

/// A decoded value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    UInt(u64),
    Float(f64),
    Str(String),
    Array(Vec<Value>),
    Struct(Vec<(String, Value)>),
}

impl Value {
    /// Field of a struct by name.
    pub fn get(&self, name: &str) -> Option<&Value> {
        match self {
            Value::Struct(fields) => fields.iter().find(|(n, _)| n == name).map(|(_, v)| v),
            _ => None,
        }
    }
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Float(x) => Some(*x),
            Value::Int(x) => Some(*x as f64),
            Value::UInt(x) => Some(*x as f64),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    ty: String,
    /// None: scalar; Some(None): unbounded sequence; Some(Some(n)): fixed array of n
    array: Option<Option<usize>>,
}

#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    #[error("schema line `{0}`: expected `TYPE NAME`")]
    Line(String),
    #[error("schema refers to type `{0}`, which it does not define")]
    Unknown(String),
    #[error("payload ends at byte {at} while reading field `{field}` ({need} more bytes needed)")]
    Truncated {
        at: usize,
        field: String,
        need: usize,
    },
    #[error("string field `{0}` is not valid UTF-8")]
    Utf8(String),
}

/// A parsed schema: the root type and every dependency.
#[derive(Debug, Clone)]
pub struct Schema {
    root: String,
    types: HashMap<String, Vec<Field>>,
}

fn parse_fields(text: &str) -> Result<Vec<Field>, SchemaError> {
    let mut out = Vec::new();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        let (ty, name) = match (it.next(), it.next()) {
            (Some(t), Some(n)) => (t, n),
            _ => return Err(SchemaError::Line(raw.to_string())),
        };
        if name.contains('=') || it.next().is_some_and(|s| s.starts_with('=')) {
            continue; // constant
        }
        let (base, array) = match ty.find('[') {
            Some(i) => {
                let inner = ty[i + 1..].trim_end_matches(']');
                let n = if inner.is_empty() || inner.starts_with("<=") {
                    None
                } else {
                    Some(
                        inner
                            .parse()
                            .map_err(|_| SchemaError::Line(raw.to_string()))?,
                    )
                };
                (&ty[..i], Some(n))
            }
            None => (ty, None),
        };
        let base = if base.starts_with("string<=") {
            "string"
        } else {
            base
        };
        out.push(Field {
            name: name.to_string(),
            ty: base.to_string(),
            array,
        });
    }
    Ok(out)
}

fn is_primitive(t: &str) -> bool {
    matches!(
        t,
        "bool"
            | "byte"
            | "char"
            | "int8"
            | "uint8"
            | "int16"
            | "uint16"
            | "int32"
            | "uint32"
            | "int64"
            | "uint64"
            | "float32"
            | "float64"
            | "string"
    )
}

/// Short name `pkg/Type` of a `pkg/msg/Type` or `pkg/Type`.
fn short(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [p, "msg", t] => format!("{p}/{t}"),
        _ => name.to_string(),
    }
}

impl Schema {
    /// Parses rosbag2 `ros2msg` schema text for the type `name` (`pkg/msg/Type`).
    pub fn parse(name: &str, text: &str) -> Result<Schema, SchemaError> {
        let sep = "=".repeat(80);
        let mut types = HashMap::new();
        let mut sections = text.split(&sep);
        let root_text = sections.next().unwrap_or("");
        let root = short(name);
        types.insert(root.clone(), parse_fields(root_text)?);
        for sec in sections {
            let sec = sec.trim_start_matches('\n');
            let (head, body) = sec.split_once('\n').unwrap_or((sec, ""));
            let tname = head.trim().trim_start_matches("MSG:").trim();
            types.insert(short(tname), parse_fields(body)?);
        }
        let s = Schema { root, types };
        // resolve nested types relative to the root's package
        for fields in s.types.values() {
            for f in fields {
                if !is_primitive(&f.ty) {
                    s.resolve(&f.ty, &s.root)?;
                }
            }
        }
        Ok(s)
    }

    fn resolve<'a>(&'a self, ty: &str, context: &str) -> Result<&'a str, SchemaError> {
        let full = if ty.contains('/') {
            short(ty)
        } else if ty == "Header" {
            "std_msgs/Header".to_string()
        } else {
            let pkg = context.split('/').next().unwrap_or("");
            format!("{pkg}/{ty}")
        };
        self.types
            .get_key_value(&full)
            .map(|(k, _)| k.as_str())
            .ok_or(SchemaError::Unknown(ty.to_string()))
    }

    /// Field names and types of the root type, in order (`uint64`, `float32[]`, ...).
    pub fn root_fields(&self) -> Vec<(String, String)> {
        self.types[&self.root]
            .iter()
            .map(|f| {
                let suffix = match f.array {
                    None => String::new(),
                    Some(None) => "[]".into(),
                    Some(Some(n)) => format!("[{n}]"),
                };
                (f.name.clone(), format!("{}{}", f.ty, suffix))
            })
            .collect()
    }

    /// Decodes a CDR payload (with its 4-byte encapsulation header).
    pub fn decode(&self, data: &[u8]) -> Result<Value, SchemaError> {
        let mut r = Reader {
            data,
            pos: 4.min(data.len()),
        };
        if data.len() < 4 {
            return Err(SchemaError::Truncated {
                at: 0,
                field: "encapsulation".into(),
                need: 4,
            });
        }
        self.read_struct(&self.root, &mut r)
    }

    fn read_struct(&self, ty: &str, r: &mut Reader) -> Result<Value, SchemaError> {
        let fields = &self.types[ty];
        let mut out = Vec::with_capacity(fields.len());
        for f in fields {
            let v = match f.array {
                None => self.read_one(&f.ty, &f.name, ty, r)?,
                Some(n) => {
                    let count = match n {
                        Some(n) => n,
                        None => r.u32(&f.name)? as usize,
                    };
                    // guard against absurd lengths in corrupt data before allocating
                    if count > r.data.len() {
                        return Err(SchemaError::Truncated {
                            at: r.pos,
                            field: f.name.clone(),
                            need: count,
                        });
                    }
                    let mut items = Vec::with_capacity(count);
                    for _ in 0..count {
                        items.push(self.read_one(&f.ty, &f.name, ty, r)?);
                    }
                    Value::Array(items)
                }
            };
            out.push((f.name.clone(), v));
        }
        Ok(Value::Struct(out))
    }

    fn read_one(
        &self,
        ty: &str,
        name: &str,
        ctx: &str,
        r: &mut Reader,
    ) -> Result<Value, SchemaError> {
        Ok(match ty {
            "bool" => Value::Bool(r.bytes::<1>(name)?[0] != 0),
            "byte" | "char" | "uint8" => Value::UInt(r.bytes::<1>(name)?[0] as u64),
            "int8" => Value::Int(r.bytes::<1>(name)?[0] as i8 as i64),
            "int16" => Value::Int(i16::from_le_bytes(r.bytes::<2>(name)?) as i64),
            "uint16" => Value::UInt(u16::from_le_bytes(r.bytes::<2>(name)?) as u64),
            "int32" => Value::Int(i32::from_le_bytes(r.bytes::<4>(name)?) as i64),
            "uint32" => Value::UInt(r.u32(name)? as u64),
            "int64" => Value::Int(i64::from_le_bytes(r.bytes::<8>(name)?)),
            "uint64" => Value::UInt(u64::from_le_bytes(r.bytes::<8>(name)?)),
            "float32" => Value::Float(f32::from_le_bytes(r.bytes::<4>(name)?) as f64),
            "float64" => Value::Float(f64::from_le_bytes(r.bytes::<8>(name)?)),
            "string" => {
                let n = r.u32(name)? as usize;
                let b = r.take(n, name)?;
                let b = b.strip_suffix(&[0]).unwrap_or(b);
                Value::Str(
                    String::from_utf8(b.to_vec()).map_err(|_| SchemaError::Utf8(name.into()))?,
                )
            }
            other => {
                let t = self.resolve(other, ctx)?.to_string();
                self.read_struct(&t, r)?
            }
        })
    }
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn align(&mut self, n: usize) {
        // alignment is relative to the start of the CDR body (after the 4-byte header)
        let body = self.pos - 4;
        self.pos += (n - body % n) % n;
    }
    fn take(&mut self, n: usize, field: &str) -> Result<&[u8], SchemaError> {
        if self.pos + n > self.data.len() {
            return Err(SchemaError::Truncated {
                at: self.pos,
                field: field.to_string(),
                need: self.pos + n - self.data.len(),
            });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn bytes<const N: usize>(&mut self, field: &str) -> Result<[u8; N], SchemaError> {
        self.align(N);
        let s = self.take(N, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u32(&mut self, field: &str) -> Result<u32, SchemaError> {
        Ok(u32::from_le_bytes(self.bytes::<4>(field)?))
    }
}
