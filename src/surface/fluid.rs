//! The fluid surface (paper §5.4): marching cubes over the SPH colour field of the particles,
//! by `splashsurf_lib` (Löschner et al.): each particle of radius R carries the volume of a
//! lattice cell, the field is the kernel-weighted sum of those volumes (cubic spline of
//! compact support 2·`mesh.smoothing_length`·R), and the surface is its `mesh.iso` level set,
//! triangulated on a grid of cell edge `mesh.cell_size` (in px). With `mesh.particles =
//! "band"` only the particles near the top of each column (and the splashes and side walls)
//! are meshed: most of the water is a height field under the video's surface, and its
//! interior only costs time.
//!
//! Thin spray is drawn as droplets: a splash particle with fewer than [`DROPLET_NEIGHBOURS`]
//! other water particles within the kernel support would become a faceted blob the size of
//! the kernel, so it is left out of the field and drawn as a small sphere of its own volume,
//! (2R)³, instead (a 48-triangle sphere scaled to that volume exactly).
//!
//! The result is put in a canonical order — vertices sorted by their coordinates, triangles
//! by their sorted vertex indices — so that the logged mesh depends only on the particles and
//! not on how the reconstruction's subdomains were scheduled on threads.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::artifact::TriMesh;
use crate::sim::columns::ColumnBins;
use crate::sim::grid::{NeighbourGrid, bounds};

/// A splash particle with fewer other water particles than this within the kernel support is
/// a droplet.
pub const DROPLET_NEIGHBOURS: usize = 4;

/// Rings of latitude of a droplet's sphere (and half its meridians): 48 triangles.
const DROPLET_RINGS: usize = 4;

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
    /// The kernel's compact support \[px\].
    pub fn support(&self) -> f32 {
        2.0 * self.smoothing_length * self.particle_radius
    }

    /// Depth of the band [`surface_band`] keeps: the support and two cells.
    pub fn band_depth(&self) -> f32 {
        self.support() + 2.0 * self.cell_size
    }
}

/// The particles the visible surface needs: in every column of 2R (see [`ColumnBins`]) those
/// within `depth` of the column's highest fluid particle, all splash particles, and the whole
/// columns within `border` columns of the edge (the water's side walls). With `depth` at least
/// the kernel support plus a cell, the colour field near the top — and so the top surface —
/// is the full set's; underneath, the mesh closes over the band instead of the bed, which no
/// camera above the water sees.
pub fn surface_band(positions: &[[f32; 3]], splash: &[bool], spacing: f32, depth: f32, border: usize) -> Vec<usize> {
    let columns = ColumnBins::new(positions, spacing);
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

/// The water's surface: the droplets of the thin spray ([`isolated_spray`]) and the field's
/// surface of the rest, of their surface band when `p.band` (`splash` marks the splash
/// particles).
pub fn water_mesh(positions: &[[f32; 3]], splash: &[bool], p: &SurfaceParams) -> Result<TriMesh, SurfaceError> {
    check_finite(positions)?;
    let isolated = isolated_spray(positions, splash, p.support());
    let body: Vec<usize> = (0..positions.len()).filter(|&i| !isolated[i]).collect();
    let keep = if p.band {
        let (points, flags): (Vec<[f32; 3]>, Vec<bool>) = body.iter().map(|&i| (positions[i], splash[i])).unzip();
        let spacing = 2.0 * p.particle_radius;
        let border = (p.support() / spacing).ceil() as usize + 1;
        surface_band(&points, &flags, spacing, p.band_depth(), border).into_iter().map(|k| body[k]).collect()
    } else {
        body
    };
    let (mut vertices, mut triangles) = field_surface(&keep.iter().map(|&i| positions[i]).collect::<Vec<_>>(), p)?;
    let drops: Vec<[f32; 3]> = (0..positions.len()).filter(|&i| isolated[i]).map(|i| positions[i]).collect();
    let (sphere, faces) = droplet(p.particle_radius);
    for c in drops {
        let base = vertices.len();
        vertices.extend(sphere.iter().map(|v| Vector3::new(c[0] + v[0], c[1] + v[1], c[2] + v[2])));
        triangles.extend(faces.iter().map(|t| t.map(|k| base + k as usize)));
    }
    Ok(named_mesh(&vertices, &triangles))
}

/// Per particle, whether it is thin spray: a splash particle with fewer than
/// [`DROPLET_NEIGHBOURS`] others within `support`.
pub fn isolated_spray(positions: &[[f32; 3]], splash: &[bool], support: f32) -> Vec<bool> {
    let mut out = vec![false; positions.len()];
    if !splash.iter().any(|&s| s) {
        return out;
    }
    let (lo, hi) = bounds(positions);
    let mut grid = NeighbourGrid::new(support, lo, hi);
    grid.build(positions);
    for (i, o) in out.iter_mut().enumerate().filter(|(i, _)| splash[*i]) {
        let x = positions[i];
        let mut near = 0;
        grid.for_each_near(x, |slot| {
            let j = grid.particle(slot);
            let q = positions[j];
            if j != i && (0..3).map(|a| (x[a] - q[a]).powi(2)).sum::<f32>() < support * support {
                near += 1;
            }
        });
        *o = near < DROPLET_NEIGHBOURS;
    }
    out
}

/// A droplet's sphere about the origin whose enclosed volume is a particle's, (2R)³.
fn droplet(radius: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let (unit, faces) = crate::surface::solid::sphere_mesh(1.0, DROPLET_RINGS);
    let volume: f64 = faces
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| Vector3::from(unit[k as usize].map(f64::from)));
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    let scale = ((2.0 * f64::from(radius)).powi(3) / volume).cbrt() as f32;
    (unit.iter().map(|v| v.map(|c| c * scale)).collect(), faces)
}

fn check_finite(positions: &[[f32; 3]]) -> Result<(), SurfaceError> {
    match positions.iter().find(|x| x.iter().any(|v| !v.is_finite())) {
        Some(x) => Err(SurfaceError::NotFinite(*x)),
        None => Ok(()),
    }
}

/// The closed surface around `positions` (empty for no particles).
pub fn fluid_mesh(positions: &[[f32; 3]], p: &SurfaceParams) -> Result<TriMesh, SurfaceError> {
    check_finite(positions)?;
    let (vertices, triangles) = field_surface(positions, p)?;
    Ok(named_mesh(&vertices, &triangles))
}

/// The fluid mesh of `vertices` and `triangles`, in the canonical order.
fn named_mesh(vertices: &[Vector3<f32>], triangles: &[[usize; 3]]) -> TriMesh {
    let (vertices, triangles) = canonical(vertices, triangles);
    TriMesh { name: "fluid".into(), vertices, triangles, color: WATER }
}

/// A mesh as splashsurf returns it: vertices and triangles by vertex index.
type RawMesh = (Vec<Vector3<f32>>, Vec<[usize; 3]>);

/// splashsurf's surface of the colour field of `positions` (finite), as it returns it.
fn field_surface(positions: &[[f32; 3]], p: &SurfaceParams) -> Result<RawMesh, SurfaceError> {
    if positions.is_empty() {
        return Ok((Vec::new(), Vec::new()));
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
    Ok((tri.vertices, tri.triangles))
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
