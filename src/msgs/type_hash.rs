//! ROS 2 type hashes (REP-2011, `RIHS01_<sha256>`) computed from `.msg` definitions: what
//! Jazzy announces on every endpoint and rosbag2 writes beside every topic.
//!
//! The hash is the sha256 of a JSON text: the type's description (its fields, each with a
//! type id, array capacity, string bound and nested type name) and those of every type it
//! references, sorted by name; constants, comments and default values are not part of it.
//!
//! A service (`pkg/srv/Type`, what Jazzy announces on both of its topics) is described by
//! its request, its response and the event message rosidl makes from them.
//!
//! ```
//! use rigsim::msgs::type_hash::type_hash;
//! let h = type_hash("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n", &[])
//!     .expect("a valid definition");
//! assert!(h.starts_with("RIHS01_") && h.len() == 7 + 64);
//! ```

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TypeHashError {
    #[error("{type_name} line `{line}`: {message}")]
    Line {
        type_name: String,
        line: String,
        message: String,
    },
    #[error("{type_name} uses {nested}, whose definition was not given")]
    Missing { type_name: String, nested: String },
}

// type ids of type_description_interfaces/FieldType
const NESTED: u8 = 1;
const BOUNDED_STRING: u8 = 21;
const BOUNDED_WSTRING: u8 = 22;
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;

fn primitive(t: &str) -> Option<u8> {
    Some(match t {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "float128" => 12,
        // a `.msg` char is an IDL uint8 (rosidl_adapter's mapping), not FieldType CHAR
        "char" => 3,
        "wchar" => 14,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

/// `pkg/Type`, `pkg/msg/Type` or `Type` (of `pkg`) as `pkg/msg/Type`.
fn full_name(t: &str, pkg: &str) -> String {
    let parts: Vec<&str> = t.split('/').collect();
    match parts.as_slice() {
        [name] => format!("{pkg}/msg/{name}"),
        [p, name] => format!("{p}/msg/{name}"),
        _ => t.to_string(),
    }
}

/// The line without its comment (a `#` inside quotes is text).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') => return &line[..i],
            _ => {}
        }
    }
    line
}

fn parse_fields(type_name: &str, definition: &str) -> Result<Vec<Field>, TypeHashError> {
    let pkg = type_name.split('/').next().unwrap_or_default();
    let mut fields = Vec::new();
    for raw in definition.lines() {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let bad = |message: &str| TypeHashError::Line {
            type_name: type_name.to_string(),
            line: raw.trim().to_string(),
            message: message.to_string(),
        };
        let mut it = line.split_whitespace();
        let (Some(ty), Some(name)) = (it.next(), it.next()) else {
            return Err(bad("expected `type name`"));
        };
        // a constant: `uint8 OK=0` or `uint8 OK = 0`
        if name.contains('=') || it.clone().next().is_some_and(|r| r.starts_with('=')) {
            continue;
        }
        let (base, array) = match ty.find('[') {
            Some(i) => (&ty[..i], Some(&ty[i..])),
            None => (ty, None),
        };
        let (increment, capacity) = match array {
            None => (0, 0),
            Some("[]") => (UNBOUNDED_SEQUENCE, 0),
            Some(a) => {
                let inner = a
                    .strip_prefix('[')
                    .and_then(|a| a.strip_suffix(']'))
                    .ok_or_else(|| bad("an array is T[], T[N] or T[<=N]"))?;
                let (inc, n) = match inner.strip_prefix("<=") {
                    Some(n) => (BOUNDED_SEQUENCE, n),
                    None => (ARRAY, inner),
                };
                let n: u64 = n.parse().map_err(|_| bad("an array bound is a number"))?;
                (inc, n)
            }
        };
        let (type_id, string_capacity, nested_type_name) =
            if let Some((s, n)) = base.split_once("<=") {
                let n: u64 = n.parse().map_err(|_| bad("a string bound is a number"))?;
                match s {
                    "string" => (BOUNDED_STRING, n, String::new()),
                    "wstring" => (BOUNDED_WSTRING, n, String::new()),
                    _ => return Err(bad("only strings have a bound")),
                }
            } else if let Some(id) = primitive(base) {
                (id, 0, String::new())
            } else {
                (NESTED, 0, full_name(base, pkg))
            };
        fields.push(Field {
            name: name.to_string(),
            type_id: increment + type_id,
            capacity,
            string_capacity,
            nested_type_name,
        });
    }
    if fields.is_empty() {
        // what rosidl gives an empty message
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(fields)
}

fn json_description(type_name: &str, fields: &[Field]) -> String {
    // the separators and key order of Python's json.dumps, which the reference uses
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                concat!(
                    "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, ",
                    "\"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
                ),
                f.name, f.type_id, f.capacity, f.string_capacity, f.nested_type_name
            )
        })
        .collect();
    format!(
        "{{\"type_name\": \"{type_name}\", \"fields\": [{}]}}",
        fields.join(", ")
    )
}

