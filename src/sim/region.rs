//! The region of interest (`sph.region = "solids"`): only the water within a margin of each
//! solid is simulated with SPH (paper §5.1–5.2); the rest follows the video's volume particles
//! (§4.4) kinematically.
//!
//! Per video frame, on the video's column lattice:
//!
//! - A solid's *footprint* is the horizontal bounding box of its samples; a column is in the
//!   region when its axis lies within `margin` of a footprint, and in the *band* when it lies
//!   further out by at most `band` (two kernel supports: the band particles within h of the
//!   region see a full support of their own, so the region's edge feels the pressure of a whole
//!   fluid).
//! - The simulated particles are those of the region's columns, and the spray: a particle
//!   outside them that stands more than two spacings over the video's top of its column (one
//!   resting on the band's surface is not spray). A
//!   simulated particle that has left the region below that is dropped (its water is the
//!   video's again); the video's particles of a column that enters the region (a solid moving,
//!   on its path or its own, or entering) are added, but for those within a spacing of a
//!   solid's samples, which it holds (counted with the water the solids displaced, as is the
//!   water a solid displaces when it enters in the region).
//! - The band's particles move on a prescribed path ([`Prescribed`]): layer k of column c from
//!   its place in the frame's volume to its place in the next, linearly over the frame, with the
//!   volume's horizontal velocity and the vertical velocity of that path. They take part in
//!   every pair sum like the simulated ones but no force moves them.
//! - Beyond the band the water is the video's volume itself, logged with kind `Video`, each
//!   column stretched to its neighbours' mean top ([`smoothed_columns`]).
//!
//! So that no seam shows between the simulated surface and the video's, the logged positions of
//! the simulated particles within `blend` of the region's edge are shifted vertically by
//! w·(video top − simulated top) of their column, w rising linearly from 0 at `blend` inside the
//! margin to 1 at it and beyond ([`Region::blend_weight`]); a difference beyond two spacings (a
//! splash at the edge) is shifted by two spacings only. The shift is in the log only; the
//! simulation keeps its own state.
//!
//! At every frame the region exchanges water with the video through the columns within the
//! blend ([`RegionRun::exchange`]), so that it holds the next volume's particles over its
//! columns (what the video holds there at the end of the frame) less those its solids displaced
//! at the start (a floating solid displaces its own weight
//! whatever its heave). A sum over the region, not column by column: a disordered fluid's count
//! per column jitters by a particle or two, and evening that out column by column stacked
//! particles over the surface and threw them off as spray (measured). Without it the band is a wall whose
//! height moves: on the eq. 1 waves the region's water around the box stayed 2 px over the
//! video's level as a trough passed (measured), since no water could leave.
//!
//! A column simulated once stays so until it lies half the band beyond the margin
//! ([`Region::hold`]), so that a drifting solid does not hand its edge columns back and forth;
//! the band lies beyond that. A column that enters the region takes the video's particles, and
//! simulated particles that had strayed into it before are dropped.

use crate::artifact::ParticleSet;

use super::columns::{ByColumn, ColumnLattice};
use super::fluid::{Fluid, FluidState};
use super::grid::{bounds, clear_of};
use super::prescribed::Prescribed;
use super::solid::RigidBody;
use crate::ids;

/// The region's extent \[px\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// Columns whose axis lies within this of a solid's footprint are simulated.
    pub margin: f32,
    /// Width of the prescribed band around them.
    pub band: f32,
    /// Width of the blend inside the region's edge (at most `margin`).
    pub blend: f32,
}

/// The solids' horizontal bounding boxes [x_lo, y_lo, x_hi, y_hi].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Footprints(pub Vec<[f32; 4]>);

impl Footprints {
    /// One box per solid, from its samples.
    pub fn of<'a>(solids: impl IntoIterator<Item = &'a [[f32; 3]]>) -> Self {
        Self(
            solids
                .into_iter()
                .filter(|s| !s.is_empty())
                .map(|s| {
                    let (lo, hi) = bounds(s);
                    [lo[0], lo[1], hi[0], hi[1]]
                })
                .collect(),
        )
    }

    /// Horizontal distance from (x, y) to the nearest footprint (0 inside one; infinite with
    /// no solids).
    pub fn distance(&self, x: f32, y: f32) -> f32 {
        self.0
            .iter()
            .map(|b| {
                let dx = (b[0] - x).max(x - b[2]).max(0.0);
                let dy = (b[1] - y).max(y - b[3]).max(0.0);
                dx.hypot(dy)
            })
            .fold(f32::INFINITY, f32::min)
    }
}

