//! MATLAB v5 MAT files: numeric variables, plain or compressed; v7.3 (HDF5) is refused.

use super::{
    Format, FormatError, MAX_DECOMPRESSED_BYTES, MAX_DEFLATE_RATIO, Table, finish, guarded,
};
use std::io::{Cursor, Read};

const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
pub(super) const HDF5_SIGNATURE: &[u8] = b"\x89HDF\r\n\x1a\n";

/// Reads a u32 with the file's byte order; `None` past the end.
fn mat_u32(b: &[u8], at: usize, big: bool) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    let a = [s[0], s[1], s[2], s[3]];
    Some(if big {
        u32::from_be_bytes(a)
    } else {
        u32::from_le_bytes(a)
    })
}

/// A data element tag: (type, payload size, tag length, small-element form).
fn mat_tag(b: &[u8], at: usize, big: bool) -> Option<(u32, usize, usize, bool)> {
    let first = mat_u32(b, at, big)?;
    if first >> 16 != 0 {
        Some((first & 0xFFFF, (first >> 16) as usize, 4, true))
    } else {
        let size = mat_u32(b, at + 4, big)?;
        Some((first, usize::try_from(size).ok()?, 8, false))
    }
}

/// Checks one uncompressed miMATRIX payload so that `matfile` (which multiplies the
/// dimensions in i32 and rounds sub-element sizes up without overflow checks) only ever
/// sees consistent values. Returns the array class.
fn check_mat_matrix(el: &[u8], big: bool) -> Result<u32, String> {
    let flags_ok = mat_u32(el, 0, big) == Some(MI_UINT32) && mat_u32(el, 4, big) == Some(8);
    let class = mat_u32(el, 8, big)
        .filter(|_| flags_ok)
        .ok_or("bad array flags")?
        & 0xFF;
    if (1..=4).contains(&class) {
        // cell, struct, object, char: skipped as a whole by the reader
        return Ok(class);
    }
    let (ty, size, hl, _) = mat_tag(el, 16, big).ok_or("missing dimensions")?;
    if ty != MI_INT32 || size < 8 || size % 4 != 0 || size > el.len().saturating_sub(16 + hl) {
        return Err("bad dimensions sub-element".into());
    }
    let mut prod: i32 = 1;
    for k in 0..size / 4 {
        let d = mat_u32(el, 16 + hl + 4 * k, big).ok_or("truncated dimensions")? as i32;
        prod = (d >= 0)
            .then(|| prod.checked_mul(d))
            .flatten()
            .ok_or("impossible array size")?;
    }
    let mut at = 16 + hl + size.next_multiple_of(8);
    while at < el.len() {
        let (_, size, hl, small) = mat_tag(el, at, big).ok_or("truncated sub-element")?;
        let room = el.len() - at - hl;
        if size > room || (small && size > 4) {
            return Err(format!(
                "a sub-element declares {size} bytes but only {room} remain"
            ));
        }
        let padded = if small { 4 } else { size.next_multiple_of(8) };
        at += hl + padded;
    }
    Ok(class)
}

const MX_DOUBLE_CLASS: u8 = 6;
const MX_INT32_CLASS: u8 = 12;

/// `matfile` rejects int32 arrays stored as miINT32 (it checks them against the uint32
/// rules). Every value is converted to f64 anyway, so the copy handed to it is relabelled
/// as double, whose rules accept miINT32 data and convert it exactly.
fn relabel_int32(out: &mut [u8], payload_at: usize, class: u32, big: bool) {
    if class == u32::from(MX_INT32_CLASS) {
        let at = payload_at + 8 + if big { 3 } else { 0 };
        if let Some(b) = out.get_mut(at) {
            *b = MX_DOUBLE_CLASS;
        }
    }
}

