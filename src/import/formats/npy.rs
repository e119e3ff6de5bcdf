//! NumPy: a single `.npy` array, or an `.npz` archive of them.

use super::{
    Format, FormatError, MAX_DECOMPRESSED_BYTES, MAX_DEFLATE_RATIO, Table, finish, guarded,
};
use std::io::{Cursor, Read};
use std::path::Path;

/// NumPy itself never writes headers near this size; a bigger one is treated as damage.
const MAX_NPY_HEADER_BYTES: usize = 1 << 16;

/// Deeply nested header literals could exhaust the stack of the recursive header parser.
const MAX_NPY_HEADER_NESTING: usize = 8;

/// A decoded NPY array, flattened in the file's storage order.
struct NpyArray {
    shape: Vec<u64>,
    fortran: bool,
    data: Vec<f64>,
}

impl NpyArray {
    /// Column `j` of an (n, c) array, whichever order it is stored in.
    fn columns(&self, n: usize, c: usize) -> Vec<Vec<f64>> {
        (0..c)
            .map(|j| {
                (0..n)
                    .filter_map(|i| {
                        let at = if self.fortran { j * n + i } else { i * c + j };
                        self.data.get(at).copied()
                    })
                    .collect()
            })
            .collect()
    }
}

/// Validates the preamble and header before handing it to `npyz`, whose header parser
/// trusts the declared length and shape (it would allocate or overflow on crafted values),
/// then decodes the data itself with explicit bounds.
fn decode_npy(bytes: &[u8], file: &str, array: &str) -> Result<NpyArray, FormatError> {
    let bad = |reason: String| FormatError::NpyMalformed {
        file: file.to_string(),
        array: array.to_string(),
        reason,
    };
    let (header, data_at) = header_extent(bytes).map_err(bad)?;
    check_nesting(header).map_err(bad)?;
    let Some(shape) = scan_shape(header) else {
        return Err(bad("the header has no readable 'shape' entry".into()));
    };
    let total = value_count(&shape).map_err(bad)?;
    let head = &bytes[..data_at];
    let parsed = guarded(file, "NPY", || npyz::NpyHeader::from_reader(head))?
        .map_err(|e| bad(e.to_string()))?;
    if parsed.shape() != shape.as_slice() {
        return Err(bad(format!("the shape {:?} is ambiguous", parsed.shape())));
    }
    let dtype = parsed.dtype();
    let Some(element) = element_type(&dtype) else {
        return Err(FormatError::NpyDtype {
            file: file.to_string(),
            array: array.to_string(),
            dtype: match &dtype {
                npyz::DType::Plain(ts) => ts.to_string(),
                other => other.descr(),
            },
        });
    };
    let body = data_bytes(&bytes[data_at..], total, element.size).map_err(bad)?;
    Ok(NpyArray {
        shape,
        fortran: parsed.order() == npyz::Order::Fortran,
        data: element.decode(body),
    })
}

/// The header literal and where the data after it starts, from the magic bytes, the
/// format version and the header length it declares (checked against the bytes present).
fn header_extent(bytes: &[u8]) -> Result<(&[u8], usize), String> {
    if bytes.len() < 10 || !bytes.starts_with(b"\x93NUMPY") {
        return Err("it does not start with the NPY magic bytes".into());
    }
    let (start, header_len) = match bytes[6] {
        1 => (10, usize::from(u16::from_le_bytes([bytes[8], bytes[9]]))),
        2 | 3 => {
            let Some(b) = bytes.get(8..12) else {
                return Err("the header is truncated".into());
            };
            let len = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            (12, usize::try_from(len).unwrap_or(usize::MAX))
        }
        v => return Err(format!("unknown NPY format version {v}")),
    };
    if header_len > MAX_NPY_HEADER_BYTES {
        return Err(format!("the header claims {header_len} bytes"));
    }
    let Some(header) = bytes.get(start..start + header_len) else {
        return Err(format!(
            "the header claims {header_len} bytes but the file has only {}",
            bytes.len().saturating_sub(start)
        ));
    };
    Ok((header, start + header_len))
}