/// Which zone a column is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Zone {
    Simulated,
    Band,
    Video,
}

impl Region {
    /// The zone of every column of `lattice` for `footprints`. A column simulated before
    /// (`previous`) stays so until it lies `hold` beyond the margin, so that a solid drifting
    /// by does not hand its edge columns back and forth; the band lies beyond that.
    pub fn zones(&self, lattice: &ColumnLattice, footprints: &Footprints, previous: Option<&[Zone]>) -> Vec<Zone> {
        let hold = self.hold();
        (0..lattice.len())
            .map(|c| {
                let [x, y] = lattice.axis(c);
                let d = footprints.distance(x, y);
                let was = previous.is_some_and(|p| p[c] == Zone::Simulated);
                if d <= self.margin || (was && d <= self.margin + hold) {
                    Zone::Simulated
                } else if d <= self.margin + hold + self.band {
                    Zone::Band
                } else {
                    Zone::Video
                }
            })
            .collect()
    }

    /// How far beyond the margin a simulated column stays simulated: half the band.
    pub fn hold(&self) -> f32 {
        self.band / 2.0
    }

    /// The blend's weight at horizontal distance `d` from the footprints (see the module doc).
    pub fn blend_weight(&self, d: f32) -> f32 {
        if self.blend <= 0.0 { 0.0 } else { ((d - (self.margin - self.blend)) / self.blend).clamp(0.0, 1.0) }
    }
}

/// The band's particles between two volumes by column: layer k of a band column from its
/// place in `prev` (its place in `next` where `prev`'s column is shorter) to its place in
/// `next`, over `duration` seconds.
pub fn band_path(
    band: impl Iterator<Item = usize>,
    prev: (&ByColumn, &[[f32; 3]]),
    next: (&ByColumn, &[[f32; 3]], &[[f32; 3]]),
    duration: f32,
) -> Prescribed {
    let (pc, pp) = prev;
    let (nc, np, nv) = next;
    let mut out = Prescribed { rate: 1.0 / duration, ..Prescribed::default() };
    for c in band {
        let old = pc.column(c);
        for (k, &i) in nc.column(c).iter().enumerate() {
            let to = np[i as usize];
            let from = old.get(k).map_or(to, |&j| pp[j as usize]);
            let v = nv[i as usize];
            out.from.push(from);
            out.to.push(to);
            out.velocity.push([v[0], v[1], (to[2] - from[2]) / duration]);
        }
    }
    out
}

/// What one frame's partition did (logged in `/sph/state/stats`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RegionCounts {
    /// Particles simulated (spray included) and prescribed in the band.
    pub simulated: usize,
    pub band: usize,
    /// Simulated particles that stand over the video's water outside the region.
    pub spray: usize,
    /// Simulated particles dropped (they left the region) and the video's added (columns that
    /// entered it).
    pub dropped: usize,
    pub added: usize,
}

/// The region of interest across frames: the video's last volume by column, the zones and
/// footprints it was partitioned by, and the next id for water that enters the region.
pub struct RegionRun {
    pub region: Region,
    lattice: ColumnLattice,
    zones: Vec<Zone>,
    footprints: Footprints,
    video: ParticleSet,
    columns: ByColumn,
    /// The video's particles as logged: each column stretched to its neighbours' mean top
    /// ([`smoothed_columns`]).
    logged_video: Vec<[f32; 3]>,
    /// The next new fluid id ([`ids::next_fluid`]).
    next_id: u32,
    /// The particles the solids displaced at the start (see the module doc).
    displaced: usize,
    pub counts: RegionCounts,
}

fn footprints_of(bodies: &[RigidBody]) -> Footprints {
    let points: Vec<Vec<[f32; 3]>> = bodies.iter().map(RigidBody::points).collect();
    Footprints::of(points.iter().map(Vec::as_slice))
}

