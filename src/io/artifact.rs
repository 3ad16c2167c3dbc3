//! The artifact convention. Every stage's output is a folder: its files first, each written
//! atomically, and a JSON manifest last, recording every file's SHA-256 and the provenance
//! (inputs' hashes, settings, versions). A folder without its manifest is absent (not built, or
//! still being built: a resume may reuse what its own record vouches for); a folder with one is
//! finished, and reading it verifies every file the manifest names, so an edited, swapped or
//! half-written file is an error naming it, never an artifact quietly misread.
//!
//! The artifacts: [`crate::objects::ObjectAsset`] (`manifest.json`), [`crate::grasps::GraspTable`]
//! (`manifest.json`), [`crate::dataset::TrainingSet`] (`manifest.json`),
//! [`crate::model::train::checkpoint::NgdfCheckpoint`] (`model.json`) and
//! [`crate::model::pretrain::artifact::PretrainedEncoder`] (`encoder.json`). Each has `save` (into a
//! folder) and [`Artifact::load`]; [`Artifact::load_if_present`] tells absent from corrupt.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::{file_sha256, sha256_hex, write_atomic, write_json};
use crate::{Error, Result};

/// A file a manifest vouches for: its name inside the folder, its SHA-256 as recorded, and the
/// manifest field that records it (named in errors).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Listed {
    /// The file's name inside the artifact's folder.
    pub file: String,
    /// Its SHA-256 as the manifest records it.
    pub sha256: String,
    /// The manifest field holding that hash.
    pub field: &'static str,
}

impl Listed {
    /// A file recorded in manifest field `field`.
    pub fn new(file: impl Into<String>, sha256: impl Into<String>, field: &'static str) -> Self {
        Listed { file: file.into(), sha256: sha256.into(), field }
    }
}

/// The description of an artifact folder, written last.
pub trait Manifest: Serialize + DeserializeOwned {
    /// The manifest's file name inside the folder.
    const FILE: &'static str;
    /// What the artifact is called in errors ("object asset").
    const KIND: &'static str;
    /// Every file the manifest vouches for, with its hash.
    fn files(&self) -> Vec<Listed>;
}

/// A typed artifact on disk. `load` reads a finished folder and verifies every file its
/// manifest names; each type's `save` writes files first and the manifest last (through
/// [`write_file`] and [`write_manifest`]).
pub trait Artifact: Sized {
    /// Its manifest.
    type Manifest: Manifest;

    /// Reads the finished artifact in `dir`: an error if it is absent, incomplete, or any file
    /// differs from its manifest.
    fn load(dir: impl AsRef<Path>) -> Result<Self>;

    /// `None` when `dir` holds no finished artifact (no manifest: build it); the artifact when
    /// it holds one; an error naming the file when it holds a corrupt or mismatched one.
    fn load_if_present(dir: impl AsRef<Path>) -> Result<Option<Self>> {
        let dir = dir.as_ref();
        if is_present::<Self::Manifest>(dir) { Self::load(dir).map(Some) } else { Ok(None) }
    }
}

/// Whether `dir` holds a manifest of type `M` (a finished artifact, or a corrupt one).
pub fn is_present<M: Manifest>(dir: &Path) -> bool {
    dir.join(M::FILE).is_file()
}

/// Writes `bytes` as file `name` of the artifact folder `dir` (created), atomically; returns
/// its hash for the manifest.
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<String> {
    check_name(dir, name)?;
    write_atomic(dir.join(name), bytes)?;
    Ok(sha256_hex(bytes))
}

/// Writes the manifest of the artifact in `dir`, atomically and last: once it is in place the
/// artifact is finished.
pub fn write_manifest<M: Manifest>(dir: &Path, manifest: &M) -> Result<PathBuf> {
    for f in manifest.files() {
        check_name(dir, &f.file)?;
    }
    let path = dir.join(M::FILE);
    write_json(&path, manifest)?;
    Ok(path)
}

/// Reads the manifest in `dir` and verifies every file it names against its hash.
pub fn read_manifest<M: Manifest>(dir: &Path) -> Result<M> {
    let manifest: M = read_manifest_unverified(dir)?;
    for f in manifest.files() {
        check_name(dir, &f.file)?;
        let path = dir.join(&f.file);
        let actual = file_sha256(&path)?;
        if actual != f.sha256 {
            return Err(Error::stale(
                format!("{} {}", M::KIND, dir.display()),
                format!(
                    "{} does not match its manifest's {} (edited, swapped or half-written)",
                    f.file, f.field
                ),
            ));
        }
    }
    Ok(manifest)
}

