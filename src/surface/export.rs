//! Mesh export (`vsph export RUN.mcap --meshes DIR`): every `/mesh/fluid` and
//! `/mesh/solid/<name>` message of a recording as one file per frame and object,
//! `<object>_<frame:06>.ply` (binary little-endian PLY with float vertex normals and an RGB
//! colour per vertex) or `.obj` (with vertex normals and a `<object>.mtl` holding its colour),
//! as Blender and Houdini read them.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::artifact::{Artifact, TriMesh};
use crate::log::codec::ChannelKind;
use crate::log::error::LogError;
use crate::log::reader::LogReader;
use crate::log::topics::{MESH_FLUID, MESH_SOLID_PREFIX, solid_name};

type Result<T, E = LogError> = std::result::Result<T, E>;

/// Export file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Ply,
    Obj,
}

/// Writes every mesh of the recording `log` into `dir`; returns the files written.
pub fn export_meshes(log: &Path, dir: &Path, format: MeshFormat) -> Result<Vec<PathBuf>> {
    let reader = LogReader::open(log)?;
    let topics: Vec<String> = reader
        .channels()
        .into_iter()
        .map(|c| c.topic)
        .filter(|t| t == MESH_FLUID || solid_name(t, MESH_SOLID_PREFIX).is_some())
        .collect();
    if topics.is_empty() {
        return Err(LogError::Missing { path: log.to_path_buf(), what: "meshes".into(), stage: "mesh" });
    }
    let objects: Vec<String> =
        topics.iter().map(|t| solid_name(t, MESH_SOLID_PREFIX).unwrap_or("fluid").to_string()).collect();
    crate::outputs::own_folder(dir, crate::outputs::kind::MESHES, |name| {
        objects.iter().any(|o| {
            name == format!("{o}.mtl")
                || [".ply", ".obj"].iter().any(|ext| crate::outputs::numbered(name, &format!("{o}_"), ext))
        })
    })?;
    let mut written = Vec::new();
    for topic in &topics {
        let object = solid_name(topic, MESH_SOLID_PREFIX).unwrap_or("fluid");
        let mut colour = None;
        for (frame, artifact) in reader.stream_decoded(topic, &ChannelKind::Mesh)? {
            if crate::stop::requested() {
                return Err(LogError::Interrupted { path: dir.to_path_buf(), written: written.len() });
            }
            let Artifact::Mesh(m) = artifact? else { unreachable!("the mesh codec yields meshes") };
            colour.get_or_insert(m.color);
            let stem = dir.join(format!("{object}_{frame:06}"));
            let path = match format {
                MeshFormat::Ply => write_ply(&stem.with_extension("ply"), &m)?,
                MeshFormat::Obj => write_obj(&stem.with_extension("obj"), object, &m)?,
            };
            written.push(path);
        }
        if let (MeshFormat::Obj, Some(colour)) = (format, colour) {
            written.push(write_mtl(dir, object, colour)?);
        }
    }
    Ok(written)
}

/// Writes `path` through `body`; a failure names the file.
fn write_file(path: &Path, body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<PathBuf> {
    let written = std::fs::File::create(path).and_then(|f| {
        let mut w = std::io::BufWriter::new(f);
        body(&mut w)?;
        w.flush()
    });
    written.map_err(|source| LogError::Export { path: path.to_path_buf(), source })?;
    Ok(path.to_path_buf())
}

fn rgb(m: &TriMesh) -> [u8; 3] {
    [0, 1, 2].map(|k| (m.color[k].clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Binary little-endian PLY: x y z nx ny nz (float), red green blue (uchar); faces as
/// uchar-counted int lists.
pub fn write_ply(path: &Path, m: &TriMesh) -> Result<PathBuf> {
    write_file(path, |w| ply(w, m))
}

fn ply(w: &mut dyn Write, m: &TriMesh) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment vsph mesh {}\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.name,
        m.vertices.len(),
        m.triangles.len()
    )?;
    let colour = rgb(m);
    for (v, n) in m.vertices.iter().zip(m.vertex_normals()) {
        for x in v.iter().chain(&n) {
            w.write_all(&x.to_le_bytes())?;
        }
        w.write_all(&colour)?;
    }
    for t in &m.triangles {
        w.write_all(&[3])?;
        for &i in t {
            w.write_all(&(i as i32).to_le_bytes())?;
        }
    }
    Ok(())
}

/// Wavefront OBJ with vertex normals, using material `object` from `<object>.mtl`.
pub fn write_obj(path: &Path, object: &str, m: &TriMesh) -> Result<PathBuf> {
    write_file(path, |w| obj(w, object, m))
}

fn obj(w: &mut dyn Write, object: &str, m: &TriMesh) -> std::io::Result<()> {
    writeln!(w, "# vsph mesh {}\nmtllib {object}.mtl\no {object}\nusemtl {object}", m.name)?;
    for v in &m.vertices {
        writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
    }
    for n in m.vertex_normals() {
        writeln!(w, "vn {} {} {}", n[0], n[1], n[2])?;
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
    }
    Ok(())
}

/// `<object>.mtl` with the object's colour.
fn write_mtl(dir: &Path, object: &str, colour: [f32; 4]) -> Result<PathBuf> {
    write_file(&dir.join(format!("{object}.mtl")), |w| {
        writeln!(
            w,
            "newmtl {object}\nKd {} {} {}\nKa 0 0 0\nKs 0.2 0.2 0.2\nNs 32\nd {}\nillum 2",
            colour[0], colour[1], colour[2], colour[3]
        )
    })
}