/// Refuses headers nested deeper than `npyz`'s recursive parser can safely take.
fn check_nesting(header: &[u8]) -> Result<(), String> {
    let mut depth = 0usize;
    for &b in header {
        match b {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_NPY_HEADER_NESTING {
            return Err("the header is nested too deeply".into());
        }
    }
    Ok(())
}

/// How many values the shape declares (0 if any dimension is 0), refusing overflow.
fn value_count(shape: &[u64]) -> Result<u64, String> {
    let total = shape
        .iter()
        .filter(|&&d| d != 0)
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| format!("the shape {shape:?} is impossibly large"))?;
    Ok(if shape.contains(&0) { 0 } else { total })
}

/// The bytes of `total` values of `size` bytes each at the start of `body`, or why the
/// file is too short for them.
fn data_bytes(body: &[u8], total: u64, size: u64) -> Result<&[u8], String> {
    let need = total
        .checked_mul(size)
        .and_then(|n| usize::try_from(n).ok())
        .filter(|&n| n <= body.len())
        .ok_or_else(|| {
            format!(
                "the header promises {total} values of {size} bytes but only {} bytes follow; the file is truncated",
                body.len()
            )
        })?;
    Ok(&body[..need])
}

/// A supported element type: float (f8, f4) or signed integer (i2, i4, i8), either byte order.
struct Element {
    float: bool,
    size: u64,
    big: bool,
}

/// The element type of a plain dtype this reader decodes, `None` for any other.
fn element_type(dtype: &npyz::DType) -> Option<Element> {
    let npyz::DType::Plain(ts) = dtype else {
        return None;
    };
    match (ts.type_char(), ts.size_field()) {
        (npyz::TypeChar::Float, 8 | 4) | (npyz::TypeChar::Int, 2 | 4 | 8) => Some(Element {
            float: ts.type_char() == npyz::TypeChar::Float,
            size: ts.size_field(),
            big: matches!(ts.endianness(), npyz::Endianness::Big),
        }),
        _ => None,
    }
}

impl Element {
    /// Every value of `body` as f64 (integers converted exactly up to 2^53).
    fn decode(&self, body: &[u8]) -> Vec<f64> {
        let big = self.big;
        match (self.float, self.size) {
            (true, 8) => each_value(body, |a| {
                if big {
                    f64::from_be_bytes(a)
                } else {
                    f64::from_le_bytes(a)
                }
            }),
            (true, _) => each_value(body, |a| {
                f64::from(if big {
                    f32::from_be_bytes(a)
                } else {
                    f32::from_le_bytes(a)
                })
            }),
            (false, 2) => each_value(body, |a| {
                f64::from(if big {
                    i16::from_be_bytes(a)
                } else {
                    i16::from_le_bytes(a)
                })
            }),
            (false, 4) => each_value(body, |a| {
                f64::from(if big {
                    i32::from_be_bytes(a)
                } else {
                    i32::from_le_bytes(a)
                })
            }),
            (false, _) => each_value(body, |a| {
                (if big {
                    i64::from_be_bytes(a)
                } else {
                    i64::from_le_bytes(a)
                }) as f64
            }),
        }
    }
}

/// Converts each `N`-byte value of `body` in storage order.
fn each_value<const N: usize>(body: &[u8], convert: impl Fn([u8; N]) -> f64) -> Vec<f64> {
    body.chunks_exact(N)
        .filter_map(|c| <[u8; N]>::try_from(c).ok())
        .map(convert)
        .collect()
}