impl RegionRun {
    /// Keeps the particles of `fluid` (the first volume placed around the solids, which took
    /// `displaced` particles of it) that lie in the region's columns and starts the band where
    /// `volume` has it, at rest for `frame_time`.
    pub fn start(
        region: Region,
        lattice: ColumnLattice,
        fluid: &mut Fluid,
        (volume, displaced): (&ParticleSet, usize),
        frame_time: f32,
    ) -> Self {
        let footprints = footprints_of(&fluid.bodies);
        let zones = region.zones(&lattice, &footprints, None);
        let columns = ByColumn::of(&lattice, &volume.position);
        let st = &fluid.state;
        let keep: Vec<usize> = (0..st.len())
            .filter(|&i| zones[lattice.column(st.position[i][0], st.position[i][1])] == Zone::Simulated)
            .collect();
        let next_id = ids::after(&st.id);
        let mut run = Self {
            region,
            lattice,
            zones,
            footprints,
            logged_video: smoothed_columns(&lattice, &columns, &volume.position),
            video: volume.clone(),
            columns,
            next_id,
            displaced,
            counts: RegionCounts::default(),
        };
        let band = run.band_path(&run.columns, &volume.position, frame_time);
        let dynamic = keep.iter().map(|&i| (st.id[i], st.position[i], st.velocity[i])).collect();
        run.install(fluid, dynamic, band);
        run
    }

    /// Counts `n` more particles of the region's water as held by its solids (a solid that
    /// entered in it displaced them), so that the exchange at its edge does not make them up.
    pub fn displace(&mut self, n: usize) {
        self.displaced += n;
    }

    /// Partitions the water again for the solids' places now (see the module doc) and sets the
    /// band on its path from the last volume to `volume` over `duration` seconds.
    pub fn next_frame(&mut self, fluid: &mut Fluid, volume: &ParticleSet, duration: f32) {
        let footprints = footprints_of(&fluid.bodies);
        let zones = self.region.zones(&self.lattice, &footprints, Some(&self.zones));
        let tops = self.columns.tops(&self.video.position);
        let (st, spacing) = (&fluid.state, fluid.params.spacing);
        let mut counts = RegionCounts::default();
        let mut dynamic = Vec::with_capacity(st.len());
        // The kept particles of each edge column (the blend's), for the exchange below.
        let weight: Vec<f32> = (0..zones.len())
            .map(|c| {
                let [x, y] = self.lattice.axis(c);
                if zones[c] == Zone::Simulated { self.region.blend_weight(footprints.distance(x, y)) } else { 0.0 }
            })
            .collect();
        let mut edge: Vec<Vec<usize>> = vec![Vec::new(); zones.len()];
        for i in (0..st.len()).filter(|&i| ids::is_fluid(st.id[i])) {
            let x = st.position[i];
            let c = self.lattice.column(x[0], x[1]);
            // A column that enters the region takes the video's particles; what strayed into
            // it from the region before is dropped with the rest outside it (spray apart).
            let stays = zones[c] == Zone::Simulated && self.zones[c] == Zone::Simulated;
            let spray = x[2] > tops[c] + 2.0 * spacing;
            if stays || spray {
                counts.spray += usize::from(spray && !stays);
                if stays && !spray && weight[c] > 0.0 {
                    edge[c].push(dynamic.len());
                }
                dynamic.push((st.id[i], x, st.velocity[i]));
            } else {
                counts.dropped += 1;
            }
        }
        // The video's particles of the columns entering the region, less those within a
        // spacing of a solid's samples (a solid that entered or moved over them holds them).
        let entering: Vec<usize> = (0..zones.len())
            .filter(|&c| zones[c] == Zone::Simulated && self.zones[c] != Zone::Simulated)
            .flat_map(|c| self.columns.column(c).iter().map(|&j| j as usize))
            .collect();
        let samples: Vec<[f32; 3]> = fluid.bodies.iter().flat_map(RigidBody::points).collect();
        let points: Vec<[f32; 3]> = entering.iter().map(|&j| self.video.position[j]).collect();
        let clear = clear_of(&samples, &points, spacing);
        self.displaced += entering.len() - clear.len();
        for j in clear.into_iter().map(|k| entering[k]) {
            dynamic.push((self.next_id, self.video.position[j], self.video.velocity[j]));
            self.next_id = ids::next_fluid(self.next_id);
            counts.added += 1;
        }
        // The exchange at the edge (see the module doc), to the next volume's count.
        let columns = ByColumn::of(&self.lattice, &volume.position);
        let held: usize =
            (0..zones.len()).filter(|&c| zones[c] == Zone::Simulated).map(|c| columns.column(c).len()).sum();
        let balance = held as f32 - self.displaced as f32 - (dynamic.len() - counts.spray) as f32;
        let gone = self.exchange(&mut dynamic, balance, (&edge, &weight), &tops, spacing, &mut counts);
        let mut k = 0;
        dynamic.retain(|_| {
            k += 1;
            !gone.get(k - 1).copied().unwrap_or(false)
        });
        (self.zones, self.footprints) = (zones, footprints);
        let band = band_path(
            (0..self.zones.len()).filter(|&c| self.zones[c] == Zone::Band),
            (&self.columns, &self.video.position),
            (&columns, &volume.position, &volume.velocity),
            duration,
        );
        self.logged_video = smoothed_columns(&self.lattice, &columns, &volume.position);
        (self.video, self.columns, self.counts) = (volume.clone(), columns, counts);
        self.install(fluid, dynamic, band);
    }

