//! What every bag storage yields: raw messages, and how a streamed read ended.

/// One message, as every storage has it.
#[derive(Debug, Clone, Copy)]
pub struct RawMessage<'a> {
    pub topic: &'a str,
    /// `pkg/msg/Type`
    pub type_name: &'a str,
    pub log_time_ns: u64,
    /// CDR with its encapsulation header
    pub data: &'a [u8],
}

/// How a streamed read ended.
#[derive(Debug, Clone, Default)]
pub struct StreamEnd {
    /// what stopped the reading before the end: damage, a cut, a failed CRC
    pub damage: Option<String>,
    /// what was dropped while the reading went on: damaged chunks (their messages counted,
    /// none used)
    pub skipped: Option<String>,
    /// the file ends with the MCAP magic (its writer finished it)
    pub ends_with_magic: bool,
}
