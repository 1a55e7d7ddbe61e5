//! A file the folder source took: who it is (path, size, modification
//! time, content hash) and what came of it. The journal keeps one record
//! per file, written after the file's points, so a restarted daemon takes
//! no file twice and loses none it had not finished.

use std::path::Path;
use std::time::UNIX_EPOCH;

/// A file taken from the watched folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TakenFile {
    pub path: String,
    pub size: u64,
    /// Modification time, nanoseconds since the Unix epoch.
    pub modified_ns: i64,
    /// BLAKE3 of the whole content: the file's identity.
    pub hash: [u8; 32],
    /// Setups and points read from it.
    pub setups: u32,
    pub points: u64,
    /// Why reading it stopped early; the points before that are kept.
    pub error: Option<String>,
}

/// A file's size and modification time (ns since the epoch): a new
/// stamp is a new file.
pub type Stamp = (u64, i64);

/// The stamp of a file's metadata.
pub fn stamp(meta: &std::fs::Metadata) -> Stamp {
    let modified = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos().min(i64::MAX as u128) as i64);
    (meta.len(), modified)
}

/// The content hash of the file at `path`.
pub fn hash_file(path: &Path) -> std::io::Result<[u8; 32]> {
    let mut hasher = blake3::Hasher::new();
    let mut file = std::fs::File::open(path)?;
    std::io::copy(&mut file, &mut hasher)?;
    Ok(*hasher.finalize().as_bytes())
}

impl TakenFile {
    /// The journal record's payload (protocol/journal.md).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + self.path.len());
        out.extend_from_slice(&self.size.to_le_bytes());
        out.extend_from_slice(&self.modified_ns.to_le_bytes());
        out.extend_from_slice(&self.hash);
        out.extend_from_slice(&self.setups.to_le_bytes());
        out.extend_from_slice(&self.points.to_le_bytes());
        for text in [Some(self.path.as_str()), self.error.as_deref()] {
            match text {
                Some(t) => {
                    let b = &t.as_bytes()[..t.len().min(u16::MAX as usize - 1)];
                    out.extend_from_slice(&(b.len() as u16).to_le_bytes());
                    out.extend_from_slice(b);
                }
                None => out.extend_from_slice(&u16::MAX.to_le_bytes()),
            }
        }
        out
    }

    pub fn decode(b: &[u8]) -> Option<TakenFile> {
        let u64_at = |i: usize| Some(u64::from_le_bytes(b.get(i..i + 8)?.try_into().ok()?));
        let size = u64_at(0)?;
        let modified_ns = u64_at(8)? as i64;
        let hash: [u8; 32] = b.get(16..48)?.try_into().ok()?;
        let setups = u32::from_le_bytes(b.get(48..52)?.try_into().ok()?);
        let points = u64_at(52)?;
        let mut at = 60;
        let mut text = || -> Option<Option<String>> {
            let n = u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?);
            at += 2;
            if n == u16::MAX {
                return Some(None);
            }
            let s = std::str::from_utf8(b.get(at..at + n as usize)?).ok()?;
            at += n as usize;
            Some(Some(s.to_string()))
        };
        let path = text()??;
        let error = text()?;
        Some(TakenFile {
            path,
            size,
            modified_ns,
            hash,
            setups,
            points,
            error,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_file_reads_back_as_written() {
        let mut f = TakenFile {
            path: "/data/scans/setup 2.e57".into(),
            size: 123_456_789,
            modified_ns: 1_765_000_000_123_456_789,
            hash: [7; 32],
            setups: 2,
            points: 4_000_000,
            error: None,
        };
        assert_eq!(TakenFile::decode(&f.encode()), Some(f.clone()));
        f.error = Some("line 12: expected 4 numbers".into());
        assert_eq!(TakenFile::decode(&f.encode()), Some(f.clone()));
        assert_eq!(TakenFile::decode(&f.encode()[..50]), None);
    }
}
