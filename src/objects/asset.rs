//! An object asset on disk: a folder with the mesh, its convex parts and a JSON manifest
//! (family, seed and parameters or the source file and its hash, scale, mass properties:
//! volume, centroid, mass, inertia; bounding box, decomposition). Every file is written
//! atomically; the manifest last, so a folder with a manifest is complete.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::decompose::{CoverReport, DecomposeOptions, decompose_fitted};
use super::family::ShapeParams;
use super::import::{
    ImportOptions, ImportReport, SourceFrame, parse_mesh_bytes, read_mesh_file, repair_mesh, to_obj,
};
use super::mesh::TriMesh;
use super::mjcf::{MassProperties, ObjectPhysics, object_mjcf};
use crate::geometry::Pose;
use crate::io::{Artifact, Listed, Manifest, artifact, sha256_hex};
use crate::{Error, Result};

/// Where an object came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
// A manifest's field, made once an asset: the imported variant's size costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum ObjectSource {
    /// A member of a procedural family.
    Family {
        /// The seed it was drawn from.
        seed: u64,
        /// Its parameters (the family is among them).
        params: ShapeParams,
        /// Mesh resolution (m).
        cell_m: f64,
    },
    /// A primitive shape (a box, a cylinder), for tests and calibration.
    Primitive {
        /// What it is, with its dimensions (e.g. "cylinder r=0.025 h=0.12").
        shape: String,
    },
    /// An imported mesh file.
    File {
        /// The file as given.
        path: String,
        /// SHA-256 of its bytes.
        sha256: String,
        /// Import settings (the scale among them).
        options: ImportOptions,
        /// What the import repaired.
        report: ImportReport,
    },
}

impl ObjectSource {
    /// The transform from the source's frame to the object frame its import applied.
    fn frame(&self) -> SourceFrame {
        match self {
            ObjectSource::File { options, report, .. } => report.source_frame(options),
            ObjectSource::Family { .. } | ObjectSource::Primitive { .. } => SourceFrame::IDENTITY,
        }
    }
}

/// The manifest of an asset folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssetManifest {
    /// The asset's name (also its MuJoCo body name).
    pub name: String,
    /// Where it came from.
    pub source: ObjectSource,
    /// Enclosed volume (m^3).
    pub volume_m3: f64,
    /// Centroid of the volume, object frame (m).
    pub centroid_m: [f64; 3],
    /// Inertia tensor about the centroid at the simulated mass, object axes (kg m^2).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Bounding box, object frame (m).
    pub bounds_m: [[f64; 3]; 2],
    /// The transform from the source file's frame to the object frame (identity for an object
    /// made in its own frame). Absent in manifests written before it was recorded: read it with
    /// [`ObjectAsset::source_frame`], which then derives it from the import's scale and shift.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_to_object: Option<SourceFrame>,
    /// Simulated mass and friction.
    pub physics: ObjectPhysics,
    /// Decomposition settings and how well the parts cover the mesh.
    pub decomposition: (DecomposeOptions, CoverReport),
    /// SHA-256 of mesh.obj as written.
    pub mesh_sha256: String,
    /// SHA-256 of each part_NNN.obj as written: the geometry MuJoCo simulates (absent in
    /// manifests written before it was recorded, whose parts are then read unchecked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub parts_sha256: Vec<String>,
    /// The toolkit version that wrote it.
    pub ngdf_version: String,
}

/// An object: mesh, convex parts and manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectAsset {
    /// The manifest.
    pub manifest: AssetManifest,
    /// The watertight mesh, object frame.
    pub mesh: TriMesh,
    /// Convex parts for MuJoCo, object frame.
    pub parts: Vec<TriMesh>,
}

