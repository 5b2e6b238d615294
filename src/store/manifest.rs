//! The run manifest (`DIR/manifest.json`): what a run is, which chunks are finished, and the
//! size and FNV-1a 64 hash of every file a chunk wrote, so `--resume` can skip finished work and
//! detect a corrupted part, and `merge` can check it has everything.
//!
//! Unlike the Parquet tables and summary.json, the manifest MAY hold non-deterministic values
//! (thread count, a timestamp); nothing downstream reads them into results.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{fnv1a64, fnv1a64_hex, write_atomic};
use crate::{Error, Result};

/// File name of the manifest of an unsharded run (and of a merged directory).
pub const MANIFEST_FILE: &str = "manifest.json";

/// A deterministic slice of a study: shard `index` (0-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

/// One file written by a chunk, relative to the results directory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileRecord {
    /// Path relative to the results directory, `/`-separated (e.g. `histories/part-000003.parquet`).
    pub path: String,
    /// File size in bytes.
    pub bytes: u64,
    /// FNV-1a 64 hash of the file's bytes, 16 lower-case hex digits.
    pub fnv1a64: String,
}

impl FileRecord {
    /// The record of `bytes` stored at `path` (relative).
    pub fn of_bytes(path: impl Into<String>, bytes: &[u8]) -> FileRecord {
        FileRecord { path: path.into(), bytes: bytes.len() as u64, fnv1a64: fnv1a64_hex(fnv1a64(bytes)) }
    }

    /// Re-reads the file under `dir` and checks size and hash; the error names the file.
    pub fn verify(&self, dir: &Path) -> Result<()> {
        let path = dir.join(&self.path);
        let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
        let hash = fnv1a64_hex(fnv1a64(&bytes));
        if bytes.len() as u64 != self.bytes || hash != self.fnv1a64 {
            return Err(Error::io(
                &path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!(
                        "does not match the manifest ({} bytes, fnv1a64 {} on disk; {} bytes, {} \
                         recorded): the part is corrupted or was overwritten; delete it and rerun \
                         with --resume",
                        bytes.len(),
                        hash,
                        self.bytes,
                        self.fnv1a64
                    ),
                ),
            ));
        }
        Ok(())
    }
}

/// One finished work unit (e.g. the cases of one replicate) and the files it wrote.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChunkRecord {
    /// Chunk number (the part-file number; unique across the shards of a study).
    pub chunk: u64,
    /// Realization ids ([`RealizationKey::id`](crate::study::RealizationKey::id)) it contains.
    pub realizations: Vec<String>,
    /// Files written for it, in table order.
    pub files: Vec<FileRecord>,
}

/// `DIR/manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Study name.
    pub study: String,
    /// Study seed.
    pub seed: u64,
    /// wlppm version that wrote the run.
    pub version: String,
    /// FNV-1a 64 hash of the study file's bytes (16 hex digits): `--resume` refuses a changed study.
    pub study_hash: String,
    /// Realizations in the whole plan.
    pub realizations: u64,
    /// The shard this directory holds, `None` for a whole run or a merge.
    pub shard: Option<Shard>,
    /// Worker threads of the (last) run — informational, not deterministic.
    #[serde(default)]
    pub threads: Option<u32>,
    /// Seconds since the Unix epoch of the last update — informational, not deterministic.
    #[serde(default)]
    pub updated_unix_s: Option<u64>,
    /// True once every realization of the shard (or study) is finished and, for a whole run,
    /// the aggregated tables and summary.json are written.
    pub complete: bool,
    /// Finished chunks, in increasing chunk number.
    pub chunks: Vec<ChunkRecord>,
    /// Files written after the chunks (aggregated tables, summary.json).
    #[serde(default)]
    pub outputs: Vec<FileRecord>,
    /// Where the study file was when the run started (canonical path) — informational for
    /// people, and the base `merge` resolves the study copy's relative file paths against.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_file: Option<String>,
}

