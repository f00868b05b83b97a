//! The stimulus grid of one or more sources in the authors' layout (SPEC section 1):
//!
//! ```text
//! <root>/<model>/source/<model>.obj                       the source, with its textures
//! <root>/<model>/distortions/JPEG_resize<TS>x<TS>_quality<TQ>/
//!     <model>.jpg                                         the folder's one texture
//!     <model>_simpL<k>_qp<qp>_qt<qt>.obj, .mtl            one mesh per (LoD, qp, qt)
//! <root>/manifest.csv                                     one row per stimulus
//! ```
//!
//! Work is shared as the grid allows: each level of detail is simplified once (all levels
//! in one progressive pass), each (LoD, qp, qt) mesh is quantized, Draco-sized and written
//! once and hard-linked into the other texture folders (its OBJ and MTL are the same
//! there, since every folder's texture has the same name), and each (TS, TQ) texture is
//! made once. A model's full grid is 250 meshes and 25 textures, not 6250 copies.
//!
//! Every file is written through a temporary file and a rename, and a mesh's record (face
//! and vertex counts, Draco size) under `<root>/<model>/.tmqa/` is written after all of its
//! files, so a rerun after a kill skips exactly the complete work and redoes the rest.
//! `--shard i/n` splits the (model, LoD, qp, qt) units into `n` contiguous blocks, so a
//! shard touches few levels of detail, and writes `manifest_shard<i>of<n>.csv`.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tmqa_mesh::Mesh;

use crate::stimulus::{distort_mesh, distort_textures, extensions, simplify_levels, texture_names, write_textures};
use crate::{Distortion, DistortError, GridLevels, JpegQuality, LevelOfDetail, QuantizationBits, TextureSize};

/// A source model and the name its stimuli carry.
pub struct Source {
    pub name: String,
    pub mesh: Mesh,
}

/// Which part of the grid this run makes: block `index` (0-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// The half-open range of the `len` units that belong to this shard.
    fn range(self, len: usize) -> std::ops::Range<usize> {
        (self.index * len / self.count)..((self.index + 1) * len / self.count)
    }
}

impl FromStr for Shard {
    type Err = DistortError;
    /// Parses `i/n` with `0 <= i < n`.
    fn from_str(s: &str) -> Result<Self, DistortError> {
        let invalid = || DistortError::InvalidParameter { name: "shard", value: format!("'{s}'"), allowed: "must be i/n with 0 <= i < n" };
        let (i, n) = s.split_once('/').ok_or_else(invalid)?;
        let (index, count) = (i.trim().parse::<usize>().map_err(|_| invalid())?, n.trim().parse::<usize>().map_err(|_| invalid())?);
        if count == 0 || index >= count {
            return Err(invalid());
        }
        Ok(Shard { index, count })
    }
}

/// One manifest row (SPEC section 1's columns); also what `tmqa distort --json` prints.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct StimulusRecord {
    pub stimulus: String,
    pub model: String,
    pub lod: Option<u8>,
    pub qp: Option<u32>,
    pub qt: Option<u32>,
    pub ts: Option<u32>,
    pub tq: Option<u8>,
    pub faces: usize,
    pub vertices: usize,
    pub mesh_bytes: usize,
    pub texture_bytes: usize,
    pub total_bytes: usize,
    /// The stimulus's OBJ, relative to the dataset root (or as written, for one stimulus).
    pub path: String,
}

impl StimulusRecord {
    pub fn new(model: &str, distortion: Distortion, mesh: MeshRecord, texture_bytes: usize, path: String) -> Self {
        StimulusRecord {
            stimulus: distortion.stimulus_name(model),
            model: model.to_string(),
            lod: distortion.lod.map(LevelOfDetail::get),
            qp: distortion.qp.map(QuantizationBits::get),
            qt: distortion.qt.map(QuantizationBits::get),
            ts: distortion.ts.map(TextureSize::get),
            tq: distortion.tq.map(JpegQuality::get),
            faces: mesh.faces,
            vertices: mesh.vertices,
            mesh_bytes: mesh.mesh_bytes,
            texture_bytes,
            total_bytes: mesh.mesh_bytes + texture_bytes,
            path,
        }
    }
}

/// What the manifest needs to know of a distorted mesh; saved once its files are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshRecord {
    pub faces: usize,
    pub vertices: usize,
    pub mesh_bytes: usize,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Stimuli in this shard (all of them are complete when [`generate`] returns).
    pub stimuli: usize,
    /// (LoD, qp, qt) meshes made by this run, and those found complete from a previous one.
    pub meshes_made: usize,
    pub meshes_skipped: usize,
    pub textures_made: usize,
    pub manifest: PathBuf,
}