/// The RIHS01 hash of `type_name` (`pkg/msg/Type`) with its `.msg` `definition`;
/// `dependencies` holds every type it uses, directly or not, as (`pkg/Type` or
/// `pkg/msg/Type`, definition).
pub fn type_hash(
    type_name: &str,
    definition: &str,
    dependencies: &[(&str, &str)],
) -> Result<String, TypeHashError> {
    let type_name = full_name(type_name, "");
    let top = parse_fields(&type_name, definition)?;
    hash_of(&type_name, top, BTreeMap::new(), dependencies)
}

/// The hashes of a service: its own, and those of its request and response messages
/// (`pkg/srv/Type_Request`, `_Response`: what a Jazzy node announces on the request and
/// the reply topic).
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceHashes {
    pub service: String,
    pub request: String,
    pub response: String,
}

/// The RIHS01 hashes of the service `service_name` (`pkg/srv/Type`) with its `.srv`
/// `definition` (request, `---`, response); `dependencies` as for [`type_hash`], with
/// `service_msgs/ServiceEventInfo` and what it uses among them.
pub fn service_type_hash(
    service_name: &str,
    definition: &str,
    dependencies: &[(&str, &str)],
) -> Result<ServiceHashes, TypeHashError> {
    let mut parts = definition.split('\n');
    let request: Vec<&str> = parts.by_ref().take_while(|l| l.trim() != "---").collect();
    let response: Vec<&str> = parts.collect();
    let nested = |name: &str, type_id: u8, capacity: u64, nested: String| Field {
        name: name.into(),
        type_id,
        capacity,
        string_capacity: 0,
        nested_type_name: nested,
    };
    let (rq, rs, ev) = (
        format!("{service_name}_Request"),
        format!("{service_name}_Response"),
        format!("{service_name}_Event"),
    );
    let mut own = BTreeMap::new();
    own.insert(rq.clone(), parse_fields(&rq, &request.join("\n"))?);
    own.insert(rs.clone(), parse_fields(&rs, &response.join("\n"))?);
    own.insert(
        ev.clone(),
        vec![
            nested(
                "info",
                NESTED,
                0,
                "service_msgs/msg/ServiceEventInfo".into(),
            ),
            nested("request", BOUNDED_SEQUENCE + NESTED, 1, rq.clone()),
            nested("response", BOUNDED_SEQUENCE + NESTED, 1, rs.clone()),
        ],
    );
    let part = |name: &str| {
        let fields = own.get(name).cloned().unwrap_or_default();
        hash_of(name, fields, BTreeMap::new(), dependencies)
    };
    let (request, response) = (part(&rq)?, part(&rs)?);
    let top = vec![
        nested("request_message", NESTED, 0, rq),
        nested("response_message", NESTED, 0, rs),
        nested("event_message", NESTED, 0, ev),
    ];
    Ok(ServiceHashes {
        service: hash_of(service_name, top, own, dependencies)?,
        request,
        response,
    })
}