/// Validates the header and every top-level element, and keeps only the elements the
/// reader understands (numeric or compressed variables), so unknown element types
/// neither abort the whole file nor reach the reader.
fn prepare_mat(bytes: &[u8], file: &str) -> Result<Vec<u8>, FormatError> {
    if bytes.starts_with(b"MATLAB 7.3 MAT-file") || bytes.get(512..520) == Some(HDF5_SIGNATURE) {
        return Err(FormatError::MatV73 {
            file: file.to_string(),
        });
    }
    let not_mat = |reason: String| FormatError::NotMat {
        file: file.to_string(),
        reason,
    };
    if bytes.len() < 128 {
        return Err(not_mat(format!(
            "it is {} bytes long, shorter than the 128-byte MAT header",
            bytes.len()
        )));
    }
    let big = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        _ => return Err(not_mat("the header has no endian marker".into())),
    };
    let version = if big {
        u16::from_be_bytes([bytes[124], bytes[125]])
    } else {
        u16::from_le_bytes([bytes[124], bytes[125]])
    };
    if version != 0x0100 || bytes[..4].contains(&0) {
        return Err(not_mat(format!(
            "unsupported header version {version:#06x}"
        )));
    }
    let malformed = |reason: String| FormatError::MatMalformed {
        file: file.to_string(),
        reason,
    };
    let mut out = bytes[..128].to_vec();
    let mut at = 128;
    let mut budget = MAX_DECOMPRESSED_BYTES;
    while at < bytes.len() {
        let Some((ty, size, hl, small)) = mat_tag(bytes, at, big) else {
            return Err(malformed(format!("truncated element at byte {at}")));
        };
        let room = bytes.len() - at - hl;
        if size > room || (small && size > 4) {
            return Err(malformed(format!(
                "the element at byte {at} declares {size} bytes but only {room} remain; the file is truncated"
            )));
        }
        let pad = match (small, ty) {
            (true, _) => 4 - size,
            (false, MI_COMPRESSED) => 0,
            (false, _) => size.next_multiple_of(8) - size,
        };
        let next = (at + hl + size + pad).min(bytes.len());
        match ty {
            MI_MATRIX if !small => {
                let class = check_mat_matrix(&bytes[at + hl..at + hl + size], big)
                    .map_err(|r| malformed(format!("the variable at byte {at}: {r}")))?;
                let payload_at = out.len() + hl;
                out.extend_from_slice(&bytes[at..next]);
                relabel_int32(&mut out, payload_at, class, big);
            }
            MI_COMPRESSED if !small => {
                let payload = &bytes[at + hl..at + hl + size];
                let inflated = guarded(file, "MAT", || inflate_mat_element(payload, big, budget))?
                    .map_err(|r| malformed(format!("the compressed variable at byte {at}: {r}")))?;
                let Some(el) = inflated else {
                    at = next;
                    continue;
                };
                budget = budget.saturating_sub(el.len() as u64);
                let class = check_mat_matrix(&el[8..], big)
                    .map_err(|r| malformed(format!("the compressed variable at byte {at}: {r}")))?;
                let payload_at = out.len() + 8;
                out.extend_from_slice(&el);
                relabel_int32(&mut out, payload_at, class, big);
                out.resize(out.len().next_multiple_of(8), 0);
            }
            _ => {}
        }
        at = next;
    }
    Ok(out)
}

/// Inflates one miCOMPRESSED payload (a zlib stream holding one data element) with
/// bounded memory: the inner element's declared size is checked against the budget and
/// the compressed length before it is read, and reading stops at that size. Returns the
/// inner element (tag included), or `None` when it is not a variable.
///
/// The deflate decoder available here is the one behind the NPZ (zip) reader, so the raw
/// deflate stream is wrapped in a minimal one-entry zip archive to reach it.
fn inflate_mat_element(payload: &[u8], big: bool, budget: u64) -> Result<Option<Vec<u8>>, String> {
    let (&cmf, rest) = payload.split_first().ok_or("empty compressed data")?;
    let (&flg, raw) = rest.split_first().ok_or("truncated zlib header")?;
    if cmf & 0x0F != 8 || (u16::from(cmf) * 256 + u16::from(flg)) % 31 != 0 || flg & 0x20 != 0 {
        return Err("not a zlib stream MATLAB writes".into());
    }
    let len = u32::try_from(raw.len()).map_err(|_| "compressed data too large")?;
    let mut zip = Vec::with_capacity(raw.len() + 128);
    let common = |z: &mut Vec<u8>| {
        z.extend(20u16.to_le_bytes()); // version needed
        z.extend(0u16.to_le_bytes()); // flags
        z.extend(8u16.to_le_bytes()); // deflate
        z.extend([0u8; 8]); // time, date, crc
        z.extend(len.to_le_bytes());
        z.extend(u32::MAX.to_le_bytes());
        z.extend(1u16.to_le_bytes()); // name length
    };
    zip.extend(0x0403_4b50u32.to_le_bytes());
    common(&mut zip);
    zip.extend(0u16.to_le_bytes()); // extra length
    zip.push(b'm');
    zip.extend(raw);
    let directory_at = zip.len() as u32;
    zip.extend(0x0201_4b50u32.to_le_bytes());
    zip.extend(20u16.to_le_bytes()); // version made by
    common(&mut zip);
    zip.extend([0u8; 12]); // extra, comment, disk, internal and external attributes
    zip.extend(0u32.to_le_bytes()); // local header offset
    zip.push(b'm');
    let directory_len = zip.len() as u32 - directory_at;
    zip.extend(0x0605_4b50u32.to_le_bytes());
    zip.extend([0u8; 4]); // disk numbers
    zip.extend(1u16.to_le_bytes());
    zip.extend(1u16.to_le_bytes());
    zip.extend(directory_len.to_le_bytes());
    zip.extend(directory_at.to_le_bytes());
    zip.extend(0u16.to_le_bytes());

    let damaged = |e: &dyn std::fmt::Display| format!("the compressed data is damaged ({e})");
    let mut archive = npyz::npz::NpzArchive::new(Cursor::new(zip)).map_err(|e| damaged(&e))?;
    let mut entry = archive.zip_archive().by_index(0).map_err(|e| damaged(&e))?;
    let mut tag = [0u8; 8];
    entry.read_exact(&mut tag).map_err(|e| damaged(&e))?;
    let Some((ty, size, _, small)) = mat_tag(&tag, 0, big) else {
        return Err("truncated inner tag".into());
    };
    if small || ty != MI_MATRIX {
        return Ok(None);
    }
    let size = size as u64;
    let limit = (raw.len() as u64).saturating_mul(MAX_DEFLATE_RATIO);
    if size > limit || size > budget {
        return Err(format!(
            "it declares {size} bytes, more than {} compressed bytes can hold or than the {MAX_DECOMPRESSED_BYTES}-byte limit allows",
            raw.len()
        ));
    }
    let mut el = tag.to_vec();
    (&mut entry)
        .take(size)
        .read_to_end(&mut el)
        .map_err(|e| damaged(&e))?;
    if (el.len() as u64) < 8 + size {
        return Err(format!(
            "it declares {size} bytes but inflates to only {}",
            el.len() - 8
        ));
    }
    Ok(Some(el))
}

