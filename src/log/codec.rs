//! Codecs between artifacts and MCAP message payloads: Foxglove well-known protobuf schemas for
//! bulk data (RawImage, Grid, PointCloud, FrameTransform, SceneUpdate) and JSON with a JSON
//! Schema for small records. Every f32 survives a round trip bit for bit; NaN is refused at
//! encode time with the name of the field that holds it. (Transforms are f64 in proto3, which
//! leaves out zeros, so a −0.0 there reads back as +0.0: an equal value.)

use foxglove::Encode as _;
use foxglove::messages::{
    self as fm, CompressedImage, FrameTransform, Grid, PackedElementField, PointCloud, RawImage, SceneUpdate,
    packed_element_field::NumericType,
};
use prost::Message as _;
use thiserror::Error;

use crate::artifact::{Artifact, Field, ParticleKind, ParticleSet, RgbImage, RigidTransform, TriMesh};

/// A JSON Schema embedded in MCAP schema records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JsonSchema {
    pub name: &'static str,
    pub data: &'static [u8],
}

/// What a channel carries, which fixes its schema and message encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelKind {
    Image,
    Field,
    Particles,
    Transform,
    Mesh,
    Json(JsonSchema),
}

/// A schema record: name, encoding and data.
pub struct SchemaRecord {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

impl ChannelKind {
    pub fn schema(&self) -> SchemaRecord {
        let fox = match self {
            Self::Image => RawImage::get_schema(),
            Self::Field => Grid::get_schema(),
            Self::Particles => PointCloud::get_schema(),
            Self::Transform => FrameTransform::get_schema(),
            Self::Mesh => SceneUpdate::get_schema(),
            Self::Json(s) => {
                return SchemaRecord { name: s.name.to_string(), encoding: "jsonschema".into(), data: s.data.to_vec() };
            }
        }
        .expect("foxglove well-known types have schemas");
        SchemaRecord { name: fox.name, encoding: fox.encoding, data: fox.data.into_owned() }
    }

    pub fn message_encoding(&self) -> &'static str {
        match self {
            Self::Json(_) => "json",
            _ => "protobuf",
        }
    }

    pub fn schema_name(&self) -> String {
        self.schema().name
    }

    /// Whether a channel with this schema name and message encoding can be decoded as `self`.
    /// Image channels also accept `foxglove.CompressedImage` (PNG/JPEG) for reading.
    pub fn accepts(&self, schema_name: &str, message_encoding: &str) -> bool {
        if message_encoding != self.message_encoding() {
            return false;
        }
        schema_name == self.schema_name() || (*self == Self::Image && schema_name == "foxglove.CompressedImage")
    }
}

#[derive(Debug, Error)]
pub enum CodecError {
    #[error("NaN in {what}")]
    NaN { what: String },
    #[error("cannot encode {0}")]
    Invalid(String),
    #[error("cannot encode {0}")]
    Artifact(#[from] crate::artifact::ArtifactError),
    #[error("malformed {schema} message: {detail}")]
    Malformed { schema: &'static str, detail: String },
    #[error("artifact kind {artifact} does not fit a {channel} channel")]
    WrongKind { artifact: &'static str, channel: &'static str },
}

fn malformed(schema: &'static str, detail: impl Into<String>) -> CodecError {
    CodecError::Malformed { schema, detail: detail.into() }
}

fn timestamp(log_time_ns: u64) -> Option<fm::Timestamp> {
    let sec = (log_time_ns / 1_000_000_000) as u32;
    Some(fm::Timestamp::new(sec, (log_time_ns % 1_000_000_000) as u32))
}

fn artifact_name(a: &Artifact) -> &'static str {
    match a {
        Artifact::Image(_) => "image",
        Artifact::Field(_) => "field",
        Artifact::Particles(_) => "particles",
        Artifact::Transform(_) => "transform",
        Artifact::Mesh(_) => "mesh",
        Artifact::Json(_) => "json",
    }
}

fn kind_name(k: &ChannelKind) -> &'static str {
    match k {
        ChannelKind::Image => "image",
        ChannelKind::Field => "field",
        ChannelKind::Particles => "particles",
        ChannelKind::Transform => "transform",
        ChannelKind::Mesh => "mesh",
        ChannelKind::Json(_) => "json",
    }
}

