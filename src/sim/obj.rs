//! Closed triangle meshes from Wavefront OBJ files, for `shape = "mesh"` solids (paper §5.2:
//! a solid of any shape): the reader (`v` and `f` records) and the point-in-mesh test that
//! samples the solid.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

/// Why an OBJ file was refused: the file, and the line where there is one.
#[derive(Debug, thiserror::Error)]
pub enum ObjError {
    #[error("cannot read mesh {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}line {line}: {problem}", path.as_ref().map(|p| format!("mesh {}: ", p.display())).unwrap_or_default())]
    Line { path: Option<PathBuf>, line: usize, problem: String },
    #[error("{}no faces", path.as_ref().map(|p| format!("mesh {}: ", p.display())).unwrap_or_default())]
    NoFaces { path: Option<PathBuf> },
}

/// A closed triangle mesh read from a Wavefront OBJ file (`v` and `f` records; polygons as
/// fans; `a/b/c` and negative indices accepted).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjMesh {
    pub vertices: Vec<Vector3<f64>>,
    pub triangles: Vec<[usize; 3]>,
}

impl ObjMesh {
    pub fn read(path: &Path) -> Result<Self, ObjError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ObjError::Read { path: path.to_path_buf(), source })?;
        Self::parse(&text).map_err(|e| match e {
            ObjError::Line { line, problem, .. } => ObjError::Line { path: Some(path.to_path_buf()), line, problem },
            ObjError::NoFaces { .. } => ObjError::NoFaces { path: Some(path.to_path_buf()) },
            other => other,
        })
    }

    pub fn parse(text: &str) -> Result<Self, ObjError> {
        let at = |line: usize, problem: String| ObjError::Line { path: None, line: line + 1, problem };
        let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
        for (n, line) in text.lines().enumerate() {
            let mut it = line.split_whitespace();
            match it.next() {
                Some("v") => {
                    let c: Vec<f64> =
                        it.take(3).map(str::parse).collect::<Result<_, _>>().map_err(|_| at(n, "bad vertex".into()))?;
                    if c.len() != 3 || c.iter().any(|v| !v.is_finite()) {
                        return Err(at(n, "a vertex needs three finite coordinates".into()));
                    }
                    vertices.push(Vector3::new(c[0], c[1], c[2]));
                }
                Some("f") => {
                    let idx: Vec<usize> = it
                        .map(|t| {
                            let i: i64 = t
                                .split('/')
                                .next()
                                .unwrap_or("")
                                .parse()
                                .map_err(|_| at(n, format!("bad face index `{t}`")))?;
                            let k = if i < 0 { vertices.len() as i64 + i } else { i - 1 };
                            if k < 0 || k as usize >= vertices.len() {
                                return Err(at(n, format!("face index {i} has no vertex")));
                            }
                            Ok(k as usize)
                        })
                        .collect::<Result<_, ObjError>>()?;
                    if idx.len() < 3 {
                        return Err(at(n, "a face needs three vertices".into()));
                    }
                    for k in 1..idx.len() - 1 {
                        triangles.push([idx[0], idx[k], idx[k + 1]]);
                    }
                }
                _ => {}
            }
        }
        if triangles.is_empty() {
            return Err(ObjError::NoFaces { path: None });
        }
        Ok(Self { vertices, triangles })
    }

    pub fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        let lo = self.vertices.iter().fold(Vector3::repeat(f64::INFINITY), |a, v| a.inf(v));
        let hi = self.vertices.iter().fold(Vector3::repeat(f64::NEG_INFINITY), |a, v| a.sup(v));
        (lo, hi)
    }

    /// Whether `p` is inside: an odd number of crossings of a ray from `p` (Möller–Trumbore; the
    /// ray leans off the axes so that it misses edges and vertices of axis-aligned meshes).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let dir = Vector3::new(1.0, 0.000_123_7, 0.000_271_3).normalize();
        let mut crossings = 0;
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i]);
            let (e1, e2) = (b - a, c - a);
            let h = dir.cross(&e2);
            let det = e1.dot(&h);
            if det.abs() < 1e-12 {
                continue;
            }
            let s = p - a;
            let u = s.dot(&h) / det;
            let q = s.cross(&e1);
            let v = dir.dot(&q) / det;
            if u < 0.0 || v < 0.0 || u + v > 1.0 {
                continue;
            }
            if e2.dot(&q) / det > 0.0 {
                crossings += 1;
            }
        }
        crossings % 2 == 1
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) const CUBE: &str = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
        f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";

    #[test]
    fn obj_cube_volume_and_inside() {
        let m = ObjMesh::parse(CUBE).unwrap();
        assert!(m.contains(&Vector3::new(0.3, -0.2, 0.9)));
        assert!(!m.contains(&Vector3::new(1.2, 0.0, 0.0)));
        assert!(!m.contains(&Vector3::new(0.0, 0.0, -1.5)));
        assert!(ObjMesh::parse("v 0 0 0\nf 1 2 3\n").is_err());
    }
}
