//! The region of interest (`sph.region = "solids"`, src/sim/region.rs): only the water near
//! the solids is simulated. Against the full simulation of the same clip, the box keeps its
//! path and the water around it follows the video's level as closely; the water beyond the
//! region is the video's volume (its columns smoothed to their neighbours' tops); the steps of the surface across the region's edge
//! are no larger than the water's own; with no solids nothing is simulated.

use crate::common::{self, scratch};

use std::collections::BTreeMap;

use vsph::artifact::{Artifact, ParticleKind, ParticleSet};
use vsph::log::codec::ChannelKind;
use vsph::log::reader::LogReader;
use vsph::pipeline::{self, Input, Output};
use vsph::scene::{Scene, SphRegion};

fn record(name: &str, scene: &Scene, w: u32, h: u32, frames: u32) -> LogReader {
    let dir = scratch(name);
    let mut spec = common::eq1_waves();
    (spec.width, spec.height, spec.frames) = (w, h, frames);
    let out = Output { path: dir.join("run.mcap"), ..Default::default() };
    pipeline::record(&Input::Synth(spec), scene, Some(vsph::log::topics::StageId::Correct), &out).unwrap();
    LogReader::open(&out.path).unwrap()
}

fn particles(log: &LogReader, topic: &str) -> BTreeMap<u32, ParticleSet> {
    let messages = log.read(topic, &ChannelKind::Particles).unwrap();
    messages
        .into_iter()
        .map(|(k, a)| match a {
            Artifact::Particles(p) => (k, p),
            _ => panic!("{topic}: particles expected"),
        })
        .collect()
}

/// The eq. 1 waves' scene with a 15×15×9 px box of half the water's density on a 160×112 cut (the
/// default margin, 6h = 36 px, then leaves a third of the columns to the video).
fn box_scene(region: SphRegion) -> Scene {
    let mut scene = common::eq1_scene();
    let solid = &mut scene.solids[0];
    solid.size = Some([15.0, 15.0, 9.0]);
    solid.position = [80.0, 56.0, 0.0];
    scene.sph.region = region;
    scene
}

#[test]
fn slow_the_box_keeps_its_path_and_its_water_with_only_the_region_simulated() {
    let frames = 12;
    let full = record("region_full", &box_scene(SphRegion::All), 160, 112, frames);
    let roi = record("region_solids", &box_scene(SphRegion::Solids), 160, 112, frames);
    let (solid, state) = ("/sph/solid/box/stats", "/sph/state/stats");
    let axes = ["x_px", "y_px", "z_px"].map(|k| (common::stat(&full, solid, k), common::stat(&roi, solid, k)));
    let (level_full, level) =
        (common::stat(&full, solid, "water_level_px"), common::stat(&roi, solid, "water_level_px"));
    let video = common::stat(&roi, solid, "video_level_px");
    let (simulated, total) = (common::stat(&roi, state, "region_simulated"), common::stat(&full, state, "particles"));
    let (mut worst, mut worst_level, mut off_video, mut off_video_full) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    eprintln!("frame  |Δx| |Δy| |Δz| px  level full/region/video px  simulated/all");
    for k in 1..frames {
        let d = axes.each_ref().map(|(a, b)| (a[&k] - b[&k]).abs());
        let dl = (level_full[&k] - level[&k]).abs();
        eprintln!(
            "{k:>5} {:>5.2} {:>5.2} {:>5.2} {:>9.2}/{:>6.2}/{:>6.2} {:>8.0}/{:.0}",
            d[0], d[1], d[2], level_full[&k], level[&k], video[&k], simulated[&k], total[&k]
        );
        worst = worst.max(d.iter().copied().fold(0.0, f64::max));
        worst_level = worst_level.max(dl);
        off_video += (level[&k] - video[&k]).abs() / f64::from(frames - 1);
        off_video_full += (level_full[&k] - video[&k]).abs() / f64::from(frames - 1);
    }
    eprintln!(
        "worst deviation of the box {worst:.3} px, of the level around it {worst_level:.3} px; \
         mean |level − video's level|: region {off_video:.3} px, full {off_video_full:.3} px"
    );
    // A tenth of the box's side; the level around it follows the video's as closely as the full
    // simulation's does (a region that keeps its water, with no exchange at its edge, stayed
    // 2 px over the video's as a trough passed).
    assert!(worst <= 1.5, "the box left the full simulation's path by {worst} px");
    assert!(off_video <= off_video_full + 0.1, "the region's water is {off_video} px off the video's level");
    let share = simulated[&(frames - 1)] / total[&(frames - 1)];
    assert!(share < 0.6, "the region simulates {share} of the water");
}

