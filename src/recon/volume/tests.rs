use super::*;
use crate::sim::compression::Compression;

#[test]
fn the_blocks_hold_the_whole_images_mean_level() {
    // 8 × 6 pixels in 3 px blocks: the last 2 columns are in no block. Water only there.
    let (w, hh) = (8usize, 6usize);
    let h: Vec<f32> = (0..w * hh).map(|i| if i % w >= 6 { 1.0 } else { 0.0 }).collect();
    let zero = vec![0.0f32; w * hh];
    let planes = [&zero[..], &zero[..], &zero[..], &zero[..], &zero[..], &zero[..]];
    let tops = column_tops(&h, planes, w, hh, 3.0);
    assert_eq!(tops.len(), 4);
    // The image's mean is 2/8: every block (whose own pixels are dry) stands at it.
    assert!(tops.iter().all(|t| (t.z - 0.25).abs() < 1e-12), "{:?}", tops.iter().map(|t| t.z).collect::<Vec<_>>());
    let surface = surface_columns(&h, w, hh, 3.0);
    assert!(surface.iter().zip(&tops).all(|(s, t)| s.1 == t.z && s.0 == [t.x, t.y]));
    // Blocks that cover the image are not moved.
    let exact: Vec<f32> = (0..6 * hh).map(|i| (i % 6) as f32).collect();
    let tops = column_tops(&exact, [&zero[..36]; 6], 6, hh, 3.0);
    assert_eq!(tops.iter().map(|t| t.z).collect::<Vec<_>>(), vec![1.0, 4.0, 1.0, 4.0]);
}

#[test]
fn hydrostatic_columns_stand_on_the_bed_compressed_with_depth() {
    let eos = Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0);
    assert!((eos.response - 0.970).abs() < 0.01, "κ = {}", eos.response);
    let layers = Layering::Hydrostatic(eos);
    let table = LayerTable::new(layers, 1.5, 60.0);
    let (n, top) = table.column_layers(60.0);
    // 20.15 compressed gaps in 60 px: 20 of them, the top 0.44 px under the surface.
    assert_eq!(n, 21);
    assert!((top - 59.6).abs() < 0.05, "top {top}");
    let mut z = Vec::new();
    table.column_heights(60.0, n, top, &mut z);
    assert_eq!((z[0], z[n - 1]), (0.0, top));
    let gaps: Vec<f64> = z.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.windows(2).all(|g| g[0] < g[1]), "deeper gaps are closer: {gaps:?}");
    // The deepest gap: the Tait density at 60 px, (1 + γg·60/c²)^(1/γ) − 1 = 1.41 %, over κ.
    assert!((gaps[0] / 3.0 - (1.0 - 0.01412 / eos.response)).abs() < 1e-3, "{}", gaps[0]);
    // Shallow water: one particle.
    assert_eq!(table.column_layers(1.0), (1, 1.0));
}

#[test]
fn the_layer_table_gives_a_columns_own_loop_to_the_bit() {
    // The twin: each column walks its gaps from the top down (a powf per gap).
    let eos = Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0);
    let (spacing, deepest) = (3.0, 70.0);
    let walk = |depth: f64| -> (f64, Vec<f64>) {
        let (mut d, mut gaps, mut below_top) = (0.0, 0.0, vec![0.0]);
        while d < depth {
            let step = eos.layer_spacing(spacing, d + spacing / 2.0);
            gaps += ((depth - d) / step).min(1.0);
            d += step;
            below_top.push(d);
        }
        (gaps, below_top)
    };
    let table = LayerTable::new(Layering::Hydrostatic(eos), 1.5, deepest);
    let (_, bounds) = walk(deepest);
    // Depths across the range, on gap boundaries and a hair either side of them.
    let depths =
        (0..=7000).map(|k| f64::from(k) / 100.0).chain(bounds.iter().flat_map(|&b| [b.next_down(), b, b.next_up()]));
    for depth in depths.filter(|&d| (0.0..=deepest).contains(&d)) {
        let (gaps, below_top) = walk(depth);
        assert_eq!(table.gaps(depth).to_bits(), gaps.to_bits(), "{depth} px");
        let whole = gaps.round() as usize;
        if whole >= 1 {
            let (n, top) = table.column_layers(depth);
            assert_eq!((n, top.to_bits()), (whole + 1, bounds[whole].to_bits()), "{depth} px");
            let mut z = Vec::new();
            table.column_heights(depth, n, top, &mut z);
            let expect: Vec<f64> = (0..n).rev().map(|u| (top - below_top[u]).max(0.0)).collect();
            assert_eq!(z, expect, "{depth} px");
        }
    }
    // A count past the table is a clear error, not a silent layer.
    let shallow = LayerTable::new(Layering::Hydrostatic(eos), 1.5, 6.0);
    assert!(std::panic::catch_unwind(|| shallow.column_heights(6.0, 12, 30.0, &mut Vec::new())).is_err());
}

#[test]
fn hydrostatic_columns_hold_the_water_of_their_neighbourhood() {
    // A swell 2 px high over 32 × 24 columns 60 px deep: rounded alone, neighbouring
    // columns round alike; diffused, any 4 × 4 block holds the particles its water asks.
    let layers = Layering::Hydrostatic(Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0));
    let (nx, ny) = (32usize, 24usize);
    let tops: Vec<ColumnTop> = (0..nx * ny)
        .map(|c| {
            let (x, y) = (1.0 + 3.0 * (c % nx) as f64, 1.0 + 3.0 * (c / nx) as f64);
            ColumnTop { x, y, z: 60.0 + 2.0 * (x / 15.0).sin() * (y / 20.0).cos(), ..Default::default() }
        })
        .collect();
    let p = fill(&tops, nx, 0.0, 1.5, 0.0, layers);
    let mut count = vec![0.0f64; nx * ny];
    for q in &p.position {
        count[((q[1] - 1.0) / 3.0).round() as usize * nx + ((q[0] - 1.0) / 3.0).round() as usize] += 1.0;
    }
    let wanted: Vec<f64> = tops.iter().map(|t| layers.gaps(t.z, 1.5) + 1.0).collect();
    let table = LayerTable::new(layers, 1.5, 62.0);
    let rounded: Vec<f64> = tops.iter().map(|t| table.column_layers(t.z).0 as f64).collect();
    let block_error = |n: &[f64]| -> f64 {
        let mut worst = 0.0f64;
        for j in (0..ny).step_by(4) {
            for i in (0..nx).step_by(4) {
                let sum = |v: &[f64]| (0..16).map(|k| v[(j + k / 4) * nx + i + k % 4]).sum::<f64>();
                worst = worst.max((sum(n) - sum(&wanted)).abs());
            }
        }
        worst
    };
    let (diffused, alone) = (block_error(&count), block_error(&rounded));
    eprintln!("largest 4×4 block error: {diffused:.2} particles diffused, {alone:.2} rounded alone");
    assert!(diffused <= 2.5 && diffused < alone / 2.0, "a block is {diffused} particles off ({alone} rounded)");
    assert!(p.position.iter().all(|q| q[2] >= 0.0));
    let total: f64 = wanted.iter().sum();
    // What is lost is the error carried off the last row and column.
    assert!((p.len() as f64 / total - 1.0).abs() <= 1e-3, "{} particles for {total}", p.len());
}