    /// The exchange of water at the region's edge (see the module doc): `balance` particles to
    /// add (negative: to take away) through the edge columns, where `edge[c]` holds the indices
    /// in `dynamic` of the simulated particles of edge column c (weight `weight[c]` > 0). Taken
    /// away are the particles standing highest over the video's top of their column (`tops`),
    /// times the weight; added, one a column at most, on top of the columns furthest below it.
    /// Marks the taken particles (the added are appended).
    fn exchange(
        &mut self,
        dynamic: &mut Vec<(u32, [f32; 3], [f32; 3])>,
        balance: f32,
        (edge, weight): (&[Vec<usize>], &[f32]),
        tops: &[f32],
        spacing: f32,
        counts: &mut RegionCounts,
    ) -> Vec<bool> {
        let mut gone = vec![false; dynamic.len()];
        let ring: Vec<usize> = (0..edge.len()).filter(|&c| weight[c] > 0.0 && !edge[c].is_empty()).collect();
        let n = balance.abs().round() as usize;
        if balance < 0.0 {
            let mut above: Vec<(f32, usize)> = ring
                .iter()
                .flat_map(|&c| edge[c].iter().map(move |&k| (c, k)))
                .map(|(c, k)| (weight[c] * (dynamic[k].1[2] - tops[c]), k))
                .collect();
            above.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            for &(_, k) in above.iter().take(n) {
                gone[k] = true;
                counts.dropped += 1;
            }
        } else if n > 0 {
            let top_of = |c: usize| edge[c].iter().map(|&k| dynamic[k].1[2]).fold(f32::MIN, f32::max);
            let mut below: Vec<(f32, usize, f32)> =
                ring.iter().map(|&c| (weight[c] * (tops[c] - top_of(c)), c, top_of(c))).collect();
            below.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            for &(_, c, top) in below.iter().take(n) {
                let Some(&j) = self.columns.column(c).last() else { continue };
                let [x, y] = self.lattice.axis(c);
                dynamic.push((self.next_id, [x, y, top + spacing], self.video.velocity[j as usize]));
                self.next_id = ids::next_fluid(self.next_id);
                counts.added += 1;
            }
        }
        gone
    }

    /// The band's path at rest where `position` (by `columns`) has it, over `duration`.
    fn band_path(&self, columns: &ByColumn, position: &[[f32; 3]], duration: f32) -> Prescribed {
        let band = (0..self.zones.len()).filter(|&c| self.zones[c] == Zone::Band);
        let zero = vec![[0.0; 3]; position.len()];
        band_path(band, (columns, position), (columns, position, &zero), duration)
    }

