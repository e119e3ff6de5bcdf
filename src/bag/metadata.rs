//! rosbag2's `BagMetadata` as YAML: what a folder's `metadata.yaml` holds, and what a
//! single file's `rosbag2` metadata record carries. Its own module: the folder writer, the
//! file writer and the recovery all write it.

/// A topic as `metadata.yaml` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicMeta {
    pub topic: String,
    pub type_name: String,
    pub qos_yaml: String,
    pub hash: String,
    pub count: u64,
}

/// One file of a folder as `metadata.yaml` lists it (log times in ns).
#[derive(Debug, Clone, PartialEq)]
pub struct FileStat {
    pub name: String,
    pub first_ns: Option<u64>,
    pub last_ns: u64,
    pub count: u64,
}

/// rosbag2's metadata, version 8 (type hashes, ros_distro; the QoS profiles as one YAML
/// string, which every rosbag2 from Humble on reads): `metadata.yaml`, whose
/// `rosbag2_bagfile_information` is [`bagfile_information`].
pub fn metadata_yaml(topics: &[TopicMeta], files: &[FileStat]) -> String {
    let mut y = String::from("rosbag2_bagfile_information:\n");
    for line in bagfile_information(topics, files).lines() {
        y += "  ";
        y += line;
        y += "\n";
    }
    y
}

/// rosbag2's `BagMetadata` as YAML (version 8): what `metadata.yaml` holds under
/// `rosbag2_bagfile_information`, and what rosbag2's MCAP storage writes into a file's
/// `rosbag2` metadata record as `serialized_metadata`.
pub fn bagfile_information(topics: &[TopicMeta], files: &[FileStat]) -> String {
    let messages: u64 = files.iter().map(|f| f.count).sum();
    let start = files.iter().filter_map(|f| f.first_ns).min().unwrap_or(0);
    let end = files.iter().map(|f| f.last_ns).max().unwrap_or(0);
    let quoted = |s: &str| {
        format!(
            "\"{}\"",
            s.replace('\\', "\\\\")
                .replace('"', "\\\"")
                .replace('\n', "\\n")
        )
    };
    let mut y = String::from("version: 8\nstorage_identifier: mcap\n");
    y += &format!("duration:\n  nanoseconds: {}\n", end.saturating_sub(start));
    y += &format!("starting_time:\n  nanoseconds_since_epoch: {start}\n");
    y += &format!("message_count: {}\ntopics_with_message_count:\n", messages);
    for t in topics {
        y += &format!(
            "  - topic_metadata:\n      name: {}\n      type: {}\n      serialization_format: cdr\n      offered_qos_profiles: {}\n      type_description_hash: {}\n    message_count: {}\n",
            quoted(&t.topic),
            t.type_name,
            quoted(&t.qos_yaml),
            t.hash,
            t.count
        );
    }
    y += "compression_format: \"\"\ncompression_mode: \"\"\nrelative_file_paths:\n";
    for f in files {
        y += &format!("  - {}\n", f.name);
    }
    y += "files:\n";
    for f in files {
        let s = f.first_ns.unwrap_or(start);
        y += &format!(
            "  - path: {}\n    starting_time:\n      nanoseconds_since_epoch: {s}\n    duration:\n      nanoseconds: {}\n    message_count: {}\n",
            f.name,
            f.last_ns.saturating_sub(s),
            f.count
        );
    }
    y += &format!("custom_data: ~\nros_distro: {}\n", super::ROS_DISTRO);
    y
}
