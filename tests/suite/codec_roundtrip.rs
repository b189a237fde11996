//! Codec round trips are bit-exact on random artifacts including the f32 extremes; NaN is
//! refused at encode time with an error naming the field.

use vsph::artifact::{Artifact, Field, ParticleKind, ParticleSet, RgbImage, RigidTransform, TriMesh};
use vsph::log::codec::{ChannelKind, decode, encode};
use vsph::log::topics::{FRAME_STATS_SCHEMA, kind_of};
use vsph::synth::Rng;

const EXTREMES: [f32; 8] = [0.0, -0.0, f32::MIN_POSITIVE / 4.0, -1e-45, f32::MAX, -f32::MAX, 1.0, -3.5];

fn value(rng: &mut Rng, i: usize) -> f32 {
    if i.is_multiple_of(3) {
        EXTREMES[(rng.next_u64() % EXTREMES.len() as u64) as usize]
    } else {
        f32::from_bits(rng.next_u64() as u32 & 0x7f7f_ffff | ((rng.next_u64() as u32) & 0x8000_0000))
    }
}

fn values(rng: &mut Rng, n: usize) -> Vec<f32> {
    (0..n).map(|i| value(rng, i)).collect()
}

fn vec3s(rng: &mut Rng, n: usize) -> Vec<[f32; 3]> {
    (0..n).map(|i| [value(rng, i), value(rng, i + 1), value(rng, i + 2)]).collect()
}

fn bits(a: &Artifact) -> Vec<u32> {
    // Compare floats by bit pattern so that −0 ≠ 0 and subnormals count.
    match a {
        Artifact::Field(f) => f.planes.iter().flatten().map(|v| v.to_bits()).collect(),
        Artifact::Particles(p) => {
            let mut out: Vec<u32> = p.position.iter().chain(&p.velocity).flatten().map(|v| v.to_bits()).collect();
            out.extend(p.acceleration.iter().flatten().flatten().map(|v| v.to_bits()));
            out.extend(p.density.iter().flatten().chain(p.pressure.iter().flatten()).map(|v| v.to_bits()));
            out
        }
        Artifact::Mesh(m) => m.vertices.iter().flatten().chain(&m.color).map(|v| v.to_bits()).collect(),
        _ => Vec::new(),
    }
}

fn round_trip(kind: ChannelKind, a: &Artifact) {
    let bytes = encode(&kind, a, 1_234_567_890).unwrap();
    let back = decode(&kind, &kind.schema_name(), &bytes).unwrap();
    assert_eq!(bits(&back), bits(a));
    if !matches!(a, Artifact::Field(_) | Artifact::Particles(_) | Artifact::Mesh(_)) {
        assert_eq!(&back, a);
    }
    // Re-encoding what was decoded gives the same bytes.
    assert_eq!(encode(&kind, &back, 1_234_567_890).unwrap(), bytes);
}

#[test]
fn all_artifact_kinds_round_trip_bit_exactly() {
    let mut rng = Rng::new(42);
    for trial in 0..20 {
        let (w, h) = (1 + (rng.next_u64() % 17) as u32, 1 + (rng.next_u64() % 9) as u32);
        let n = (w * h) as usize;
        let img = RgbImage::new(w, h, (0..3 * n).map(|_| rng.next_u64() as u8).collect()).unwrap();
        round_trip(ChannelKind::Image, &Artifact::Image(img));

        let field = Field {
            width: w,
            height: h,
            names: vec!["h".into(), "u".into(), "mask".into()],
            planes: (0..3).map(|_| values(&mut rng, n)).collect(),
        };
        round_trip(ChannelKind::Field, &Artifact::Field(field));

        let m = (rng.next_u64() % 50) as usize + trial % 2;
        let full = trial % 2 == 0;
        let particles = ParticleSet {
            id: (0..m as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect(),
            position: vec3s(&mut rng, m),
            velocity: vec3s(&mut rng, m),
            acceleration: full.then(|| vec3s(&mut rng, m)),
            density: full.then(|| values(&mut rng, m)),
            pressure: full.then(|| values(&mut rng, m)),
            kind: full.then(|| {
                (0..m).map(|i| [ParticleKind::Fluid, ParticleKind::Solid, ParticleKind::Splash][i % 3]).collect()
            }),
        };
        round_trip(ChannelKind::Particles, &Artifact::Particles(particles));

        let t = RigidTransform {
            parent: "world".into(),
            child: format!("solid{trial}"),
            translation: [rng.normal(), -0.0, f64::MAX],
            rotation: [0.0, 0.0, (0.3f64).sin(), (0.3f64).cos()],
        };
        round_trip(ChannelKind::Transform, &Artifact::Transform(t));

        let nv = 3 + m;
        let mesh = TriMesh {
            name: "fluid".into(),
            vertices: vec3s(&mut rng, nv),
            triangles: (0..m as u32).map(|i| [i, i + 1, i + 2]).collect(),
            color: [0.1, 0.4, 0.9, 0.75],
        };
        round_trip(ChannelKind::Mesh, &Artifact::Mesh(mesh));

        let json = serde_json::json!({ "frame": trial, "stats": { "rms": rng.normal(), "count": m } });
        round_trip(ChannelKind::Json(FRAME_STATS_SCHEMA), &Artifact::Json(json));
    }
}

#[test]
fn nan_is_refused_naming_the_field() {
    let mut f = Field::zeros(4, 3, &["h", "u"]);
    f.planes[1][6] = f32::NAN;
    let kind = kind_of("/recon/velocity").unwrap();
    let e = encode(&kind, &Artifact::Field(f), 0).unwrap_err().to_string();
    assert_eq!(e, "NaN in field `u` at row 1, column 2");

    let mut p = ParticleSet {
        id: vec![7, 9],
        position: vec![[0.0; 3]; 2],
        velocity: vec![[0.0; 3]; 2],
        density: Some(vec![1000.0, f32::NAN]),
        ..Default::default()
    };
    let e = encode(&ChannelKind::Particles, &Artifact::Particles(p.clone()), 0).unwrap_err().to_string();
    assert_eq!(e, "NaN in particle attribute `density` of particle id 9");
    p.density = None;
    p.position[0][2] = f32::NAN;
    let e = encode(&ChannelKind::Particles, &Artifact::Particles(p), 0).unwrap_err().to_string();
    assert_eq!(e, "NaN in particle attribute `z` of particle id 7");
}

#[test]
fn wrong_kinds_and_malformed_payloads_are_errors() {
    let img = Artifact::Image(RgbImage::from_grey(1, 1, &[3]));
    assert!(encode(&ChannelKind::Field, &img, 0).is_err());
    let bytes = encode(&ChannelKind::Image, &img, 0).unwrap();
    assert!(decode(&ChannelKind::Particles, "foxglove.PointCloud", &bytes).is_err());
    assert!(decode(&ChannelKind::Field, "foxglove.Grid", &[0xff, 0xff, 0xff]).is_err());
}
