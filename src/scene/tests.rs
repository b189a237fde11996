use super::*;

#[test]
fn the_cameras_view_is_an_optional_key_that_reads_back() {
    let s = Scene::from_toml_str("[sfs]\nview_azimuth_deg = 270.0\n").unwrap();
    assert_eq!(s.sfs.view_azimuth_deg, Some(270.0));
    assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
    assert_eq!(Scene::default().sfs.view_azimuth_deg, None);
    let e = Scene::from_toml_str("[sfs]\nview_azimuth = 270.0\n").unwrap_err().to_string();
    assert!(e.contains("view_azimuth_deg"), "{e}");
    assert!(Scene::from_toml_str("[sfs]\nview_azimuth_deg = nan\n").is_err());
}

#[test]
fn default_scene_is_complete_and_valid() {
    let s = Scene::default();
    assert_eq!(s.sph.dt, 0.001);
    assert_eq!(s.sfs.light, Light::Named(LightName::Estimate));
    assert_eq!(s.clean.k, 30);
    // The printed complete scene reads back to the same scene.
    assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
}

#[test]
fn user_keys_override_and_integers_widen() {
    let s = Scene::from_toml_str("[sph]\ndt = 1\n[video]\nfps = 0.5\n").unwrap();
    assert_eq!(s.sph.dt, 1.0);
    let s = Scene::from_toml_str("[sfs]\nlight = { slant_deg = 45.0, tilt_deg = 0.0 }\n").unwrap();
    let (ps, qs) = s.sfs.light.gradient().unwrap();
    assert!((ps - 1.0).abs() < 1e-12 && qs.abs() < 1e-12);
    let s = Scene::from_toml_str("[sfs]\nlight = \"estimate\"\n").unwrap();
    assert_eq!((s.sfs.light, s.sfs.light.gradient()), (Light::Named(LightName::Estimate), None));
    assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
    assert!(Scene::from_toml_str("[sfs]\nlight = \"guess\"\n").is_err());
}

#[test]
fn errors_name_the_key_value_and_range() {
    let e = Scene::from_toml_str("[sph]\ndt = -1.0\n").unwrap_err().to_string();
    assert_eq!(e, "sph.dt = -1: must be > 0");
    let e = Scene::from_toml_str("[sph]\nbogus = 3\n").unwrap_err().to_string();
    assert!(e.starts_with("unknown key `sph.bogus`"), "{e}");
    let e = Scene::from_toml_str("[sfs]\nmethod = \"magic\"\n").unwrap_err().to_string();
    assert!(e.starts_with("sfs.method: unknown variant `magic`"), "{e}");
    let e = Scene::from_toml_str("[clean]\nk = \"many\"\n").unwrap_err().to_string();
    assert!(e.starts_with("clean.k = \"many\": expected a integer"), "{e}");
    let e = Scene::from_toml_str(
        "[[solid]]\nname = \"b\"\nshape = \"box\"\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("solid[0].size"), "{e}");
    let e = Scene::from_toml_str("[[solid]]\nname = \"b\"\nshape = \"sphere\"\nradius = 2.0\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\ncolour = 1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field `colour`"), "{e}");
}

/// Time-step bounds that would ask more substeps a frame than a run can take are refused
/// naming the key (at 1e9 each of these ran for effectively ever: found by a probe of every
/// key at 0, −1, 1e9 and NaN), and the defaults' 40 substeps pass.
#[test]
fn settings_asking_endless_substeps_are_refused_by_name() {
    for (toml, key) in [
        ("[sph]\nspeed_of_sound = 1e9\n", "sph.speed_of_sound"),
        ("[sph]\nviscosity = 1e9\n", "sph.viscosity"),
        ("[sph]\ngravity = [1e9, 1e9, 1e9]\n", "sph.gravity"),
        ("[sph]\ndt = 1e-9\n", "sph.dt"),
    ] {
        let e = Scene::from_toml_str(toml).unwrap_err().to_string();
        assert!(e.starts_with(key) && e.contains("substeps a frame"), "{toml}: {e}");
    }
    for (toml, key) in [
        ("[sph]\nsupport_factor = 1e9\n", "sph.support_factor"),
        ("[volume]\nsmoothing_radius = 1e9\n", "volume.smoothing_radius"),
        ("[mesh]\ncell_size = 1e9\n", "mesh.cell_size"),
    ] {
        assert!(Scene::from_toml_str(toml).unwrap_err().to_string().starts_with(key), "{toml}");
    }
    assert!(Scene::from_toml_str("[sph]\nspeed_of_sound = 20000.0\n").is_ok(), "400 substeps a frame are fine");
}

