//! Reading measured accelerometer recordings (WAV, CSV, NPY, NPZ, MAT v5) into plain data.
//!
//! Everything here treats the file as untrusted: sizes declared inside a file are checked
//! against the bytes actually present before anything is allocated from them, and the
//! third-party parsers are fed only input that has passed those checks (with a panic guard
//! as a last line of defence), so a damaged or hostile file yields a [`FormatError`].

use std::io::{Cursor, Read};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// Upper bound on bytes produced by decompressing NPZ members or compressed MAT
/// variables, so that a small file cannot expand into an unbounded allocation; it stays
/// above any honest recording that fits the input-size limits callers use.
const MAX_DECOMPRESSED_BYTES: u64 = 1 << 32;

/// NumPy itself never writes headers near this size; a bigger one is treated as damage.
const MAX_NPY_HEADER_BYTES: usize = 1 << 16;

/// Deeply nested header literals could exhaust the stack of the recursive header parser.
const MAX_NPY_HEADER_NESTING: usize = 8;

const SUPPORTED_EXTENSIONS: &str = ".wav, .csv, .npy, .npz, .mat";

/// A recording's file format, from its extension (`.wav`, `.csv`, `.npy`, `.npz`, `.mat`), case-insensitive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Wav,
    Csv,
    Npy,
    Npz,
    Mat,
}

impl Format {
    /// The extension is the only format hint users reliably give; content sniffing would
    /// make a misnamed file fail with a confusing message from the wrong parser.
    pub fn of_path(p: &Path) -> Result<Format, FormatError> {
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "wav" => Ok(Format::Wav),
            "csv" => Ok(Format::Csv),
            "npy" => Ok(Format::Npy),
            "npz" => Ok(Format::Npz),
            "mat" => Ok(Format::Mat),
            _ => Err(FormatError::UnknownExtension {
                path: p.display().to_string(),
                ext,
            }),
        }
    }

    /// Short lowercase name, the same as the extension, for messages and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Wav => "wav",
            Format::Csv => "csv",
            Format::Npy => "npy",
            Format::Npz => "npz",
            Format::Mat => "mat",
        }
    }
}

/// What a file holds: named channels of samples (all of one length), named scalars, and the sample rate if the file says it.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub format: Format,
    /// channel names in file order
    pub channels: Vec<(String, Vec<f64>)>,
    /// scalar variables (a MAT 1x1 numeric array, an .npz 0-d or 1-element array); e.g. CWRU's `X106RPM`
    pub scalars: Vec<(String, f64)>,
    /// WAV only: the header's rate
    pub sample_rate_hz: Option<f64>,
}

impl Table {
    /// Callers pick channels by the name the file gives them (e.g. `X105_DE_time`).
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Operating conditions such as shaft speed are often stored beside the signals.
    pub fn scalar(&self, name: &str) -> Option<f64> {
        self.scalars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// For listing what a file offers when the user asked for a channel it lacks.
    pub fn channel_names(&self) -> Vec<&str> {
        self.channels.iter().map(|(n, _)| n.as_str()).collect()
    }
}

/// Why a recording could not be read; every message names the offending value and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    #[error(
        "{path}: unknown file extension '{ext}'; supported extensions are {SUPPORTED_EXTENSIONS} (rename the file or convert it)"
    )]
    UnknownExtension { path: String, ext: String },

    #[error("{path}: cannot read the file: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },

    #[error(
        "{path}: the file is {size} bytes, more than the limit of {limit} bytes; cut the recording into shorter files or raise the limit"
    )]
    TooLarge { path: String, size: u64, limit: u64 },

    #[error("{file}: the file is empty; check that the recording was written completely")]
    Empty { file: String },

    #[error("{file}: the CSV has a header row but no data rows; add one row of numbers per sample")]
    NoDataRows { file: String },

    #[error("{file}: the {format} file holds no channel of samples; {hint}")]
    NoChannels {
        file: String,
        format: &'static str,
        hint: &'static str,
    },

    #[error("{file}: channel '{channel}' has no samples; remove it or export the recording again")]
    ZeroLength { file: String, channel: String },

    #[error(
        "{file}: channel '{channel}' has {count} non-finite value(s) (NaN or infinity), the first at sample index {index} (0-based); fix or drop those samples before analysis"
    )]
    NonFinite {
        file: String,
        channel: String,
        index: usize,
        count: usize,
    },

    #[error(
        "{file}: channel '{first}' has {first_len} samples but channel '{other}' has {other_len}; all channels of one recording must have the same length, so store them in separate files or trim them"
    )]
    LengthMismatch {
        file: String,
        first: String,
        first_len: usize,
        other: String,
        other_len: usize,
    },

    #[error("{file}: not a readable WAV file: {reason}")]
    Wav { file: String, reason: String },

    #[error(
        "{file}: {bits}-bit {kind} WAV is not supported; convert it to 16-bit or 32-bit integer PCM or to 32-bit float (e.g. `sox in.wav -b 16 out.wav`)"
    )]
    WavUnsupportedBits {
        file: String,
        bits: u16,
        kind: &'static str,
    },

    #[error("{file}: cannot parse the CSV: {reason}; the file must be comma-separated text")]
    Csv { file: String, reason: String },

    #[error(
        "{file}: row {row}, column '{column}': '{text}' is not a number; every cell below the header must be a decimal number"
    )]
    CsvNotNumber {
        file: String,
        row: u64,
        column: String,
        text: String,
    },

    #[error(
        "{file}: row {row} has {found} cells but the header has {expected}; every row needs one cell per column (only ',' separates cells)"
    )]
    CsvRagged {
        file: String,
        row: u64,
        expected: usize,
        found: usize,
    },

    #[error(
        "{file}: the header names column '{name}' more than once; give each column a unique name"
    )]
    CsvDuplicateHeader { file: String, name: String },

    #[error(
        "{file}: array '{array}' is not a valid NPY array: {reason}; save it again with numpy.save"
    )]
    NpyMalformed {
        file: String,
        array: String,
        reason: String,
    },

    #[error(
        "{file}: array '{array}' has dtype '{dtype}', which is not supported; convert it with .astype(numpy.float64) (supported: f8, f4, i2, i4, i8)"
    )]
    NpyDtype {
        file: String,
        array: String,
        dtype: String,
    },

    #[error(
        "{file}: array '{array}' has shape {shape:?}, which is not supported; store signals as 1-D (n,) or 2-D (n, channels) arrays"
    )]
    NpyShape {
        file: String,
        array: String,
        shape: Vec<u64>,
    },

    #[error("{file}: not a readable NPZ archive: {reason}; save it again with numpy.savez")]
    Npz { file: String, reason: String },

    #[error(
        "{file}: decompressed contents exceed {limit} bytes; split the archive or save it uncompressed"
    )]
    DecompressedTooLarge { file: String, limit: u64 },

    #[error(
        "{file}: this is a MATLAB v7.3 (HDF5) MAT file, which is not supported; re-save it in MATLAB with save(file, '-v7') or in Python with scipy.io.savemat"
    )]
    MatV73 { file: String },

    #[error(
        "{file}: not a MATLAB v5 MAT file ({reason}); re-save it in MATLAB with save(file, '-v7') or in Python with scipy.io.savemat"
    )]
    NotMat { file: String, reason: String },

    #[error("{file}: damaged MAT file: {reason}; re-save it in MATLAB with save(file, '-v7')")]
    MatMalformed { file: String, reason: String },

    #[error(
        "{file}: variable '{variable}' is complex; vibration signals must be real, so store real(x) instead"
    )]
    MatComplex { file: String, variable: String },

    #[error(
        "{file}: variable '{variable}' has size {shape:?}, which is not supported; store signals as n-by-1 vectors or n-by-channels matrices"
    )]
    MatShape {
        file: String,
        variable: String,
        shape: Vec<usize>,
    },

    #[error(
        "{file}: the {parser} reader failed unexpectedly on this file; the file is probably damaged"
    )]
    Internal { file: String, parser: &'static str },
}