/// A (model, LoD, qp, qt) unit of work: one mesh, hard-linked into every texture folder.
#[derive(Clone, Copy, Debug)]
struct Unit {
    model: usize,
    lod: LevelOfDetail,
    qp: QuantizationBits,
    qt: QuantizationBits,
}

impl Unit {
    fn distortion(&self, ts: Option<TextureSize>, tq: Option<JpegQuality>) -> Distortion {
        Distortion { lod: Some(self.lod), qp: Some(self.qp), qt: Some(self.qt), ts, tq }
    }
}

/// Where one model's files go.
struct ModelLayout {
    name: String,
    root: PathBuf,
}

impl ModelLayout {
    fn texture_dir(&self, ts: TextureSize, tq: JpegQuality) -> PathBuf {
        self.root.join("distortions").join(format!("JPEG_resize{ts}x{ts}_quality{tq}"))
    }

    fn source_dir(&self) -> PathBuf {
        self.root.join("source")
    }

    fn record_path(&self, mesh_name: &str) -> PathBuf {
        self.root.join(".tmqa").join(format!("{mesh_name}.json"))
    }
}

/// Makes the grid `levels` of every source under `root` (see the module doc), calling
/// `progress(n)` as `n` more stimuli are complete.
pub fn generate(sources: &[Source], root: &Path, levels: &GridLevels, shard: Shard, progress: &(dyn Fn(usize) + Sync)) -> Result<Summary, DistortError> {
    check_names(sources)?;
    if levels.is_empty() {
        return Err(DistortError::InvalidParameter { name: "grid", value: "(empty)".into(), allowed: "every parameter needs at least one level" });
    }
    let layouts: Vec<ModelLayout> = sources.iter().map(|s| ModelLayout { name: s.name.clone(), root: root.join(&s.name) }).collect();
    let all_units = units(sources.len(), levels);
    let units = &all_units[shard.range(all_units.len())];
    let textures_per_mesh = levels.sizes.len() * levels.qualities.len();
    let models: Vec<usize> = dedup_sorted(units.iter().map(|u| u.model));

    // Sources and textures first: every mesh file refers to its folder's texture.
    let textures_made: usize = models
        .par_iter()
        .map(|&m| {
            write_source(&sources[m], &layouts[m])?;
            write_grid_textures(&sources[m].mesh, &layouts[m], levels)
        })
        .collect::<Result<Vec<usize>, _>>()?
        .into_iter()
        .sum();

    // Meshes: find the incomplete units, simplify what they need once per model, then make
    // the units in parallel.
    let records: Vec<Option<MeshRecord>> = units.par_iter().map(|u| complete_record(u, &layouts[u.model], levels)).collect();
    let done = records.iter().filter(|r| r.is_some()).count();
    progress(done * textures_per_mesh);
    let made = AtomicUsize::new(0);
    let mut records = records;
    for &m in &models {
        let todo: Vec<usize> = (0..units.len()).filter(|&i| units[i].model == m && records[i].is_none()).collect();
        if todo.is_empty() {
            continue;
        }
        let lods: Vec<LevelOfDetail> = dedup_sorted(todo.iter().map(|&i| units[i].lod));
        let simplified = simplify_levels(&sources[m].mesh, &lods.iter().map(|&l| Some(l)).collect::<Vec<_>>());
        let new: Vec<(usize, MeshRecord)> = todo
            .par_iter()
            .map(|&i| {
                let unit = &units[i];
                let level = &simplified[lods.iter().position(|&l| l == unit.lod).expect("level simplified")];
                let record = make_unit(unit, level, &sources[m].mesh, &layouts[m], levels)?;
                made.fetch_add(1, Ordering::Relaxed);
                progress(textures_per_mesh);
                Ok((i, record))
            })
            .collect::<Result<_, DistortError>>()?;
        for (i, record) in new {
            records[i] = Some(record);
        }
    }

    let manifest = write_manifest(root, shard, units, &records, sources, &layouts, levels)?;
    Ok(Summary {
        stimuli: units.len() * textures_per_mesh,
        meshes_made: made.into_inner(),
        meshes_skipped: done,
        textures_made,
        manifest,
    })
}

/// Every (model, LoD, qp, qt) unit of the grid, in grid order.
fn units(models: usize, levels: &GridLevels) -> Vec<Unit> {
    (0..models)
        .flat_map(|model| levels.lods.iter().flat_map(move |&lod| levels.qps.iter().flat_map(move |&qp| levels.qts.iter().map(move |&qt| Unit { model, lod, qp, qt }))))
        .collect()
}