impl Manifest {
    /// A manifest with no finished chunk; `study_file` is hashed into `study_hash`.
    pub fn new(study: &str, seed: u64, study_file: &[u8], realizations: u64, shard: Option<Shard>) -> Manifest {
        Manifest {
            study: study.to_owned(),
            seed,
            version: crate::version().to_owned(),
            study_hash: fnv1a64_hex(fnv1a64(study_file)),
            realizations,
            shard,
            threads: None,
            updated_unix_s: None,
            complete: false,
            chunks: Vec::new(),
            outputs: Vec::new(),
            study_file: None,
        }
    }

    /// The manifest file name: [`MANIFEST_FILE`] for a whole run or a merge, and
    /// `manifest-shard-IIII-of-NNNN.json` for a shard, so shards sharing one directory never
    /// write the same file.
    pub fn file_name(shard: Option<Shard>) -> String {
        match shard {
            None => MANIFEST_FILE.to_owned(),
            Some(s) => format!("manifest-shard-{:04}-of-{:04}.json", s.index, s.count),
        }
    }

    /// Every manifest file (`manifest.json`, `manifest-shard-*.json`) in `dir`, sorted by name.
    pub fn find(dir: &Path) -> Result<Vec<PathBuf>> {
        let mut out = Vec::new();
        let entries = match std::fs::read_dir(dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
            Err(e) => return Err(Error::io(dir, e)),
        };
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name == MANIFEST_FILE || (name.starts_with("manifest-shard-") && name.ends_with(".json")) {
                out.push(entry.path());
            }
        }
        out.sort();
        Ok(out)
    }

    /// Reads a manifest; the error names the file.
    pub fn load(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| {
            Error::input(
                path.display().to_string(),
                "manifest",
                format!("not a valid wlppm manifest: {e}"),
                Some("delete the results directory and rerun, or point at a wlppm results directory"),
            )
        })
    }

    /// Writes the manifest atomically (pretty JSON with a trailing newline).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut text =
            serde_json::to_string_pretty(self).map_err(|e| Error::numerical("manifest.json", e.to_string()))?;
        text.push('\n');
        write_atomic(path, text.as_bytes())
    }

    /// Records a finished chunk (replacing an earlier record of the same number), keeping the
    /// chunks sorted by number.
    pub fn add_chunk(&mut self, chunk: ChunkRecord) {
        match self.chunks.binary_search_by_key(&chunk.chunk, |c| c.chunk) {
            Ok(i) => self.chunks[i] = chunk,
            Err(i) => self.chunks.insert(i, chunk),
        }
    }

    /// The record of chunk `chunk`, if finished.
    pub fn chunk(&self, chunk: u64) -> Option<&ChunkRecord> {
        self.chunks.binary_search_by_key(&chunk, |c| c.chunk).ok().map(|i| &self.chunks[i])
    }

    /// Checks that every file of chunk `chunk` exists under `dir` with its recorded size and
    /// hash. `Ok(false)` if the chunk is not recorded as finished.
    pub fn verify_chunk(&self, dir: &Path, chunk: u64) -> Result<bool> {
        match self.chunk(chunk) {
            None => Ok(false),
            Some(c) => {
                for f in &c.files {
                    f.verify(dir)?;
                }
                Ok(true)
            }
        }
    }

    /// Checks that `other` (e.g. another shard's manifest) belongs to the same study run: same
    /// study, seed, version and study-file hash. The error names `other_path`.
    pub fn check_compatible(&self, other: &Manifest, other_path: &Path) -> Result<()> {
        for (field, a, b) in [
            ("study", self.study.clone(), other.study.clone()),
            ("seed", self.seed.to_string(), other.seed.to_string()),
            ("version", self.version.clone(), other.version.clone()),
            ("study_hash", self.study_hash.clone(), other.study_hash.clone()),
        ] {
            if a != b {
                return Err(Error::input(
                    other_path.display().to_string(),
                    field,
                    format!("is {b:?}, but the other manifests say {a:?}"),
                    Some("merge only the shards of one study run (same study file, seed and wlppm version)"),
                ));
            }
        }
        Ok(())
    }
}