/// Reads the whole file. `max_bytes` bounds the file size (error if bigger, checked before reading).
pub fn read(path: &Path, max_bytes: u64) -> Result<Table, FormatError> {
    let format = Format::of_path(path)?;
    let shown = path.display().to_string();
    let io_err = |source| FormatError::Io {
        path: shown.clone(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io_err)?.len();
    if size > max_bytes {
        return Err(FormatError::TooLarge {
            path: shown,
            size,
            limit: max_bytes,
        });
    }
    let file = std::fs::File::open(path).map_err(io_err)?;
    // The file may grow between the size check and the read; never take more than the limit.
    let mut bytes = Vec::new();
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io_err)?;
    if bytes.len() as u64 > max_bytes {
        return Err(FormatError::TooLarge {
            path: shown,
            size: bytes.len() as u64,
            limit: max_bytes,
        });
    }
    parse(format, &bytes, &shown)
}

/// The same from bytes already in memory (the tests use this; `read` calls it).
///
/// `source` names the file in error messages; for `.npy` its stem also names the channel.
/// WAV integer samples are divided by 2^(bits-1), so their unit is full scale, in [-1, 1),
/// and the caller's `--unit` applies; every other format's numbers are returned as stored.
pub fn parse(format: Format, bytes: &[u8], source: &str) -> Result<Table, FormatError> {
    if bytes.is_empty() {
        return Err(FormatError::Empty {
            file: source.to_string(),
        });
    }
    match format {
        Format::Wav => parse_wav(bytes, source),
        Format::Csv => parse_csv(bytes, source),
        Format::Npy => parse_npy(bytes, source),
        Format::Npz => parse_npz(bytes, source),
        Format::Mat => parse_mat(bytes, source),
    }
}

/// Runs a third-party parser so that a bug in it surfaces as an error, not a crash.
fn guarded<T>(file: &str, parser: &'static str, f: impl FnOnce() -> T) -> Result<T, FormatError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|_| FormatError::Internal {
        file: file.to_string(),
        parser,
    })
}

/// Enforces the invariants callers rely on: at least one channel, one common non-zero
/// length, and no NaN or infinity anywhere.
fn finish(
    format: Format,
    file: &str,
    channels: Vec<(String, Vec<f64>)>,
    scalars: Vec<(String, f64)>,
    sample_rate_hz: Option<f64>,
    hint: &'static str,
) -> Result<Table, FormatError> {
    let Some((first, first_data)) = channels.first() else {
        return Err(FormatError::NoChannels {
            file: file.to_string(),
            format: format.as_str(),
            hint,
        });
    };
    for (name, data) in &channels {
        if data.is_empty() {
            return Err(FormatError::ZeroLength {
                file: file.to_string(),
                channel: name.clone(),
            });
        }
        if data.len() != first_data.len() {
            return Err(FormatError::LengthMismatch {
                file: file.to_string(),
                first: first.clone(),
                first_len: first_data.len(),
                other: name.clone(),
                other_len: data.len(),
            });
        }
        check_finite(file, name, data)?;
    }
    for (name, value) in &scalars {
        check_finite(file, name, std::slice::from_ref(value))?;
    }
    Ok(Table {
        format,
        channels,
        scalars,
        sample_rate_hz,
    })
}

fn check_finite(file: &str, name: &str, data: &[f64]) -> Result<(), FormatError> {
    let mut bad = data.iter().enumerate().filter(|(_, v)| !v.is_finite());
    if let Some((index, _)) = bad.next() {
        return Err(FormatError::NonFinite {
            file: file.to_string(),
            channel: name.to_string(),
            index,
            count: 1 + bad.count(),
        });
    }
    Ok(())
}

// ---------------------------------------------------------------- WAV

/// Integer samples come back divided by 2^(bits-1), i.e. in full-scale units in [-1, 1);
/// the physical unit is then unknown here and the caller's `--unit` applies. 32-bit float
/// samples are returned as stored. Channels are named `ch0`, `ch1`, ... in interleave order.
fn parse_wav(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let wav_err = |reason: String| FormatError::Wav {
        file: file.to_string(),
        reason,
    };
    let reader = guarded(file, "WAV", || hound::WavReader::new(Cursor::new(bytes)))?
        .map_err(|e| wav_err(e.to_string()))?;
    let spec = reader.spec();
    let n_ch = usize::from(spec.channels);
    if n_ch == 0 {
        return Err(wav_err("the header declares zero channels".into()));
    }
    if spec.sample_rate == 0 {
        return Err(wav_err("the header declares a sample rate of 0 Hz".into()));
    }
    let bits = spec.bits_per_sample;
    let is_float = spec.sample_format == hound::SampleFormat::Float;
    let supported = if is_float {
        bits == 32
    } else {
        matches!(bits, 8 | 16 | 32)
    };
    if !supported {
        return Err(FormatError::WavUnsupportedBits {
            file: file.to_string(),
            bits,
            kind: if is_float { "float" } else { "integer PCM" },
        });
    }
    // The declared sample count is not trusted for allocation: cap it by what the bytes can hold.
    let declared = usize::try_from(reader.len()).unwrap_or(usize::MAX);
    let per_channel = declared.min(bytes.len() / usize::from(bits / 8).max(1)) / n_ch;
    let mut channels: Vec<Vec<f64>> = (0..n_ch).map(|_| Vec::with_capacity(per_channel)).collect();
    let collected = guarded(file, "WAV", || -> Result<(), String> {
        let mut reader = reader;
        let mut push = |i: usize, v: f64| {
            if let Some(ch) = channels.get_mut(i % n_ch) {
                ch.push(v);
            }
        };
        if is_float {
            for (i, s) in reader.samples::<f32>().enumerate() {
                push(i, f64::from(s.map_err(|e| e.to_string())?));
            }
        } else {
            let scale = f64::from(1u32 << (bits - 1));
            for (i, s) in reader.samples::<i32>().enumerate() {
                push(i, f64::from(s.map_err(|e| e.to_string())?) / scale);
            }
        }
        Ok(())
    })?;
    collected.map_err(wav_err)?;
    let lens: Vec<usize> = channels.iter().map(Vec::len).collect();
    if lens.iter().any(|&l| l != lens[0]) {
        return Err(wav_err(format!(
            "the sample data ends in the middle of a frame ({} samples for {n_ch} channels); the file is truncated",
            lens.iter().sum::<usize>()
        )));
    }
    let channels = channels
        .into_iter()
        .enumerate()
        .map(|(i, d)| (format!("ch{i}"), d))
        .collect();
    finish(
        Format::Wav,
        file,
        channels,
        Vec::new(),
        Some(f64::from(spec.sample_rate)),
        "the data chunk is empty",
    )
}

