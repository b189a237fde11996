//! Helpers shared by the integration tests: running the `vsph` binary and temporary folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh, empty folder under the target directory, named after the test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `vsph` with `args` in `dir`.
pub fn vsph(dir: &Path, args: &[&str]) -> Output {
    vsph_env(dir, args, &[])
}

/// Runs `vsph` with `args` and extra environment variables.
pub fn vsph_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vsph"));
    cmd.args(args).current_dir(dir);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("vsph runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Whether `program args…` runs and exits 0.
pub fn runs(program: &str, args: &[&str]) -> bool {
    Command::new(program).args(args).output().is_ok_and(|o| o.status.success())
}

/// The command that runs the Blender script `script` (then its arguments) with a Blender built
/// with USD: the `bpy` module under `python3`, or a `blender` binary; `None` without one.
pub fn blender_with_usd(script: &Path) -> Option<Command> {
    let usd_build = "import bpy, sys; sys.exit(0 if bpy.app.build_options.usd else 1)";
    if runs("python3", &["-c", usd_build]) {
        let mut c = Command::new("python3");
        c.arg(script);
        Some(c)
    } else if runs("blender", &["-b", "--factory-startup", "--python-exit-code", "1", "--python-expr", usd_build]) {
        let mut c = Command::new("blender");
        c.args(["-b", "--factory-startup", "--python-exit-code", "1", "--python"]).arg(script).arg("--");
        Some(c)
    } else {
        None
    }
}

/// Asserts a failed run with a one-line error containing `needle` and no panic.
pub fn assert_clean_error(o: &Output, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, got success; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected a one-line error, got: {err}");
    assert!(lines[0].starts_with("vsph: error: "), "{err}");
    assert!(lines[0].contains(needle), "error `{}` does not mention `{needle}`", lines[0]);
}

/// A lattice block of `n` particles per axis, `s` apart, from `origin`.
pub fn block(n: [usize; 3], s: f32, origin: [f32; 3]) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                out.push([origin[0] + i as f32 * s, origin[1] + j as f32 * s, origin[2] + k as f32 * s]);
            }
        }
    }
    out
}

/// Water of rest density `rest_density`, speed of sound `speed_of_sound`, Tait γ = 7 and
/// kinematic viscosity `viscosity`.
pub fn water(rest_density: f32, speed_of_sound: f32, viscosity: f32) -> vsph::sim::fluid::Water {
    vsph::sim::fluid::Water { rest_density, speed_of_sound, gamma: 7.0, viscosity }
}

/// Still water over `n` × `n` columns 3 px apart (the default spacing), its top layer `depth` px
/// above the bed, laid in hydrostatic equilibrium under the default scene's water with a kernel
/// support of `support` spacings, in a tank as wide as the water; and its column lattice.
pub fn still_tank(n: usize, depth: f64, support: f32) -> (vsph::sim::fluid::Fluid, vsph::sim::columns::ColumnLattice) {
    let water = vsph::stages::sph::water(&vsph::scene::Scene::default().sph);
    still_channel([n, n], depth, support, water)
}

/// Still water of `water` over `columns[0]` × `columns[1]` columns 3 px apart, its top layer
/// `depth` px above the bed, laid in hydrostatic equilibrium under the default scene's gravity
/// with a kernel support of `support` spacings, in a tank as large as the water; and its column
/// lattice.
pub fn still_channel(
    columns: [usize; 2],
    depth: f64,
    support: f32,
    water: vsph::sim::fluid::Water,
) -> (vsph::sim::fluid::Fluid, vsph::sim::columns::ColumnLattice) {
    use vsph::recon::volume::{ColumnTop, Layering, fill};
    use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
    const S: f64 = 3.0;
    let [nx, ny] = columns;
    let g = vsph::scene::Scene::default().gravity_px();
    let eos = vsph::sim::compression::Compression::new(
        g,
        f64::from(water.speed_of_sound),
        f64::from(water.gamma),
        S,
        f64::from(support),
    );
    let tops: Vec<ColumnTop> = (0..nx * ny)
        .map(|c| ColumnTop {
            x: S / 2.0 + S * (c % nx) as f64,
            y: S / 2.0 + S * (c / nx) as f64,
            z: depth,
            ..Default::default()
        })
        .collect();
    let p = fill(&tops, nx, 0.0, S / 2.0, 0.0, Layering::Hydrostatic(eos));
    let (sx, sy) = ((nx as f64 * S) as f32, (ny as f64 * S) as f32);
    let domain = ([0.0, 0.0, -S as f32 / 2.0], [sx, sy, 400.0]);
    let params = FluidParams::new(S as f32, support, water, [0.0, 0.0, -g as f32], domain, (2e5, 200.0));
    let lattice = vsph::sim::columns::ColumnLattice::of(&p.position, S as f32).expect("water");
    (Fluid::new(params, FluidState::new(p.position, p.velocity)), lattice)
}

