//! Reading input files with a bound on their size.

use crate::error::LoadError;
use std::io::Read;
use std::path::Path;

/// Reads a whole file of at most `limit` bytes. Reading stops at `limit + 1` bytes, so a
/// device such as `/dev/zero` or a runaway file is refused (as `InvalidData`), not read until
/// memory runs out.
pub fn read_limited(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("the file is larger than the {} MiB limit", limit >> 20),
        ));
    }
    Ok(bytes)
}

/// [`read_limited`], with an error naming the file.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, LoadError> {
    read_limited(path, limit).map_err(|e| match e.kind() {
        std::io::ErrorKind::InvalidData => LoadError::new(path, "", e.to_string()),
        _ => LoadError::new(path, "", format!("cannot read the file: {e}")),
    })
}

/// Largest result file read (`episodes.jsonl`, `run.json`): 1 GiB, some 100,000 episodes.
pub const MAX_RESULT_BYTES: u64 = 1 << 30;

/// A result file as text, bounded in size.
pub fn read_result_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_limited(path, MAX_RESULT_BYTES)?)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}")))
}