/// Encodes `artifact` for a channel of `kind`; `log_time_ns` becomes the message's timestamp.
pub fn encode(kind: &ChannelKind, artifact: &Artifact, log_time_ns: u64) -> Result<Vec<u8>, CodecError> {
    let ts = timestamp(log_time_ns);
    let bytes = match (kind, artifact) {
        (ChannelKind::Image, Artifact::Image(img)) => encode_image(img, ts)?.encode_to_vec(),
        (ChannelKind::Field, Artifact::Field(f)) => encode_field(f, ts)?.encode_to_vec(),
        (ChannelKind::Particles, Artifact::Particles(p)) => encode_particles(p, ts)?.encode_to_vec(),
        (ChannelKind::Transform, Artifact::Transform(t)) => encode_transform(t, ts)?.encode_to_vec(),
        (ChannelKind::Mesh, Artifact::Mesh(m)) => encode_mesh(m, ts)?.encode_to_vec(),
        (ChannelKind::Json(_), Artifact::Json(v)) => {
            serde_json::to_vec(v).map_err(|e| CodecError::Invalid(format!("JSON record: {e}")))?
        }
        (k, a) => {
            return Err(CodecError::WrongKind { artifact: artifact_name(a), channel: kind_name(k) });
        }
    };
    Ok(bytes)
}

/// Decodes a payload of a channel of `kind` whose schema is `schema_name`.
pub fn decode(kind: &ChannelKind, schema_name: &str, data: &[u8]) -> Result<Artifact, CodecError> {
    Ok(match kind {
        ChannelKind::Image if schema_name == "foxglove.CompressedImage" => {
            Artifact::Image(decode_compressed_image(data)?)
        }
        ChannelKind::Image => Artifact::Image(decode_image(data)?),
        ChannelKind::Field => Artifact::Field(decode_field(data)?),
        ChannelKind::Particles => Artifact::Particles(decode_particles(data)?),
        ChannelKind::Transform => Artifact::Transform(decode_transform(data)?),
        ChannelKind::Mesh => Artifact::Mesh(decode_mesh(data)?),
        ChannelKind::Json(s) => {
            Artifact::Json(serde_json::from_slice(data).map_err(|e| malformed(s.name, e.to_string()))?)
        }
    })
}

// ------------------------------------------------------------------------------------ images

fn encode_image(img: &RgbImage, timestamp: Option<fm::Timestamp>) -> Result<RawImage, CodecError> {
    if img.data.len() != 3 * img.width as usize * img.height as usize {
        return Err(CodecError::Invalid(format!("image {}x{} with {} bytes", img.width, img.height, img.data.len())));
    }
    Ok(RawImage {
        timestamp,
        frame_id: "camera".into(),
        width: img.width,
        height: img.height,
        encoding: "rgb8".into(),
        step: 3 * img.width,
        data: img.data.clone().into(),
    })
}

fn decode_image(data: &[u8]) -> Result<RgbImage, CodecError> {
    const S: &str = "foxglove.RawImage";
    let m = RawImage::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let (w, h) = (m.width as usize, m.height as usize);
    let bpp = match m.encoding.as_str() {
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" => 4,
        "mono8" => 1,
        other => return Err(malformed(S, format!("unsupported encoding `{other}`"))),
    };
    let step = m.step as usize;
    if step < w * bpp || m.data.len() < step * h.saturating_sub(1) + w * bpp {
        return Err(malformed(S, format!("{w}x{h} {} with step {step} and {} bytes", m.encoding, m.data.len())));
    }
    let mut out = Vec::with_capacity(3 * w * h);
    for row in 0..h {
        let line = &m.data[row * step..row * step + w * bpp];
        for px in line.chunks_exact(bpp) {
            match m.encoding.as_str() {
                "rgb8" | "rgba8" => out.extend_from_slice(&px[..3]),
                "bgr8" | "bgra8" => out.extend_from_slice(&[px[2], px[1], px[0]]),
                _ => out.extend_from_slice(&[px[0]; 3]),
            }
        }
    }
    Ok(RgbImage { width: m.width, height: m.height, data: out })
}

fn decode_compressed_image(data: &[u8]) -> Result<RgbImage, CodecError> {
    const S: &str = "foxglove.CompressedImage";
    let m = CompressedImage::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let img =
        image::load_from_memory(&m.data).map_err(|e| malformed(S, format!("{} payload: {e}", m.format)))?.to_rgb8();
    Ok(RgbImage { width: img.width(), height: img.height(), data: img.into_raw() })
}

// ------------------------------------------------------------------------------------ fields

/// Grid pose that maps cell (column c, row r) to world (c, height − 1 − r, 0): rows run down the
/// image, world y runs up it (a half turn about x).
fn field_pose(height: u32) -> Option<fm::Pose> {
    Some(fm::Pose {
        position: Some(fm::Vector3 { x: 0.0, y: f64::from(height) - 1.0, z: 0.0 }),
        orientation: Some(fm::Quaternion { x: 1.0, y: 0.0, z: 0.0, w: 0.0 }),
    })
}