/// Reads the manifest in `dir` without checking the files (for a resume that checks each file
/// it reuses itself).
pub fn read_manifest_unverified<M: Manifest>(dir: &Path) -> Result<M> {
    let path = dir.join(M::FILE);
    if !path.is_file() {
        return Err(Error::io(
            &path,
            std::io::Error::new(std::io::ErrorKind::NotFound, format!("no {} here", M::KIND)),
        ));
    }
    super::read_json(&path)
}

/// The SHA-256 of the manifest file itself: the identity later stages record of an artifact.
pub fn manifest_sha256<M: Manifest>(dir: &Path) -> Result<String> {
    file_sha256(dir.join(M::FILE))
}

/// Refuses a file name that would leave the folder (a manifest edited to point elsewhere).
pub(crate) fn check_name(dir: &Path, name: &str) -> Result<()> {
    if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
        return Err(Error::invalid(
            format!("artifact {}", dir.display()),
            format!("names a file outside its folder: {name:?}"),
        ));
    }
    Ok(())
}

/// That an artifact made from an object (`derived`: "grasp table PATH", "training set PATH")
/// was made from `object` (its name): the mesh hash it records against the object's. An [`Error::Stale`]
/// naming both when not. The one provenance check of every stage that pairs an object with
/// something made from it.
pub fn same_object(
    derived: &str,
    derived_mesh_sha256: &str,
    object: &str,
    object_mesh_sha256: &str,
) -> Result<()> {
    if derived_mesh_sha256 == object_mesh_sha256 {
        return Ok(());
    }
    Err(Error::stale(
        derived.to_string(),
        format!(
            "was made for another mesh than object {}'s (mesh sha256 {} against {}): pair it with its own object, or rebuild it",
            object,
            short(derived_mesh_sha256),
            short(object_mesh_sha256)
        ),
    ))
}

fn short(sha: &str) -> &str {
    &sha[..sha.len().min(12)]
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_artifact_of_another_object_is_stale_and_names_both() {
        super::same_object("grasp table g", "aaaa", "mug_0", "aaaa").unwrap();
        let e = super::same_object("grasp table g", "aaaabbbbccccdddd", "mug_0", "eeee").unwrap_err();
        assert!(matches!(e, crate::Error::Stale { .. }), "{e:?}");
        let e = e.to_string();
        assert!(e.contains("grasp table g") && e.contains("mug_0") && e.contains("aaaabbbbcccc"), "{e}");
    }

    use super::*;

    #[derive(serde::Serialize, serde::Deserialize)]
    struct Notes {
        a_sha256: String,
        b_sha256: String,
    }

    impl Manifest for Notes {
        const FILE: &'static str = "notes.json";
        const KIND: &'static str = "notes";
        fn files(&self) -> Vec<Listed> {
            vec![
                Listed::new("a.txt", &self.a_sha256, "a_sha256"),
                Listed::new("b.txt", &self.b_sha256, "b_sha256"),
            ]
        }
    }

    struct Pair(Notes);

    impl Artifact for Pair {
        type Manifest = Notes;
        fn load(dir: impl AsRef<Path>) -> Result<Self> {
            read_manifest(dir.as_ref()).map(Pair)
        }
    }

    #[test]
    fn an_artifact_is_absent_until_its_manifest_and_any_changed_file_is_named() {
        let dir = std::env::temp_dir().join(format!("ngdf-artifact-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let a_sha256 = write_file(&dir, "a.txt", b"first").unwrap();
        let b_sha256 = write_file(&dir, "b.txt", b"second").unwrap();
        assert!(
            Pair::load_if_present(&dir).unwrap().is_none(),
            "files without a manifest are not an artifact"
        );
        assert!(Pair::load(&dir).is_err());
        write_manifest(&dir, &Notes { a_sha256, b_sha256 }).unwrap();
        let loaded = Pair::load_if_present(&dir).unwrap().expect("a finished artifact");
        assert_eq!(loaded.0.a_sha256, sha256_hex(b"first"));
        std::fs::write(dir.join("b.txt"), b"swapped").unwrap();
        let e = Pair::load_if_present(&dir).err().unwrap().to_string();
        assert!(e.contains("b.txt") && e.contains("b_sha256") && e.contains("notes"), "{e}");
        assert!(write_file(&dir, "../escape", b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