// ---------------------------------------------------------------- CSV

/// The first row names the columns; a column with an empty header cell is skipped, so
/// index or comment columns can be blanked out rather than deleted. Row numbers in errors
/// are file line numbers, with the header on line 1.
fn parse_csv(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let csv_err = |e: csv::Error| FormatError::Csv {
        file: file.to_string(),
        reason: e.to_string(),
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .delimiter(b',')
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = reader.headers().map_err(csv_err)?.clone();
    let mut columns: Vec<(usize, String)> = Vec::new();
    for (i, h) in headers.iter().enumerate() {
        if h.is_empty() {
            continue;
        }
        if columns.iter().any(|(_, n)| n == h) {
            return Err(FormatError::CsvDuplicateHeader {
                file: file.to_string(),
                name: h.to_string(),
            });
        }
        columns.push((i, h.to_string()));
    }
    if columns.is_empty() {
        return Err(FormatError::NoChannels {
            file: file.to_string(),
            format: Format::Csv.as_str(),
            hint: "the first row must name the columns, e.g. 'time,accel'",
        });
    }
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut rows = 0usize;
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(csv_err)?;
        let row = record.position().map(|p| p.line()).unwrap_or(k as u64 + 2);
        if record.len() != headers.len() {
            return Err(FormatError::CsvRagged {
                file: file.to_string(),
                row,
                expected: headers.len(),
                found: record.len(),
            });
        }
        for ((idx, name), out) in columns.iter().zip(data.iter_mut()) {
            let text = record.get(*idx).unwrap_or("");
            let v: f64 = text.parse().map_err(|_| FormatError::CsvNotNumber {
                file: file.to_string(),
                row,
                column: name.clone(),
                text: text.to_string(),
            })?;
            out.push(v);
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(FormatError::NoDataRows {
            file: file.to_string(),
        });
    }
    let channels = columns.into_iter().map(|(_, n)| n).zip(data).collect();
    finish(Format::Csv, file, channels, Vec::new(), None, "")
}

// ---------------------------------------------------------------- NPY / NPZ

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
    if bytes.len() < 10 || !bytes.starts_with(b"\x93NUMPY") {
        return Err(bad("it does not start with the NPY magic bytes".into()));
    }
    let (start, header_len) = match bytes[6] {
        1 => (10, usize::from(u16::from_le_bytes([bytes[8], bytes[9]]))),
        2 | 3 => {
            let Some(b) = bytes.get(8..12) else {
                return Err(bad("the header is truncated".into()));
            };
            let len = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            (12, usize::try_from(len).unwrap_or(usize::MAX))
        }
        v => return Err(bad(format!("unknown NPY format version {v}"))),
    };
    if header_len > MAX_NPY_HEADER_BYTES {
        return Err(bad(format!("the header claims {header_len} bytes")));
    }
    let Some(header) = bytes.get(start..start + header_len) else {
        return Err(bad(format!(
            "the header claims {header_len} bytes but the file has only {}",
            bytes.len().saturating_sub(start)
        )));
    };
    let mut depth = 0usize;
    for &b in header {
        match b {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_NPY_HEADER_NESTING {
            return Err(bad("the header is nested too deeply".into()));
        }
    }
    let Some(shape) = scan_shape(header) else {
        return Err(bad("the header has no readable 'shape' entry".into()));
    };
    let total = shape
        .iter()
        .filter(|&&d| d != 0)
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| bad(format!("the shape {shape:?} is impossibly large")))?;
    let total = if shape.contains(&0) { 0 } else { total };
    let head = &bytes[..start + header_len];
    let parsed = guarded(file, "NPY", || npyz::NpyHeader::from_reader(head))?
        .map_err(|e| bad(e.to_string()))?;
    if parsed.shape() != shape.as_slice() {
        return Err(bad(format!("the shape {:?} is ambiguous", parsed.shape())));
    }
    let dtype = parsed.dtype();
    let unsupported = || FormatError::NpyDtype {
        file: file.to_string(),
        array: array.to_string(),
        dtype: match &dtype {
            npyz::DType::Plain(ts) => ts.to_string(),
            other => other.descr(),
        },
    };
    let npyz::DType::Plain(ts) = &dtype else {
        return Err(unsupported());
    };
    let size = match (ts.type_char(), ts.size_field()) {
        (npyz::TypeChar::Float, 8 | 4) | (npyz::TypeChar::Int, 2 | 4 | 8) => ts.size_field(),
        _ => return Err(unsupported()),
    };
    let big = matches!(ts.endianness(), npyz::Endianness::Big);
    let body = &bytes[start + header_len..];
    let need = total
        .checked_mul(size)
        .and_then(|n| usize::try_from(n).ok())
        .filter(|&n| n <= body.len())
        .ok_or_else(|| {
            bad(format!(
                "the header promises {total} values of {size} bytes but only {} bytes follow; the file is truncated",
                body.len()
            ))
        })?;
    let body = &body[..need];
    let float = ts.type_char() == npyz::TypeChar::Float;
    let data: Vec<f64> = match (float, size) {
        (true, 8) => body
            .chunks_exact(8)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]];
                if big {
                    f64::from_be_bytes(a)
                } else {
                    f64::from_le_bytes(a)
                }
            })
            .collect(),
        (true, _) => body
            .chunks_exact(4)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3]];
                f64::from(if big {
                    f32::from_be_bytes(a)
                } else {
                    f32::from_le_bytes(a)
                })
            })
            .collect(),
        (false, 2) => body
            .chunks_exact(2)
            .map(|c| {
                let a = [c[0], c[1]];
                f64::from(if big {
                    i16::from_be_bytes(a)
                } else {
                    i16::from_le_bytes(a)
                })
            })
            .collect(),
        (false, 4) => body
            .chunks_exact(4)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3]];
                f64::from(if big {
                    i32::from_be_bytes(a)
                } else {
                    i32::from_le_bytes(a)
                })
            })
            .collect(),
        (false, _) => body
            .chunks_exact(8)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]];
                (if big {
                    i64::from_be_bytes(a)
                } else {
                    i64::from_le_bytes(a)
                }) as f64
            })
            .collect(),
    };
    Ok(NpyArray {
        shape,
        fortran: parsed.order() == npyz::Order::Fortran,
        data,
    })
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
fn parse_npy(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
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
fn parse_npz(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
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

// ---------------------------------------------------------------- MAT

const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const HDF5_SIGNATURE: &[u8] = b"\x89HDF\r\n\x1a\n";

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

/// Deflate cannot expand data by more than about 1032:1, so a compressed variable that
/// declares more than this per input byte is damaged or hostile.
const MAX_DEFLATE_RATIO: u64 = 1032;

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
fn parse_mat(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use npyz::WriterBuilder;

    // ------------------------------------------------------------ builders

    fn wav_bytes(spec: hound::WavSpec, frames: &[Vec<f64>]) -> Vec<u8> {
        let mut cur = Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cur, spec).expect("writer");
            for frame in frames {
                for &s in frame {
                    match spec.sample_format {
                        hound::SampleFormat::Float => w.write_sample(s as f32).expect("write"),
                        hound::SampleFormat::Int => w.write_sample(s as i32).expect("write"),
                    }
                }
            }
            w.finalize().expect("finalize");
        }
        cur.into_inner()
    }

    fn spec(channels: u16, bits: u16, float: bool) -> hound::WavSpec {
        hound::WavSpec {
            channels,
            sample_rate: 12_000,
            bits_per_sample: bits,
            sample_format: if float {
                hound::SampleFormat::Float
            } else {
                hound::SampleFormat::Int
            },
        }
    }

    fn npy_f64(shape: &[u64], data: &[f64], order: npyz::Order) -> Vec<u8> {
        let mut buf = Vec::new();
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .shape(shape)
            .order(order)
            .writer(&mut buf)
            .begin_nd()
            .expect("npy writer");
        w.extend(data.iter().copied()).expect("npy data");
        w.finish().expect("npy finish");
        buf
    }

    fn npy_typed<T: npyz::Serialize + npyz::AutoSerialize + Copy>(data: &[T]) -> Vec<u8> {
        let mut buf = Vec::new();
        let mut w = npyz::WriteOptions::<T>::new()
            .default_dtype()
            .shape(&[data.len() as u64])
            .writer(&mut buf)
            .begin_nd()
            .expect("npy writer");
        w.extend(data.iter().copied()).expect("npy data");
        w.finish().expect("npy finish");
        buf
    }

    fn npz_bytes(members: &[(&str, &[u64], &[f64])]) -> Vec<u8> {
        let mut npz = npyz::npz::NpzWriter::new(Cursor::new(Vec::new()));
        for (name, shape, data) in members {
            let mut w = npz
                .array::<f64>(name, Default::default())
                .expect("member")
                .default_dtype()
                .shape(shape)
                .begin_nd()
                .expect("npz writer");
            w.extend(data.iter().copied()).expect("npz data");
            w.finish().expect("npz finish");
        }
        npz.zip_writer().finish().expect("zip finish").into_inner()
    }

    fn npz_with_i8_member() -> Vec<u8> {
        let mut npz = npyz::npz::NpzWriter::new(Cursor::new(Vec::new()));
        let mut w = npz
            .array::<i8>("flags", Default::default())
            .expect("member")
            .default_dtype()
            .shape(&[2])
            .begin_nd()
            .expect("npz writer");
        w.extend([1i8, 2]).expect("npz data");
        w.finish().expect("npz finish");
        npz.zip_writer().finish().expect("zip finish").into_inner()
    }

    fn pad8(v: &mut Vec<u8>) {
        while !v.len().is_multiple_of(8) {
            v.push(0);
        }
    }

    fn tagged(ty: u32, payload: &[u8]) -> Vec<u8> {
        let mut v = ty.to_le_bytes().to_vec();
        v.extend((payload.len() as u32).to_le_bytes());
        v.extend(payload);
        pad8(&mut v);
        v
    }

    /// One uncompressed Level-5 miMATRIX element; class 6 = double, 4 = char.
    fn mat_var(
        name: &str,
        dims: &[i32],
        class: u32,
        real: &[f64],
        imag: Option<&[f64]>,
    ) -> Vec<u8> {
        let complex = if imag.is_some() { 0x0800 } else { 0 };
        let mut flags = (class | complex).to_le_bytes().to_vec();
        flags.extend(0u32.to_le_bytes());
        let mut body = tagged(6, &flags);
        let d: Vec<u8> = dims.iter().flat_map(|x| x.to_le_bytes()).collect();
        body.extend(tagged(5, &d));
        body.extend(tagged(1, name.as_bytes()));
        let f64s = |xs: &[f64]| -> Vec<u8> { xs.iter().flat_map(|x| x.to_le_bytes()).collect() };
        if class == 12 {
            let ints: Vec<u8> = real
                .iter()
                .flat_map(|&x| (x as i32).to_le_bytes())
                .collect();
            body.extend(tagged(5, &ints));
        } else if class == 4 {
            let chars: Vec<u8> = real
                .iter()
                .flat_map(|&x| (x as u16).to_le_bytes())
                .collect();
            body.extend(tagged(4, &chars));
        } else {
            body.extend(tagged(9, &f64s(real)));
            if let Some(im) = imag {
                body.extend(tagged(9, &f64s(im)));
            }
        }
        tagged(14, &body)
    }

    fn mat_header(text: &str) -> Vec<u8> {
        let mut h = text.as_bytes().to_vec();
        h.resize(116, b' ');
        h.extend([0u8; 8]);
        h.extend(0x0100u16.to_le_bytes());
        h.extend(b"IM");
        h
    }

    fn mat_file(vars: &[Vec<u8>]) -> Vec<u8> {
        let mut f = mat_header("MATLAB 5.0 MAT-file, Platform: test, Created on: test");
        for v in vars {
            f.extend(v);
        }
        f
    }

    /// A zlib stream with one stored (uncompressed) deflate block.
    fn zlib_stored(data: &[u8]) -> Vec<u8> {
        let mut z = vec![0x78, 0x01, 0x01];
        let len = data.len() as u16;
        z.extend(len.to_le_bytes());
        z.extend((!len).to_le_bytes());
        z.extend(data);
        let (mut a, mut b) = (1u32, 0u32);
        for &x in data {
            a = (a + u32::from(x)) % 65521;
            b = (b + a) % 65521;
        }
        z.extend(((b << 16) | a).to_be_bytes());
        z
    }

    fn err_text(r: Result<Table, FormatError>) -> (FormatError, String) {
        let e = r.expect_err("expected an error");
        let s = e.to_string();
        (e, s)
    }

    // ------------------------------------------------------------ Format / read

    #[test]
    fn format_from_extension_is_case_insensitive() {
        assert_eq!(
            Format::of_path(Path::new("a/b.WAV")).ok(),
            Some(Format::Wav)
        );
        assert_eq!(Format::of_path(Path::new("x.Csv")).ok(), Some(Format::Csv));
        assert_eq!(Format::of_path(Path::new("x.npy")).ok(), Some(Format::Npy));
        assert_eq!(Format::of_path(Path::new("x.NPZ")).ok(), Some(Format::Npz));
        assert_eq!(Format::of_path(Path::new("x.mat")).ok(), Some(Format::Mat));
        assert_eq!(Format::Npz.as_str(), "npz");
        assert_eq!(Format::Mat.as_str(), "mat");
    }

    #[test]
    fn unknown_extension_lists_supported_ones() {
        let e = Format::of_path(Path::new("rec.flac")).expect_err("flac");
        let s = e.to_string();
        assert!(matches!(&e, FormatError::UnknownExtension { ext, .. } if ext == "flac"));
        assert!(
            s.contains("'flac'") && s.contains(".wav, .csv, .npy, .npz, .mat"),
            "{s}"
        );
        assert!(matches!(
            Format::of_path(Path::new("noext")),
            Err(FormatError::UnknownExtension { .. })
        ));
    }

    #[test]
    fn read_checks_size_before_reading_and_reads_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("rec.csv");
        std::fs::write(&p, "a,b\n1,2\n3,4\n").expect("write");
        let (e, s) = err_text(read(&p, 5));
        assert!(
            matches!(
                e,
                FormatError::TooLarge {
                    size: 12,
                    limit: 5,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(s.contains("12 bytes") && s.contains("limit of 5"), "{s}");
        let t = read(&p, 1 << 20).expect("read");
        assert_eq!(t.format, Format::Csv);
        assert_eq!(t.channel("b"), Some(&[2.0, 4.0][..]));
        let missing = dir.path().join("missing.wav");
        assert!(matches!(read(&missing, 100), Err(FormatError::Io { .. })));
        let bad = dir.path().join("rec.txt");
        std::fs::write(&bad, "x").expect("write");
        assert!(matches!(
            read(&bad, 100),
            Err(FormatError::UnknownExtension { .. })
        ));
    }

    #[test]
    fn empty_input_is_refused_for_every_format() {
        for f in [
            Format::Wav,
            Format::Csv,
            Format::Npy,
            Format::Npz,
            Format::Mat,
        ] {
            let (e, s) = err_text(parse(f, b"", "empty.bin"));
            assert!(matches!(e, FormatError::Empty { .. }), "{f:?}: {e:?}");
            assert!(s.contains("empty.bin") && s.contains("empty"), "{s}");
        }
    }

    // ------------------------------------------------------------ WAV

    #[test]
    fn wav_16bit_stereo_is_deinterleaved_and_scaled() {
        let frames = vec![
            vec![0.0, 16384.0],
            vec![-32768.0, 32767.0],
            vec![8192.0, -1.0],
        ];
        let bytes = wav_bytes(spec(2, 16, false), &frames);
        let t = parse(Format::Wav, &bytes, "r.wav").expect("wav");
        assert_eq!(t.format, Format::Wav);
        assert_eq!(t.channel_names(), vec!["ch0", "ch1"]);
        assert_eq!(t.channel("ch0"), Some(&[0.0, -1.0, 0.25][..]));
        assert_eq!(
            t.channel("ch1"),
            Some(&[0.5, 32767.0 / 32768.0, -1.0 / 32768.0][..])
        );
        assert_eq!(t.sample_rate_hz, Some(12_000.0));
        assert!(t.scalars.is_empty());
    }

    #[test]
    fn wav_8bit_and_32bit_integer_are_scaled_to_full_scale() {
        let b8 = wav_bytes(spec(1, 8, false), &[vec![-128.0], vec![64.0], vec![0.0]]);
        let t = parse(Format::Wav, &b8, "r.wav").expect("8-bit");
        assert_eq!(t.channel("ch0"), Some(&[-1.0, 0.5, 0.0][..]));
        let b32 = wav_bytes(
            spec(1, 32, false),
            &[vec![-2147483648.0], vec![1073741824.0]],
        );
        let t = parse(Format::Wav, &b32, "r.wav").expect("32-bit");
        assert_eq!(t.channel("ch0"), Some(&[-1.0, 0.5][..]));
    }

    #[test]
    fn wav_float32_is_read_as_stored() {
        let frames = vec![vec![0.5, -0.25, 3.0], vec![1.5, 0.125, -2.0]];
        let bytes = wav_bytes(spec(3, 32, true), &frames);
        let t = parse(Format::Wav, &bytes, "r.wav").expect("float wav");
        assert_eq!(t.channel_names(), vec!["ch0", "ch1", "ch2"]);
        assert_eq!(t.channel("ch0"), Some(&[0.5, 1.5][..]));
        assert_eq!(t.channel("ch1"), Some(&[-0.25, 0.125][..]));
        assert_eq!(t.channel("ch2"), Some(&[3.0, -2.0][..]));
    }

    #[test]
    fn wav_24bit_is_refused_with_advice() {
        let bytes = wav_bytes(spec(1, 24, false), &[vec![1.0], vec![2.0]]);
        let (e, s) = err_text(parse(Format::Wav, &bytes, "r24.wav"));
        assert!(
            matches!(e, FormatError::WavUnsupportedBits { bits: 24, .. }),
            "{e:?}"
        );
        assert!(s.contains("24-bit") && s.contains("not supported"), "{s}");
        assert!(
            s.contains("16-bit or 32-bit integer") && s.contains("32-bit float"),
            "{s}"
        );
    }

    #[test]
    fn wav_float_nan_is_refused() {
        let bytes = wav_bytes(spec(1, 32, true), &[vec![0.0], vec![f64::NAN], vec![1.0]]);
        let (e, s) = err_text(parse(Format::Wav, &bytes, "n.wav"));
        assert!(
            matches!(&e, FormatError::NonFinite { channel, index: 1, count: 1, .. } if channel == "ch0"),
            "{e:?}"
        );
        assert!(s.contains("'ch0'") && s.contains("index 1"), "{s}");
    }

    #[test]
    fn wav_garbage_is_a_wav_error() {
        let (e, s) = err_text(parse(Format::Wav, b"not a wav file at all", "g.wav"));
        assert!(matches!(e, FormatError::Wav { .. }), "{e:?}");
        assert!(s.contains("g.wav"), "{s}");
    }

    #[test]
    fn wav_without_samples_has_zero_length_channel() {
        let bytes = wav_bytes(spec(1, 16, false), &[]);
        let (e, _) = err_text(parse(Format::Wav, &bytes, "z.wav"));
        assert!(matches!(e, FormatError::ZeroLength { .. }), "{e:?}");
    }

    // ------------------------------------------------------------ CSV

    #[test]
    fn csv_columns_become_channels_with_trimmed_names() {
        let text = " time , accel ,,z\n0, 1.5 ,skip, -2\n0.001,2.5e-1,x,3\n";
        let t = parse(Format::Csv, text.as_bytes(), "c.csv").expect("csv");
        assert_eq!(t.channel_names(), vec!["time", "accel", "z"]);
        assert_eq!(t.channel("time"), Some(&[0.0, 0.001][..]));
        assert_eq!(t.channel("accel"), Some(&[1.5, 0.25][..]));
        assert_eq!(t.channel("z"), Some(&[-2.0, 3.0][..]));
        assert_eq!(t.sample_rate_hz, None);
    }

    #[test]
    fn csv_non_number_names_row_column_and_text() {
        let text = "a,b\n1,2\n3,oops\n";
        let (e, s) = err_text(parse(Format::Csv, text.as_bytes(), "bad.csv"));
        assert!(
            matches!(&e, FormatError::CsvNotNumber { row: 3, column, text, .. } if column == "b" && text == "oops"),
            "{e:?}"
        );
        assert!(
            s.contains("bad.csv")
                && s.contains("row 3")
                && s.contains("'b'")
                && s.contains("'oops'"),
            "{s}"
        );
    }

    #[test]
    fn csv_ragged_rows_are_refused() {
        let (e, s) = err_text(parse(Format::Csv, b"a,b\n1,2\n3\n", "r.csv"));
        assert!(
            matches!(
                e,
                FormatError::CsvRagged {
                    row: 3,
                    expected: 2,
                    found: 1,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(s.contains("row 3"), "{s}");
    }

    #[test]
    fn csv_duplicate_header_is_refused() {
        let (e, s) = err_text(parse(Format::Csv, b"a, b ,b\n1,2,3\n", "d.csv"));
        assert!(
            matches!(&e, FormatError::CsvDuplicateHeader { name, .. } if name == "b"),
            "{e:?}"
        );
        assert!(s.contains("'b'"), "{s}");
    }

    #[test]
    fn csv_header_only_has_no_data_rows() {
        let (e, _) = err_text(parse(Format::Csv, b"a,b\n", "h.csv"));
        assert!(matches!(e, FormatError::NoDataRows { .. }), "{e:?}");
    }

    #[test]
    fn csv_semicolons_are_not_separators() {
        let (e, s) = err_text(parse(Format::Csv, b"a;b\n1;2\n", "s.csv"));
        assert!(
            matches!(&e, FormatError::CsvNotNumber { column, text, .. } if column == "a;b" && text == "1;2"),
            "{e:?}"
        );
        assert!(s.contains("'1;2'"), "{s}");
    }

    #[test]
    fn csv_nan_and_inf_are_counted() {
        let (e, s) = err_text(parse(Format::Csv, b"a,v\n1,NaN\n2,3\n3,inf\n", "n.csv"));
        assert!(
            matches!(&e, FormatError::NonFinite { channel, index: 0, count: 2, .. } if channel == "v"),
            "{e:?}"
        );
        assert!(s.contains("2 non-finite") && s.contains("index 0"), "{s}");
    }

    // ------------------------------------------------------------ NPY

    #[test]
    fn npy_1d_is_named_after_the_file_stem() {
        let bytes = npy_f64(&[3], &[1.0, -2.5, 3.25], npyz::Order::C);
        let t = parse(Format::Npy, &bytes, "dir/drive_end.npy").expect("npy");
        assert_eq!(t.format, Format::Npy);
        assert_eq!(t.channel_names(), vec!["drive_end"]);
        assert_eq!(t.channel("drive_end"), Some(&[1.0, -2.5, 3.25][..]));
    }

    #[test]
    fn npy_2d_c_order_gives_columns() {
        let bytes = npy_f64(&[3, 2], &[1.0, 10.0, 2.0, 20.0, 3.0, 30.0], npyz::Order::C);
        let t = parse(Format::Npy, &bytes, "m.npy").expect("npy");
        assert_eq!(t.channel_names(), vec!["ch0", "ch1"]);
        assert_eq!(t.channel("ch0"), Some(&[1.0, 2.0, 3.0][..]));
        assert_eq!(t.channel("ch1"), Some(&[10.0, 20.0, 30.0][..]));
    }

    #[test]
    fn npy_2d_fortran_order_gives_columns() {
        let bytes = npy_f64(
            &[3, 2],
            &[1.0, 2.0, 3.0, 10.0, 20.0, 30.0],
            npyz::Order::Fortran,
        );
        let t = parse(Format::Npy, &bytes, "m.npy").expect("npy");
        assert_eq!(t.channel("ch0"), Some(&[1.0, 2.0, 3.0][..]));
        assert_eq!(t.channel("ch1"), Some(&[10.0, 20.0, 30.0][..]));
    }

    #[test]
    fn npy_integer_and_f32_dtypes_are_read() {
        let t = parse(Format::Npy, &npy_typed(&[1i16, -7, 300]), "a.npy").expect("i2");
        assert_eq!(t.channel("a"), Some(&[1.0, -7.0, 300.0][..]));
        let t = parse(Format::Npy, &npy_typed(&[1i32, -70_000]), "a.npy").expect("i4");
        assert_eq!(t.channel("a"), Some(&[1.0, -70_000.0][..]));
        let t = parse(Format::Npy, &npy_typed(&[1i64 << 40, -1]), "a.npy").expect("i8");
        assert_eq!(t.channel("a"), Some(&[(1i64 << 40) as f64, -1.0][..]));
        let t = parse(Format::Npy, &npy_typed(&[0.5f32, -0.25]), "a.npy").expect("f4");
        assert_eq!(t.channel("a"), Some(&[0.5, -0.25][..]));
    }

    /// An NPY v1.0 file with a hand-written header dictionary.
    fn npy_raw(dict: &str, body: &[u8]) -> Vec<u8> {
        let mut header = dict.to_string();
        while !(10 + header.len() + 1).is_multiple_of(64) {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header.as_bytes());
        out.extend(body);
        out
    }

    #[test]
    fn npy_big_endian_f8_is_read() {
        let mut body = 1.5f64.to_be_bytes().to_vec();
        body.extend((-4.0f64).to_be_bytes());
        let bytes = npy_raw(
            "{'descr': '>f8', 'fortran_order': False, 'shape': (2,), }",
            &body,
        );
        let t = parse(Format::Npy, &bytes, "b.npy").expect("big endian");
        assert_eq!(t.channel("b"), Some(&[1.5, -4.0][..]));
    }

    #[test]
    fn npy_huge_declared_shape_is_refused_without_allocating() {
        let body = 1.0f64.to_le_bytes();
        let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (4000000000000,), }";
        let (e, s) = err_text(parse(Format::Npy, &npy_raw(dict, &body), "h.npy"));
        assert!(matches!(e, FormatError::NpyMalformed { .. }), "{e:?}");
        assert!(
            s.contains("4000000000000") && s.contains("truncated"),
            "{s}"
        );
        let dict =
            "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296, 2), }";
        let (e, s) = err_text(parse(Format::Npy, &npy_raw(dict, &body), "h.npy"));
        assert!(matches!(e, FormatError::NpyMalformed { .. }), "{e:?}");
        assert!(s.contains("impossibly large"), "{s}");
        let mut bytes = npy_raw(dict, &body);
        bytes[8..10].copy_from_slice(&u16::MAX.to_le_bytes());
        let (e, s) = err_text(parse(Format::Npy, &bytes, "h.npy"));
        assert!(matches!(e, FormatError::NpyMalformed { .. }), "{e:?}");
        assert!(s.contains("65535"), "{s}");
    }

    #[test]
    fn npy_unsupported_dtype_is_named() {
        let (e, s) = err_text(parse(Format::Npy, &npy_typed(&[1u8, 2]), "u.npy"));
        assert!(
            matches!(&e, FormatError::NpyDtype { dtype, array, .. } if dtype == "|u1" && array == "u"),
            "{e:?}"
        );
        assert!(s.contains("'|u1'"), "{s}");
    }

    #[test]
    fn npy_3d_and_truncated_are_refused() {
        let bytes = npy_f64(&[2, 1, 2], &[1.0, 2.0, 3.0, 4.0], npyz::Order::C);
        let (e, _) = err_text(parse(Format::Npy, &bytes, "t.npy"));
        assert!(
            matches!(&e, FormatError::NpyShape { shape, .. } if shape == &vec![2, 1, 2]),
            "{e:?}"
        );
        let bytes = npy_f64(&[4], &[1.0, 2.0, 3.0, 4.0], npyz::Order::C);
        let (e, s) = err_text(parse(Format::Npy, &bytes[..bytes.len() - 3], "t.npy"));
        assert!(matches!(e, FormatError::NpyMalformed { .. }), "{e:?}");
        assert!(s.contains("truncated"), "{s}");
    }

    #[test]
    fn npy_nan_is_refused() {
        let bytes = npy_f64(&[4], &[1.0, f64::INFINITY, 2.0, f64::NAN], npyz::Order::C);
        let (e, _) = err_text(parse(Format::Npy, &bytes, "sig.npy"));
        assert!(
            matches!(&e, FormatError::NonFinite { channel, index: 1, count: 2, .. } if channel == "sig"),
            "{e:?}"
        );
    }

    // ------------------------------------------------------------ NPZ

    #[test]
    fn npz_members_become_channels_and_scalars() {
        let bytes = npz_bytes(&[
            ("de", &[3], &[1.0, 2.0, 3.0]),
            ("rpm", &[], &[1797.0]),
            ("fs", &[1], &[12000.0]),
            ("pair", &[3, 2], &[4.0, 40.0, 5.0, 50.0, 6.0, 60.0]),
        ]);
        let t = parse(Format::Npz, &bytes, "r.npz").expect("npz");
        assert_eq!(t.format, Format::Npz);
        assert_eq!(t.channel_names(), vec!["de", "pair/ch0", "pair/ch1"]);
        assert_eq!(t.channel("de"), Some(&[1.0, 2.0, 3.0][..]));
        assert_eq!(t.channel("pair/ch1"), Some(&[40.0, 50.0, 60.0][..]));
        assert_eq!(t.scalar("rpm"), Some(1797.0));
        assert_eq!(t.scalar("fs"), Some(12000.0));
        assert_eq!(t.scalars.len(), 2);
    }

    #[test]
    fn npz_length_mismatch_names_both_channels() {
        let bytes = npz_bytes(&[("a", &[3], &[1.0, 2.0, 3.0]), ("b", &[2], &[1.0, 2.0])]);
        let (e, s) = err_text(parse(Format::Npz, &bytes, "m.npz"));
        assert!(
            matches!(&e, FormatError::LengthMismatch { first, first_len: 3, other, other_len: 2, .. } if first == "a" && other == "b"),
            "{e:?}"
        );
        assert!(s.contains("'a' has 3") && s.contains("'b' has 2"), "{s}");
    }

    #[test]
    fn npz_unsupported_dtype_names_the_member() {
        let (e, s) = err_text(parse(Format::Npz, &npz_with_i8_member(), "f.npz"));
        assert!(
            matches!(&e, FormatError::NpyDtype { array, dtype, .. } if array == "flags" && dtype == "|i1"),
            "{e:?}"
        );
        assert!(s.contains("'flags'"), "{s}");
    }

    #[test]
    fn npz_only_scalars_has_no_channels_and_garbage_is_refused() {
        let bytes = npz_bytes(&[("rpm", &[], &[1797.0])]);
        let (e, _) = err_text(parse(Format::Npz, &bytes, "s.npz"));
        assert!(matches!(e, FormatError::NoChannels { .. }), "{e:?}");
        let (e, _) = err_text(parse(Format::Npz, b"PK\x03\x04 nonsense", "g.npz"));
        assert!(matches!(e, FormatError::Npz { .. }), "{e:?}");
    }

    #[test]
    fn npz_zero_length_member_is_refused() {
        let bytes = npz_bytes(&[("a", &[2], &[1.0, 2.0]), ("e", &[0], &[])]);
        let (e, s) = err_text(parse(Format::Npz, &bytes, "z.npz"));
        assert!(
            matches!(&e, FormatError::ZeroLength { channel, .. } if channel == "e"),
            "{e:?}"
        );
        assert!(s.contains("'e'"), "{s}");
    }

    // ------------------------------------------------------------ MAT

    #[test]
    fn mat_hand_written_file_gives_channels_scalars_and_columns() {
        let bytes = mat_file(&[
            mat_var("X1_DE_time", &[3, 1], 6, &[0.5, -1.0, 2.0], None),
            mat_var("row", &[1, 3], 6, &[7.0, 8.0, 9.0], None),
            mat_var("X1RPM", &[1, 1], 6, &[1797.0], None),
            mat_var("label", &[1, 2], 4, &[104.0, 105.0], None),
            mat_var("m", &[3, 2], 6, &[1.0, 2.0, 3.0, 10.0, 20.0, 30.0], None),
        ]);
        let t = parse(Format::Mat, &bytes, "h.mat").expect("mat");
        assert_eq!(t.format, Format::Mat);
        assert_eq!(
            t.channel_names(),
            vec!["X1_DE_time", "row", "m/ch0", "m/ch1"]
        );
        assert_eq!(t.channel("X1_DE_time"), Some(&[0.5, -1.0, 2.0][..]));
        assert_eq!(t.channel("row"), Some(&[7.0, 8.0, 9.0][..]));
        assert_eq!(t.channel("m/ch0"), Some(&[1.0, 2.0, 3.0][..]));
        assert_eq!(t.channel("m/ch1"), Some(&[10.0, 20.0, 30.0][..]));
        assert_eq!(t.scalar("X1RPM"), Some(1797.0));
        assert_eq!(t.scalar("label"), None);
        assert_eq!(t.sample_rate_hz, None);
    }

    #[test]
    fn mat_int32_variable_is_read_exactly() {
        let bytes = mat_file(&[
            mat_var("counts", &[3, 1], 12, &[-70000.0, 1.0, 2147483647.0], None),
            mat_var("n", &[1, 1], 12, &[42.0], None),
        ]);
        let t = parse(Format::Mat, &bytes, "i.mat").expect("int32 mat");
        assert_eq!(
            t.channel("counts"),
            Some(&[-70000.0, 1.0, 2147483647.0][..])
        );
        assert_eq!(t.scalar("n"), Some(42.0));
    }

    #[test]
    fn mat_compressed_variable_is_read() {
        let bytes = mat_file(&[
            mat_compressed(&mat_var("c", &[2, 1], 6, &[3.0, 4.0], None)),
            mat_compressed(&mat_var("rpm", &[1, 1], 6, &[1750.0], None)),
        ]);
        let t = parse(Format::Mat, &bytes, "z.mat").expect("compressed mat");
        assert_eq!(t.channel("c"), Some(&[3.0, 4.0][..]));
        assert_eq!(t.scalar("rpm"), Some(1750.0));
    }

    fn mat_compressed(inner: &[u8]) -> Vec<u8> {
        let z = zlib_stored(inner);
        let mut el = 15u32.to_le_bytes().to_vec();
        el.extend((z.len() as u32).to_le_bytes());
        el.extend(&z);
        el
    }

    #[test]
    fn mat_damaged_compressed_variables_are_refused() {
        let mut inner = mat_var("c", &[2, 1], 6, &[3.0, 4.0], None);
        // Claim far more bytes than the compressed data can hold.
        inner[4..8].copy_from_slice(&0x7FFF_FFF0u32.to_le_bytes());
        let (e, s) = err_text(parse(
            Format::Mat,
            &mat_file(&[mat_compressed(&inner)]),
            "z.mat",
        ));
        assert!(matches!(e, FormatError::MatMalformed { .. }), "{e:?}");
        assert!(s.contains("2147483632 bytes"), "{s}");
        let mut el = mat_compressed(&mat_var("c", &[2, 1], 6, &[3.0, 4.0], None));
        el[8] = 0x12; // not a zlib header
        let (e, s) = err_text(parse(Format::Mat, &mat_file(&[el]), "z.mat"));
        assert!(matches!(e, FormatError::MatMalformed { .. }), "{e:?}");
        assert!(s.contains("zlib"), "{s}");
        let mut el = mat_compressed(&mat_var("c", &[2, 1], 6, &[3.0, 4.0], None));
        el[11] = 0x07; // invalid deflate block type
        let (e, s) = err_text(parse(Format::Mat, &mat_file(&[el]), "z.mat"));
        assert!(matches!(e, FormatError::MatMalformed { .. }), "{e:?}");
        assert!(s.contains("damaged"), "{s}");
    }

    #[test]
    fn mat_complex_is_refused() {
        let bytes = mat_file(&[mat_var("z", &[2, 1], 6, &[1.0, 2.0], Some(&[0.0, 1.0]))]);
        let (e, s) = err_text(parse(Format::Mat, &bytes, "c.mat"));
        assert!(
            matches!(&e, FormatError::MatComplex { variable, .. } if variable == "z"),
            "{e:?}"
        );
        assert!(s.contains("'z'") && s.contains("complex"), "{s}");
    }

    #[test]
    fn mat_length_mismatch_and_nan_are_refused() {
        let bytes = mat_file(&[
            mat_var("a", &[3, 1], 6, &[1.0, 2.0, 3.0], None),
            mat_var("b", &[2, 1], 6, &[1.0, 2.0], None),
        ]);
        let (e, _) = err_text(parse(Format::Mat, &bytes, "l.mat"));
        assert!(
            matches!(&e, FormatError::LengthMismatch { first, other, first_len: 3, other_len: 2, .. } if first == "a" && other == "b"),
            "{e:?}"
        );
        let bytes = mat_file(&[mat_var("a", &[3, 1], 6, &[1.0, 2.0, f64::NAN], None)]);
        let (e, _) = err_text(parse(Format::Mat, &bytes, "n.mat"));
        assert!(
            matches!(&e, FormatError::NonFinite { channel, index: 2, count: 1, .. } if channel == "a"),
            "{e:?}"
        );
    }

    #[test]
    fn mat_v73_is_refused_with_advice() {
        let mut bytes = mat_header("MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00");
        bytes.resize(512, 0);
        bytes.extend(HDF5_SIGNATURE);
        bytes.extend([0u8; 64]);
        let (e, s) = err_text(parse(Format::Mat, &bytes, "v73.mat"));
        assert!(matches!(e, FormatError::MatV73 { .. }), "{e:?}");
        assert!(
            s.contains("v7.3 (HDF5)") && s.contains("'-v7'") && s.contains("scipy.io.savemat"),
            "{s}"
        );
        // The HDF5 signature alone is enough.
        let mut bytes = vec![b'x'; 512];
        bytes.extend(HDF5_SIGNATURE);
        let (e, _) = err_text(parse(Format::Mat, &bytes, "v73.mat"));
        assert!(matches!(e, FormatError::MatV73 { .. }), "{e:?}");
    }

    #[test]
    fn mat_not_a_mat_file_is_refused() {
        let (e, s) = err_text(parse(Format::Mat, b"hello, this is text", "t.mat"));
        assert!(matches!(e, FormatError::NotMat { .. }), "{e:?}");
        assert!(s.contains("not a MATLAB v5 MAT file"), "{s}");
        let (e, _) = err_text(parse(Format::Mat, &[7u8; 400], "t.mat"));
        assert!(matches!(e, FormatError::NotMat { .. }), "{e:?}");
    }

    #[test]
    fn mat_truncated_and_oversized_dims_are_refused() {
        let bytes = mat_file(&[mat_var("a", &[3, 1], 6, &[1.0, 2.0, 3.0], None)]);
        let (e, s) = err_text(parse(Format::Mat, &bytes[..bytes.len() - 5], "t.mat"));
        assert!(matches!(e, FormatError::MatMalformed { .. }), "{e:?}");
        assert!(s.contains("truncated"), "{s}");
        let bytes = mat_file(&[mat_var("a", &[65536, 65536], 6, &[1.0], None)]);
        let (e, _) = err_text(parse(Format::Mat, &bytes, "t.mat"));
        assert!(matches!(e, FormatError::MatMalformed { .. }), "{e:?}");
    }

    #[test]
    fn mat_with_only_scalars_has_no_channels() {
        let bytes = mat_file(&[mat_var("rpm", &[1, 1], 6, &[1797.0], None)]);
        let (e, s) = err_text(parse(Format::Mat, &bytes, "s.mat"));
        assert!(matches!(e, FormatError::NoChannels { .. }), "{e:?}");
        assert!(s.contains("s.mat"), "{s}");
    }

    #[test]
    fn cwru_real_file_if_present() {
        let root = std::env::var("RIGSIM_REALDATA")
            .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/realdata").into());
        let path = Path::new(&root).join("cwru/12k_Drive_End_IR007_0_105.mat");
        if !path.exists() {
            println!("skipping: {} not present", path.display());
            return;
        }
        let t = read(&path, 64 << 20).expect("CWRU file");
        for name in ["X105_DE_time", "X105_FE_time", "X105_BA_time"] {
            assert_eq!(t.channel(name).map(<[f64]>::len), Some(121_265), "{name}");
        }
        assert_eq!(t.scalar("X105RPM"), Some(1797.0));
    }

    // ------------------------------------------------------------ robustness

    struct XorShift(u64);
    impl XorShift {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    fn assert_no_crash(bytes: &[u8], what: &str) {
        for f in [
            Format::Wav,
            Format::Csv,
            Format::Npy,
            Format::Npz,
            Format::Mat,
        ] {
            if let Err(FormatError::Internal { parser, .. }) = parse(f, bytes, "fuzz.bin") {
                panic!(
                    "{parser} reader panicked on {what} ({} bytes) as {f:?}",
                    bytes.len()
                );
            }
        }
    }

    #[test]
    fn arbitrary_bytes_and_truncations_never_crash() {
        let valid = vec![
            wav_bytes(spec(2, 16, false), &[vec![1.0, 2.0], vec![3.0, 4.0]]),
            wav_bytes(spec(1, 32, true), &[vec![0.5], vec![0.25]]),
            b"a,b\n1,2\n3,4\n".to_vec(),
            npy_f64(&[3, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], npyz::Order::C),
            npz_bytes(&[("de", &[3], &[1.0, 2.0, 3.0]), ("rpm", &[], &[5.0])]),
            mat_file(&[
                mat_var("a", &[3, 1], 6, &[1.0, 2.0, 3.0], None),
                mat_var("s", &[1, 1], 6, &[2.0], None),
            ]),
            mat_file(&[mat_compressed(&mat_var("c", &[2, 1], 6, &[3.0, 4.0], None))]),
        ];
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        for v in &valid {
            let step = (v.len() / 60).max(1);
            for cut in (0..v.len()).step_by(step) {
                assert_no_crash(&v[..cut], "a truncation");
            }
            for _ in 0..40 {
                let mut m = v.clone();
                for _ in 0..1 + rng.next() % 4 {
                    let at = (rng.next() as usize) % m.len();
                    m[at] = rng.next() as u8;
                }
                assert_no_crash(&m, "a mutation");
            }
        }
        let prefixes: [&[u8]; 5] = [
            b"RIFF\x24\x00\x00\x00WAVEfmt ",
            b"\x93NUMPY\x01\x00",
            b"PK\x03\x04",
            b"MATLAB 5.0 MAT-file",
            b"",
        ];
        for i in 0..300 {
            let len = (rng.next() % 700) as usize;
            let mut b: Vec<u8> = prefixes[i % prefixes.len()].to_vec();
            b.extend((0..len).map(|_| rng.next() as u8));
            if i % 5 == 3 && b.len() > 128 {
                b[124..128].copy_from_slice(b"\x00\x01IM");
            }
            assert_no_crash(&b, "random bytes");
        }
    }
}