/// How many stimuli `shard` of the grid `levels` of `models` sources holds.
pub fn stimuli_in_shard(models: usize, levels: &GridLevels, shard: Shard) -> usize {
    let units = models * levels.lods.len() * levels.qps.len() * levels.qts.len();
    shard.range(units).len() * levels.sizes.len() * levels.qualities.len()
}

fn check_names(sources: &[Source]) -> Result<(), DistortError> {
    for (i, s) in sources.iter().enumerate() {
        if let Err(allowed) = crate::params::check_model_name(&s.name) {
            return Err(DistortError::InvalidParameter { name: "model name", value: format!("'{}'", s.name), allowed });
        }
        if sources[..i].iter().any(|o| o.name == s.name) {
            return Err(DistortError::InvalidParameter { name: "model name", value: format!("'{}'", s.name), allowed: "is given twice: name the sources apart (NAME=PATH)" });
        }
    }
    Ok(())
}

fn dedup_sorted<T: Ord>(items: impl Iterator<Item = T>) -> Vec<T> {
    let mut v: Vec<T> = items.collect();
    v.sort();
    v.dedup();
    v
}

/// The source as `<root>/<model>/source/<model>.obj` with its textures, unless already there.
fn write_source(source: &Source, layout: &ModelLayout) -> Result<(), DistortError> {
    let dir = layout.source_dir();
    let obj = dir.join(format!("{}.obj", source.name));
    if obj.exists() {
        return Ok(());
    }
    create_dir(&dir)?;
    let textures = distort_textures(&source.mesh, None, None)?;
    let names = texture_names(&source.name, &extensions(&textures));
    write_textures(&dir, &textures, &names)?;
    // The OBJ last: its presence marks the source complete.
    tmqa_mesh::write_obj(&source.mesh, &obj, &names, true)?;
    Ok(())
}

/// Makes and writes the textures of every (TS, TQ) folder that lacks them; returns how many
/// folders got textures.
fn write_grid_textures(mesh: &Mesh, layout: &ModelLayout, levels: &GridLevels) -> Result<usize, DistortError> {
    let names = grid_texture_names(mesh, &layout.name);
    let missing = |ts, tq| names.iter().flatten().any(|n| !layout.texture_dir(ts, tq).join(n).exists());
    let todo: Vec<(TextureSize, JpegQuality)> = levels.sizes.iter().flat_map(|&ts| levels.qualities.iter().map(move |&tq| (ts, tq))).filter(|&(ts, tq)| missing(ts, tq)).collect();
    todo.par_iter().try_for_each(|&(ts, tq)| {
        let textures = distort_textures(mesh, Some(ts), Some(tq))?;
        let dir = layout.texture_dir(ts, tq);
        create_dir(&dir)?;
        write_textures(&dir, &textures, &names)
    })?;
    Ok(todo.len())
}

/// The texture names inside every distortion folder: the model's name, `.jpg`.
fn grid_texture_names(mesh: &Mesh, model: &str) -> Vec<Option<String>> {
    let jpeg: Vec<Option<&str>> = mesh.materials.iter().map(|m| m.texture.as_ref().map(|_| "jpg")).collect();
    texture_names(model, &jpeg)
}

/// The unit's saved record when all its files are there, else `None`.
fn complete_record(unit: &Unit, layout: &ModelLayout, levels: &GridLevels) -> Option<MeshRecord> {
    let name = unit.distortion(None, None).mesh_name(&layout.name);
    let record: MeshRecord = serde_json::from_slice(&std::fs::read(layout.record_path(&name)).ok()?).ok()?;
    let all_there = texture_dirs(layout, levels).all(|dir| dir.join(format!("{name}.obj")).exists() && dir.join(format!("{name}.mtl")).exists());
    all_there.then_some(record)
}

fn texture_dirs<'a>(layout: &'a ModelLayout, levels: &'a GridLevels) -> impl Iterator<Item = PathBuf> + 'a {
    levels.sizes.iter().flat_map(move |&ts| levels.qualities.iter().map(move |&tq| layout.texture_dir(ts, tq)))
}

