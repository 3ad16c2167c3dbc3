//! An append-only journal of finished work items (one JSON line each, synced after each), so that
//! a long experiment killed at any point resumes where it stopped: the lines read back are the
//! items not to redo, and a line cut by the kill (the last, without its newline) is no item and
//! is cut from the file so the next line starts clean.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::{Error, Result};

/// An open journal.
pub struct Journal {
    file: std::fs::File,
    path: PathBuf,
}

impl Journal {
    /// Opens (or creates) the journal at `path` and reads its finished items back.
    pub fn open<T: DeserializeOwned>(path: &Path) -> Result<(Journal, Vec<T>)> {
        let io = |e: std::io::Error| Error::invalid(format!("journal {}", path.display()), e.to_string());
        let items = match super::input::read_input_if_present(path, super::input::InputKind::Text)? {
            Some(bytes) => {
                let text = super::input::utf8(path, bytes)?;
                let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
                if complete.len() < text.len() {
                    let file = std::fs::OpenOptions::new().write(true).open(path).map_err(io)?;
                    file.set_len(complete.len() as u64).map_err(io)?;
                    file.sync_all().map_err(io)?;
                }
                complete
                    .lines()
                    .enumerate()
                    .map(|(i, l)| {
                        serde_json::from_str(l).map_err(|e| {
                            Error::invalid(
                                format!("journal {}", path.display()),
                                format!("line {} is not a finished item: {e}", i + 1),
                            )
                        })
                    })
                    .collect::<Result<Vec<T>>>()?
            }
            None => Vec::new(),
        };
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(io)?;
        Ok((Journal { file, path: path.to_path_buf() }, items))
    }

    /// Appends `item` as one line and syncs it to disk.
    pub fn append<T: Serialize>(&mut self, item: &T) -> Result<()> {
        let io = |e: std::io::Error| Error::io(&self.path, e);
        let line =
            serde_json::to_string(item).map_err(Error::json(format!("journal {}", self.path.display())))?;
        self.file.write_all(format!("{line}\n").as_bytes()).map_err(io)?;
        self.file.sync_data().map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_journal_reads_back_its_items_and_drops_a_line_cut_by_a_kill() {
        let dir = std::env::temp_dir().join(format!("ngdf-journal-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("j.jsonl");
        let (mut j, items) = Journal::open::<(u32, String)>(&path).unwrap();
        assert!(items.is_empty());
        j.append(&(1u32, "a".to_string())).unwrap();
        j.append(&(2u32, "b".to_string())).unwrap();
        drop(j);
        // A kill in the middle of the third line.
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"[3,\"c").unwrap();
        drop(f);
        let (mut j, items) = Journal::open::<(u32, String)>(&path).unwrap();
        assert_eq!(items, vec![(1, "a".to_string()), (2, "b".to_string())]);
        j.append(&(3u32, "c".to_string())).unwrap();
        let (_, items) = Journal::open::<(u32, String)>(&path).unwrap();
        assert_eq!(items.len(), 3);
        // A line that is not an item is an error naming the journal and the line.
        std::fs::write(&path, "[1,\"a\"]\nnot json\n").unwrap();
        let e = Journal::open::<(u32, String)>(&path).err().unwrap().to_string();
        assert!(e.contains("j.jsonl") && e.contains("line 2"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