#[test]
fn beyond_the_region_the_water_is_the_videos_volume_and_meets_it_without_a_step() {
    let frames = 6;
    let log = record("region_video", &box_scene(SphRegion::Solids), 160, 112, frames);
    let (states, volumes) = (particles(&log, "/sph/state"), particles(&log, "/recon/volume"));
    let spacing = 2.0 * common::eq1_scene().volume.radius as f32;
    for k in 0..frames {
        let (s, v) = (&states[&k], &volumes[&k]);
        let kind = s.kind.as_ref().unwrap();
        let video: Vec<[f32; 3]> =
            (0..s.len()).filter(|&i| kind[i] == ParticleKind::Video).map(|i| s.position[i]).collect();
        let fluid = (0..s.len()).filter(|&i| kind[i] == ParticleKind::Fluid).count();
        assert!(!video.is_empty() && fluid > 0, "frame {k}: {} video and {fluid} simulated particles", video.len());
        // Every video particle stands on a column of the frame's volume (its place to the bit
        // horizontally), within a spacing of one of its particles (the column stretched to its
        // neighbours' mean top).
        let mut volume: BTreeMap<[u32; 2], Vec<f32>> = BTreeMap::new();
        for x in &v.position {
            volume.entry([x[0].to_bits(), x[1].to_bits()]).or_default().push(x[2]);
        }
        for x in &video {
            let column = volume.get(&[x[0].to_bits(), x[1].to_bits()]).expect("on a column of the volume");
            assert!(column.iter().any(|z| (z - x[2]).abs() <= spacing), "frame {k}: {x:?} off its column {column:?}");
        }
        // The surface over each column (highest water particle): the steps between neighbouring
        // columns where simulated water meets the video's are no larger than the video's own.
        let top = |set: &ParticleSet, water: &dyn Fn(usize) -> bool| {
            let mut t: BTreeMap<(i32, i32), (f32, bool)> = BTreeMap::new();
            for i in (0..set.len()).filter(|&i| water(i)) {
                let x = set.position[i];
                let c = ((x[0] / spacing).floor() as i32, (x[1] / spacing).floor() as i32);
                let sim = set.kind.as_ref().is_some_and(|kd| kd[i] == ParticleKind::Fluid);
                let e = t.entry(c).or_insert((f32::MIN, sim));
                if x[2] > e.0 {
                    *e = (x[2], sim);
                }
            }
            t
        };
        let logged = top(s, &|i| kind[i] != ParticleKind::Solid);
        // Steps between neighbouring columns: across the edge (simulated beside video), within
        // the simulated water, within the video's. A seam is an edge whose steps stand out.
        let (mut edge, mut within_sim, mut within_video) = (Vec::new(), Vec::new(), Vec::new());
        for (&(i, j), &(z, sim)) in &logged {
            for n in [(i + 1, j), (i, j + 1)] {
                let Some(&(zn, simn)) = logged.get(&n) else { continue };
                let step = (z - zn).abs();
                match (sim, simn) {
                    (true, true) => within_sim.push(step),
                    (false, false) => within_video.push(step),
                    _ => edge.push(step),
                }
            }
        }
        let p95 = |v: &mut Vec<f32>| {
            v.sort_by(f32::total_cmp);
            v[(v.len() * 95 / 100).min(v.len() - 1)]
        };
        let (e, si, vi) = (p95(&mut edge), p95(&mut within_sim), p95(&mut within_video));
        eprintln!(
            "frame {k}: 95th percentile of the steps between columns: across the edge {e:.3} px ({} pairs), \
             within the simulation {si:.3}, within the video {vi:.3}",
            edge.len()
        );
        assert!(e <= si.max(vi) + 0.25 * spacing, "frame {k}: the edge's steps ({e} px) stand out of the water's own");
    }
}

#[test]
fn with_no_solids_the_region_is_empty_and_the_state_is_the_video() {
    let mut scene = box_scene(SphRegion::Solids);
    scene.solids.clear();
    let log = record("region_empty", &scene, 48, 32, 3);
    let (states, volumes) = (particles(&log, "/sph/state"), particles(&log, "/recon/volume"));
    for (k, s) in &states {
        assert!(s.kind.as_ref().unwrap().iter().all(|kd| *kd == ParticleKind::Video), "frame {k}");
        let sorted = |x: &[[f32; 3]]| {
            let mut b: Vec<[u32; 3]> = x.iter().map(|p| p.map(f32::to_bits)).collect();
            b.sort_unstable();
            b
        };
        let horizontal = |x: &[[f32; 3]]| {
            let mut b: Vec<[u32; 2]> = sorted(x).iter().map(|p| [p[0], p[1]]).collect();
            b.sort_unstable();
            b
        };
        assert_eq!(horizontal(&s.position), horizontal(&volumes[k].position), "frame {k}");
    }
    assert_eq!(common::stat(&log, "/sph/state/stats", "region_simulated")[&2], 0.0);
}