fn check_finite(values: &[f32], what: impl Fn(usize) -> String) -> Result<(), CodecError> {
    match values.iter().position(|v| v.is_nan()) {
        Some(i) => Err(CodecError::NaN { what: what(i) }),
        None => Ok(()),
    }
}

fn f32_field(name: &str, offset: u32) -> PackedElementField {
    PackedElementField { name: name.into(), offset, r#type: NumericType::Float32 as i32 }
}

fn encode_field(f: &Field, timestamp: Option<fm::Timestamp>) -> Result<Grid, CodecError> {
    let n = f.len();
    if f.planes.is_empty() || f.names.len() != f.planes.len() || f.width == 0 {
        return Err(CodecError::Invalid(format!(
            "field {}x{} with {} names and {} planes",
            f.width,
            f.height,
            f.names.len(),
            f.planes.len()
        )));
    }
    for (name, plane) in f.names.iter().zip(&f.planes) {
        if plane.len() != n {
            return Err(CodecError::Invalid(format!("plane `{name}` has {} values for {n} cells", plane.len())));
        }
        check_finite(plane, |i| {
            format!("field `{name}` at row {}, column {}", i / f.width as usize, i % f.width as usize)
        })?;
    }
    let k = f.planes.len();
    let mut data = Vec::with_capacity(4 * k * n);
    for i in 0..n {
        for plane in &f.planes {
            data.extend_from_slice(&plane[i].to_le_bytes());
        }
    }
    let cell_stride = 4 * k as u32;
    Ok(Grid {
        timestamp,
        frame_id: crate::log::topics::WORLD_FRAME_ID.into(),
        pose: field_pose(f.height),
        column_count: f.width,
        cell_size: Some(fm::Vector2 { x: 1.0, y: 1.0 }),
        row_stride: cell_stride * f.width,
        cell_stride,
        fields: f.names.iter().enumerate().map(|(i, name)| f32_field(name, 4 * i as u32)).collect(),
        data: data.into(),
    })
}

fn decode_field(data: &[u8]) -> Result<Field, CodecError> {
    const S: &str = "foxglove.Grid";
    let g = Grid::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let (w, cs, rs) = (g.column_count as usize, g.cell_stride as usize, g.row_stride as usize);
    if w == 0 || cs == 0 || rs < w * cs || g.data.len() % rs != 0 {
        return Err(malformed(S, format!("{w} columns, cell stride {cs}, row stride {rs}, {} bytes", g.data.len())));
    }
    let h = g.data.len() / rs;
    let mut planes = Vec::with_capacity(g.fields.len());
    for fd in &g.fields {
        let off = fd.offset as usize;
        if fd.r#type != NumericType::Float32 as i32 || off + 4 > cs {
            return Err(malformed(S, format!("field `{}` is not a float32 inside the cell", fd.name)));
        }
        let mut plane = Vec::with_capacity(w * h);
        for r in 0..h {
            for c in 0..w {
                let at = r * rs + c * cs + off;
                plane.push(f32::from_le_bytes(g.data[at..at + 4].try_into().expect("4 bytes")));
            }
        }
        planes.push(plane);
    }
    Ok(Field { width: w as u32, height: h as u32, names: g.fields.iter().map(|f| f.name.clone()).collect(), planes })
}

// -------------------------------------------------------------------------------- particles

/// The f32 attributes of a particle set in wire order: (name, values per particle).
fn particle_f32_columns(p: &ParticleSet) -> Vec<(&'static str, Vec<f32>)> {
    let mut cols = Vec::new();
    let mut vec3 = |names: [&'static str; 3], v: &[[f32; 3]]| {
        for (k, name) in names.into_iter().enumerate() {
            cols.push((name, v.iter().map(|a| a[k]).collect::<Vec<f32>>()));
        }
    };
    vec3(["x", "y", "z"], &p.position);
    vec3(["vx", "vy", "vz"], &p.velocity);
    if let Some(a) = &p.acceleration {
        vec3(["ax", "ay", "az"], a);
    }
    if let Some(d) = &p.density {
        cols.push(("density", d.clone()));
    }
    if let Some(pr) = &p.pressure {
        cols.push(("pressure", pr.clone()));
    }
    cols
}

