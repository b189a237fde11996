//! In-memory artifacts that flow between pipeline stages and are logged to MCAP channels.
//!
//! Coordinates: lengths are pixels of the input video. Fields
//! are stored in image order (row 0 is the top row). The 3D world frame is right-handed with
//! x = column, y = (height − 1 − row) and z up (the height field's value), so the paper's camera
//! at (176, −50, 50) looking at (176, 144, 0) sees the water from the near (bottom) edge of the
//! image.

/// An artifact whose parts do not fit together.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ArtifactError {
    #[error("rgb8 image {width}x{height} needs {expected} bytes, got {got}")]
    ImageSize { width: u32, height: u32, expected: usize, got: usize },
    #[error("particle attribute {attribute} has {len} values for {ids} ids")]
    AttributeLength { attribute: &'static str, len: usize, ids: usize },
}

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl RgbImage {
    /// An image from raw rgb8 bytes; the length must be `3 * width * height`.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, ArtifactError> {
        let expected = 3 * width as usize * height as usize;
        if data.len() != expected {
            return Err(ArtifactError::ImageSize { width, height, expected, got: data.len() });
        }
        Ok(Self { width, height, data })
    }

    /// A grey image with every channel equal to `grey[i]`.
    pub fn from_grey(width: u32, height: u32, grey: &[u8]) -> Self {
        let data = grey.iter().flat_map(|&g| [g, g, g]).collect();
        Self { width, height, data }
    }

    /// Luma in [0, 1] by the BT.601 weights (the Y of YUV, as the paper's "grey value").
    pub fn luma(&self) -> Vec<f32> {
        self.data.chunks_exact(3).map(|p| luma_of(p[0], p[1], p[2])).collect()
    }
}

/// BT.601 luma of one rgb8 pixel, in [0, 1].
pub fn luma_of(r: u8, g: u8, b: u8) -> f32 {
    (0.299 * f32::from(r) + 0.587 * f32::from(g) + 0.114 * f32::from(b)) / 255.0
}

/// A scalar field per pixel with several named f32 planes (height `h`, velocity `u`, `v`, `w`,
/// accelerations `ax`, `ay`, `az`, masks ...). Each plane has `width * height` values in
/// image order.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub width: u32,
    pub height: u32,
    pub names: Vec<String>,
    pub planes: Vec<Vec<f32>>,
}

impl Field {
    /// A field whose planes are all zero.
    pub fn zeros(width: u32, height: u32, names: &[&str]) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            names: names.iter().map(|s| s.to_string()).collect(),
            planes: vec![vec![0.0; n]; names.len()],
        }
    }

    /// The plane called `name`, if present.
    pub fn plane(&self, name: &str) -> Option<&[f32]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.planes[i])
    }

    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What a particle is (`kind` field of point clouds).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum ParticleKind {
    Fluid = 0,
    Solid = 1,
    Splash = 2,
    /// Water that follows the video's volume instead of the simulation (`sph.region = "solids"`
    /// beyond the simulated region).
    Video = 3,
}

impl ParticleKind {
    pub fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Fluid),
            1 => Some(Self::Solid),
            2 => Some(Self::Splash),
            3 => Some(Self::Video),
            _ => None,
        }
    }
}

/// A set of particles, attribute by attribute. Optional attributes are either absent or have
/// one value per particle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleSet {
    pub id: Vec<u32>,
    pub position: Vec<[f32; 3]>,
    pub velocity: Vec<[f32; 3]>,
    pub acceleration: Option<Vec<[f32; 3]>>,
    pub density: Option<Vec<f32>>,
    pub pressure: Option<Vec<f32>>,
    pub kind: Option<Vec<ParticleKind>>,
}

impl ParticleSet {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// The particles at `indices`, with every attribute this set has.
    pub fn select(&self, indices: &[usize]) -> ParticleSet {
        fn pick<T: Copy>(v: &[T], indices: &[usize]) -> Vec<T> {
            indices.iter().map(|&i| v[i]).collect()
        }
        ParticleSet {
            id: pick(&self.id, indices),
            position: pick(&self.position, indices),
            velocity: pick(&self.velocity, indices),
            acceleration: self.acceleration.as_deref().map(|v| pick(v, indices)),
            density: self.density.as_deref().map(|v| pick(v, indices)),
            pressure: self.pressure.as_deref().map(|v| pick(v, indices)),
            kind: self.kind.as_deref().map(|v| pick(v, indices)),
        }
    }

    /// Checks that every present attribute has one value per particle.
    pub fn check_lengths(&self) -> Result<(), ArtifactError> {
        let n = self.id.len();
        let lens = [
            ("position", Some(self.position.len())),
            ("velocity", Some(self.velocity.len())),
            ("acceleration", self.acceleration.as_ref().map(Vec::len)),
            ("density", self.density.as_ref().map(Vec::len)),
            ("pressure", self.pressure.as_ref().map(Vec::len)),
            ("kind", self.kind.as_ref().map(Vec::len)),
        ];
        for (name, len) in lens {
            if let Some(len) = len
                && len != n
            {
                return Err(ArtifactError::AttributeLength { attribute: name, len, ids: n });
            }
        }
        Ok(())
    }
}

/// A rigid transform from `child` to `parent` coordinates: x_parent = R·x_child + t.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidTransform {
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    /// Unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

/// A triangle mesh with one colour.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    pub name: String,
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// RGBA in [0, 1].
    pub color: [f32; 4],
}

impl TriMesh {
    /// Area-weighted vertex normals (unit length; zero for unused vertices).
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        let mut n = vec![[0.0f32; 3]; self.vertices.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| nalgebra::Vector3::from(self.vertices[i as usize]));
            let face = (b - a).cross(&(c - a));
            for &i in t {
                let v = &mut n[i as usize];
                for k in 0..3 {
                    v[k] += face[k];
                }
            }
        }
        for v in &mut n {
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if len > 0.0 {
                *v = v.map(|x| x / len);
            }
        }
        n
    }
}

/// Any artifact a channel can carry.
#[derive(Clone, Debug, PartialEq)]
pub enum Artifact {
    Image(RgbImage),
    Field(Field),
    Particles(ParticleSet),
    Transform(RigidTransform),
    Mesh(TriMesh),
    /// A small JSON record (run info, timings, reports, statistics).
    Json(serde_json::Value),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_that_do_not_fit_are_named() {
        let e = RgbImage::new(2, 2, vec![0; 11]).unwrap_err();
        assert_eq!(e, ArtifactError::ImageSize { width: 2, height: 2, expected: 12, got: 11 });
        let p =
            ParticleSet { id: vec![1, 2], position: vec![[0.0; 3]; 2], velocity: vec![[0.0; 3]], ..Default::default() };
        assert_eq!(p.check_lengths(), Err(ArtifactError::AttributeLength { attribute: "velocity", len: 1, ids: 2 }));
        assert_eq!(p.check_lengths().unwrap_err().to_string(), "particle attribute velocity has 1 values for 2 ids");
    }
}