/// The hash of `type_name` with fields `top`: the types it references are looked up in
/// `own` (already parsed), then in `dependencies`.
fn hash_of(
    type_name: &str,
    top: Vec<Field>,
    own: BTreeMap<String, Vec<Field>>,
    dependencies: &[(&str, &str)],
) -> Result<String, TypeHashError> {
    let known: BTreeMap<String, &str> = dependencies
        .iter()
        .map(|(n, d)| (full_name(n, ""), *d))
        .collect();
    // every referenced type, once, by name (the order the hash wants)
    let mut referenced: BTreeMap<String, Vec<Field>> = BTreeMap::new();
    let mut pending: Vec<(String, String)> = top
        .iter()
        .filter(|f| !f.nested_type_name.is_empty())
        .map(|f| (type_name.to_string(), f.nested_type_name.clone()))
        .collect();
    while let Some((user, name)) = pending.pop() {
        if referenced.contains_key(&name) || name == type_name {
            continue;
        }
        let fields = match own.get(&name) {
            Some(f) => f.clone(),
            None => {
                let def = known.get(&name).ok_or_else(|| TypeHashError::Missing {
                    type_name: user.clone(),
                    nested: name.clone(),
                })?;
                parse_fields(&name, def)?
            }
        };
        pending.extend(
            fields
                .iter()
                .filter(|f| !f.nested_type_name.is_empty())
                .map(|f| (name.clone(), f.nested_type_name.clone())),
        );
        referenced.insert(name, fields);
    }
    let refs: Vec<String> = referenced
        .iter()
        .map(|(n, f)| json_description(n, f))
        .collect();
    let text = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        json_description(type_name, &top),
        refs.join(", ")
    );
    let digest = Sha256::digest(text.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_parse_as_rosidl_describes_them() {
        let f = parse_fields(
            "p/msg/T",
            "# c\nuint8 A=1\nint32 B = 2\nstring<=8 s  # bounded\nfloat64[3] a\nuint8[<=4] b\n\
             Other[] o\nq/Thing t\nstring d \"x#y\"\n",
        )
        .expect("valid");
        let got: Vec<(&str, u8, u64, u64, &str)> = f
            .iter()
            .map(|f| {
                (
                    f.name.as_str(),
                    f.type_id,
                    f.capacity,
                    f.string_capacity,
                    f.nested_type_name.as_str(),
                )
            })
            .collect();
        assert_eq!(
            got,
            [
                ("s", 21, 0, 8, ""),
                ("a", 48 + 11, 3, 0, ""),
                ("b", 96 + 3, 4, 0, ""),
                ("o", 144 + 1, 0, 0, "p/msg/Other"),
                ("t", 1, 0, 0, "q/msg/Thing"),
                ("d", 17, 0, 0, ""),
            ]
        );
        assert_eq!(
            parse_fields("p/msg/E", "# nothing\n").expect("ok")[0].type_id,
            3
        );
    }

    #[test]
    fn a_missing_or_malformed_definition_is_named() {
        let e = type_hash("p/msg/T", "q/U u\n", &[]).expect_err("U unknown");
        assert_eq!(
            e.to_string(),
            "p/msg/T uses q/msg/U, whose definition was not given"
        );
        let e = type_hash("p/msg/T", "uint8[x] u\n", &[]).expect_err("bad bound");
        assert!(e.to_string().contains("array bound"), "{e}");
        // comments, constants and the spelling of a nested name do not change the hash
        let a = type_hash("p/msg/T", "q/U u\n", &[("q/U", "int8 x\n")]);
        let b = type_hash(
            "p/msg/T",
            "uint8 K=3\nq/msg/U u # c\n",
            &[("q/msg/U", "int8 x # y\n")],
        );
        assert_eq!(a, b);
        assert_ne!(a, type_hash("p/msg/T", "q/U v\n", &[("q/U", "int8 x\n")]));
    }
}