impl ObjectAsset {
    /// Builds an asset from a closed mesh (decomposing it).
    pub fn build(name: &str, source: ObjectSource, mesh: TriMesh, physics: ObjectPhysics) -> Result<Self> {
        physics.check()?;
        let topo = mesh.topology();
        if !topo.is_watertight() {
            return Err(Error::invalid(
                format!("object {name}"),
                format!("mesh is not watertight: {topo:?}"),
            ));
        }
        let (parts, opts, cover) = decompose_fitted(&mesh, &DecomposeOptions::default())?;
        let (lo, hi) = mesh.bounds()?;
        let centroid = mesh
            .volume_centroid()
            .ok_or_else(|| Error::invalid(format!("object {name}"), "has no volume"))?;
        let inertia = mesh
            .inertia_about_centroid(physics.mass_kg)
            .ok_or_else(|| Error::invalid(format!("object {name}"), "has no volume"))?;
        let source_to_object = Some(source.frame());
        let manifest = AssetManifest {
            name: name.to_string(),
            source_to_object,
            source,
            volume_m3: mesh.signed_volume(),
            centroid_m: [centroid.x, centroid.y, centroid.z],
            inertia_kg_m2: [0, 1, 2].map(|r| [0, 1, 2].map(|c| inertia[(r, c)])),
            bounds_m: [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]],
            physics,
            decomposition: (opts, cover),
            mesh_sha256: sha256_hex(to_obj(&mesh).as_bytes()),
            parts_sha256: parts.iter().map(|p| sha256_hex(to_obj(p).as_bytes())).collect(),
            ngdf_version: crate::VERSION.to_string(),
        };
        Ok(ObjectAsset { manifest, mesh, parts })
    }

    /// A family member: meshed at `cell_m` and decomposed.
    pub fn from_family(name: &str, params: ShapeParams, seed: u64, cell_m: f64) -> Result<Self> {
        let mesh = super::make_mesh(&params, cell_m)?;
        Self::build(name, ObjectSource::Family { seed, params, cell_m }, mesh, ObjectPhysics::default())
    }

    /// An imported OBJ or STL file; it must come out watertight. `physics` gives its simulated
    /// mass and friction (the protocol's 0.5 kg and 0.9 by default; see
    /// [`ObjectPhysics::from_density`] for a real object of known material).
    pub fn from_file(
        name: &str,
        path: &Path,
        options: ImportOptions,
        physics: ObjectPhysics,
    ) -> Result<Self> {
        // One read: the bytes hashed are the bytes parsed.
        let bytes = crate::io::input::read_input(path, crate::io::input::InputKind::Mesh)?;
        let what = format!("mesh file {}", path.display());
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let (mesh, report) = repair_mesh(parse_mesh_bytes(&bytes, ext, &what)?, &options, &what)?;
        if !report.watertight {
            return Err(Error::invalid(
                format!("mesh file {}", path.display()),
                format!(
                    "is not watertight after repair ({}); convex decomposition and the SDF need a closed mesh",
                    report.warnings.join("; ")
                ),
            ));
        }
        let source = ObjectSource::File {
            path: path.display().to_string(),
            sha256: sha256_hex(&bytes),
            options,
            report,
        };
        Self::build(name, source, mesh, physics)
    }

    /// Writes the asset into folder `dir` (created): mesh.obj, part_NNN.obj, then manifest.json.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<PathBuf> {
        self.save_with(dir, false)
    }

    /// [`Self::save`], holding the folder's lock while it writes (a second writer is refused); a
    /// folder that holds another object already is refused unless `replace` (its files are then
    /// removed first, so none of the old parts stays beside the new ones). The same object again
    /// is written over with the same bytes.
    pub fn save_with(&self, dir: impl AsRef<Path>, replace: bool) -> Result<PathBuf> {
        let dir = dir.as_ref();
        let _lock = crate::io::FolderLock::acquire(dir)?;
        if std::fs::symlink_metadata(dir.join(AssetManifest::FILE)).is_ok() {
            let old = artifact::read_manifest_unverified::<AssetManifest>(dir);
            let same = old
                .as_ref()
                .is_ok_and(|m| serde_json::to_value(m).ok() == serde_json::to_value(&self.manifest).ok());
            if !same {
                if !replace {
                    let held = match &old {
                        Ok(m) => format!("object {}", m.name),
                        Err(_) => "a manifest that does not load".into(),
                    };
                    return Err(Error::invalid(
                        format!("asset folder {}", dir.display()),
                        format!("holds {held} already: --replace overwrites it, or choose another folder"),
                    ));
                }
                if let Ok(m) = &old {
                    for f in m.files() {
                        if artifact::check_name(dir, &f.file).is_ok() {
                            let _ = std::fs::remove_file(dir.join(&f.file));
                        }
                    }
                }
                std::fs::remove_file(dir.join(AssetManifest::FILE)).map_err(|e| Error::io(dir, e))?;
            }
        }
        artifact::write_file(dir, "mesh.obj", to_obj(&self.mesh).as_bytes())?;
        for (i, p) in self.parts.iter().enumerate() {
            artifact::write_file(dir, &format!("part_{i:03}.obj"), to_obj(p).as_bytes())?;
        }
        artifact::write_manifest(dir, &self.manifest)
    }

    /// The transform from the source file's frame to the object frame (see [`SourceFrame`]).
    pub fn source_frame(&self) -> SourceFrame {
        self.manifest.source_to_object.unwrap_or_else(|| self.manifest.source.frame())
    }

    /// The object as MJCF (`<asset>`, `<body>`) placed at `pose`; see [`object_mjcf`].
    pub fn to_mjcf(&self, pose: &Pose) -> Result<(String, String)> {
        let mass =
            MassProperties { centre_m: self.manifest.centroid_m, inertia_kg_m2: self.manifest.inertia_kg_m2 };
        object_mjcf(&self.manifest.name, &self.parts, &self.manifest.physics, Some(&mass), pose)
    }
}

impl Manifest for AssetManifest {
    const FILE: &'static str = "manifest.json";
    const KIND: &'static str = "object asset";
    /// The mesh and every convex part (a manifest from before the parts were hashed lists the
    /// mesh alone).
    fn files(&self) -> Vec<Listed> {
        std::iter::once(Listed::new("mesh.obj", &self.mesh_sha256, "mesh_sha256"))
            .chain(
                self.parts_sha256
                    .iter()
                    .enumerate()
                    .map(|(i, sha)| Listed::new(format!("part_{i:03}.obj"), sha, "parts_sha256")),
            )
            .collect()
    }
}

impl Artifact for ObjectAsset {
    type Manifest = AssetManifest;

    /// Reads an asset folder written by [`ObjectAsset::save`] (coordinates come back in the
    /// files' single precision). An error if mesh.obj or a convex part is not the one the
    /// manifest describes.
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let manifest: AssetManifest = artifact::read_manifest(dir)?;
        let read = |name: &str| read_mesh_file(dir.join(name));
        let mesh = read("mesh.obj")?;
        let parts = (0..manifest.decomposition.1.parts)
            .map(|i| read(&format!("part_{i:03}.obj")))
            .collect::<Result<_>>()?;
        Ok(ObjectAsset { manifest, mesh, parts })
    }
}
