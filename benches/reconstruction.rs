//! `cargo bench`: the reconstruction stages at the paper's 352×288 on synthetic waves, with both
//! SFS methods, in the release profile (the same report as `vsph bench`).

use vsph::scene::SfsMethod;

fn main() -> anyhow::Result<()> {
    // As `vsph` does: the work runs on a worker of the pool (see src/main.rs).
    rayon::ThreadPoolBuilder::new().build()?.install(run)
}

fn run() -> anyhow::Result<()> {
    for method in [SfsMethod::TsaiShah, SfsMethod::Global] {
        let mut scene = vsph::pipeline::demo_scene();
        scene.sfs.method = method;
        println!("sfs.method = {method:?}");
        println!("{}", vsph::bench::reconstruction(&scene, 352, 288, 5)?);
    }
    Ok(())
}