    /// The fluid's state: the simulated particles, then the band's at the start of its path.
    fn install(&mut self, fluid: &mut Fluid, dynamic: Vec<(u32, [f32; 3], [f32; 3])>, band: Prescribed) {
        self.counts.simulated = dynamic.len();
        self.counts.band = band.len();
        let n = dynamic.len() + band.len();
        let (mut id, mut position, mut velocity) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for (i, x, v) in dynamic {
            id.push(i);
            position.push(x);
            velocity.push(v);
        }
        id.extend((0..band.len()).map(ids::prescribed));
        position.extend_from_slice(&band.from);
        velocity.extend_from_slice(&band.velocity);
        fluid.state = FluidState::with_ids(id, position, velocity);
        fluid.prescribed = Some(band);
    }

    /// The water to log: the simulated particles' indices in `state` with their blend shifts,
    /// and the indices in [`Self::video`] of the video's particles beyond the region.
    /// A simulated particle that strayed out of the region's columns during the frame is left
    /// out, spray apart: the video's particles stand for its water there (the next partition
    /// drops it).
    pub fn logged(&self, state: &FluidState) -> (Vec<usize>, Vec<f32>, Vec<usize>) {
        let tops = self.columns.tops(&self.video.position);
        let kept = |x: [f32; 3]| {
            let c = self.lattice.column(x[0], x[1]);
            self.zones[c] == Zone::Simulated || x[2] > tops[c] + 2.0 * self.lattice.spacing
        };
        let simulated: Vec<usize> =
            (0..state.len()).filter(|&i| ids::is_fluid(state.id[i]) && kept(state.position[i])).collect();
        let video: Vec<usize> = (0..self.zones.len())
            .filter(|&c| self.zones[c] != Zone::Simulated)
            .flat_map(|c| self.columns.column(c).iter().map(|&i| i as usize))
            .collect();
        let sim_pos: Vec<[f32; 3]> = simulated.iter().map(|&i| state.position[i]).collect();
        let shifts = blend_shifts(&self.region, &self.footprints, &self.lattice, &sim_pos, &self.logged_video);
        (simulated, shifts, video)
    }

    /// The video's last volume.
    pub fn video(&self) -> &ParticleSet {
        &self.video
    }

    /// The video's particles as logged, by the volume's indices.
    pub fn logged_video(&self) -> &[[f32; 3]] {
        &self.logged_video
    }
}

