//! WAV: integer PCM (8, 16, 32 bits) or 32-bit float, channels interleaved.

use super::{Format, FormatError, Table, finish, guarded};
use std::io::Cursor;

/// Integer samples come back divided by 2^(bits-1), i.e. in full-scale units in [-1, 1);
/// the physical unit is then unknown here and the caller's `--unit` applies. 32-bit float
/// samples are returned as stored. Channels are named `ch0`, `ch1`, ... in interleave order.
pub(super) fn parse_wav(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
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