/// Scenes a hostile run got past validation: a NaN eye, an eye on the target (every frame
/// sky), a NaN orientation (later a misleading "NaN in particle attribute x").
#[test]
fn validation_names_the_camera_and_orientation_keys() {
    let key = |toml: &str| Scene::from_toml_str(toml).unwrap_err().key().map(str::to_string);
    assert_eq!(key("[render]\neye = [nan, 0.0, 1.0]\n").as_deref(), Some("render.eye"));
    assert_eq!(key("[render]\neye = [1.0, 2.0, 3.0]\ntarget = [1.0, 2.0, 3.0]\n").as_deref(), Some("render.eye"));
    let solid = "[[solid]]\nname = \"b\"\nshape = \"sphere\"\nradius = 2.0\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\n";
    let e = Scene::from_toml_str(&format!("{solid}orientation_deg = [0.0, nan, 0.0]\n")).unwrap_err();
    assert_eq!(e.to_string(), "solid[0].orientation_deg = NaN: must be a finite number");
    assert_eq!(key("[sph]\ndt = 0.5\n").as_deref(), Some("sph.dt"));
}

/// A scripted solid's keyframes and a later entry read back, and what cannot be followed is
/// refused by the key: times that do not increase, a single key, keys on a dynamic solid, a NaN
/// position, a negative entry time; a later entry and a path with the region of interest are
/// taken.
#[test]
fn scripted_solids_keyframes_are_checked_by_key() {
    let solid = "[[solid]]\nname = \"boat\"\nshape = \"box\"\nsize = [9.0, 6.0, 6.0]\nrelative_density = 0.5\nposition = [0.0, 0.0, 0.0]\n";
    let path = "keyframes = [{ time = 0.0, position = [10.0, 10.0, 5.0] }, { time = 2.0, position = [90.0, 10.0, 5.0], orientation_deg = [0.0, 0.0, 30.0] }]\n";
    let s = Scene::from_toml_str(&format!("{solid}motion = \"scripted\"\n{path}")).unwrap();
    assert_eq!(s.solids[0].motion, SolidMotion::Scripted);
    assert_eq!(s.solids[0].keyframes[1].orientation_deg, [0.0, 0.0, 30.0]);
    assert_eq!(Scene::from_toml_str(&s.to_toml()).unwrap(), s);
    let key = |toml: String| Scene::from_toml_str(&toml).unwrap_err().key().map(str::to_string);
    let backwards =
        "keyframes = [{ time = 1.0, position = [0.0, 0.0, 0.0] }, { time = 1.0, position = [1.0, 0.0, 0.0] }]\n";
    assert_eq!(
        key(format!("{solid}motion = \"scripted\"\n{backwards}")).as_deref(),
        Some("solid[0].keyframes[1].time")
    );
    let single = "keyframes = [{ time = 0.0, position = [0.0, 0.0, 0.0] }]\n";
    assert_eq!(key(format!("{solid}motion = \"scripted\"\n{single}")).as_deref(), Some("solid[0].keyframes"));
    assert_eq!(key(format!("{solid}{path}")).as_deref(), Some("solid[0].keyframes"));
    let nan = "keyframes = [{ time = 0.0, position = [nan, 0.0, 0.0] }, { time = 1.0, position = [1.0, 0.0, 0.0] }]\n";
    assert_eq!(key(format!("{solid}motion = \"scripted\"\n{nan}")).as_deref(), Some("solid[0].keyframes[0].position"));
    let turned = "keyframes = [{ time = 0.0, position = [0.0, 0.0, 0.0], orientation_deg = [0.0, nan, 0.0] }, { time = 1.0, position = [1.0, 0.0, 0.0] }]\n";
    assert_eq!(
        key(format!("{solid}motion = \"scripted\"\n{turned}")).as_deref(),
        Some("solid[0].keyframes[0].orientation_deg")
    );
    assert_eq!(key(format!("{solid}enter_time = -1.0\n")).as_deref(), Some("solid[0].enter_time"));
    let region = "[sph]\nregion = \"solids\"\n[correct]\nmode = \"nudge\"\n";
    assert!(Scene::from_toml_str(&format!("{region}{solid}enter_time = 1.0\n")).is_ok());
    assert!(Scene::from_toml_str(&format!("{region}{solid}motion = \"scripted\"\n{path}")).is_ok());
    let later = Scene::from_toml_str(&format!("{solid}enter_time = 1.5\n")).unwrap();
    assert_eq!(Scene::from_toml_str(&later.to_toml()).unwrap().solids[0].enter_time, 1.5);
}

/// The example scenes of `scenes/` are valid scenes with the solids their comments describe.
#[test]
fn the_example_scenes_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    names.sort();
    assert_eq!(names.len(), 3, "{names:?}");
    for path in &names {
        let scene = Scene::from_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let want = if path.ends_with("crates-collide.toml") { 2 } else { 1 };
        assert_eq!(scene.solids.len(), want, "{}", path.display());
    }
    let boat = Scene::from_file(&dir.join("boat-path.toml")).unwrap();
    assert_eq!((boat.solids[0].motion, boat.solids[0].keyframes.len()), (SolidMotion::Scripted, 3));
    let rock = Scene::from_file(&dir.join("rock-thrown.toml")).unwrap();
    assert!(rock.solids[0].enter_time > 0.0);
}
