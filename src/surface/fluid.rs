//! The fluid surface (paper §5.4): marching cubes over the SPH colour field of the particles,
//! by `splashsurf_lib` (Löschner et al.): each particle of radius R carries the volume of a
//! lattice cell, the field is the kernel-weighted sum of those volumes (cubic spline of
//! compact support 2·`mesh.smoothing_length`·R), and the surface is its `mesh.iso` level set,
//! triangulated on a grid of cell edge `mesh.cell_size` (in px). With `mesh.particles =
//! "band"` only the particles near the top of each column (and the splashes and side walls)
//! are meshed: most of the water is a height field under the video's surface, and its
//! interior only costs time.
//!
//! The result is put in a canonical order — vertices sorted by their coordinates, triangles
//! by their sorted vertex indices — so that the logged mesh depends only on the particles and
//! not on how the reconstruction's subdomains were scheduled on threads.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::artifact::TriMesh;
use crate::sim::grid::Columns;

/// Marching-cubes settings (from the scene's `[mesh]` and the particle radius:
/// `stages::mesh::surface_params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceParams {
    pub particle_radius: f32,
    /// Kernel radius for the colour field, in particle radii.
    pub smoothing_length: f32,
    pub cell_size: f32,
    pub iso: f32,
    /// Mesh only the surface band ([`surface_band`]) instead of every particle.
    pub band: bool,
}

impl SurfaceParams {
    /// The kernel's compact support [px].
    pub fn support(&self) -> f32 {
        2.0 * self.smoothing_length * self.particle_radius
    }

    /// Depth of the band [`surface_band`] keeps: the support and two cells.
    pub fn band_depth(&self) -> f32 {
        self.support() + 2.0 * self.cell_size
    }
}

/// The particles the visible surface needs: in every column of 2R (see [`Columns`]) those
/// within `depth` of the column's highest fluid particle, all splash particles, and the whole
/// columns within `border` columns of the edge (the water's side walls). With `depth` at least
/// the kernel support plus a cell, the colour field near the top — and so the top surface —
/// is the full set's; underneath, the mesh closes over the band instead of the bed, which no
/// camera above the water sees.
pub fn surface_band(positions: &[[f32; 3]], splash: &[bool], spacing: f32, depth: f32, border: usize) -> Vec<usize> {
    let columns = Columns::new(positions, spacing);
    let mut top = vec![f32::MIN; columns.len()];
    for (x, &s) in positions.iter().zip(splash) {
        if !s {
            let t = &mut top[columns.index(*x)];
            *t = t.max(x[2]);
        }
    }
    (0..positions.len())
        .filter(|&i| {
            let c = columns.index(positions[i]);
            splash[i] || columns.near_border(c, border) || positions[i][2] >= top[c] - depth
        })
        .collect()
}

/// Water blue of the fluid mesh.
pub const WATER: [f32; 4] = [0.1, 0.32, 0.6, 1.0];

/// Why a surface could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SurfaceError {
    #[error("a particle position is not finite: {0:?}")]
    NotFinite([f32; 3]),
    /// splashsurf's own error, as text.
    #[error("surface reconstruction failed: {0}")]
    Reconstruction(String),
}

/// The water's surface: of the surface band of `positions` (`splash` marks the splash
/// particles) when `p.band`, else of all of them.
pub fn water_mesh(positions: &[[f32; 3]], splash: &[bool], p: &SurfaceParams) -> Result<TriMesh, SurfaceError> {
    if !p.band {
        return fluid_mesh(positions, p);
    }
    let spacing = 2.0 * p.particle_radius;
    let border = (p.support() / spacing).ceil() as usize + 1;
    let keep = surface_band(positions, splash, spacing, p.band_depth(), border);
    fluid_mesh(&keep.into_iter().map(|i| positions[i]).collect::<Vec<_>>(), p)
}

/// The closed surface around `positions` (empty for no particles).
pub fn fluid_mesh(positions: &[[f32; 3]], p: &SurfaceParams) -> Result<TriMesh, SurfaceError> {
    let mut mesh = TriMesh { name: "fluid".into(), vertices: Vec::new(), triangles: Vec::new(), color: WATER };
    if positions.is_empty() {
        return Ok(mesh);
    }
    if let Some(x) = positions.iter().find(|x| x.iter().any(|v| !v.is_finite())) {
        return Err(SurfaceError::NotFinite(*x));
    }
    let points: Vec<Vector3<f32>> = positions.iter().map(|&x| Vector3::from(x)).collect();
    let mut params =
        splashsurf_lib::Parameters::new(p.particle_radius, 2.0 * p.smoothing_length * p.particle_radius, p.cell_size);
    params.iso_surface_threshold = p.iso;
    // splashsurf's threads sum the colour field in an order that depends on the thread count,
    // which moved vertices by an ulp between runs (a 48×40 clip: three runs at 2 threads, three
    // different /mesh/fluid). Serial, the mesh is the same at any thread count.
    params.enable_multi_threading = false;
    let surface = splashsurf_lib::reconstruct_surface::<i64, f32>(&points, &params)
        .map_err(|e| SurfaceError::Reconstruction(format!("{e:#}")))?;
    let tri = surface.mesh;
    let (vertices, triangles) = canonical(&tri.vertices, &tri.triangles);
    mesh.vertices = vertices;
    mesh.triangles = triangles;
    Ok(mesh)
}

/// Vertices sorted by (x, y, z) and renumbered, triangles rotated to start at their smallest
/// index and sorted; duplicate vertices (equal coordinates) merged. The sorts run on rayon's
/// threads (38–56 ms serial for the 352×288 pipeline's 213–234 thousand vertices, measured);
/// their orders are total, so the result is the same at any thread count.
fn canonical(vertices: &[Vector3<f32>], triangles: &[[usize; 3]]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let cmp =
        |a: &Vector3<f32>, b: &Vector3<f32>| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z));
    let mut order: Vec<usize> = (0..vertices.len()).collect();
    // A total order (ties by index), so the parallel sort gives the serial one's result.
    order.par_sort_unstable_by(|&i, &j| cmp(&vertices[i], &vertices[j]).then(i.cmp(&j)));
    let mut new_index = vec![0u32; vertices.len()];
    let mut out: Vec<[f32; 3]> = Vec::with_capacity(vertices.len());
    let mut last: Option<&Vector3<f32>> = None;
    for &i in &order {
        let v = &vertices[i];
        if last.is_none_or(|l| cmp(l, v).is_ne()) {
            out.push([v.x, v.y, v.z]);
            last = Some(v);
        }
        new_index[i] = (out.len() - 1) as u32;
    }
    let mut tris: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| t.map(|i| new_index[i]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .map(|t| {
            let m = (0..3).min_by_key(|&k| t[k]).expect("three");
            [t[m], t[(m + 1) % 3], t[(m + 2) % 3]]
        })
        .collect();
    tris.par_sort_unstable();
    (out, tris)
}
