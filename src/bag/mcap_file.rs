//! One MCAP file as a stream of messages: opened only if it is a regular file, chunk CRCs
//! checked, record lengths bounded.

use super::BagError;
use super::message::StreamEnd;
use std::path::Path;

/// Records longer than this are refused as damaged (rigsim's chunks hold about one second,
/// well under 1 MiB; a corrupt length field must not become an allocation).
pub const RECORD_LENGTH_LIMIT: usize = 256 << 20;

/// Opens a bag that must be a regular file (a device or a pipe could be endless).
pub(crate) fn open_regular(path: &Path) -> Result<(std::fs::File, std::fs::Metadata), BagError> {
    let open = |source| BagError::Open {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(open)?;
    if !meta.is_file() {
        return Err(BagError::Content {
            path: path.display().to_string(),
            message: "not a regular file; give the path of an .mcap file".into(),
        });
    }
    Ok((std::fs::File::open(path).map_err(open)?, meta))
}

/// Streams every message of an MCAP file to `on_message` (which returns false to stop),
/// with chunk CRCs checked and record lengths bounded: memory is bounded by a chunk, not by
/// the file. A damaged or cut file is read up to the damage, which [`StreamEnd`] names.
pub fn for_each_message(
    path: &Path,
    mut on_message: impl FnMut(mcap::Message<'static>) -> bool,
) -> Result<StreamEnd, BagError> {
    use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
    use std::io::{Read, Seek, SeekFrom};
    let (mut file, meta) = open_regular(path)?;
    let open = |source| BagError::Open {
        path: path.display().to_string(),
        source,
    };
    let mut tail = [0u8; 8];
    let ends_with_magic = meta.len() >= 16
        && file.seek(SeekFrom::End(-8)).is_ok()
        && file.read_exact(&mut tail).is_ok()
        && tail == *mcap::MAGIC;
    file.seek(SeekFrom::Start(0)).map_err(open)?;
    let mut reader = MessageReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT),
    );
    let mut end = StreamEnd {
        damage: None,
        ends_with_magic,
    };
    while let Some(event) = reader.next_event() {
        match event {
            Ok(MessageReadEvent::ReadRequest(n)) => {
                let buf = reader.insert(n);
                let got = file.read(buf).map_err(open)?;
                reader.notify_read(got);
            }
            Ok(MessageReadEvent::Message(m)) => {
                if !on_message(m) {
                    return Ok(end);
                }
            }
            Err(e) => {
                end.damage = Some(e.to_string());
                break;
            }
        }
    }
    if end.damage.is_none() && !ends_with_magic {
        end.damage = Some(
            "the file does not end with the MCAP magic: the writer did not finish \
             (`rigsim bag recover` rebuilds it)"
                .into(),
        );
    }
    Ok(end)
}