/// Quantizes and sizes one (LoD, qp, qt) mesh, writes it into the first texture folder,
/// hard-links it into the others, and saves its record.
fn make_unit(unit: &Unit, simplified: &Mesh, source: &Mesh, layout: &ModelLayout, levels: &GridLevels) -> Result<MeshRecord, DistortError> {
    let distorted = distort_mesh(simplified, Some(unit.qp), Some(unit.qt))?;
    let name = unit.distortion(None, None).mesh_name(&layout.name);
    let names = grid_texture_names(source, &layout.name);
    let mut dirs = texture_dirs(layout, levels);
    let first = dirs.next().expect("a non-empty grid");
    let obj = first.join(format!("{name}.obj"));
    let mtl = first.join(format!("{name}.mtl"));
    tmqa_mesh::write_obj(&distorted.mesh, &obj, &names, false)?;
    for dir in dirs {
        link_or_copy(&mtl, &dir.join(format!("{name}.mtl")))?;
        link_or_copy(&obj, &dir.join(format!("{name}.obj")))?;
    }
    let record = MeshRecord { faces: distorted.faces(), vertices: distorted.vertices(), mesh_bytes: distorted.draco_bytes };
    let record_path = layout.record_path(&name);
    create_dir(record_path.parent().expect("in a folder"))?;
    let json = serde_json::to_vec(&record).expect("a record serialises");
    tmqa_mesh::atomic_write_bytes(&record_path, &json)?;
    Ok(record)
}

/// Makes `to` a hard link to `from` (a copy where the file system has no hard links),
/// replacing whatever was there in one rename.
fn link_or_copy(from: &Path, to: &Path) -> Result<(), DistortError> {
    let dir = to.parent().expect("in a folder");
    let tmp = dir.join(format!(".tmqa-link-{}-{}", std::process::id(), to.file_name().expect("a file").to_string_lossy()));
    let _ = std::fs::remove_file(&tmp);
    if std::fs::hard_link(from, &tmp).is_err() {
        std::fs::copy(from, &tmp).map_err(|e| DistortError::io(to, e))?;
    }
    std::fs::rename(&tmp, to).map_err(|e| DistortError::io(to, e))
}

fn create_dir(dir: &Path) -> Result<(), DistortError> {
    std::fs::create_dir_all(dir).map_err(|e| DistortError::io(dir, e))
}

/// Writes the manifest of this shard's stimuli, in grid order.
fn write_manifest(root: &Path, shard: Shard, units: &[Unit], records: &[Option<MeshRecord>], sources: &[Source], layouts: &[ModelLayout], levels: &GridLevels) -> Result<PathBuf, DistortError> {
    let name = if shard == Shard::WHOLE { "manifest.csv".to_string() } else { format!("manifest_shard{}of{}.csv", shard.index, shard.count) };
    let path = root.join(name);
    let mut rows = Vec::new();
    for (unit, record) in units.iter().zip(records) {
        let record = record.expect("every unit of the shard is complete");
        let layout = &layouts[unit.model];
        let names = grid_texture_names(&sources[unit.model].mesh, &layout.name);
        for &ts in &levels.sizes {
            for &tq in &levels.qualities {
                let distortion = unit.distortion(Some(ts), Some(tq));
                let dir = layout.texture_dir(ts, tq);
                let texture_bytes = grid_texture_bytes(&dir, &names)?;
                let obj = dir.join(format!("{}.obj", distortion.mesh_name(&layout.name)));
                let relative = obj.strip_prefix(root).unwrap_or(&obj).to_string_lossy().into_owned();
                rows.push(StimulusRecord::new(&layout.name, distortion, record, texture_bytes, relative));
            }
        }
    }
    tmqa_mesh::atomic_write(&path, |w| write_csv(w, &rows))?;
    Ok(path)
}

/// The size of a distortion folder's textures, from the files themselves.
fn grid_texture_bytes(dir: &Path, names: &[Option<String>]) -> Result<usize, DistortError> {
    names.iter().flatten().map(|n| {
        let path = dir.join(n);
        std::fs::metadata(&path).map(|m| m.len() as usize).map_err(|e| DistortError::io(path, e))
    }).sum()
}

/// Writes rows as CSV with SPEC section 1's columns; left-out parameters are empty fields.
pub fn write_csv(w: &mut dyn std::io::Write, rows: &[StimulusRecord]) -> std::io::Result<()> {
    writeln!(w, "stimulus,model,lod,qp,qt,ts,tq,faces,vertices,mesh_bytes,texture_bytes,total_bytes,path")?;
    let opt = |v: Option<String>| v.unwrap_or_default();
    for r in rows {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.stimulus,
            r.model,
            opt(r.lod.map(|v| v.to_string())),
            opt(r.qp.map(|v| v.to_string())),
            opt(r.qt.map(|v| v.to_string())),
            opt(r.ts.map(|v| v.to_string())),
            opt(r.tq.map(|v| v.to_string())),
            r.faces,
            r.vertices,
            r.mesh_bytes,
            r.texture_bytes,
            r.total_bytes,
            r.path
        )?;
    }
    Ok(())
}
