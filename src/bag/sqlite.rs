//! Reading rosbag2's sqlite3 storage (`.db3`): the `topics` and `messages` tables, messages
//! in time order, streamed row by row.

use super::BagError;
use super::message::{RawMessage, StreamEnd};
use rusqlite::{Connection, OpenFlags};
use std::collections::BTreeMap;
use std::path::Path;

struct Topic {
    name: String,
    type_name: String,
    cdr: bool,
}

/// Streams every CDR message of the `.db3` file at `path` in log-time order (messages of
/// other serializations are left out: rigsim reads only its own CDR types).
pub fn for_each_message(
    path: &Path,
    on_message: &mut dyn FnMut(RawMessage<'_>) -> bool,
) -> Result<StreamEnd, BagError> {
    let err = |what: &str, e: rusqlite::Error| sqlite_err(path, what, e);
    let db = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| err("not a readable sqlite3 file", e))?;
    let topics = read_topics(&db, path)?;
    let mut end = StreamEnd {
        damage: None,
        skipped: None,
        ends_with_magic: true,
    };
    let mut stmt = db
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        .map_err(|e| err("its messages table cannot be read", e))?;
    let mut rows = stmt
        .query([])
        .map_err(|e| err("its messages table cannot be read", e))?;
    loop {
        let row = match rows.next() {
            Ok(Some(r)) => r,
            Ok(None) => break,
            Err(e) => {
                end.damage = Some(format!("sqlite3: {e}"));
                break;
            }
        };
        let fields = (|| {
            Ok::<_, rusqlite::Error>((
                row.get::<_, i64>(0)?,
                row.get::<_, i64>(1)?,
                row.get_ref(2)?.as_blob()?,
            ))
        })();
        let (topic_id, t, data) = match fields {
            Ok(f) => f,
            Err(e) => {
                end.damage = Some(format!("sqlite3: a message row does not read: {e}"));
                break;
            }
        };
        let Some(topic) = topics.get(&topic_id) else {
            end.damage = Some(format!(
                "a message of topic id {topic_id}, which is not in topics"
            ));
            break;
        };
        if !topic.cdr {
            continue;
        }
        let m = RawMessage {
            topic: &topic.name,
            type_name: &topic.type_name,
            log_time_ns: t.max(0) as u64,
            data,
        };
        if !on_message(m) {
            break;
        }
    }
    Ok(end)
}

/// Why the bag at `path` does not read: `what` failed with `e`, or a hot journal is in the way.
fn sqlite_err(path: &Path, what: &str, e: rusqlite::Error) -> BagError {
    // a writer that died inside a transaction leaves a hot journal, which sqlite must roll
    // back (a write) before it reads: read-only, that reads "attempt to write a readonly
    // database"
    let journal = {
        let mut j = path.as_os_str().to_owned();
        j.push("-journal");
        std::path::PathBuf::from(j)
    };
    BagError::Content {
        path: path.display().to_string(),
        message: match e.sqlite_error_code() {
            Some(rusqlite::ErrorCode::ReadOnly) if journal.is_file() => format!(
                "it has a hot journal ({}): its writer died inside a transaction, which \
                 must be rolled back before the file reads, and rigsim opens bags \
                 read-only; roll it back first (open a copy of the bag with its journal once \
                 in `sqlite3 FILE .tables`)",
                journal.display()
            ),
            _ => format!("{what}: {e}"),
        },
    }
}

/// The bag's topics by id, once the file is known to have a rosbag2 bag's tables.
fn read_topics(db: &Connection, path: &Path) -> Result<BTreeMap<i64, Topic>, BagError> {
    let err = |what: &str, e: rusqlite::Error| sqlite_err(path, what, e);
    let tables: Vec<String> = db
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")
        .and_then(|mut s| {
            s.query_map([], |r| r.get::<_, String>(0))?
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(|e| err("the database cannot be read (damaged?)", e))?;
    if !["topics", "messages"]
        .iter()
        .all(|t| tables.iter().any(|n| n == t))
    {
        return Err(BagError::Content {
            path: path.display().to_string(),
            message: "an sqlite3 file without the `topics` and `messages` tables is not a \
                      rosbag2 bag"
                .into(),
        });
    }
    db.prepare("SELECT id, name, type, serialization_format FROM topics")
        .and_then(|mut s| {
            s.query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    Topic {
                        name: r.get(1)?,
                        type_name: r.get(2)?,
                        cdr: r.get::<_, String>(3)? == "cdr",
                    },
                ))
            })?
            .collect::<Result<BTreeMap<_, _>, _>>()
        })
        .map_err(|e| err("its topics table cannot be read", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db3(path: &Path, rows: &[(i64, i64, &[u8])]) {
        let db = Connection::open(path).expect("create");
        db.execute_batch(
            "CREATE TABLE IF NOT EXISTS topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
             serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
             CREATE TABLE IF NOT EXISTS messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL);
             INSERT OR IGNORE INTO topics VALUES (1, '/a', 'p/msg/A', 'cdr', '');
             INSERT OR IGNORE INTO topics VALUES (2, '/j', 'p/msg/J', 'json', '');",
        )
        .expect("schema");
        for (topic, t, data) in rows {
            db.execute(
                "INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                rusqlite::params![topic, t, data],
            )
            .expect("insert");
        }
    }

    #[test]
    fn messages_come_in_time_order_and_other_serializations_are_left_out() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("b.db3");
        db3(
            &p,
            &[(1, 30, b"c"), (1, 10, b"a"), (2, 15, b"{}"), (1, 20, b"b")],
        );
        let mut got = Vec::new();
        let end = for_each_message(&p, &mut |m| {
            got.push((
                m.topic.to_string(),
                m.type_name.to_string(),
                m.log_time_ns,
                m.data.to_vec(),
            ));
            true
        })
        .expect("reads");
        assert!(end.damage.is_none());
        let times: Vec<u64> = got.iter().map(|g| g.2).collect();
        assert_eq!(times, [10, 20, 30]);
        assert_eq!(got[0].3, b"a");
        assert_eq!(got[0].1, "p/msg/A");
        // a message of an unknown topic is damage, read up to
        db3(&p, &[(7, 40, b"x")]);
        let mut n = 0;
        let end = for_each_message(&p, &mut |_| {
            n += 1;
            true
        })
        .expect("reads");
        assert_eq!(n, 3);
        assert!(end.damage.expect("damage").contains("topic id 7"));
    }

    #[test]
    fn a_foreign_or_damaged_file_is_named() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("x.db3");
        Connection::open(&p)
            .and_then(|d| d.execute_batch("CREATE TABLE t(x);"))
            .expect("db");
        let e = for_each_message(&p, &mut |_| true).expect_err("not rosbag2");
        assert!(e.to_string().contains("not a rosbag2 bag"), "{e}");
        let q = dir.path().join("cut.db3");
        db3(&q, &[(1, 1, &[7u8; 5000]), (1, 2, &[8u8; 5000])]);
        let bytes = std::fs::read(&q).expect("read");
        std::fs::write(&q, &bytes[..bytes.len() / 2]).expect("cut");
        // a cut database is an error or damage, never a panic or a clean end
        match for_each_message(&q, &mut |_| true) {
            Err(e) => assert!(!e.to_string().is_empty()),
            Ok(end) => assert!(end.damage.is_some()),
        }
    }
}
