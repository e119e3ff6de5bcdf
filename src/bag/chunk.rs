//! One chunk of an MCAP file, read whole before any of its records is used: decompressed
//! into a buffer bounded by [`RECORD_LENGTH_LIMIT`] (a corrupt size field is an error, never
//! an allocation), its CRC checked, and only then its records handed out. A chunk that fails
//! is damaged as a whole: its messages are counted, none is used.

/// Records longer than this are refused as damaged (rigsim's chunks hold about one second,
/// well under 1 MiB; a corrupt length field must not become an allocation).
pub const RECORD_LENGTH_LIMIT: usize = 256 << 20;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// What one chunk held.
pub(crate) enum Chunk {
    /// every record of a chunk whose CRC holds (or that has none), in file order
    Records(Vec<Record<'static>>),
    /// the chunk fails its CRC or does not decode: why, and how many message records could
    /// still be made out in it (they are dropped)
    Damaged { why: String, messages: u64 },
}

/// A reader of one chunk record (`body`: the record without its opcode and length).
fn reader_of(body: &[u8], options: LinearReaderOptions) -> (LinearReader, [u8; 9]) {
    let mut head = [0u8; 9];
    head[0] = op::CHUNK;
    head[1..].copy_from_slice(&(body.len() as u64).to_le_bytes());
    let reader = LinearReader::new_with_options(
        options
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT.max(body.len() + 9)),
    );
    (reader, head)
}

/// Runs `on` on each record of the chunk `body` (opcode, data); the first error ends it.
fn each_record(
    body: &[u8],
    options: LinearReaderOptions,
    mut on: impl FnMut(u8, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    let (mut reader, head) = reader_of(body, options);
    // the bytes still to give the reader: the record's head, then its body
    let (mut head, mut body) = (&head[..], body);
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(n) => {
                let src = if head.is_empty() {
                    &mut body
                } else {
                    &mut head
                };
                let k = n.min(src.len());
                reader.insert(k).copy_from_slice(&src[..k]);
                reader.notify_read(k);
                *src = &src[k..];
            }
            LinearReadEvent::Record { data, opcode } => on(opcode, data)?,
        }
    }
    Ok(())
}

/// Reads the chunk record `body` whole: see the module's comment.
pub(crate) fn read_chunk(body: &[u8]) -> Chunk {
    let mut records = Vec::new();
    let checked = LinearReaderOptions::default().with_prevalidate_chunk_crcs(true);
    let read = each_record(body, checked, |opcode, data| {
        let rec = mcap::parse_record(opcode, data).map_err(|e| e.to_string())?;
        records.push(rec.into_owned());
        Ok(())
    });
    match read {
        Ok(()) => Chunk::Records(records),
        Err(why) => {
            // how many messages are lost: those that can be made out without the CRC
            let mut messages = 0;
            let unchecked = LinearReaderOptions::default().with_validate_chunk_crcs(false);
            let _ = each_record(body, unchecked, |opcode, _| {
                messages += u64::from(opcode == op::MESSAGE);
                Ok(())
            });
            Chunk::Damaged { why, messages }
        }
    }
}