/// The mean of `value` over column `c` and its neighbours in the lattice, where it is finite
/// (`None` where it is nowhere).
fn neighbour_mean(lattice: &ColumnLattice, c: usize, value: impl Fn(usize) -> f32) -> Option<f32> {
    let [nx, ny] = lattice.dims.map(|d| d as isize);
    let (i, j) = ((c as isize) % nx, (c as isize) / nx);
    let (mut sum, mut n) = (0.0f32, 0u32);
    for (a, b) in (i - 1..=i + 1).flat_map(|a| (j - 1..=j + 1).map(move |b| (a, b))) {
        if a < 0 || b < 0 || a >= nx || b >= ny {
            continue;
        }
        let v = value((b * nx + a) as usize);
        if v.is_finite() {
            sum += v;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f32)
}

/// The volume's particles `position` (by `columns`) with each column stretched from its lowest
/// particle so that its top stands at the mean top of the column and its eight neighbours. A
/// hydrostatic volume holds a whole number of gaps per column, so its tops step by up to a gap
/// between neighbours (the rounding, `recon::volume::diffuse`); the simulation relaxes those
/// steps in its first steps, the logged video water would keep them, and its mesh showed them
/// as terraces beside the simulated water's smooth surface (seen on the eq. 1 waves' frames).
pub fn smoothed_columns(lattice: &ColumnLattice, columns: &ByColumn, position: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let tops = columns.tops(position);
    let mut out = position.to_vec();
    for c in 0..lattice.len() {
        let members = columns.column(c);
        let (Some(&first), Some(&last)) = (members.first(), members.last()) else { continue };
        let (bottom, top) = (position[first as usize][2], position[last as usize][2]);
        let Some(mean) = neighbour_mean(lattice, c, |k| tops[k]) else { continue };
        if top <= bottom {
            continue;
        }
        let stretch = (mean - bottom) / (top - bottom);
        for &k in members {
            let z = &mut out[k as usize][2];
            *z = bottom + (*z - bottom) * stretch;
        }
    }
    out
}

/// Vertical shifts of the logged simulated particles (see the module doc): per particle, the
/// blend's w times the video's top minus the simulation's over its column, both the highest
/// particle whose nearest axis is the column's, averaged over the column and its eight
/// neighbours where both have one (a disordered fluid's top particle is not always its own
/// column's); 0 outside the blend.
pub fn blend_shifts(
    region: &Region,
    footprints: &Footprints,
    lattice: &ColumnLattice,
    simulated: &[[f32; 3]],
    video: &[[f32; 3]],
) -> Vec<f32> {
    let tops = |points: &[[f32; 3]]| {
        let mut top = vec![f32::NEG_INFINITY; lattice.len()];
        for x in points {
            let c = lattice.column(x[0], x[1]);
            top[c] = top[c].max(x[2]);
        }
        top
    };
    let (sim, vid) = (tops(simulated), tops(video));
    let difference: Vec<f32> =
        (0..lattice.len()).map(|c| neighbour_mean(lattice, c, |k| vid[k] - sim[k]).unwrap_or(0.0)).collect();
    let limit = 2.0 * lattice.spacing;
    simulated
        .iter()
        .map(|x| {
            let d = footprints.distance(x[0], x[1]);
            let w = if d <= region.margin + region.hold() { region.blend_weight(d) } else { 0.0 };
            if w <= 0.0 { 0.0 } else { w * difference[lattice.column(x[0], x[1])].clamp(-limit, limit) }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> ColumnLattice {
        ColumnLattice { origin: [0.0, 0.0], spacing: 2.0, dims: [20, 10], smoothing: 1.0 }
    }

    #[test]
    fn zones_ring_the_footprint_at_the_margin_and_the_band() {
        let region = Region { margin: 6.0, band: 4.0, blend: 2.0 };
        let fp = Footprints::of([&[[10.0, 8.0, 5.0], [14.0, 12.0, 5.0]][..]]);
        let zones = region.zones(&lattice(), &fp, None);
        // Brute force: each axis's distance to the box [10, 14] × [8, 12].
        for (c, z) in zones.iter().enumerate() {
            let [x, y] = lattice().axis(c);
            let d = ((10.0 - x).max(x - 14.0).max(0.0f32)).hypot((8.0 - y).max(y - 12.0).max(0.0));
            let want = if d <= 6.0 {
                Zone::Simulated
            } else if d <= 12.0 {
                Zone::Band
            } else {
                Zone::Video
            };
            assert_eq!(*z, want, "column {c} at ({x}, {y})");
        }
        assert!(zones.contains(&Zone::Video) && zones.contains(&Zone::Band));
        assert!(region.zones(&lattice(), &Footprints::default(), None).iter().all(|z| *z == Zone::Video));
        // Moved 1.5 px: the columns simulated before and within the hold stay simulated.
        let moved = Footprints::of([&[[11.5, 8.0, 5.0], [15.5, 12.0, 5.0]][..]]);
        let held = region.zones(&lattice(), &moved, Some(&zones));
        for (c, z) in held.iter().enumerate() {
            let [x, y] = lattice().axis(c);
            let d = moved.distance(x, y);
            let want = if d <= 6.0 || (zones[c] == Zone::Simulated && d <= 8.0) {
                Zone::Simulated
            } else if d <= 12.0 {
                Zone::Band
            } else {
                Zone::Video
            };
            assert_eq!(*z, want, "column {c}");
        }
        assert!((0..held.len()).any(|c| held[c] == Zone::Simulated && moved.distance(lattice().axis(c)[0], lattice().axis(c)[1]) > 6.0));
        assert_eq!(region.blend_weight(3.0), 0.0);
        assert_eq!(region.blend_weight(5.0), 0.5);
        assert_eq!(region.blend_weight(6.0), 1.0);
    }

    #[test]
    fn smoothed_columns_take_the_mean_top_of_their_neighbours() {
        let l = ColumnLattice { origin: [0.0, 0.0], spacing: 2.0, dims: [3, 1], smoothing: 1.0 };
        // Tops 6, 9, 6 over a bed at 0 (three, four and three layers).
        let p = vec![
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 3.0],
            [0.0, 0.0, 6.0],
            [2.0, 0.0, 0.0],
            [2.0, 0.0, 3.0],
            [2.0, 0.0, 6.0],
            [2.0, 0.0, 9.0],
            [4.0, 0.0, 0.0],
            [4.0, 0.0, 3.0],
            [4.0, 0.0, 6.0],
        ];
        let s = smoothed_columns(&l, &ByColumn::of(&l, &p), &p);
        let z: Vec<f32> = s.iter().map(|x| x[2]).collect();
        // Means: (6 + 9) / 2 = 7.5 at the ends, 7 in the middle; the bed layers stay.
        let want = [0.0, 3.75, 7.5, 0.0, 7.0 / 3.0, 14.0 / 3.0, 7.0, 0.0, 3.75, 7.5];
        assert!(z.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5), "{z:?}");
        assert!(s.iter().zip(&p).all(|(a, b)| a[0] == b[0] && a[1] == b[1]));
    }

    #[test]
    fn the_band_runs_each_layer_from_the_last_volume_to_the_next() {
        let l = lattice();
        // Column 0: two layers then three; column 1: one layer throughout.
        let prev = vec![[0.0, 0.0, 1.0], [2.0, 0.0, 3.0], [0.0, 0.0, 3.0]];
        let next = vec![[0.0, 0.0, 1.5], [0.0, 0.0, 3.5], [0.0, 0.0, 5.5], [2.0, 0.0, 2.0]];
        let vel = vec![[1.0, 2.0, 9.0]; 4];
        let (pc, nc) = (ByColumn::of(&l, &prev), ByColumn::of(&l, &next));
        assert_eq!(pc.column(0), &[0, 2]);
        assert_eq!(pc.tops(&prev)[..2], [3.0, 3.0]);
        let band = band_path([0usize, 1].into_iter(), (&pc, &prev), (&nc, &next, &vel), 0.5);
        assert_eq!(band.from, vec![[0.0, 0.0, 1.0], [0.0, 0.0, 3.0], [0.0, 0.0, 5.5], [2.0, 0.0, 3.0]]);
        assert_eq!(band.to, vec![next[0], next[1], next[2], next[3]]);
        assert_eq!(band.velocity[0], [1.0, 2.0, 1.0]);
        assert_eq!(band.velocity[2], [1.0, 2.0, 0.0]);
        assert_eq!(band.velocity[3], [1.0, 2.0, -2.0]);
        let mut half = band.clone();
        half.progress = 0.5;
        assert_eq!(half.position(1), [0.0, 0.0, 3.25]);
    }

    #[test]
    fn the_blend_takes_the_edge_to_the_videos_top_and_leaves_the_inside() {
        let region = Region { margin: 8.0, band: 4.0, blend: 4.0 };
        let fp = Footprints::of([&[[0.0, 0.0, 0.0], [2.0, 2.0, 0.0]][..]]);
        // Simulated tops at 10 along x; the video's at 12.
        let sim: Vec<[f32; 3]> = (0..7).map(|i| [2.0 + 2.0 * i as f32, 1.0, 10.0]).collect();
        let video: Vec<[f32; 3]> = (0..12).map(|i| [2.0 * i as f32, 1.0, 12.0]).collect();
        let l = ColumnLattice { origin: [0.0, 1.0], spacing: 2.0, dims: [12, 1], smoothing: 1.0 };
        let shifts = blend_shifts(&region, &fp, &l, &sim, &video);
        // At d = 0, 2, 4 (w = 0), 6 (w = 0.5), 8 (w = 1, on the edge), 10 (held: w = 1), 12
        // (beyond the hold: none).
        assert_eq!(shifts, vec![0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 0.0]);
        // A splash over the edge is taken down by two spacings at most.
        let splash = blend_shifts(&region, &fp, &l, &[[10.0, 1.0, 30.0]], &video);
        assert_eq!(splash, vec![-4.0]);
    }
}
