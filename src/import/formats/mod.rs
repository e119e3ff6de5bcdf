//! Reading measured accelerometer recordings (WAV, CSV, NPY, NPZ, MAT v5) into plain data.
//!
//! Everything here treats the file as untrusted: sizes declared inside a file are checked
//! against the bytes actually present before anything is allocated from them, and the
//! third-party parsers are fed only input that has passed those checks (with a panic guard
//! as a last line of defence), so a damaged or hostile file yields a [`FormatError`].

mod csv_text;
mod mat;
mod npy;
mod wav;

use csv_text::parse_csv;
use mat::parse_mat;
use npy::{parse_npy, parse_npz};
use std::io::Read;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use wav::parse_wav;

/// Upper bound on bytes produced by decompressing NPZ members or compressed MAT
/// variables, so that a small file cannot expand into an unbounded allocation; it stays
/// above any honest recording that fits the input-size limits callers use.
const MAX_DECOMPRESSED_BYTES: u64 = 1 << 32;

/// Deflate cannot expand data by more than about 1032:1, so a compressed NPZ member or
/// MAT variable that declares more than this per input byte is damaged or hostile.
const MAX_DEFLATE_RATIO: u64 = 1032;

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

// what the tests build their input files with
#[cfg(test)]
use mat::HDF5_SIGNATURE;
#[cfg(test)]
use std::io::Cursor;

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