/// Extracts the `shape` tuple from an NPY header literal such as
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (3, 2), }`.
fn scan_shape(header: &[u8]) -> Option<Vec<u64>> {
    let text = std::str::from_utf8(header).ok()?;
    let at = text.find("'shape'").or_else(|| text.find("\"shape\""))?;
    let rest = text
        .get(at + 7..)?
        .trim_start()
        .strip_prefix(':')?
        .trim_start();
    let close = match rest.chars().next()? {
        '(' => ')',
        '[' => ']',
        _ => return None,
    };
    let inner = &rest[1..rest.find(close)?];
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('L').parse::<u64>().ok())
        .collect()
}

fn usize_dim(d: u64) -> usize {
    usize::try_from(d).unwrap_or(usize::MAX)
}

/// A 1-D array is one channel named after the file stem (so `drive_end.npy` gives
/// `drive_end`); a 2-D (n, c) array gives `ch0`..`ch{c-1}`, in C or Fortran order.
pub(super) fn parse_npy(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let stem = Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .unwrap_or("x")
        .to_string();
    let arr = decode_npy(bytes, file, &stem)?;
    let channels = match arr.shape.as_slice() {
        [_] => vec![(stem, arr.data)],
        &[n, c] => {
            let (n, c) = (usize_dim(n), usize_dim(c));
            arr.columns(n, c)
                .into_iter()
                .enumerate()
                .map(|(j, d)| (format!("ch{j}"), d))
                .collect()
        }
        _ => {
            return Err(FormatError::NpyShape {
                file: file.to_string(),
                array: stem,
                shape: arr.shape,
            });
        }
    };
    finish(
        Format::Npy,
        file,
        channels,
        Vec::new(),
        None,
        "the array has a zero-sized dimension",
    )
}

/// Members are taken in archive order: a 0-d or 1-element array is a scalar, a 1-D array
/// a channel named by the member, a 2-D (n, c) array channels `name/ch0`..; members not
/// ending in `.npy` are ignored.
pub(super) fn parse_npz(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let npz_err = |reason: String| FormatError::Npz {
        file: file.to_string(),
        reason,
    };
    let mut archive = guarded(file, "NPZ", || {
        npyz::npz::NpzArchive::new(Cursor::new(bytes))
    })?
    .map_err(|e| npz_err(e.to_string()))?;
    let zip = archive.zip_archive();
    let mut budget = MAX_DECOMPRESSED_BYTES;
    let mut channels = Vec::new();
    let mut scalars = Vec::new();
    for index in 0..zip.len() {
        let member = guarded(
            file,
            "NPZ",
            || -> Result<Option<(String, Vec<u8>, u64)>, String> {
                let mut entry = zip.by_index(index).map_err(|e| e.to_string())?;
                let Some(name) = entry.name().strip_suffix(".npy").map(str::to_string) else {
                    return Ok(None);
                };
                // Deflate expands at most about 1032:1, so the stored size bounds the output.
                let stored = entry.compressed_size().min(bytes.len() as u64);
                let cap = budget.min(stored.saturating_mul(MAX_DEFLATE_RATIO).saturating_add(64));
                let mut buf = Vec::new();
                (&mut entry)
                    .take(cap.saturating_add(1))
                    .read_to_end(&mut buf)
                    .map_err(|e| format!("member '{name}.npy': {e}"))?;
                Ok(Some((name, buf, cap)))
            },
        )?
        .map_err(npz_err)?;
        let Some((name, buf, cap)) = member else {
            continue;
        };
        if buf.len() as u64 > cap {
            return Err(FormatError::DecompressedTooLarge {
                file: file.to_string(),
                limit: cap,
            });
        }
        budget -= buf.len() as u64;
        let arr = decode_npy(&buf, file, &name)?;
        let len = arr.data.len();
        match arr.shape.as_slice() {
            _ if len == 1 && arr.shape.len() <= 2 => scalars.push((name, arr.data[0])),
            [] => {}
            [_] => channels.push((name, arr.data)),
            &[n, c] => {
                let (n, c) = (usize_dim(n), usize_dim(c));
                for (j, d) in arr.columns(n, c).into_iter().enumerate() {
                    channels.push((format!("{name}/ch{j}"), d));
                }
            }
            _ => {
                return Err(FormatError::NpyShape {
                    file: file.to_string(),
                    array: name,
                    shape: arr.shape,
                });
            }
        }
    }
    finish(
        Format::Npz,
        file,
        channels,
        scalars,
        None,
        "it needs at least one 1-D or 2-D array member",
    )
}