fn mat_real(data: &matfile::NumericData) -> Option<Vec<f64>> {
    use matfile::NumericData as N;
    fn conv<T: Copy>(real: &[T], imag: &Option<Vec<T>>, f: impl Fn(T) -> f64) -> Option<Vec<f64>> {
        imag.is_none().then(|| real.iter().map(|&x| f(x)).collect())
    }
    match data {
        N::Int8 { real, imag } => conv(real, imag, f64::from),
        N::UInt8 { real, imag } => conv(real, imag, f64::from),
        N::Int16 { real, imag } => conv(real, imag, f64::from),
        N::UInt16 { real, imag } => conv(real, imag, f64::from),
        N::Int32 { real, imag } => conv(real, imag, f64::from),
        N::UInt32 { real, imag } => conv(real, imag, f64::from),
        N::Int64 { real, imag } => conv(real, imag, |x| x as f64),
        N::UInt64 { real, imag } => conv(real, imag, |x| x as f64),
        N::Single { real, imag } => conv(real, imag, f64::from),
        N::Double { real, imag } => conv(real, imag, |x| x),
    }
}

/// Numeric n-by-1 or 1-by-n variables (n > 1) become channels by variable name, 1-by-1
/// variables scalars, n-by-c matrices channels `name/ch0`.. (one per column); character,
/// cell, struct and sparse variables are ignored.
pub(super) fn parse_mat(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let prepared = prepare_mat(bytes, file)?;
    let mat =
        guarded(file, "MAT", || matfile::MatFile::parse(prepared.as_slice()))?.map_err(|e| {
            FormatError::MatMalformed {
                file: file.to_string(),
                reason: format!("the MAT reader rejected it ({e})"),
            }
        })?;
    let mut channels = Vec::new();
    let mut scalars = Vec::new();
    for a in mat.arrays() {
        let name = a.name().to_string();
        let Some(data) = mat_real(a.data()) else {
            return Err(FormatError::MatComplex {
                file: file.to_string(),
                variable: name,
            });
        };
        let shape_err = || FormatError::MatShape {
            file: file.to_string(),
            variable: name.clone(),
            shape: a.size().clone(),
        };
        match a.size().as_slice() {
            &[1, 1] => scalars.push((name, data.first().copied().unwrap_or(f64::NAN))),
            &[_, 1] | &[1, _] => channels.push((name, data)),
            &[r, c] if r > 1 && c > 1 => {
                for (j, col) in data.chunks(r).take(c).enumerate() {
                    channels.push((format!("{name}/ch{j}"), col.to_vec()));
                }
            }
            &[r, c] if r == 0 || c == 0 => {
                return Err(FormatError::ZeroLength {
                    file: file.to_string(),
                    channel: name,
                });
            }
            _ => return Err(shape_err()),
        }
    }
    finish(
        Format::Mat,
        file,
        channels,
        scalars,
        None,
        "it needs at least one numeric vector variable",
    )
}