/// Feeds `frames` frames of one still volume (30 × 30 columns, 8 layers, its top at z = 1.5)
/// to the sph stage of `scene`; the value `name` of the stats on `topic` by frame.
fn still_run(scene: &Scene, frames: u32) -> impl Fn(&str, &str) -> BTreeMap<u32, f64> + use<> {
    let volume = common::volume_at_rest(common::block([30, 30, 8], 3.0, [1.5, 1.5, -19.5]));
    let inputs: Vec<_> = (0..frames).map(|k| ("/recon/volume", k, &volume)).collect();
    let out = common::run_stage(&mut vsph::stages::sph::SphStage::new(scene), &inputs).expect("the run");
    move |topic: &str, name: &str| {
        out.iter()
            .filter(|(t, _, _)| t == topic)
            .filter_map(|(_, f, a)| vsph::log::records::FrameStats::from_artifact(a)?.get(name).map(|v| (*f, v)))
            .collect()
    }
}

fn still_scene(solid: &str) -> Scene {
    let mut scene =
        Scene::from_toml_str(&format!("[sph]\nregion = \"solids\"\n[correct]\nenabled = false\n{solid}")).unwrap();
    scene.video.fps = 25.0;
    scene
}

/// The region follows solids that enter later and solids on a path: a rock that enters at
/// 0.2 s above still water has no water simulated until it is there, then falls into simulated
/// water that carries it; a block that enters inside the water rises as with all the water
/// simulated; a box on a path across the tank keeps simulated water around it all the way, the
/// region taking in the columns ahead of it.
#[test]
fn the_region_follows_a_solid_that_enters_and_one_on_a_path() {
    let rock = "[[solid]]\nname = \"rock\"\nshape = \"sphere\"\nradius = 4.5\nrelative_density = 1.5\nposition = [45.0, 45.0, 12.0]\nenter_time = 0.2\n";
    let scene = still_scene(rock);
    let stats = still_run(&scene, 14);
    let simulated = stats("/sph/state/stats", "region_simulated");
    eprintln!("simulated by frame: {simulated:?}");
    assert!((0..=5).all(|k| simulated[&k] == 0.0), "nothing is simulated before the rock is there");
    assert!((6..14).all(|k| simulated[&k] > 500.0), "the water around the rock is simulated from frame 6");
    let (z, carried) = (stats("/sph/solid/rock/stats", "z_px"), stats("/sph/solid/rock/stats", "fluid_fz_over_weight"));
    eprintln!("rock z {z:?}\ncarried {carried:?}");
    assert!(z[&13] < 5.0, "the rock has fallen into the water: z {}", z[&13]);
    assert!((9..14).any(|k| carried[&k] > 0.5), "the water carries the rock: {carried:?}");
    // A block that enters inside the water: the columns the region takes in leave it the water
    // it holds, and it rises as it does with all the water simulated (measured 2026-12-21:
    // within 0.1 px over frames 6–9, from z = −9 to −7.04 against −7.06).
    let block = "[[solid]]\nname = \"block\"\nshape = \"box\"\nsize = [9.0, 9.0, 9.0]\nrelative_density = 0.5\nposition = [45.0, 45.0, -9.0]\nenter_time = 0.2\n";
    let scene = still_scene(block);
    let z = still_run(&scene, 10)("/sph/solid/block/stats", "z_px");
    let mut all = still_scene(block);
    all.sph.region = SphRegion::All;
    let z_all = still_run(&all, 10)("/sph/solid/block/stats", "z_px");
    assert!(z[&9] > z[&5] + 1.0, "the block rises: {z:?}");
    assert!((6..10).all(|k| (z[&k] - z_all[&k]).abs() < 0.3), "the block's path {z:?}, all simulated {z_all:?}");
    let boat = "[[solid]]\nname = \"boat\"\nshape = \"box\"\nsize = [12.0, 9.0, 6.0]\nrelative_density = 0.5\nposition = [20.0, 45.0, 0.0]\nmotion = \"scripted\"\nkeyframes = [{ time = 0.0, position = [20.0, 45.0, 0.0] }, { time = 0.5, position = [70.0, 45.0, 0.0] }]\n";
    let scene = still_scene(boat);
    let stats = still_run(&scene, 14);
    let (added, nearby, x) = (
        stats("/sph/state/stats", "region_added"),
        stats("/sph/solid/boat/stats", "water_nearby"),
        stats("/sph/solid/boat/stats", "x_px"),
    );
    eprintln!("added {added:?}\nnearby {nearby:?}\nx {x:?}");
    assert!((x[&13] - 70.0).abs() < 1e-6, "the boat ends where its path has it: {}", x[&13]);
    assert!(
        (2..12).filter(|k| added[k] > 0.0).count() >= 5,
        "the region takes in columns ahead of the boat: {added:?}"
    );
    assert!((0..14).all(|k| nearby[&k] > 100.0), "simulated water around the boat all the way: {nearby:?}");
}
