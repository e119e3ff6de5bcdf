//! Staged outputs: what a batch job (`bag recover`, `import`) writes goes beside its
//! output, hidden and named by the process, and takes the output's name only once it is
//! finished. An interrupted or killed run then never leaves a part of a bag under the
//! output's name, nor (with `--force`) loses the bag that was there.

use super::BagError;
use std::path::{Path, PathBuf};

/// Where the output `output` (a file or a folder) is written until it is complete.
pub fn staging_path(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!(
        ".{name}.{}{}",
        std::process::id(),
        super::PARTIAL_SUFFIX
    ))
}

/// Whether `a` and `b` name one file (the same device and inode: a hard link, a symlink or
/// another spelling of the path).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// A staged output file ([`staging_path`]): removed when dropped unless [`Staged::commit`]
/// renamed it to its final name.
pub struct Staged {
    pub path: PathBuf,
    output: PathBuf,
    done: bool,
}

impl Staged {
    /// Stages the file `output`, refusing an existing one unless `force`, and a folder
    /// always (before any work is done, not at the rename).
    pub fn new(output: &Path, force: bool) -> Result<Staged, BagError> {
        if output.is_dir() {
            return Err(BagError::Content {
                path: output.display().to_string(),
                message: "is a folder; give the path of the file to write".into(),
            });
        }
        if output.exists() && !force {
            return Err(BagError::Exists {
                path: output.display().to_string(),
            });
        }
        Ok(Staged {
            path: staging_path(output),
            output: output.to_path_buf(),
            done: false,
        })
    }

    /// Gives the finished file its name, replacing what was there.
    pub fn commit(mut self) -> Result<(), BagError> {
        std::fs::rename(&self.path, &self.output).map_err(|source| BagError::Create {
            path: self.output.display().to_string(),
            source,
        })?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// A staged rosbag2 folder: its files are written into a hidden folder beside the output
/// and moved into it when finished, replacing the earlier bag's files there (its split
/// files and `metadata.yaml`; nothing else in the folder is touched).
pub struct StagedFolder {
    pub path: PathBuf,
    output: PathBuf,
    name: String,
    done: bool,
}

impl StagedFolder {
    /// Stages the folder `output`: an existing one only with `force`, never a file.
    pub fn new(output: &Path, force: bool) -> Result<StagedFolder, BagError> {
        let content = |message: &str| BagError::Content {
            path: output.display().to_string(),
            message: message.into(),
        };
        let name = output
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| content("a bag folder needs a name"))?
            .to_string();
        if output.exists() {
            if !force {
                return Err(BagError::Exists {
                    path: output.display().to_string(),
                });
            }
            if !output.is_dir() {
                return Err(content("exists and is not a folder"));
            }
        }
        let path = staging_path(output);
        std::fs::create_dir_all(&path).map_err(|source| BagError::Create {
            path: path.display().to_string(),
            source,
        })?;
        Ok(StagedFolder {
            path,
            output: output.to_path_buf(),
            name,
            done: false,
        })
    }

    /// The output folder's name, which names its split files.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Moves the finished files into the output folder, after removing the earlier bag's.
    pub fn commit(mut self) -> Result<(), BagError> {
        let io = |path: &Path| {
            let path = path.display().to_string();
            move |source| BagError::Create { path, source }
        };
        if self.output.is_dir() {
            let mut old: Vec<PathBuf> = split_files(&self.output, &self.name)?
                .into_iter()
                .map(|(_, p)| p)
                .collect();
            old.push(self.output.join("metadata.yaml"));
            for p in old.into_iter().filter(|p| p.exists()) {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
        std::fs::create_dir_all(&self.output).map_err(io(&self.output))?;
        for e in std::fs::read_dir(&self.path).map_err(io(&self.path))? {
            let e = e.map_err(io(&self.path))?;
            let to = self.output.join(e.file_name());
            std::fs::rename(e.path(), &to).map_err(io(&to))?;
        }
        std::fs::remove_dir(&self.path).map_err(io(&self.path))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for StagedFolder {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// The split files `<name>_<k>.mcap` of the folder `dir` named `name`, in the order of k.
pub(crate) fn split_files(dir: &Path, name: &str) -> Result<Vec<(u64, PathBuf)>, BagError> {
    let io = |source| BagError::Open {
        path: dir.display().to_string(),
        source,
    };
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let e = e.map_err(io)?;
        let file = e.file_name();
        let Some(f) = file.to_str() else { continue };
        let k = f
            .strip_prefix(name)
            .and_then(|r| r.strip_prefix('_'))
            .and_then(|r| r.strip_suffix(".mcap"))
            .filter(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|k| k.parse::<u64>().ok());
        if let Some(k) = k {
            found.push((k, e.path()));
        }
    }
    found.sort();
    Ok(found)
}