/// The volume stage's particles at `position`, at rest (ids in order).
pub fn volume_at_rest(position: Vec<[f32; 3]>) -> vsph::artifact::Artifact {
    let n = position.len();
    vsph::artifact::Artifact::Particles(vsph::artifact::ParticleSet {
        id: (0..n as u32).collect(),
        position,
        velocity: vec![[0.0; 3]; n],
        acceleration: Some(vec![[0.0; 3]; n]),
        ..Default::default()
    })
}

/// Feeds `inputs` (topic, frame, artifact) to `stage` in order and ends its input, as the runner
/// does; every message it wrote, or the first error.
pub fn run_stage(
    stage: &mut dyn vsph::stages::Stage,
    inputs: &[(&str, u32, &vsph::artifact::Artifact)],
) -> Result<Vec<(String, u32, vsph::artifact::Artifact)>, vsph::stages::StageError> {
    let mut out = vsph::stages::Outbox::default();
    for (topic, frame, artifact) in inputs {
        stage.on_message(topic, *frame, artifact, &mut out)?;
    }
    stage.finish(&mut out)?;
    Ok(out.messages)
}

/// The root mean square of `values`.
pub fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = values.into_iter().fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// The root mean square of `a − b` after each has its mean removed.
pub fn centred_rms_difference(a: &[f32], b: &[f32]) -> f64 {
    let mean = |x: &[f32]| x.iter().map(|&v| f64::from(v)).sum::<f64>() / x.len() as f64;
    let (ma, mb) = (mean(a), mean(b));
    rms(a.iter().zip(b).map(|(&x, &y)| f64::from(x) - ma - f64::from(y) + mb))
}

/// The default scene's `[sfs]` under the paper's light (the default's is estimated by `record`).
pub fn lit_default_sfs() -> vsph::scene::Sfs {
    let mut s = vsph::scene::Scene::default().sfs;
    s.light = vsph::scene::Light::Gradient { ps: 0.01, qs: 0.01 };
    s
}

/// The eq. 1 waves (`vsph synth --preset waves`): the travelling waves shaded by the paper's
/// Lambertian grey under a known light, on which the coupling's figures are measured.
pub fn eq1_waves() -> vsph::synth::SynthSpec {
    vsph::synth::SynthSpec::preset(vsph::synth::Preset::Waves)
}

/// The scene of the coupling's tests on [`eq1_waves`]: the defaults with the waves' light and
/// the global SFS, and a 30×30×18 px box of half the water's density floating in the middle.
pub fn eq1_scene() -> vsph::scene::Scene {
    let spec = eq1_waves();
    let mut scene = vsph::scene::Scene::default();
    scene.sfs.light = vsph::synth::scene_light(&spec);
    scene.sfs.method = vsph::scene::SfsMethod::Global;
    scene.solids.push(vsph::pipeline::floating_box((spec.width, spec.height), [30.0, 30.0, 18.0]));
    scene
}

/// The statistic `name` of each frame of the `/…/stats` channel `topic` (NaN where a record
/// lacks it).
pub fn stat(log: &vsph::log::reader::LogReader, topic: &str, name: &str) -> std::collections::BTreeMap<u32, f64> {
    let kind = vsph::log::topics::kind_of(topic).unwrap();
    log.read(topic, &kind)
        .unwrap()
        .into_iter()
        .map(|(k, a)| {
            let stats =
                vsph::log::records::FrameStats::from_artifact(&a).unwrap_or_else(|| panic!("{topic}: stats expected"));
            (k, stats.get(name).unwrap_or(f64::NAN))
        })
        .collect()
}