fn encode_particles(p: &ParticleSet, timestamp: Option<fm::Timestamp>) -> Result<PointCloud, CodecError> {
    p.check_lengths()?;
    let cols = particle_f32_columns(p);
    for (name, values) in &cols {
        check_finite(values, |i| format!("particle attribute `{name}` of particle id {}", p.id[i]))?;
    }
    let mut fields = vec![PackedElementField { name: "id".into(), offset: 0, r#type: NumericType::Uint32 as i32 }];
    let mut offset = 4u32;
    for (name, _) in &cols {
        fields.push(f32_field(name, offset));
        offset += 4;
    }
    if p.kind.is_some() {
        fields.push(PackedElementField { name: "kind".into(), offset, r#type: NumericType::Uint8 as i32 });
        offset += 1;
    }
    let stride = offset as usize;
    let mut data = Vec::with_capacity(stride * p.len());
    for i in 0..p.len() {
        data.extend_from_slice(&p.id[i].to_le_bytes());
        for (_, values) in &cols {
            data.extend_from_slice(&values[i].to_le_bytes());
        }
        if let Some(kind) = &p.kind {
            data.push(kind[i] as u8);
        }
    }
    Ok(PointCloud {
        timestamp,
        frame_id: crate::log::topics::WORLD_FRAME_ID.into(),
        pose: None,
        point_stride: offset,
        fields,
        data: data.into(),
    })
}

fn decode_particles(data: &[u8]) -> Result<ParticleSet, CodecError> {
    const S: &str = "foxglove.PointCloud";
    let m = PointCloud::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let stride = m.point_stride as usize;
    if stride == 0 || m.data.len() % stride != 0 {
        return Err(malformed(S, format!("point stride {stride} with {} bytes", m.data.len())));
    }
    let n = m.data.len() / stride;
    let find = |name: &str, ty: NumericType, size: usize| -> Result<Option<usize>, CodecError> {
        match m.fields.iter().find(|f| f.name == name) {
            None => Ok(None),
            Some(f) if f.r#type == ty as i32 && f.offset as usize + size <= stride => Ok(Some(f.offset as usize)),
            Some(_) => Err(malformed(S, format!("field `{name}` has the wrong type or offset"))),
        }
    };
    let f32_col = |name: &str| -> Result<Option<Vec<f32>>, CodecError> {
        Ok(find(name, NumericType::Float32, 4)?.map(|off| {
            (0..n)
                .map(|i| {
                    let at = i * stride + off;
                    f32::from_le_bytes(m.data[at..at + 4].try_into().expect("4 bytes"))
                })
                .collect()
        }))
    };
    let required = |name: &str| -> Result<Vec<f32>, CodecError> {
        f32_col(name)?.ok_or_else(|| malformed(S, format!("missing field `{name}`")))
    };
    let vec3 =
        |x: Vec<f32>, y: Vec<f32>, z: Vec<f32>| -> Vec<[f32; 3]> { (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect() };
    let id_off = find("id", NumericType::Uint32, 4)?.ok_or_else(|| malformed(S, "missing field `id`"))?;
    let id = (0..n)
        .map(|i| {
            let at = i * stride + id_off;
            u32::from_le_bytes(m.data[at..at + 4].try_into().expect("4 bytes"))
        })
        .collect();
    let position = vec3(required("x")?, required("y")?, required("z")?);
    let velocity = vec3(required("vx")?, required("vy")?, required("vz")?);
    let acceleration = match (f32_col("ax")?, f32_col("ay")?, f32_col("az")?) {
        (Some(x), Some(y), Some(z)) => Some(vec3(x, y, z)),
        (None, None, None) => None,
        _ => return Err(malformed(S, "acceleration needs all of ax, ay, az")),
    };
    let kind = match find("kind", NumericType::Uint8, 1)? {
        None => None,
        Some(off) => Some(
            (0..n)
                .map(|i| {
                    let v = m.data[i * stride + off];
                    ParticleKind::from_u8(v).ok_or_else(|| malformed(S, format!("unknown particle kind {v}")))
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    Ok(ParticleSet {
        id,
        position,
        velocity,
        acceleration,
        density: f32_col("density")?,
        pressure: f32_col("pressure")?,
        kind,
    })
}

// ------------------------------------------------------------------------------- transforms

fn encode_transform(t: &RigidTransform, timestamp: Option<fm::Timestamp>) -> Result<FrameTransform, CodecError> {
    let [x, y, z] = t.translation;
    let [qx, qy, qz, qw] = t.rotation;
    if [x, y, z, qx, qy, qz, qw].iter().any(|v| v.is_nan()) {
        return Err(CodecError::NaN { what: format!("transform {} -> {}", t.child, t.parent) });
    }
    Ok(FrameTransform {
        timestamp,
        parent_frame_id: t.parent.clone(),
        child_frame_id: t.child.clone(),
        translation: Some(fm::Vector3 { x, y, z }),
        rotation: Some(fm::Quaternion { x: qx, y: qy, z: qz, w: qw }),
    })
}

fn decode_transform(data: &[u8]) -> Result<RigidTransform, CodecError> {
    const S: &str = "foxglove.FrameTransform";
    let m = FrameTransform::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let t = m.translation.ok_or_else(|| malformed(S, "missing translation"))?;
    let q = m.rotation.ok_or_else(|| malformed(S, "missing rotation"))?;
    Ok(RigidTransform {
        parent: m.parent_frame_id,
        child: m.child_frame_id,
        translation: [t.x, t.y, t.z],
        rotation: [q.x, q.y, q.z, q.w],
    })
}

// ----------------------------------------------------------------------------------- meshes

/// Metadata key of the mesh codec listing vertex coordinates that are −0.0.
const NEGATIVE_ZEROS: &str = "vsph.negative_zeros";

fn encode_mesh(mesh: &TriMesh, timestamp: Option<fm::Timestamp>) -> Result<SceneUpdate, CodecError> {
    let nv = mesh.vertices.len() as u32;
    if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&i| i >= nv)) {
        return Err(CodecError::Invalid(format!("mesh `{}` triangle {t:?} indexes past {nv} vertices", mesh.name)));
    }
    for (i, v) in mesh.vertices.iter().enumerate() {
        check_finite(v, |_| format!("vertex {i} of mesh `{}`", mesh.name))?;
    }
    let [r, g, b, a] = mesh.color.map(f64::from);
    let triangles = fm::TriangleListPrimitive {
        pose: None,
        points: mesh.vertices.iter().map(|v| fm::Point3 { x: v[0].into(), y: v[1].into(), z: v[2].into() }).collect(),
        color: Some(fm::Color { r, g, b, a }),
        colors: Vec::new(),
        indices: mesh.triangles.iter().flatten().copied().collect(),
    };
    // proto3 leaves out doubles equal to 0, so −0.0 would read back as +0.0: the entity's
    // metadata lists where the vertices hold −0.0 to keep the round trip bit-exact.
    let negative_zeros: Vec<String> = mesh
        .vertices
        .iter()
        .flatten()
        .enumerate()
        .filter(|(_, v)| v.to_bits() == (-0.0f32).to_bits())
        .map(|(i, _)| i.to_string())
        .collect();
    let metadata = if negative_zeros.is_empty() {
        Vec::new()
    } else {
        vec![fm::KeyValuePair { key: NEGATIVE_ZEROS.into(), value: negative_zeros.join(",") }]
    };
    Ok(SceneUpdate {
        deletions: Vec::new(),
        entities: vec![fm::SceneEntity {
            timestamp,
            frame_id: crate::log::topics::WORLD_FRAME_ID.into(),
            id: mesh.name.clone(),
            metadata,
            triangles: vec![triangles],
            ..Default::default()
        }],
    })
}

fn decode_mesh(data: &[u8]) -> Result<TriMesh, CodecError> {
    const S: &str = "foxglove.SceneUpdate";
    let m = SceneUpdate::decode(data).map_err(|e| malformed(S, e.to_string()))?;
    let [entity] = m.entities.as_slice() else {
        return Err(malformed(S, format!("{} entities, expected 1", m.entities.len())));
    };
    let [tri] = entity.triangles.as_slice() else {
        return Err(malformed(S, format!("{} triangle lists, expected 1", entity.triangles.len())));
    };
    if tri.indices.len() % 3 != 0 || tri.indices.iter().any(|&i| i as usize >= tri.points.len()) {
        return Err(malformed(S, "triangle indices out of range or not a multiple of 3"));
    }
    let c = tri.color.unwrap_or_default();
    let mut vertices: Vec<[f32; 3]> = tri.points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
    for kv in entity.metadata.iter().filter(|kv| kv.key == NEGATIVE_ZEROS) {
        for i in kv.value.split(',') {
            let i: usize = i.parse().map_err(|_| malformed(S, format!("bad {NEGATIVE_ZEROS} entry `{i}`")))?;
            let v = vertices
                .get_mut(i / 3)
                .ok_or_else(|| malformed(S, format!("{NEGATIVE_ZEROS} index {i} out of range")))?;
            v[i % 3] = -0.0;
        }
    }
    Ok(TriMesh {
        name: entity.id.clone(),
        vertices,
        triangles: tri.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        color: [c.r as f32, c.g as f32, c.b as f32, c.a as f32],
    })
}
